"""The search over estimator settings (thesis: "Finding optimal algorithm settings"; SPEC §6;
docs/search.md): the search space (:mod:`.space`), the strategy interface (:mod:`.base`),
the genetic algorithm (:mod:`.ga`) and random search (:mod:`.random_search`), the genetic
operators (:mod:`.operators`), parallel and distributed evaluation (:mod:`.parallel`) and
resumable runs on disk (:mod:`.run`)."""

from evo.search.base import HallOfFame, Strategy
from evo.search.ga import GeneticAlgorithm
from evo.search.random_search import RandomSearch
from evo.search.space import DEFAULT_SPACE, Gene, SearchSpace, load_space, save_space

__all__ = ["HallOfFame", "Strategy", "GeneticAlgorithm", "RandomSearch", "DEFAULT_SPACE", "Gene", "SearchSpace",
           "load_space", "save_space"]

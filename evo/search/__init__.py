"""The search over estimator settings (thesis: "Finding optimal algorithm settings"; SPEC §6;
docs/search.md): the generic gene space (:mod:`.genes`), the strategy interface
(:mod:`.base`) and the strategies by name (:mod:`.registry`: :mod:`.ga`,
:mod:`.random_search`), the genetic operators (:mod:`.operators`), parallel and distributed
evaluation (:mod:`.parallel`), the run loop and its callbacks (:mod:`.loop`,
:mod:`.callbacks`), run settings (:mod:`.settings`), run folders (:mod:`.folder`,
:mod:`.run`) and the conversion of older run folders (:mod:`.convert`). Nothing here knows an
estimator's config: each estimator family's codec (:mod:`evo.estimator.family`) does."""

from evo.search.base import HallOfFame, Param, Strategy
from evo.search.ga import GeneticAlgorithm
from evo.search.genes import Gene, GeneSpace
from evo.search.random_search import RandomSearch

__all__ = ["HallOfFame", "Param", "Strategy", "GeneticAlgorithm", "Gene", "GeneSpace", "RandomSearch"]

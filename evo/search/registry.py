"""Search strategies by name (docs/search.md "Strategies", "Adding a strategy"): what
``--strategy`` accepts. An unknown name is an error, never a fallback.

Adding a strategy is one module (a :class:`~evo.search.base.Strategy` subclass with its
``name``, ``summary`` and declared ``parameters``) plus one line in :data:`STRATEGIES`, or a
call to :func:`register_strategy`.
"""

from __future__ import annotations

from evo.errors import ConfigError
from evo.search.base import Param, Strategy
from evo.search.cma import CmaEs
from evo.search.ga import GeneticAlgorithm
from evo.search.niche import NicheSearch
from evo.search.random_search import RandomSearch

#: name -> strategy class.
STRATEGIES: dict[str, type[Strategy]] = {s.name: s for s in (
    GeneticAlgorithm,
    RandomSearch,
    CmaEs,
    NicheSearch,
)}
DEFAULT_STRATEGY = "niche"   # ahead of the peers (docs/search.md "Search power"; issue 12)


def register_strategy(cls: type[Strategy]) -> type[Strategy]:
    """Add a strategy class (usable as a decorator); a name may be registered once."""
    if cls.name in STRATEGIES and STRATEGIES[cls.name] is not cls:
        raise ConfigError(f"strategy {cls.name!r} is registered already")
    STRATEGIES[cls.name] = cls
    return cls


def get_strategy(name: str) -> type[Strategy]:
    try:
        return STRATEGIES[name]
    except KeyError:
        raise ConfigError(f"unknown strategy {name!r}; known: {', '.join(STRATEGIES)}") from None


def all_parameters() -> dict[str, list[tuple[str, Param]]]:
    """Parameter name -> the (strategy, declaration) pairs that declare it (for CLI flags)."""
    out: dict[str, list[tuple[str, Param]]] = {}
    for name, cls in STRATEGIES.items():
        for p in cls.parameters:
            out.setdefault(p.name, []).append((name, p))
    return out

"""Scenario sources: what the fitness, the evaluator and the reports score on (SPEC §4, §6,
§7). A simulated spec (:class:`~evo.fitness.scenario.ScenarioSpec`), a motion-capture clip
(:class:`~evo.mocap.scenario.MocapSpec`) and, later, a recorded live session each implement
:class:`ScenarioSource`: a frozen, hashable description whose ``simulate()`` is a pure
function of it.

``key()`` is a digest of everything the scenario depends on (for a clip, the file's content
too); it is computed once per object (:func:`cached`), since the parallel evaluator asks for
it on every evaluation.
"""

from __future__ import annotations

from typing import Any, Callable, Protocol, runtime_checkable

from evo.arm.geometry import ArmGeometry


@runtime_checkable
class ScenarioSource(Protocol):
    """A source of one scenario (frames with known truth, and the arm the estimator assumes)."""

    @property
    def label(self) -> str:
        """A name for tables (unique within a set)."""

    @property
    def group(self) -> str:
        """What scores are aggregated under: a regime, a fixed T, "mocap", ..."""

    @property
    def geometry(self) -> ArmGeometry:
        """The true arm of the scenario (the estimator is given its ``nominal()``)."""

    def key(self) -> str:
        """A stable digest of the scenario's content, computed once."""

    def simulate(self) -> Any:
        """The :class:`~evo.fitness.scenario.Scenario`: a pure function of the source."""


def cached(obj: Any, name: str, compute: Callable[[], Any]) -> Any:
    """``compute()`` once per (frozen) object, kept in its ``__dict__`` under ``name``."""
    d = obj.__dict__
    if name not in d:
        object.__setattr__(obj, name, compute())
    return d[name]

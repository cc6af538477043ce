"""The estimator-family protocol (thesis: "Algorithm implementation", "Future work"; SPEC §5):
what every estimator evo can run, score, search and export provides.

A family is one package of its own (the thesis's climber: :mod:`evo.estimator.climber`; the
baselines: :mod:`evo.estimator.baselines`) described by a :class:`Family` record and named
in :mod:`evo.estimator.registry`. The rest of evo sees only this:

- a frozen **config** type with a ``provenance`` tuple (``without_provenance()``),
- ``load`` / ``dump``: plain data (a TOML table) to a validated config and back; a family
  other than the climber writes ``family = "<name>"`` at the top of its files,
- ``make(config, geometry)``: a :class:`StreamEstimator` (``reset`` / ``step`` / ``run``),
- for a searchable family, its **codec**: ``space_from_dict`` / ``default_space`` give a
  :class:`Codec` (genes, ``decode``, ``encode``, ``key``, ``to_dict``, ``seeds``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.errors import StreamError
from evo.search.genes import GeneSpace


class StreamEstimator(Protocol):
    """A causal estimator for one arm: ``step`` never looks at a later reading.

    ``gyro`` is the MotionPlus rates (rad/s, each unit's own frame, shape (3, 3) a frame or
    (N, 3, 3) a stream), or None for a stream without gyros; a frame whose gyro row is NaN
    has none (a MotionPlus gap). An estimator that does not use gyros ignores them; one
    whose config needs them refuses a stream without them (:func:`require_gyro`)."""

    def reset(self) -> None:
        """Forget the stream: the next frame is a first frame."""

    def step(self, t: float, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        """The pose (7,) at time ``t`` from this frame's readings (3, 3) in m/s²."""

    def run(self, t: np.ndarray, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        """Angles (N, 7) of a whole stream from its start."""


def stream_frame(t: float, readings: np.ndarray, last_t: float | None) -> tuple[np.ndarray, np.ndarray]:
    """One streamed frame checked as every estimator's ``step`` checks it: readings (3, 3)
    finite, time after the last one; as the (1,) and (1, 3, 3) arrays a batch call takes."""
    r = np.asarray(readings, dtype=float).reshape(1, 3, 3)
    if not np.all(np.isfinite(r)):
        raise ValueError("readings must be finite numbers")
    if last_t is not None and not t > last_t:
        raise ValueError(f"frame times must increase: {t} after {last_t}")
    return np.array([t], dtype=float), r


def gyro_rows(gyro: np.ndarray | None, n: int) -> np.ndarray | None:
    """A stream's gyro rates as an (n, 3, 3) float array (NaN rows: gaps), or None.
    Infinite values are refused; NaN marks a frame without gyro."""
    if gyro is None:
        return None
    g = np.asarray(gyro, dtype=float).reshape(n, 3, 3)
    if np.any(np.isinf(g)):
        raise ValueError("gyro rates must be finite numbers or NaN (no gyro in that frame)")
    return g


def require_gyro(gyro: np.ndarray | None, who: str) -> None:
    """One clear line for a config with a gyro term given a stream without gyros."""
    if gyro is None:
        raise StreamError(f"{who} has a gyro term but the stream has no gyro columns "
                         f"(record with a MotionPlus, or use a <set>+gyro scenario set)")


class Codec(Protocol):
    """A family's search space: config <-> genome over a :class:`GeneSpace`."""

    genes: GeneSpace

    def decode(self, genome: Sequence[float]) -> Any:
        """The config a genome stands for."""

    def encode(self, config: Any) -> np.ndarray:
        """The genome of a config (:class:`~evo.errors.ConfigError` if not representable)."""

    def key(self, genome: Sequence[float]) -> str:
        """What a genome means: equal for genomes that decode to the same config."""

    def to_dict(self) -> dict[str, Any]:
        """The space as plain data (the TOML of a space file)."""

    def seeds(self) -> list[np.ndarray]:
        """Genomes a search starts from (e.g. the hand-set configs), possibly none."""


@dataclass(frozen=True)
class Family:
    """One estimator family (see the module docstring).

    Attributes:
        name: the family's name in files and on the command line ("climber", "kalman").
        config_type: the frozen config dataclass.
        load: ``(data, source) -> config``; errors name ``source`` and the key.
        dump: ``config -> data``.
        make: ``(config, geometry) -> StreamEstimator``.
        space_from_dict: ``(data, source) -> Codec`` for a space file, or None (not searchable).
        default_space: ``() -> Codec``, or None.
        summary: one line for help texts.
        gyro_space: ``() -> Codec``: the default space for streams with gyros, or None (the
            family has no gyro genes; a run on a "+gyro" set then needs ``--space``).
    """

    name: str
    config_type: type
    load: Callable[[dict[str, Any], str], Any]
    dump: Callable[[Any], dict[str, Any]]
    make: Callable[[Any, ArmGeometry], StreamEstimator]
    space_from_dict: Callable[[dict[str, Any], str], Codec] | None = None
    default_space: Callable[[], Codec] | None = None
    summary: str = ""
    gyro_space: Callable[[], Codec] | None = None

    @property
    def searchable(self) -> bool:
        return self.default_space is not None

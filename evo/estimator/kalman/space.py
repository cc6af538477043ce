"""The kalman family's search space and codec (issue 11 item 3: "its deviations are genes";
docs/search.md "Adding an estimator family"): one log-scale gene per deviation of
:data:`~evo.estimator.kalman.config.KALMAN_GENES` (process noise per joint, measurement noise
per sensor, the start's angle deviation); the filter's structure (state, iterations,
saturation, start, clamping) is fixed at :class:`KalmanConfig`'s defaults, chosen by
measurement (docs/model.md "Kalman family").

With gyros (issue 13): ``KalmanSpace(gyro=True)`` (a space file's ``gyro = true``;
:func:`default_space` ``(gyro=True)``) adds the gyro genes of
:data:`~evo.estimator.kalman.config.KALMAN_GYRO_GENES` (the gyro-rate deviation per sensor
and the calibration start's angle deviation, in place of ``init_angle``) and fixes the
structure at :func:`~evo.estimator.kalman.config.gyro_config` (gyro measurement,
calibration start, no gyro-bias states). Without ``gyro`` the space is exactly the one
before gyros.

With gyro-bias states (``KalmanSpace(gyro=True, gyro_bias=True)``, a space file's ``gyro_bias =
true``; issue 24 item 2): the structure has the nine gyro-bias states and their start deviation
and random walk are genes (:data:`~evo.estimator.kalman.config.KALMAN_GYRO_BIAS_GENES`, seeded
at the config's defaults; docs/model.md "Kalman with gyros"). It needs ``gyro``.

With the hypothesis bank (``KalmanSpace(bank=True)``, a space file's ``bank = true``): the same
genes on the structure plus :data:`BANK` (docs/model.md "Static twins and the hypothesis
bank"); a space file without the key is the single filter, as every run before the bank.

With the pull to the middle of the limits (``KalmanSpace(pull=True)``, a space file's
``pull = true``): the wrist's pulls are genes too
(:data:`~evo.estimator.kalman.config.KALMAN_PULL_GENES`, seeded at :data:`PULL`; docs/model.md
"The pull to the middle of the limits"); the other joints have none.

With the units' fits (``KalmanSpace(fit=True)``, a space file's ``fit = true``): every filter
fits the units' offsets and elbow axes while it runs, and the fits' priors are genes
(:data:`~evo.estimator.kalman.config.KALMAN_FIT_GENES`, seeded at the config's defaults;
docs/model.md "Fitting the units while running").

With the hand's read-out (``KalmanSpace(readout=True)``, a space file's ``readout = true``):
the wrist's angles are read out along the hand's free turn (:mod:`evo.estimator.kalman.readout`),
and its deviation ``hand_readout`` is a gene
(:data:`~evo.estimator.kalman.config.KALMAN_READOUT_GENES`, seeded at :data:`READOUT`).

A space file::

    family = "kalman"
    gyro = true         # optional (default false): the gyro genes and the gyro structure
    gyro_bias = true    # optional (default false; needs gyro): the gyro-bias states and their genes
    bank = true         # optional (default false): the hypothesis bank
    pull = true         # optional (default false): the wrist's pull genes
    fit = true          # optional (default false): the units' fits and their genes
    readout = true      # optional (default false): the hand's read-out and its gene
    [ranges]            # optional: [low, high] per gene name, replacing the default range
    process_a1 = [1.0, 3000.0]
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np

from evo.errors import ConfigError
from evo.estimator.kalman.config import (FAMILY, KALMAN_GENES, KALMAN_GENES_WITH_GYRO, KALMAN_GYRO_BIAS_GENES,
                                         KALMAN_GYRO_GENES,
                                         KALMAN_FIT_GENES, KALMAN_PULL_GENES, KALMAN_READOUT_GENES, SENSORS,
                                         KalmanConfig, gyro_config)
from evo.schema import Interval, IsBool, NumberOrRange, show
from evo.search.genes import Gene, GeneSpace

_RANGE = NumberOrRange(Interval(0.0, 1e6, lo_open=True))
#: The bank a ``bank = true`` space fixes: chosen on training data (docs/model.md).
BANK: dict[str, Any] = {"hypotheses": 4, "spawn_every": 20}
#: The pull a ``pull = true`` space starts from (rad⁻²·s⁻¹ per joint; the wrist only):
#: chosen on training data (docs/model.md "The pull to the middle of the limits").
PULL: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 4.0)
#: The read-out deviation a ``readout = true`` space starts from (rad): chosen on training data
#: (docs/model.md "Reading out the hand's turn").
READOUT: float = 0.6
#: The optional gene groups: the space's flag, its genes (appended to ``ranges`` when the flag
#: is on and ``ranges`` has none of them), and the error when ``ranges`` has them and it is off.
_OPTIONAL_GENES: tuple[tuple[str, tuple[tuple[str, float, float], ...], str], ...] = (
    ("gyro_bias", KALMAN_GYRO_BIAS_GENES, "gyro-bias genes belong to a kalman space with gyro_bias = true"),
    ("pull", KALMAN_PULL_GENES, "pull genes belong to a kalman space with pull = true"),
    ("fit", KALMAN_FIT_GENES, "fit genes belong to a kalman space with fit = true"),
    ("readout", KALMAN_READOUT_GENES, "the read-out gene belongs to a kalman space with readout = true"),
)


def _value(config: KalmanConfig, name: str) -> float:
    if name.startswith("pull_a"):
        return config.pull[int(name[len("pull_a"):]) - 1]
    if name.startswith("process_a"):
        return config.process[int(name[len("process_a"):]) - 1]
    if name.startswith("measurement_"):
        return config.measurement[SENSORS.index(name[len("measurement_"):])]
    if name.startswith("gyro_") and name[len("gyro_"):] in SENSORS:
        return config.gyro_measurement[SENSORS.index(name[len("gyro_"):])]
    return float(getattr(config, name))


@dataclass(frozen=True)
class KalmanSpace:
    """The kalman codec: genes, decode, encode, key, the space file, seeds.

    Attributes:
        ranges: (gene, low, high) per gene; with ``gyro`` and the default ranges, those of
            :data:`KALMAN_GENES_WITH_GYRO`.
        gyro: the gyro form (genes of :data:`KALMAN_GYRO_GENES`, structure of :func:`gyro_config`).
        bank: the structure carries the hypothesis bank :data:`BANK`.
        pull: the wrist's pulls to the middle of the limits are genes
            (:data:`~evo.estimator.kalman.config.KALMAN_PULL_GENES`, appended to ``ranges``
            unless it has them), seeded at :data:`PULL`.
        fit: every filter fits the units (``fit_offsets``, ``fit_axes``), and the fits'
            priors are genes (:data:`~evo.estimator.kalman.config.KALMAN_FIT_GENES`, appended
            to ``ranges`` unless it has them), seeded at the config's defaults.
        gyro_bias: the structure has the gyro-bias states, and their start deviation and walk
            are genes (:data:`~evo.estimator.kalman.config.KALMAN_GYRO_BIAS_GENES`, appended to
            ``ranges`` unless it has them), seeded at the config's defaults; needs ``gyro``.
        readout: the hand's read-out is on, and its deviation is a gene
            (:data:`~evo.estimator.kalman.config.KALMAN_READOUT_GENES`, appended to ``ranges``
            unless it has them), seeded at :data:`READOUT`.
    """

    ranges: tuple[tuple[str, float, float], ...] = KALMAN_GENES
    gyro: bool = False
    bank: bool = False
    pull: bool = False
    fit: bool = False
    readout: bool = False
    gyro_bias: bool = False
    genes: GeneSpace = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.gyro_bias and not self.gyro:
            raise ConfigError("gyro_bias = true needs gyro = true (the bias states are the gyros')")
        gyro_names = {n for n, _, _ in KALMAN_GYRO_GENES}
        if self.gyro and tuple(self.ranges) == KALMAN_GENES:
            object.__setattr__(self, "ranges", KALMAN_GENES_WITH_GYRO)
        if not self.gyro and any(n in gyro_names for n, _, _ in self.ranges):
            raise ConfigError("gyro genes belong to a kalman space with gyro = true")
        for key, group, error in _OPTIONAL_GENES:
            names = {n for n, _, _ in group}
            held = any(n in names for n, _, _ in self.ranges)
            if getattr(self, key) and not held:
                object.__setattr__(self, "ranges", (*self.ranges, *group))
            if not getattr(self, key) and held:
                raise ConfigError(error)
        object.__setattr__(self, "genes", GeneSpace(tuple(Gene(n, "log", lo, hi) for n, lo, hi in self.ranges)))

    @property
    def base(self) -> KalmanConfig:
        """The config whose structure (everything but the genes) the space fixes."""
        base = gyro_config() if self.gyro else KalmanConfig()
        base = replace(base, gyro_bias=True) if self.gyro_bias else base
        base = replace(base, **BANK) if self.bank else base
        base = replace(base, pull=PULL) if self.pull else base
        base = replace(base, fit_offsets=True, fit_axes=True) if self.fit else base
        return replace(base, hand_readout=READOUT) if self.readout else base

    def decode(self, genome: Sequence[float]) -> KalmanConfig:
        g = self.genes.check_genome(genome)
        return self.base.with_genes({n: float(v) for n, v in zip(self.genes.names, g)})

    def encode(self, config: KalmanConfig) -> np.ndarray:
        if not isinstance(config, KalmanConfig):
            raise ConfigError(f"a kalman space encodes kalman configs, got a {type(config).__name__}")
        base = self.base
        fixed = replace(config, provenance=()).with_genes({n: _value(base, n) for n in self.genes.names})
        if fixed != base:
            form = "gyro form (gyro_config())" if self.gyro else "defaults"
            form += " with gyro-bias states" if self.gyro_bias else ""
            form += " with the hypothesis bank" if self.bank else ""
            form += " with the wrist's pull (none on a1..a4)" if self.pull else ""
            form += " with the units' fits" if self.fit else ""
            form += " with the hand's read-out" if self.readout else ""
            raise ConfigError(f"this kalman space fixes the filter's structure at the {form}; "
                              "the config differs outside the deviations")
        out = []
        for gene in self.genes.genes:
            v = _value(config, gene.name)
            if not gene.contains(v):
                raise ConfigError(f"gene {gene.name}: {show(v)} is outside the space's range [{gene.low:g}, {gene.high:g}]")
            out.append(v)
        return np.array(out, dtype=float)

    def key(self, genome: Sequence[float]) -> str:
        return repr(tuple(float(v) for v in genome))

    def seeds(self) -> list[np.ndarray]:
        """The default config (the first round's medium tuning; with gyro, its gyro form),
        when the space holds it."""
        try:
            return [self.encode(self.base)]
        except ConfigError:
            return []

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"family": FAMILY}
        if self.gyro:
            out["gyro"] = True
        if self.gyro_bias:
            out["gyro_bias"] = True
        if self.bank:
            out["bank"] = True
        if self.pull:
            out["pull"] = True
        if self.fit:
            out["fit"] = True
        if self.readout:
            out["readout"] = True
        out["ranges"] = {n: [float(lo), float(hi)] for n, lo, hi in self.ranges}
        return out

    @staticmethod
    def from_dict(data: Any, source: str = "<space>") -> "KalmanSpace":
        if not isinstance(data, dict) or data.get("family") != FAMILY:
            raise ConfigError(f"{source}: family: not a kalman space")
        unknown = set(data) - {"family", "gyro", "gyro_bias", "bank", "pull", "fit", "readout", "ranges"}
        if unknown:
            raise ConfigError(f"{source}: unknown key {sorted(unknown)[0]!r} "
                              "(known: family, gyro, gyro_bias, bank, pull, fit, readout, ranges)")
        gyro, bank, pull = data.get("gyro", False), data.get("bank", False), data.get("pull", False)
        fit, readout, gyro_bias = data.get("fit", False), data.get("readout", False), data.get("gyro_bias", False)
        for key, value in (("gyro", gyro), ("gyro_bias", gyro_bias), ("bank", bank), ("pull", pull), ("fit", fit),
                           ("readout", readout)):
            msg = IsBool.error(value)
            if msg:
                raise ConfigError(f"{source}: {key} {msg}")
        if gyro_bias and not gyro:
            raise ConfigError(f"{source}: gyro_bias = true needs gyro = true (the bias states are the gyros')")
        given = data.get("ranges", {})
        if not isinstance(given, dict):
            raise ConfigError(f"{source}: [ranges] must be a table")
        flags = {"gyro_bias": gyro_bias, "pull": pull, "fit": fit, "readout": readout}
        known = {n: (lo, hi) for n, lo, hi in (*(KALMAN_GENES_WITH_GYRO if gyro else KALMAN_GENES),
                                               *(g for key, group, _ in _OPTIONAL_GENES if flags[key]
                                                 for g in group))}
        for k, v in given.items():
            if k not in known:
                raise ConfigError(f"{source}: [ranges] unknown gene {k!r} (known: {', '.join(known)})")
            msg = _RANGE.error(v) if isinstance(v, list) else "must be a [low, high] pair"
            if msg:
                raise ConfigError(f"{source}: [ranges] {k} {msg}")
        return KalmanSpace(tuple((n, *(float(x) for x in given.get(n, known[n]))) for n in known), gyro=gyro,
                           bank=bank, pull=pull, fit=fit, readout=readout, gyro_bias=gyro_bias)


def default_space(gyro: bool = False) -> KalmanSpace:
    """The kalman family's default search space; ``gyro=True`` for a training set with
    gyros (a ``+gyro`` set): the gyro genes and the gyro structure (issue 13)."""
    return KalmanSpace(gyro=gyro)

"""Recorded sessions as scenarios, and the live-like simulator noise (issue 8 items 7, 8;
SPEC §6 held-out checks, §7).

:class:`LogSpec` is a registered session folder (``evo align ... --save`` wrote its
``align.json``) as a scenario with the duck type of
:class:`~evo.fitness.scenario.ScenarioSpec` (``label``, ``group``, ``key()``,
``simulate() -> Scenario``): its frames are the session's, built at the tick on the truth's
clock with the saved registration, and its angles the truth's. :func:`log_set` makes a
folder of such sessions a scenario set ("logs"). A registration is trusted only as far as
:func:`read_registration` checks it: its values' types and ranges, and ``fitted_on``, the
length and SHA-256 of the session.json and samples.csv it was fitted on, which must be the
session's files as they are now (so another session's align.json, or one saved before
``record --append``, is refused).

:class:`LiveSpec` wraps any simulated spec and gives the estimator what a live session
would (:func:`live_frames`): each of three units samples the motion at about 100 Hz on its
own clock (a phase, a rate error of a few tens of ppm, ±1 ms delivery jitter, 1 % dropped
reports), through its own calibration (zero and 1 g points per axis drawn around the
nominal ones, :func:`evo.live.virtual.draw_calibration`) to 10-bit counts with Y and Z
losing bit 0, back to m/s² with that calibration and resampled to the tick by the very
function the session path uses (:func:`evo.live.frames.tick_frames`). The set
"train-live" is the training set's motions through this path, so the GA can tune for
the devices it will meet.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from evo.arm.geometry import DEFAULT_GEOMETRY, SENSOR_NAMES, ArmGeometry
from evo.arm.sensor import G
from evo.fitness.scenario import Scenario
from evo.fitness.source import cached
from evo.live.axes import to_model
from evo.errors import EvoError, not_a_file, not_a_folder
from evo.live.errors import LiveError
from evo.limits import MAX_DATA_BYTES, MAX_TEXT_BYTES, parse_json, read_bytes_bounded
from evo.live.axes import ROLES
from evo.live.frames import DEFAULT_TICK, TICK, session_frames, tick_frames
from evo.live.session import META, SAMPLES, read_meta, read_session
from evo.schema import Interval, IsBool, ListOf, Matches, OneOf, check_fields, check_value, show
from evo.live.truth import truth_geometry, truth_of_file, truth_of_spec
from evo.live.virtual import draw_calibration, render_counts

ALIGN_FILE = "align.json"


#: What align.json's values must be (the one validation vocabulary, :mod:`evo.schema`).
REGISTRATION_FIELDS = {"truth": Matches(r"(?s).{1,4096}", "must be a clip name or a file's path"),
                       "arm": OneOf(("left", "right")), "tick": TICK, "drift": IsBool}
#: A unit's time map s = a + b·t: a shift within a day, a clock rate within 1 % (a crystal is
#: within 100 ppm; ``evo align`` measures tens).
UNIT_FIELDS = {"a": Interval(-86400.0, 86400.0), "b": Interval(0.99, 1.01), "drift_ppm": Interval(-1e4, 1e4)}
SPAN = ListOf(Interval(0.0, 1e6), n=2, what="times (s)")
#: The files a registration is fitted on; align.json keeps each one's length and SHA-256.
FITTED_ON = (META, SAMPLES)


def file_identity(path: Path) -> dict:
    """A file's length and SHA-256 (what align.json ties itself to)."""
    data = read_bytes_bounded(path, MAX_DATA_BYTES, "session file", LiveError)
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def registration_digest(folder: Path | str) -> dict:
    """The identity of the session files a registration is fitted on (session.json and
    samples.csv: length and SHA-256 each); ``evo align --save`` stores it as ``fitted_on``."""
    return {name: file_identity(Path(folder) / name) for name in FITTED_ON}


def read_registration(folder: Path, samples: bool = True) -> dict:
    """A session's align.json, every value checked (types, ranges, finite, the span's order)
    and tied to the session: its ``fitted_on`` must match session.json (and, with ``samples``,
    samples.csv) as they are now. One :class:`LiveError` line naming align.json otherwise: a
    registration from another session, or of this one before ``record --append``, is refused."""
    folder = Path(folder)
    path = folder / ALIGN_FILE
    why = not_a_file(path)
    if why:
        raise LiveError(f"{path}: {why}")
    if not path.is_file():
        raise LiveError(f"{folder}: no registration {ALIGN_FILE}; run 'evo align {folder} TRUTH --config FILE --save'")
    data = read_bytes_bounded(path, MAX_TEXT_BYTES, "registration file", LiveError)
    try:
        reg = parse_json(data.decode("utf-8"), str(path), LiveError)
    except UnicodeDecodeError as exc:
        raise LiveError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    if not isinstance(reg, dict):
        raise LiveError(f"{path}: not a registration written by evo align (not a JSON object)")
    for key in ("truth", "arm", "tick", "units", "span", "fitted_on"):
        if key not in reg:
            raise LiveError(f"{path}: missing key {key!r}" + (
                "; it was saved by an older evo or not by evo align: run 'evo align ... --save' again"
                if key == "fitted_on" else ""))
    check_fields(reg, REGISTRATION_FIELDS, str(path), LiveError)
    units = reg["units"]
    if not isinstance(units, dict) or sorted(units) != sorted(ROLES):
        raise LiveError(f"{path}: units must map each of {', '.join(ROLES)} to its time map, "
                        f"got {show(sorted(units) if isinstance(units, dict) else units)}")
    for role, u in units.items():
        if not isinstance(u, dict) or any(k not in u for k in ("a", "b")):
            raise LiveError(f"{path}: units.{role} must hold a and b (s = a + b·t)")
        check_fields(u, UNIT_FIELDS, f"{path}: units.{role}", LiveError)
    check_value(reg["span"], SPAN, f"{path}: span", LiveError)
    if not reg["span"][0] < reg["span"][1]:
        raise LiveError(f"{path}: span must run forward, got {show(reg['span'])}")
    fitted = reg["fitted_on"]
    for name in FITTED_ON if samples else FITTED_ON[:1]:
        saved = fitted.get(name) if isinstance(fitted, dict) else None
        if saved != file_identity(folder / name):
            raise LiveError(f"{path}: fitted on another {name} than the session's (another session's "
                            f"registration, or the session changed since, e.g. record --append); "
                            f"run 'evo align {folder} TRUTH --config FILE --save' again")
    maps = {r: (float(u["a"]), float(u["b"])) for r, u in units.items()}
    return {**reg, "maps": maps}


def registered_truth(folder: Path, reg: dict[str, Any], read: Any) -> Any:
    """``read(truth, arm, geometry)`` of a registration's truth (:func:`truth_of_file` or
    :func:`truth_geometry`); a truth that cannot be read is one line naming the registration
    file first (the clip or CSV it names may be gone, or it was edited)."""
    try:
        return read(reg["truth"], reg["arm"], DEFAULT_GEOMETRY)
    except EvoError as exc:
        raise LiveError(f"{folder / ALIGN_FILE}: truth {show(reg['truth'])}: {exc}") from None


@dataclass(frozen=True)
class LogSpec:
    """A registered session as a scenario.

    Attributes:
        folder: the session folder (with session.json, samples.csv and align.json).
        tick: frame interval in seconds (default: the registration's).
        name: a label for tables.
    """

    kind: ClassVar[str] = "logs"

    folder: str
    tick: float | None = None
    name: str = ""

    @property
    def label(self) -> str:
        return self.name or f"log-{Path(self.folder).name}"

    @property
    def group(self) -> str:
        return "logs"

    @property
    def geometry(self) -> ArmGeometry:
        """The true arm (the :class:`~evo.fitness.source.ScenarioSource` protocol): the truth's
        arm on the session's side; :meth:`simulate` gives the estimator its ``nominal()``.
        Read from the registration and the session's metadata only (no samples, no frames)."""
        def compute() -> ArmGeometry:
            reg = read_registration(Path(self.folder), samples=False)
            side = read_meta(Path(self.folder))["side"]
            return replace(registered_truth(Path(self.folder), reg, truth_geometry), side=side)
        return cached(self, "_geometry", compute)

    def key(self) -> str:
        """A digest of the spec and the session's files (read once per object)."""
        def compute() -> str:
            h = hashlib.sha256(repr(replace(self, name="", folder=Path(self.folder).name)).encode())
            for f in ("session.json", "samples.csv", ALIGN_FILE):
                p = Path(self.folder) / f
                h.update(p.read_bytes() if p.exists() else b"")
            return h.hexdigest()[:16]
        return cached(self, "_key", compute)

    def simulate(self) -> Scenario:
        session = read_session(self.folder)
        reg = read_registration(Path(self.folder))
        truth = registered_truth(Path(self.folder), reg, truth_of_file)
        tick = float(self.tick or reg["tick"])
        frames, _ = session_frames(session, tick, reg["maps"], span=tuple(reg["span"]))
        frames = replace(frames, angles=truth.angles(frames.t))
        # truth.nominal is truth.geometry.nominal(), so this is self.geometry.nominal()
        return Scenario(spec=self, frames=frames, geometry=replace(truth.nominal, side=session.side))


def log_set(folder: str | Path | None) -> list[LogSpec]:
    """Every registered session in ``folder`` (sub-folders with session.json and align.json)."""
    if folder is None:
        raise LiveError("the logs set needs --logs-dir DIR: a folder of sessions registered with 'evo align --save'")
    d = Path(folder)
    why = not_a_folder(d)
    if why:
        raise LiveError(f"{d}: {why}")
    if not d.is_dir():
        raise LiveError(f"{d}: no such folder of sessions")
    found = sorted(p for p in d.iterdir() if (p / "session.json").is_file() and (p / ALIGN_FILE).is_file())
    if (d / "session.json").is_file() and (d / ALIGN_FILE).is_file():
        found = [d]
    if not found:
        raise LiveError(f"{d}: no registered session in this folder (each needs session.json and {ALIGN_FILE})")
    return [LogSpec(folder=str(p), name=f"log-{p.name}") for p in found]


# --- live-like simulation ---------------------------------------------------------------


def live_frames(spec, tick: float = DEFAULT_TICK, seed: int = 0, rate: float = 100.0, drop: float = 0.01,
                ppm: float = 50.0, jitter: float = 0.001):
    """Frames of ``spec``'s motion as a live session gives them (see the module docstring)."""
    truth = truth_of_spec(spec)
    side = truth.geometry.side
    idle = getattr(getattr(spec, "noise", None), "idle_noise", 0.0)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x11FE]))
    times, readings = [], []
    for role in SENSOR_NAMES:
        cal = draw_calibration(rng)
        r = rate * (1.0 + rng.uniform(-ppm, ppm) * 1e-6)
        h = rng.uniform(0.0, 1.0 / rate) + np.arange(int(truth.duration * r) + 1) / r
        h = h[h <= truth.duration]
        step = float(np.mean(np.subtract(cal.one_g, cal.zero)))
        counts = render_counts(truth, role, side, "along", cal, h, idle * step / 32.0, rng)
        keep = rng.random(len(h)) >= drop
        received = np.maximum.accumulate(h + np.abs(rng.normal(0.0, jitter, len(h))))
        times.append(received[keep])
        readings.append(to_model(cal.to_g(counts[keep]) * G, side, "along"))
    frames, _ = tick_frames(times, readings, tick)
    # the estimator is given the times it would see; the truth is taken at the same times
    return replace(frames, angles=truth.angles(frames.t)), truth


@dataclass(frozen=True)
class LiveSpec:
    """A simulated spec seen through three virtual units and the tick resampling."""

    kind: ClassVar[str] = "live"

    base: object
    tick: float = DEFAULT_TICK
    seed: int = 0
    name: str = ""

    @property
    def label(self) -> str:
        return self.name or f"live-{self.base.label}"

    @property
    def group(self) -> str:
        return self.base.group

    @property
    def geometry(self):
        return self.base.geometry

    def key(self) -> str:
        return cached(self, "_key", lambda: hashlib.sha256(
            f"live|{self.tick!r}|{self.seed}|{self.base.key()}".encode()).hexdigest()[:16])

    def simulate(self) -> Scenario:
        frames, truth = live_frames(self.base, self.tick, self.seed)
        return Scenario(spec=self, frames=frames, geometry=truth.nominal)


def train_live_set(regime: str, count: int, duration: float, dt: float, seed_base: int) -> list[LiveSpec]:
    """The "train-live" set: ``count`` simulated motions per regime through :func:`live_frames`."""
    from evo.fitness.scenario import ScenarioSpec
    from evo.fitness.scenarios import TRAIN_NOISE

    return [LiveSpec(base=ScenarioSpec(seed=seed_base + i, regime=regime, duration=duration, dt=dt,
                                       noise=TRAIN_NOISE, name=f"train-live-{regime}-{i}"),
                     tick=dt, seed=seed_base + i, name=f"train-live-{regime}-{i}") for i in range(count)]

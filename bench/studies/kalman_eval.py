"""Score kalman configs and the climber's evolved configs, raw and heading-aligned, on the
named scenario sets (the measurements behind docs/model.md "Kalman family").

    python bench/studies/kalman_eval.py --kalman runs/kalman/fast.toml --climber runs/fast/best_export.toml \
        --sets heldout/fast,mocap,sweep

Each line: set/regime, estimator, end-point MAE raw, aligned per frame and aligned by one
constant turn per stream, heading error (deg), covariance repairs. ``--exact``: the same
motions read without sensor noise; ``--per-stream``: each stream's figures too; ``--reseed
K``: the aligned MAE again with every seed moved by 1000 k, k = 1..K (how much of a figure is
the luck of one noise draw); ``--noise KEY=VALUE`` (repeatable): one field of every scenario's
noise model changed (``zero_offset=0``, ``mount_tilt=0``, ``quantise=false``, ...: what one
noise source costs an estimator); ``--bank-oracle``: for a bank config, also the aligned MAE
of a perfect choice among its filters (per frame, the one nearest the truth: what a better
ranking could gain at most); ``--with KEY=VALUE`` (repeatable, a TOML value): one key of every
kalman config changed (``hypotheses=8``, ``pull=[0, 0, 0, 0, 0.5, 1, 4]``); ``--count`` and
``--duration``: the sets' sizes (a set's own defaults otherwise). Nothing is asserted: read
the numbers.
"""

from __future__ import annotations

import argparse
import tomllib
from dataclasses import fields, replace
from typing import Any, Sequence

import numpy as np

from evo.errors import EvoError
from evo.estimator import Estimator, load_config
from evo.estimator.kalman import KalmanConfig, KalmanEstimator, load_kalman_config
from evo.fitness.aligned import AlignedSums, aligned_error_sums, aligned_frame_errors, constant_heading_mae
from evo.fitness.metrics import ErrorSums, QUANTITIES, error_sums
from evo.fitness.scenario import NoiseSpec, Scenario
from evo.fitness.scenarios import scenario_set


def noise_override(text: str) -> tuple[str, Any]:
    """``"zero_offset=0"`` -> ("zero_offset", 0.0): one field of :class:`NoiseSpec` (an
    argparse type: a bad one is a one-line usage error naming it)."""
    key, sep, value = text.partition("=")
    known = [f.name for f in fields(NoiseSpec)]
    if not sep or key not in known:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=VALUE with KEY one of {', '.join(known)}")
    if key == "quantise":
        if value.lower() not in ("true", "false", "1", "0"):
            raise argparse.ArgumentTypeError(f"{key}: {value!r} is not true or false")
        return key, value.lower() in ("true", "1")
    try:
        return key, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{key}: {value!r} is not a number") from None


def config_override(text: str) -> tuple[str, Any]:
    """``"pull=[0, 0, 0, 0, 0.5, 1, 4]"`` -> ("pull", [...]): a kalman config key and a TOML
    value (an argparse type; the config checks the value when it is applied)."""
    key, sep, value = text.partition("=")
    known = [f.name for f in fields(KalmanConfig) if f.name != "provenance"]
    if not sep or key.strip() not in known:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=VALUE with KEY a kalman config key "
                                         f"({', '.join(known)})")
    try:
        return key.strip(), tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        raise argparse.ArgumentTypeError(f"{key}: {value!r} is not a TOML value") from None


def with_changes(config: KalmanConfig, changes: Sequence[tuple[str, Any]], source: str) -> KalmanConfig:
    """``config`` with the ``--with`` keys set, checked as a file's would be (errors name ``source``)."""
    data = config.to_dict()  # a fresh dict: changing it changes nothing else
    data["kalman"].update(changes)
    return KalmanConfig.from_dict(data, source)


def scenarios_of(where: str, count: int | None = None, duration: float | None = None,
                 exact: bool = False, seed_offset: int = 0,
                 noise: Sequence[tuple[str, Any]] = ()) -> list[Scenario]:
    """"heldout/fast", "train/slow", "mocap", ... simulated; with ``exact``, the same motions
    and arms sensed without any noise (exact readings, no rounding, no offsets or tilts); with
    ``seed_offset``, every spec's seed moved by it (mocap: the same clips with other sensor
    noise and frame times; a simulated set: other motions too); ``noise``: (field, value)
    pairs set in every spec's noise model (after ``exact``; the spec checks the values)."""
    name, _, regime = where.partition("/")
    kw = {}
    if count is not None:
        kw["count"] = count
    if duration is not None:
        kw["duration"] = duration
    specs = scenario_set(name, regime or "all", **kw)
    if exact:
        specs = [replace(s, noise=NoiseSpec(quantise=False)) for s in specs]
    if seed_offset:
        specs = [replace(s, seed=s.seed + seed_offset) for s in specs]
    if noise:
        specs = [replace(s, noise=replace(s.noise, **dict(noise))) for s in specs]
    return [s.simulate() for s in specs]


def run_watching_bank(est, sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The estimate of ``sc`` and the aligned end-point error (N,) of a perfect choice among
    the bank's filters: per frame, the least over the filters held (the estimate's own error
    on the frames before the bank starts)."""
    held: list[np.ndarray] = []
    est.on_bank_frame = lambda filters, leader: held.append(filters)
    angles = est.run(sc.frames.t, sc.frames.observed, getattr(sc.frames, "gyro", None))
    est.on_bank_frame = None
    best = aligned_frame_errors(sc.frames.angles, angles, sc.geometry)[0].mean(axis=1)
    first = len(angles) - len(held)  # frames of a calibration hold come before the bank
    for h in range(max((len(f) for f in held), default=0)):
        rows = np.array([k for k, f in enumerate(held) if len(f) > h], dtype=int) + first
        if len(rows):
            pose = np.array([held[k - first][h] for k in rows])
            err = aligned_frame_errors(sc.frames.angles[rows], pose, sc.geometry)[0].mean(axis=1)
            best[rows] = np.minimum(best[rows], err)
    return angles, best


def score(estimator_of, scenarios: Sequence[Scenario], bank_oracle: bool = False) -> dict[str, float]:
    """Pooled raw and aligned end-point MAE, heading error and repairs of an estimator factory;
    with ``bank_oracle``, also "oracle": the aligned MAE of a perfect choice among a bank's filters."""
    raw = ErrorSums(np.zeros(len(QUANTITIES)), np.zeros(len(QUANTITIES)), 0)
    al = AlignedSums.zero()
    repairs, const, frames, oracle = 0, 0.0, 0, 0.0
    for sc in scenarios:
        est = estimator_of(sc.geometry)
        if bank_oracle:
            angles, best = run_watching_bank(est, sc)
            oracle += float(best.sum())
        else:
            angles = est.run(sc.frames.t, sc.frames.observed, getattr(sc.frames, "gyro", None))  # gyro: None or rates
        raw = raw + error_sums(sc.frames.angles, angles, sc.geometry)
        al = al + aligned_error_sums(sc.frames.angles, angles, sc.geometry)
        repairs += getattr(est, "repairs", 0)
        const += constant_heading_mae(sc.frames.angles, angles, sc.geometry) * len(angles)
        frames += len(angles)
    return {"raw": raw.value("positions", "mae"), "aligned": al.value("aligned_positions", "mae"),
            "heading": al.value("heading", "mae"), "tip": raw.value("tip", "mae"),
            "aligned_tip": al.value("aligned_tip", "mae"), "constant": const / frames, "repairs": repairs,
            "oracle": oracle / frames}


def kalman(config: KalmanConfig):
    return lambda geometry: KalmanEstimator(config, geometry)


def climber(path: str):
    config = load_config(path)
    return lambda geometry: Estimator(config, geometry)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kalman", action="append", default=[], metavar="TOML")
    ap.add_argument("--climber", action="append", default=[], metavar="TOML")
    ap.add_argument("--sets", default="heldout/fast,heldout/medium,heldout/slow,mocap")
    ap.add_argument("--exact", action="store_true", help="the sets' motions with exact readings (no sensor noise)")
    ap.add_argument("--per-stream", action="store_true", help="also one line per stream (not for the sweep)")
    ap.add_argument("--reseed", type=int, default=0, metavar="K",
                    help="also the aligned MAE with every seed + 1000 k, k = 1..K, and its mean and sd (not for the sweep)")
    ap.add_argument("--noise", action="append", default=[], type=noise_override, metavar="KEY=VALUE",
                    help="set one field of every scenario's noise model (repeatable), e.g. zero_offset=0")
    ap.add_argument("--bank-oracle", action="store_true",
                    help="for bank configs, also the aligned MAE of a perfect choice among the bank's filters")
    ap.add_argument("--with", dest="changes", action="append", default=[], type=config_override,
                    metavar="KEY=VALUE", help="set one key of every kalman config (repeatable; a TOML value)")
    ap.add_argument("--count", type=int, default=None, help="scenarios per set (default: the set's)")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="seconds per scenario (default: the set's)")
    args = ap.parse_args()
    configs = {p: load_kalman_config(p) for p in args.kalman}
    if args.changes:
        configs = {p: with_changes(c, args.changes, f"{p} --with") for p, c in configs.items()}
    ests = {p: kalman(c) for p, c in configs.items()}
    ests.update({p: climber(p) for p in args.climber})
    banks = {p for p, c in configs.items() if c.hypotheses > 1} if args.bank_oracle else set()
    for where in args.sets.split(","):
        size = {"count": args.count, "duration": args.duration} if where != "mocap" else {}
        scs = scenarios_of(where, exact=args.exact, noise=args.noise, **size)
        # --reseed: the set again with moved seeds, simulated once for every estimator
        reseeded = [scenarios_of(where, exact=args.exact, seed_offset=1000 * k, noise=args.noise, **size)
                    for k in range(1, args.reseed + 1)]
        if where == "sweep":  # one line per movement time
            for g in dict.fromkeys(sc.spec.group for sc in scs):
                part = [sc for sc in scs if sc.spec.group == g]
                for name, factory in ests.items():
                    r = score(factory, part)
                    print(f"sweep/{g:9s} {name:40s} raw {r['raw']:.4f}  aligned {r['aligned']:.4f}  "
                          f"heading {r['heading']:5.1f} deg", flush=True)
            continue
        for name, factory in ests.items():
            whole = score(factory, scs, bank_oracle=name in banks)
            print(f"{where:15s} {name:40s} raw {whole['raw']:.4f}  aligned {whole['aligned']:.4f}  "
                  f"one turn per stream {whole['constant']:.4f}  heading {whole['heading']:5.1f} deg  "
                  f"repairs {whole['repairs']}", flush=True)
            if name in banks:
                print(f"  a perfect choice among the bank's filters: aligned {whole['oracle']:.4f}", flush=True)
            for sc in scs if args.per_stream else ():
                r = score(factory, [sc])
                print(f"  {sc.spec.name:52s} raw {r['raw']:.4f}  aligned {r['aligned']:.4f}", flush=True)
            if args.reseed:
                values = [whole["aligned"], *(score(factory, part)["aligned"] for part in reseeded)]
                print(f"  aligned with seeds + 1000 k, k = 0..{args.reseed}: "
                      f"{', '.join(f'{v:.4f}' for v in values)}; mean {np.mean(values):.4f} "
                      f"sd {np.std(values, ddof=1):.4f}", flush=True)


if __name__ == "__main__":
    try:
        main()
    except EvoError as e:  # a bad config or noise value: its one line, not a traceback
        raise SystemExit(f"kalman_eval.py: {e}") from None

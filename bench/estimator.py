"""Benchmark: frames per second of the compiled estimator kernel and of the reference
estimator in the same run, with their ratio; of the kernel with the gyro term against the
same config without it, on one stream with MotionPlus rates (issue 13: within 30 %); of the
kalman family's filter (compiled, one core, on the same scenario); and of the simulator.

    python bench/estimator.py [--duration 60] [--reference-frames 120] [--config TOML] [--kalman TOML]
        [--kalman-gyro TOML] [--kalman-bank TOML] [--kalman-fit TOML] [--kalman-readout TOML]
        [--no-before] [--profile] [--kalman-only] [--clock wall|cpu]

The kalman filter also runs with and without its gyro measurement on one stream with gyros
(the climber's gyro stream: the scenario with training gyro noise and a 1-s calibration lead-in);
issue 13's target is the gyro form within 30 % of the speed without. The kalman filter's
hypothesis bank (issue 11; evo.estimator.kalman.bank) runs next to its single filter (the same
config with ``hypotheses = 1``) on the kernel's stream, and so do the units' fits and the
hand's read-out (evo.estimator.kalman.selfcal, readout), each next to its config without it.

Issue 27: the bank, its fits and read-out, and the single filter also run on the code before
issue 27 (bench/kalman_before.py, a verbatim copy) in the same run, each printed with its ratio
now/before (``--no-before`` skips them); ``--profile`` prints where the bank's time goes, before
and now: the filter steps, the twin search (static solves, far twins), the fits, the read-out
and the Python loop around them, and per filter step the measurement with its Jacobian against
the rest (a compiled harness on one state).

The kernel runs on one core (numba, compiled before timing); the reference runs on the
first --reference-frames frames of the same scenario (it is slow). Each rate is the best of
--repeats runs, since machines here are noisy (``--clock cpu``: CPU seconds of this process).
Nothing here is asserted but that the code before issue 27 gives the same bits: read the numbers.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import numpy as np

from evo.estimator import Estimator, ClimberEstimatorConfig, load_config
from evo.estimator.kalman import KalmanConfig, KalmanEstimator, load_kalman_config
from evo.arm.geometry import CALIBRATION_POSE
from evo.estimator.kalman.config import gyro_config
from evo.estimator.kalman.space import BANK
from evo.estimator.climber.space import HANDSET_GYRO
from evo.fitness.scenario import GyroSpec, NoiseSpec, ScenarioSpec, simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/kalman_before.py, however this is loaded

#: What every rate here is timed by: wall seconds, or with ``--clock cpu`` this process's CPU
#: seconds (on a machine shared with other jobs, what the code itself costs).
CLOCK = time.perf_counter


def best_rate(fn, frames: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = CLOCK()
        fn()
        best = min(best, CLOCK() - t0)
    return frames / best


def kalman_rates(on: KalmanConfig, off: KalmanConfig, geometry, t, obs, repeats: int) -> tuple[float, float]:
    """Frames/s of a kalman config and of the same config without one of its parts, on one
    stream (the first is run on three twin-search intervals first: that compiles the search too)."""
    k_on, k_off = KalmanEstimator(on, geometry), KalmanEstimator(off, geometry)
    k_on.run(t[:3 * on.spawn_every], obs[:3 * on.spawn_every])
    return (best_rate(lambda: k_on.run(t, obs), len(t), repeats),
            best_rate(lambda: k_off.run(t, obs), len(t), repeats))


def before_after(config: KalmanConfig, geometry, t, obs, repeats: int) -> tuple[float, float]:
    """Frames/s of a kalman config now and on the code before issue 27 (bench/kalman_before.py),
    alternated so both see the same load; the two must give the same bits (checked)."""
    from kalman_before import BeforeEstimator
    now, then = KalmanEstimator(config, geometry), BeforeEstimator(config, geometry)
    warm = max(3, 3 * config.spawn_every)
    now.run(t[:warm], obs[:warm])
    then.run(t[:warm], obs[:warm])
    best_now = best_then = float("inf")
    for _ in range(repeats):
        t0 = CLOCK()
        a = now.run(t, obs)
        t1 = CLOCK()
        b = then.run(t, obs)
        t2 = CLOCK()
        best_now, best_then = min(best_now, t1 - t0), min(best_then, t2 - t1)
    if not np.array_equal(a, b):
        raise SystemExit(f"bench: the code before issue 27 gives other bits ({np.abs(a - b).max():.3g} rad)")
    return len(t) / best_now, len(t) / best_then


@contextmanager
def timed(targets: list[tuple[object, str, str]], acc: dict[str, float]):
    """Each (owner, attribute, label): the attribute replaced by a wrapper that adds its wall
    time to acc[label] (Python-level calls only: what compiled code calls is not seen)."""
    saved = [(owner, name, getattr(owner, name)) for owner, name, _ in targets]

    def wrap(fn, label):
        def inner(*args, **kwargs):
            t0 = CLOCK()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[label] = acc.get(label, 0.0) + CLOCK() - t0
        return inner

    for (owner, name, label), (_, _, fn) in zip(targets, saved):
        setattr(owner, name, wrap(fn, label))
    try:
        yield acc
    finally:
        for owner, name, fn in saved:
            setattr(owner, name, fn)


def bank_profile(config: KalmanConfig, geometry, t, obs) -> dict[str, dict[str, float]]:
    """Seconds per phase of one run of a bank config, before issue 27 and now: the filter
    steps (before: every hypothesis's per-frame call; now: the compiled bank between twin
    searches, which includes the fits), the twin search's static solves and far twins, the
    fits (before only: their per-frame calls), the read-out, and the rest (the Python loop)."""
    import kalman_before
    from evo.estimator.kalman import estimator as est, readout, selfcal
    out = {}
    fits = [(selfcal, name, "fits") for name in ("correct", "turn_rates", "dynamic_part", "observe")]
    for label, make, targets in (
        ("before", kalman_before.BeforeEstimator,
         [(kalman_before.BeforeEstimator, "_run_one", "filter steps"), (kalman_before, "twins_before", "static solves"),
          (kalman_before, "far_twins", "far twins"), *fits, (kalman_before, "hand_readout_before", "read-out")]),
        ("now", KalmanEstimator,
         [(est, "run_bank", "filter steps"), (est, "twins", "static solves"), (est, "far_twins", "far twins"),
          (readout, "hand_readout", "read-out")]),
    ):
        e = make(config, geometry)
        e.run(t[:3 * config.spawn_every], obs[:3 * config.spawn_every])  # compiled before timing
        acc: dict[str, float] = {}
        with timed(targets, acc):
            t0 = CLOCK()
            e.run(t, obs)
            total = CLOCK() - t0
        acc["rest (Python)"] = total - sum(acc.values())
        acc["total"] = total
        out[label] = acc
    return out


def step_split(config: KalmanConfig, geometry, t, obs, repeats: int) -> dict[str, tuple[float, float]]:
    """Microseconds, before and now, of one filter step (the single filter's frames/s) and of
    the measurement with its Jacobian that each of its ``iterations`` updates makes (a compiled
    harness on the state the filter ends the stream with)."""
    import kalman_before
    from evo.estimator.kalman import filter as kf
    from evo.jit import jit
    one = replace(config, hypotheses=1, fit_offsets=False, fit_axes=False, hand_readout=0.0)
    now, then = before_after(one, geometry, t, obs, repeats)
    e = KalmanEstimator(one, geometry)
    e.run(t, obs)
    x, nd, nb = e._x.copy(), e._nd, e._nb

    @jit
    def jac_before(x, nd, nb, arm, n):
        m, k = 9, x.shape[0]
        scratch, h3, hj = np.zeros((3, 3, 3)), np.zeros((3, 3)), np.zeros((m, k))
        xs, hp, hm, h = np.zeros(k), np.zeros(m), np.zeros(m), np.zeros(m)
        for _ in range(n):
            kalman_before._measure(x, nd, nb, arm, scratch, h3, h)
            kalman_before._jacobian(x, nd, nb, arm, scratch, h3, hj, xs, hp, hm)
        return hj[0, 0]

    @jit
    def jac_now(x, nd, nb, arm, n):
        w = kf._work(np.zeros((x.shape[0], x.shape[0])), 9)
        for _ in range(n):
            kf._measure_jacobian(x, nd, nb, arm, w.th, w.cs, w.pre, w.scratch, w.h3, w.rd, w.hq, w.zero7, w.h, w.hj,
                                 w.xs, w.hp, w.hm)
        return w.hj[0, 0]

    calls = 2000
    times = {}
    for label, fn in (("before", jac_before), ("now", jac_now)):
        fn(x, nd, nb, e._arm, 2)
        best = float("inf")
        for _ in range(repeats):
            t0 = CLOCK()
            fn(x, nd, nb, e._arm, calls)
            best = min(best, CLOCK() - t0)
        times[label] = 1e6 * best / calls
    it = one.iterations
    return {"filter step": (1e6 / then, 1e6 / now),
            f"measurement + Jacobian x {it}": (it * times["before"], it * times["now"])}


def print_profile(profile: dict[str, dict[str, float]], split: dict[str, tuple[float, float]], frames: int,
                  config: KalmanConfig) -> None:
    """The profile's table: ms per phase and its share of the run, before and now."""
    print(f"profile of the bank ({config.hypotheses} hypotheses, a twin search every {config.spawn_every} frames"
          f"{', fits' if config.fit_offsets or config.fit_axes else ''}"
          f"{', read-out' if config.hand_readout > 0 else ''}; {frames} frames), ms and share:")
    b, n = profile["before"], profile["now"]
    print(f"  {'phase':30s} {'before':>10s} {'':>6s} {'now':>10s} {'':>6s}")
    for key in ("filter steps", "static solves", "far twins", "fits", "read-out", "rest (Python)", "total"):
        if key not in b and key not in n:
            continue
        cells = []
        for acc in (b, n):
            v = acc.get(key)
            cells.append(f"{1e3 * v:10.1f} {100 * v / acc['total']:5.0f}%" if v is not None else
                         f"{'in steps':>10s} {'':6s}")  # the fits run inside the compiled bank now
        print(f"  {key:30s} {cells[0]} {cells[1]}")
    print("  per filter step (one filter, us):")
    for key, (before, now) in split.items():
        print(f"  {key:30s} {before:10.1f} {'':6s} {now:10.1f} {'':6s}  ({before / now:.2f} x)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="scenario seconds for the kernel (default 60)")
    ap.add_argument("--regime", default="all")
    ap.add_argument("--reference-frames", type=int, default=120, help="frames for the reference (default 120)")
    ap.add_argument("--config", help="estimator config TOML (default: the thesis's initial hand-set config)")
    ap.add_argument("--kalman", help="kalman config TOML (default: KalmanConfig())")
    ap.add_argument("--kalman-gyro", help="kalman gyro config TOML (default: gyro_config() of --kalman)")
    ap.add_argument("--kalman-bank", help="kalman config TOML with a bank (default: --kalman with the bank of "
                    "a bank space, evo.estimator.kalman.space.BANK)")
    ap.add_argument("--kalman-fit", help="kalman config TOML with the units' fits (default: --kalman-bank with "
                    "fit_offsets and fit_axes on)")
    ap.add_argument("--kalman-readout", help="kalman config TOML with the hand's read-out (default: --kalman-fit "
                    "with hand_readout = 0.6)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-before", action="store_true", help="skip the code before issue 27 (bench/kalman_before.py)")
    ap.add_argument("--profile", action="store_true", help="print where the bank's time goes, before and now")
    ap.add_argument("--kalman-only", action="store_true", help="only the climber's kernel and the kalman lines")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="time by wall seconds (default) or by this process's CPU seconds (a shared machine)")
    ap.add_argument("--sim-seconds", type=float, default=30000.0, help="scenario seconds for the simulator rate")
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter

    config = load_config(args.config) if args.config else ClimberEstimatorConfig()
    spec = ScenarioSpec(seed=1, regime=args.regime, duration=args.duration, noise=NoiseSpec(idle_noise=0.7))
    sc = simulate(spec)
    t, obs = sc.frames.t, sc.frames.observed
    kernel = Estimator(config, sc.geometry)
    kernel.run(t[:3], obs[:3])  # compile (or load the cache) before timing
    k_rate = best_rate(lambda: kernel.run(t, obs), len(t), args.repeats)
    n = min(args.reference_frames, len(t))
    ref = Estimator(config, sc.geometry, backend="reference")
    r_rate = best_rate(lambda: ref.run(t[:n], obs[:n]), n, 1) if not args.kalman_only else float("nan")
    same = np.abs(ref.run(t[:n], obs[:n]) - kernel.run(t[:n], obs[:n])).max() if not args.kalman_only else np.nan

    # the gyro term: the same config from the calibration pose, with and without the term
    gsc = simulate(replace(spec, gyro=GyroSpec(zero_offset=1.0, noise=0.3, drift=0.02), calibration=1.0))
    gt, gobs, gyro = gsc.frames.t, gsc.frames.observed, gsc.frames.gyro
    cal = replace(config, climber=replace(config.climber, start_pose=CALIBRATION_POSE), gyro_calibration=1.0)
    g_off, g_on = Estimator(cal, gsc.geometry), Estimator(replace(cal, gyro=HANDSET_GYRO), gsc.geometry)
    on_rate = off_rate = float("nan")
    if not args.kalman_only:
        g_on.run(gt[:3], gobs[:3], gyro[:3])
        off_rate = best_rate(lambda: g_off.run(gt, gobs, gyro), len(gt), args.repeats)
        on_rate = best_rate(lambda: g_on.run(gt, gobs, gyro), len(gt), args.repeats)

    kcfg = load_kalman_config(args.kalman) if args.kalman else KalmanConfig()
    kf = KalmanEstimator(kcfg, sc.geometry)
    kf.run(t[:3], obs[:3])  # compile (or load the cache) before timing
    kf_rate = best_rate(lambda: kf.run(t, obs), len(t), args.repeats)
    kref = None
    if not (args.kalman_only or kcfg.candidates or kcfg.bias or kcfg.hypotheses > 1):  # the plain filter has none
        from evo.estimator.kalman import reference as kalman_reference
        kn = min(args.reference_frames, len(t))
        kref = best_rate(lambda: kalman_reference.estimate(t[:kn], obs[:kn], kcfg, sc.geometry), kn, 1)

    # the hypothesis bank against its own single filter
    bcfg = load_kalman_config(args.kalman_bank) if args.kalman_bank else replace(kcfg, **BANK)
    kb_rate, ks_rate = kalman_rates(bcfg, replace(bcfg, hypotheses=1), sc.geometry, t, obs, args.repeats)

    # the units' fits against the same config without them
    fcfg = load_kalman_config(args.kalman_fit) if args.kalman_fit else replace(bcfg, fit_offsets=True, fit_axes=True)
    kfit_rate, knofit_rate = kalman_rates(fcfg, replace(fcfg, fit_offsets=False, fit_axes=False), sc.geometry,
                                          t, obs, args.repeats)

    # the hand's read-out against the same config without it
    rcfg = load_kalman_config(args.kalman_readout) if args.kalman_readout else replace(fcfg, hand_readout=0.6)
    kro_rate, knoro_rate = kalman_rates(rcfg, replace(rcfg, hand_readout=0.0), sc.geometry, t, obs, args.repeats)

    # issue 27: each of them now and on the code before, alternated in the same run
    before = {}
    if not args.no_before:
        for label, cfg in (("kalman", kcfg), ("kalman bank", bcfg), ("kalman fit", fcfg), ("kalman ro", rcfg)):
            before[label] = before_after(cfg, sc.geometry, t, obs, args.repeats)
    profile = split = None
    if args.profile:
        profile, split = bank_profile(rcfg, sc.geometry, t, obs), step_split(bcfg, sc.geometry, t, obs, args.repeats)

    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    print(f"timed by {'CPU' if args.clock == 'cpu' else 'wall'} seconds; load average (1, 5, 15 min): {load}")
    if args.kalman_only:
        print(f"kernel     {k_rate:12,.0f} frames/s   ({len(t)} frames, {args.regime}, one core)")
        print_kalman(kf_rate, k_rate, kcfg, t, kb_rate, ks_rate, bcfg, kfit_rate, knofit_rate, fcfg, kro_rate,
                     knoro_rate, rcfg, before)
        if profile is not None:
            print_profile(profile, split, len(t), rcfg)
        return

    # the same filter with and without the gyro measurement, on one stream with gyros
    gcfg = load_kalman_config(args.kalman_gyro) if args.kalman_gyro else gyro_config(kcfg)
    plain = replace(gcfg, gyro=False, gyro_bias=False)
    gf = gsc.frames  # the gyro term's stream
    kg, kp = KalmanEstimator(gcfg, gsc.geometry), KalmanEstimator(plain, gsc.geometry)
    kg.run(gf.t[:3], gf.observed[:3], gf.gyro[:3])
    kg_rate = best_rate(lambda: kg.run(gf.t, gf.observed, gf.gyro), len(gf.t), args.repeats)
    kp_rate = best_rate(lambda: kp.run(gf.t, gf.observed), len(gf.t), args.repeats)

    simulate(ScenarioSpec(duration=1.0))
    sim_rates = {}
    for label, noise in (("8-bit counts only", NoiseSpec()), ("+ idle noise 0.7 counts", NoiseSpec(idle_noise=0.7))):
        sim_spec = ScenarioSpec(seed=2, regime=args.regime, duration=args.sim_seconds, noise=noise)
        s_frames = len(simulate(sim_spec))
        sim_rates[label] = best_rate(lambda: simulate(sim_spec), s_frames, args.repeats)

    c = config.climber
    print(f"config: {args.config or 'default (thesis initial)'}; climber: {c.halvings + 1} step sizes "
          f"(2pi/{2 ** c.halvings} smallest), {c.passes} pass(es) per level")
    print(f"kernel     {k_rate:12,.0f} frames/s   ({len(t)} frames, {args.regime}, one core)")
    print(f"reference  {r_rate:12,.1f} frames/s   ({n} frames)")
    print(f"ratio      {k_rate / r_rate:12,.0f} x      (largest angle difference on the shared frames: {same:.1e} rad)")
    print(f"gyro term  {on_rate:12,.0f} frames/s   (the same config without it: {off_rate:,.0f}; "
          f"{on_rate / off_rate:.2f} x)")
    print(f"kalman     {kf_rate:12,.0f} frames/s   ({len(t)} frames, {kcfg.state} state, "
          f"{kcfg.iterations} iteration(s), one core; {kf_rate / k_rate:.2f} x the kernel)")
    if "kalman" in before:
        now, old = before["kalman"]
        print(f"  before   {old:12,.0f} frames/s   (bench/kalman_before.py, the same run: now {now:,.0f}, "
              f"{now / old:.2f} x)")
    if kref is not None:
        print(f"kalman ref {kref:12,.1f} frames/s   ({kn} frames, plain numpy; ratio {kf_rate / kref:,.0f} x)")
    print_kalman(None, None, None, None, kb_rate, ks_rate, bcfg, kfit_rate, knofit_rate, fcfg, kro_rate, knoro_rate,
                 rcfg, before)
    print(f"kalman -g  {kp_rate:12,.0f} frames/s   ({len(gf.t)} frames with gyros, the gyro config without its gyro)")
    print(f"kalman +g  {kg_rate:12,.0f} frames/s   (same stream, gyro measurement"
          f"{' and gyro biases' if gcfg.gyro_bias else ''}; {kg_rate / kp_rate:.2f} x without)")
    for label, rate in sim_rates.items():
        print(f"simulator  {rate:12,.0f} frames/s   ({s_frames} frames, {label})")
    if profile is not None:
        print_profile(profile, split, len(t), rcfg)


def print_kalman(kf_rate, k_rate, kcfg, t, kb_rate, ks_rate, bcfg, kfit_rate, knofit_rate, fcfg, kro_rate, knoro_rate,
                 rcfg, before) -> None:
    """The kalman bank's lines (and with ``kf_rate``, the single filter's), each followed by
    its rate on the code before issue 27 and the ratio now/before when measured."""
    def then(label: str) -> None:
        if label in before:
            now, old = before[label]
            print(f"  before   {old:12,.0f} frames/s   (bench/kalman_before.py, the same run: now {now:,.0f}, "
                  f"{now / old:.2f} x)")
    if kf_rate is not None:
        print(f"kalman     {kf_rate:12,.0f} frames/s   ({len(t)} frames, {kcfg.state} state, "
              f"{kcfg.iterations} iteration(s), one core; {kf_rate / k_rate:.2f} x the kernel)")
        then("kalman")
    print(f"kalman bank{kb_rate:12,.0f} frames/s   ({bcfg.hypotheses} hypotheses, a twin search every "
          f"{bcfg.spawn_every} frames; {kb_rate / ks_rate:.2f} x its single filter, {ks_rate:,.0f} frames/s)")
    then("kalman bank")
    print(f"kalman fit {kfit_rate:12,.0f} frames/s   (the units' fits, {fcfg.hypotheses} hypothesis(es); "
          f"{kfit_rate / knofit_rate:.2f} x the same config without them, {knofit_rate:,.0f} frames/s)")
    then("kalman fit")
    print(f"kalman ro  {kro_rate:12,.0f} frames/s   (the hand's read-out, deviation {rcfg.hand_readout:g} rad; "
          f"{kro_rate / knoro_rate:.2f} x the same config without it, {knoro_rate:,.0f} frames/s)")
    then("kalman ro")


if __name__ == "__main__":
    main()

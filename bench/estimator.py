"""Benchmark: frames per second of the compiled estimator kernel and of the reference
estimator in the same run, with their ratio; of the kernel with the gyro term against the
same config without it, on one stream with MotionPlus rates (issue 13: within 30 %); of the
kalman family's filter (compiled, one core, on the same scenario); and of the simulator.

    python bench/estimator.py [--duration 60] [--reference-frames 120] [--config TOML] [--kalman TOML]
        [--kalman-gyro TOML] [--kalman-bank TOML] [--kalman-fit TOML] [--kalman-readout TOML]

The kalman filter also runs with and without its gyro measurement on one stream with gyros
(the climber's gyro stream: the scenario with training gyro noise and a 1-s calibration lead-in);
issue 13's target is the gyro form within 30 % of the speed without. The kalman filter's
hypothesis bank (issue 11; evo.estimator.kalman.bank) runs next to its single filter (the same
config with ``hypotheses = 1``) on the kernel's stream, and so do the units' fits and the
hand's read-out (evo.estimator.kalman.selfcal, readout), each next to its config without it.

The kernel runs on one core (numba, compiled before timing); the reference runs on the
first --reference-frames frames of the same scenario (it is slow). Each rate is the best of
--repeats runs, since machines here are noisy. Nothing here is asserted: read the numbers.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from evo.estimator import Estimator, EstimatorConfig, load_config
from evo.estimator.kalman import KalmanConfig, KalmanEstimator, load_kalman_config
from evo.arm.geometry import CALIBRATION_POSE
from evo.estimator.kalman.config import gyro_config
from evo.estimator.kalman.space import BANK
from evo.estimator.space import HANDSET_GYRO
from evo.fitness.scenario import GyroSpec, NoiseSpec, ScenarioSpec, simulate


def best_rate(fn, frames: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return frames / best


def kalman_rates(on: KalmanConfig, off: KalmanConfig, geometry, t, obs, repeats: int) -> tuple[float, float]:
    """Frames/s of a kalman config and of the same config without one of its parts, on one
    stream (the first is run on three twin-search intervals first: that compiles the search too)."""
    k_on, k_off = KalmanEstimator(on, geometry), KalmanEstimator(off, geometry)
    k_on.run(t[:3 * on.spawn_every], obs[:3 * on.spawn_every])
    return (best_rate(lambda: k_on.run(t, obs), len(t), repeats),
            best_rate(lambda: k_off.run(t, obs), len(t), repeats))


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
    ap.add_argument("--sim-seconds", type=float, default=30000.0, help="scenario seconds for the simulator rate")
    args = ap.parse_args()

    config = load_config(args.config) if args.config else EstimatorConfig()
    spec = ScenarioSpec(seed=1, regime=args.regime, duration=args.duration, noise=NoiseSpec(idle_noise=0.7))
    sc = simulate(spec)
    t, obs = sc.frames.t, sc.frames.observed
    kernel = Estimator(config, sc.geometry)
    kernel.run(t[:3], obs[:3])  # compile (or load the cache) before timing
    k_rate = best_rate(lambda: kernel.run(t, obs), len(t), args.repeats)
    n = min(args.reference_frames, len(t))
    ref = Estimator(config, sc.geometry, backend="reference")
    r_rate = best_rate(lambda: ref.run(t[:n], obs[:n]), n, 1)
    same = np.abs(ref.run(t[:n], obs[:n]) - kernel.run(t[:n], obs[:n])).max()

    # the gyro term: the same config from the calibration pose, with and without the term
    gsc = simulate(replace(spec, gyro=GyroSpec(zero_offset=1.0, noise=0.3, drift=0.02), calibration=1.0))
    gt, gobs, gyro = gsc.frames.t, gsc.frames.observed, gsc.frames.gyro
    cal = replace(config, climber=replace(config.climber, start_pose=CALIBRATION_POSE), gyro_calibration=1.0)
    g_off, g_on = Estimator(cal, gsc.geometry), Estimator(replace(cal, gyro=HANDSET_GYRO), gsc.geometry)
    g_on.run(gt[:3], gobs[:3], gyro[:3])
    off_rate = best_rate(lambda: g_off.run(gt, gobs, gyro), len(gt), args.repeats)
    on_rate = best_rate(lambda: g_on.run(gt, gobs, gyro), len(gt), args.repeats)

    kcfg = load_kalman_config(args.kalman) if args.kalman else KalmanConfig()
    kf = KalmanEstimator(kcfg, sc.geometry)
    kf.run(t[:3], obs[:3])  # compile (or load the cache) before timing
    kf_rate = best_rate(lambda: kf.run(t, obs), len(t), args.repeats)
    kref = None
    if not (kcfg.candidates or kcfg.bias or kcfg.hypotheses > 1):  # the plain filter has none of them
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
    if kref is not None:
        print(f"kalman ref {kref:12,.1f} frames/s   ({kn} frames, plain numpy; ratio {kf_rate / kref:,.0f} x)")
    print(f"kalman bank{kb_rate:12,.0f} frames/s   ({bcfg.hypotheses} hypotheses, a twin search every "
          f"{bcfg.spawn_every} frames; {kb_rate / ks_rate:.2f} x its single filter, {ks_rate:,.0f} frames/s)")
    print(f"kalman fit {kfit_rate:12,.0f} frames/s   (the units' fits, {fcfg.hypotheses} hypothesis(es); "
          f"{kfit_rate / knofit_rate:.2f} x the same config without them, {knofit_rate:,.0f} frames/s)")
    print(f"kalman ro  {kro_rate:12,.0f} frames/s   (the hand's read-out, deviation {rcfg.hand_readout:g} rad; "
          f"{kro_rate / knoro_rate:.2f} x the same config without it, {knoro_rate:,.0f} frames/s)")
    print(f"kalman -g  {kp_rate:12,.0f} frames/s   ({len(gf.t)} frames with gyros, the gyro config without its gyro)")
    print(f"kalman +g  {kg_rate:12,.0f} frames/s   (same stream, gyro measurement"
          f"{' and gyro biases' if gcfg.gyro_bias else ''}; {kg_rate / kp_rate:.2f} x without)")
    for label, rate in sim_rates.items():
        print(f"simulator  {rate:12,.0f} frames/s   ({s_frames} frames, {label})")


if __name__ == "__main__":
    main()

"""Per-clip fit residuals and movement-speed statistics, compared with the simulator's
regimes (SPEC §4 regimes, §7 mocap; issue 4). The tables of ``docs/mocap.md``.

Usage::

    python -m evo.mocap.stats [--folder DIR] [--smoothing HZ] [--dt S]
"""

from __future__ import annotations

import argparse
import sys

from tabulate import tabulate

from evo.errors import EvoError
from evo.fitness.scenario import ScenarioSpec
from evo.mocap.scenario import DEFAULT_SMOOTHING, MocapSpec, clip_speed, shipped_clips, smoothing_residuals

#: The regime scenarios the clips' speeds are compared with (seed outside every set's range).
REGIME_SEED = 79_000


def residual_rows(specs: list[MocapSpec]) -> list[dict[str, object]]:
    rows = []
    for spec in specs:
        fit = spec.fit()
        r = fit.residuals()
        s = smoothing_residuals(spec)
        rows.append({
            "clip / arm": spec.label, "naming": fit.track.joints.naming, "frames": len(fit.angles),
            "l1 m": fit.track.upper_arm, "l2 m": fit.track.forearm, "LS frames": fit.refit,
            "repaired": fit.repaired,
            "fit elbow mm mean/max": f"{1e3 * r['elbow_error_mean']:.2f} / {1e3 * r['elbow_error_max']:.1f}",
            "fit wrist mm mean/max": f"{1e3 * r['wrist_error_mean']:.2f} / {1e3 * r['wrist_error_max']:.1f}",
            "fit hand rad mean/max": f"{r['hand_error_mean']:.4f} / {r['hand_error_max']:.3f}",
            "smoothed elbow mm mean/max": f"{1e3 * s['elbow_mean']:.1f} / {1e3 * s['elbow_max']:.1f}",
            "smoothed wrist mm mean/max": f"{1e3 * s['wrist_mean']:.1f} / {1e3 * s['wrist_max']:.1f}",
            "smoothed hand rad mean/max": f"{s['hand_mean']:.3f} / {s['hand_max']:.3f}",
        })
    return rows


def speed_rows(specs: list[MocapSpec], dt: float) -> list[dict[str, object]]:
    def row(label: str, st: dict[str, float]) -> dict[str, object]:
        return {"scenario": label, "ang rms rad/s": st["angular_rms"], "ang p95": st["angular_p95"],
                "elbow rms m/s": st["elbow_rms"], "elbow p95": st["elbow_p95"],
                "wrist rms m/s": st["wrist_rms"], "wrist p95": st["wrist_p95"],
                "tip rms m/s": st["tip_rms"], "tip p95": st["tip_p95"],
                "T_eq wrist s": st["T_eq_wrist"], "T_eq angular s": st["T_eq_angular"]}

    rows = [row(spec.label, clip_speed(spec)) for spec in specs]
    for regime in ("fast", "medium", "slow"):
        spec = ScenarioSpec(seed=REGIME_SEED, regime=regime, duration=60.0, dt=dt)
        rows.append(row(f"simulated {regime} (60 s)", clip_speed(spec)))
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m evo.mocap.stats", description=__doc__.split("\n\n")[0])
    p.add_argument("--folder", default=None, help="folder of .bvh clips (default: the shipped clips)")
    p.add_argument("--smoothing", type=float, default=DEFAULT_SMOOTHING, help="spline half-gain frequency (Hz)")
    p.add_argument("--dt", type=float, default=0.03, help="frame interval of the scenarios (s)")
    args = p.parse_args(argv)
    try:
        specs = [MocapSpec(clip=str(path), arm=arm, dt=args.dt, smoothing=args.smoothing)
                 for path in shipped_clips(args.folder) for arm in ("left", "right")]
        print(f"Fit residuals (fit: at every mocap frame against the clip; smoothed: the {args.smoothing:g} Hz "
              f"spline tracks against the clip)\n")
        print(tabulate(residual_rows(specs), headers="keys", tablefmt="github", floatfmt=".3f"))
        print(f"\nMovement speed (scenarios at dt {args.dt:g} s; T_eq: the fixed Hermite movement time with the "
              f"same RMS speed)\n")
        print(tabulate(speed_rows(specs, args.dt), headers="keys", tablefmt="github", floatfmt=".2f"))
    except EvoError as exc:
        print(f"evo.mocap.stats: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

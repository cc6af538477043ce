"""Which config for which use, decided on fresh scenarios with paired tests (issue 24 item 4).

The presets were chosen on ``heldout`` (bench/presets.py) and the configs behind them were
tuned on ``train``; this bench scores them on scenarios neither ever saw and compares them
scenario by scenario:

- **fresh simulated streams**: built like ``heldout`` (its noise, jitter, the nominal, long and
  short arms) from a seed range no set, run or bench uses, :data:`RECOMMEND_SEED` (80,000 +
  1000 · regime index + 100 · arm index + i), ``--count`` per arm and regime of ``--duration`` s;
- **the motion-capture clip arms** with fresh noise draws (:data:`MOCAP_FRESH_SEED` + 100 · draw
  + 2 · clip + arm), ``--draws`` each, half with the mocap set's noise, half with the held-out
  noise (misplaced mounts, unit offsets: what a real session has). The takes are the shipped
  ones, which the figures in evo/presets/index.toml also use; only the noise draws are new.

Uses: ``fast``, ``medium``, ``slow`` (the regime's fresh streams), ``mixed`` (all three),
``real motion`` (the clip arms); with ``--gyro`` the same with a MotionPlus on every unit (the
held-out gyro model) for the gyro contenders. Per use it prints every contender's mean, median
and spread (sd over scenarios) of the raw end-point MAE and of the per-stream heading-aligned
one, then the best by mean against each other contender, paired: the mean and sd of the
per-scenario difference, how many scenarios the best wins, and the two-sided Wilcoxon
signed-rank p. "tie" means the best is not significantly ahead (p >= 0.05) of that one.

    python bench/recommend.py                 # without gyros
    python bench/recommend.py --gyro          # the gyro configs
    python bench/recommend.py -o fresh.csv    # also every (contender, scenario) score

Every scenario is simulated once in a worker and scored for every contender there (``--n-jobs``
loky workers; the scores do not depend on it).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from evo.fitness.scenarios import (HELDOUT_GEOMETRIES, HELDOUT_GYRO, HELDOUT_NOISE,  # noqa: E402
                                   TRAIN_NOISE, heldout_geometry, regime_index, with_gyro)

#: Seeds of the fresh simulated streams: a range no named set uses (tests/test_recommend.py).
RECOMMEND_SEED = 80_000
#: Seeds of the clip arms' fresh noise draws (also in 80,000-89,999, above the three regimes').
MOCAP_FRESH_SEED = 83_000
REGIMES = ("fast", "medium", "slow")
#: The contenders without gyros: the presets a user picks among, and the config the old README
#: recommended for fast motion (issue 24: "not supported on fresh seeds").
PLAIN = {"real-motion": "real-motion", "mixed": "mixed", "slow": "slow", "climber": "climber",
         "fast-bank-tuned": "runs/kalman/fast-bank-tuned.toml"}
GYRO = {"gyro": "gyro", "gyro-bias": "runs/kalman-gyro/kalman-gyro-bias.toml",
        "gyro-bias-off": "runs/kalman-gyro/kalman-gyro-bias-off.toml"}
RAW, STREAM = "positions_mae", "stream_aligned_positions_mae"


def fresh_specs(regime: str, count: int, duration: float, dt: float = 0.03) -> list[Any]:
    """``count`` fresh streams per held-out arm size: heldout's construction on fresh seeds."""
    from evo.fitness.scenario import ScenarioSpec

    if regime not in REGIMES:  # "all" would reach the clips' seeds
        raise ValueError(f"fresh streams are per regime: one of {', '.join(REGIMES)}, got {regime!r}")
    base = RECOMMEND_SEED + 1000 * regime_index(regime)
    return [ScenarioSpec(seed=base + 100 * j + i, regime=regime, duration=duration, dt=dt, jitter=0.1,
                         noise=HELDOUT_NOISE, geometry=heldout_geometry(g), name=f"fresh-{regime}-{g}-{i}")
            for j, g in enumerate(HELDOUT_GEOMETRIES) for i in range(count)]


def mocap_specs(draws: int) -> list[Any]:
    """Every shipped clip arm with ``draws`` fresh noise draws: the even ones with the mocap
    set's noise, the odd ones with the held-out noise."""
    from evo.mocap.scenario import MocapSpec, shipped_clips

    out = []
    for d in range(draws):
        noise, tag = (TRAIN_NOISE, "mocap-noise") if d % 2 == 0 else (HELDOUT_NOISE, "heldout-noise")
        for i, path in enumerate(shipped_clips(None)):
            for j, arm in enumerate(("left", "right")):
                out.append(MocapSpec(clip=str(path), arm=arm, seed=MOCAP_FRESH_SEED + 100 * d + 2 * i + j,
                                     noise=noise, name=f"fresh-mocap-{path.stem}-{arm}-{tag}-{d}"))
    return out


def _score_one(spec: Any, configs: dict[str, Any]) -> list[dict[str, Any]]:
    """Simulate one scenario and score every config on it (what a worker runs: pure)."""
    from evo.fitness.fitness import Objective, score

    sc = spec.simulate()
    rows = []
    for name, config in configs.items():
        r = score(config, [sc], Objective(), aligned=True)
        rows.append({"scenario": spec.label, "contender": name, RAW: r.breakdown[RAW],
                     STREAM: r.breakdown[STREAM]})
    return rows


def score_all(specs: Sequence[Any], configs: dict[str, Any], n_jobs: int) -> pd.DataFrame:
    """The long table: one row per (scenario, contender)."""
    from joblib import Parallel, delayed

    parts = Parallel(n_jobs=n_jobs, backend="loky")(delayed(_score_one)(s, configs) for s in specs)
    return pd.DataFrame([row for part in parts for row in part])


@dataclass(frozen=True)
class Paired:
    """The best contender against another one, scenario by scenario.

    Attributes:
        other: the other contender.
        mean_diff: mean over scenarios of other - best (m; > 0: best is better).
        sd_diff: the differences' standard deviation (ddof 1).
        wins: scenarios where best is lower, of ``n``.
        n: scenarios.
        p: two-sided Wilcoxon signed-rank p (1.0 when every difference is 0).
    """

    other: str
    mean_diff: float
    sd_diff: float
    wins: int
    n: int
    p: float

    @property
    def verdict(self) -> str:
        return "ahead" if self.p < 0.05 and self.mean_diff > 0 else "tie"


def paired(best: np.ndarray, other: np.ndarray, name: str) -> Paired:
    """The paired comparison of two contenders' per-scenario scores (same scenario order)."""
    from scipy.stats import wilcoxon

    d = np.asarray(other, float) - np.asarray(best, float)
    if d.size == 0:
        raise ValueError("no scenarios to compare")
    p = 1.0 if not np.any(d) else float(wilcoxon(d, alternative="two-sided").pvalue)
    sd = float(np.std(d, ddof=1)) if d.size > 1 else float("nan")
    return Paired(name, float(np.mean(d)), sd, int(np.sum(d > 0)), int(d.size), p)


def decide(table: pd.DataFrame, metric: str = RAW) -> tuple[str, pd.DataFrame, list[Paired]]:
    """The best contender by mean of ``metric``, the summary per contender, and the best
    paired against each other one (scenarios in the table's order)."""
    wide = table.pivot(index="scenario", columns="contender", values=metric)
    wide = wide.loc[list(dict.fromkeys(table["scenario"]))]
    summary = pd.DataFrame({"mean": wide.mean(), "median": wide.median(), "sd": wide.std(ddof=1)})
    summary = summary.sort_values("mean")
    best = str(summary.index[0])
    tests = [paired(wide[best].to_numpy(), wide[c].to_numpy(), str(c)) for c in summary.index[1:]]
    return best, summary, tests


def report(use: str, table: pd.DataFrame) -> str:
    """The lines printed for one use."""
    lines = [f"\n## {use}: {table['scenario'].nunique()} scenarios"]
    for metric, what in ((RAW, "raw end-point MAE (m)"), (STREAM, "per-stream heading-aligned end-point MAE (m)")):
        best, summary, tests = decide(table, metric)
        lines.append(f"\n{what}: best by mean **{best}**")
        lines.append("| contender | mean | median | sd over scenarios | best − it, mean ± sd | best wins | p (Wilcoxon) | |")
        lines.append("|---|---|---|---|---|---|---|---|")
        by = {t.other: t for t in tests}
        for c, row in summary.iterrows():
            t = by.get(str(c))
            pair = ("—", "—", "—", "") if t is None else (
                f"{-t.mean_diff:+.4f} ± {t.sd_diff:.4f}", f"{t.wins}/{t.n}", f"{t.p:.2g}", t.verdict)
            lines.append(f"| {c} | {row['mean']:.4f} | {row['median']:.4f} | {row['sd']:.4f} | " + " | ".join(pair) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gyro", action="store_true", help="the gyro configs, on the same scenarios with MotionPlus units")
    ap.add_argument("--count", type=int, default=4, help="fresh streams per arm size and regime (default: 4)")
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per fresh stream (default: 60)")
    ap.add_argument("--draws", type=int, default=4, help="noise draws per clip arm (default: 4)")
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("-o", "--out", default=None, help="write every (contender, scenario) score here (CSV)")
    args = ap.parse_args(argv)
    if args.count < 1 or args.draws < 1 or args.duration <= 0:
        ap.error("--count and --draws must be at least 1, --duration positive")

    from evo.api import load_config
    from evo.presets import presets

    names = GYRO if args.gyro else PLAIN
    shipped = presets()
    configs = {k: load_config(v if v in shipped else ROOT / v) for k, v in names.items()}
    sims = {r: fresh_specs(r, args.count, args.duration) for r in REGIMES}
    clips = mocap_specs(args.draws)
    if args.gyro:
        sims = {r: [with_gyro(s, HELDOUT_GYRO) for s in ss] for r, ss in sims.items()}
        clips = [with_gyro(s, HELDOUT_GYRO) for s in clips]
    specs = [s for r in REGIMES for s in sims[r]] + clips
    print(f"{len(specs)} fresh scenarios (seeds {RECOMMEND_SEED:,}+ and {MOCAP_FRESH_SEED:,}+), "
          f"{len(configs)} contenders: {', '.join(configs)}", flush=True)
    table = score_all(specs, configs, args.n_jobs)
    if args.out:
        from evo.atomic import atomic_write_text

        atomic_write_text(Path(args.out), table.to_csv(index=False))
    labels = {r: {s.label for s in sims[r]} for r in REGIMES}
    uses = {r: table[table["scenario"].isin(labels[r])] for r in REGIMES}
    uses["mixed (all three regimes)"] = table[table["scenario"].isin(set().union(*labels.values()))]
    uses["real motion (clip arms)"] = table[table["scenario"].isin({s.label for s in clips})]
    for use, t in uses.items():
        print(report(use, t), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

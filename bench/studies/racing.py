"""Benchmark (issue 12, item 4: "measure what each rule saves"): how many frames racing would
save on a committed run's real candidates, and which decisions it would change. Nothing is
changed in a run; this replays candidates of chosen generations on the run's own training
scenarios, per frame.

    python bench/studies/racing.py runs/all [--generations 1,10,30] [--n-jobs 2]

Rules measured, per generation, against the scores the run recorded (`positions_mae`, the
mean over regimes of each regime's pooled mean):

* **exact bound**: scenarios in the run's order, frames in order; a candidate stops once its
  lower bound (the frames seen so far, the unseen ones counted as 0) exceeds a threshold. Two
  thresholds: the 10th best score known before the generation (the hall of fame's entry bar,
  so no hall-of-fame or elite decision can change; none in the first generation) and the generation's median (what a
  truncation selection of half would need). Tournament selection can pick any candidate but
  the worst, so for the GA neither is a selection-exact stop: the saving is an upper bound.
* **successive halving over scenarios**: rung r holds the r-th scenario of every regime;
  after each rung the better half (by the partial objective) continues. Reported: frames
  saved, and whether the generation's two best (the elites) and its hall-of-fame entrants
  were among the fully scored.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from evo.estimator.registry import estimate
from evo.fitness.metrics import frame_errors
from evo.search.folder import RunFolder
from evo.search.racing import rungs
from evo.search.settings import training_specs


def per_frame(config, specs):
    """Per scenario: the per-frame positions error (mean of the three end points)."""
    out = []
    for spec in specs:
        sc = spec.simulate()
        _, dist = frame_errors(sc.frames.angles, estimate(config, sc), sc.geometry)
        out.append(dist.mean(axis=1))
    return out


def score_of(errs, groups, seen=None):
    """Mean over groups of each group's pooled mean; with ``seen`` (frames seen per scenario)
    the lower bound: the unseen frames count as 0, the denominators stay the full ones."""
    total, count = {}, {}
    for k, (e, g) in enumerate(zip(errs, groups)):
        n = len(e) if seen is None else seen[k]
        total[g] = total.get(g, 0.0) + float(e[:n].sum())
        count[g] = count.get(g, 0) + len(e)
    return float(np.mean([total[g] / count[g] for g in total]))


def exact_saving(errs_all, groups, threshold):
    """Fraction of frames an exact-bound stop at ``threshold`` saves over all candidates."""
    used = full = 0
    for errs in errs_all:
        n_total = sum(len(e) for e in errs)
        full += n_total
        seen = [0] * len(errs)
        stop_at = n_total
        frames_done = 0
        for k, e in enumerate(errs):
            cum = np.cumsum(e)
            # bound after i frames of scenario k = const + cum[i-1] / count[g] / n_groups
            seen[k] = 0
            base = score_of(errs, groups, seen)
            g = groups[k]
            count_g = sum(len(x) for x, gg in zip(errs, groups) if gg == g)
            bound = base + cum / count_g / len(set(groups))
            over = np.nonzero(bound > threshold)[0]
            if len(over):
                stop_at = frames_done + int(over[0]) + 1
                break
            seen[k] = len(e)
            frames_done += len(e)
        used += stop_at
    return 1.0 - used / full


def halving(errs_all, groups, keep=0.5):
    """Successive halving over scenario rungs: frames saved and who was fully scored."""
    steps = rungs(groups)  # the run loop's rungs (evo/search/racing.py)
    alive = list(range(len(errs_all)))
    used = 0
    for r, rung in enumerate(steps):
        used += sum(len(errs_all[i][k]) for i in alive for k in rung)
        if r == len(steps) - 1:
            break
        done = sorted(k for rr in steps[: r + 1] for k in rr)
        part = {i: score_of([errs_all[i][k] for k in done], [groups[k] for k in done]) for i in alive}
        alive = sorted(sorted(alive, key=lambda i: (part[i], i))[: max(1, math.ceil(keep * len(alive)))])
    full = sum(len(e) for errs in errs_all for e in errs)
    return 1.0 - used / full, set(alive)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("--generations", default="1,10,30")
    ap.add_argument("--n-jobs", type=int, default=2)
    args = ap.parse_args()
    rf = RunFolder(Path(args.run))
    settings = rf.settings()
    specs = training_specs(settings)
    groups = [s.group for s in specs]
    codec = settings.space
    ev = pd.read_csv(rf.file("evaluations.csv"))
    genes = list(codec.genes.names)
    print(f"{args.run}: {len(specs)} training scenarios, objective {settings.objective}")
    for gen in (int(g) for g in args.generations.split(",")):
        rows = ev[ev["generation"] == gen]
        before = ev[ev["generation"] < gen]["score"].sort_values().to_numpy()
        configs = [codec.decode(r[genes].to_numpy(dtype=float)) for _, r in rows.iterrows()]
        errs_all = Parallel(n_jobs=args.n_jobs)(delayed(per_frame)(c, specs) for c in configs)
        scores = np.array([score_of(e, groups) for e in errs_all])
        drift = np.abs(scores - rows["score"].to_numpy()).max()
        hof_bar = before[9] if len(before) >= 10 else np.inf
        median = float(np.median(scores))
        saved_hof = exact_saving(errs_all, groups, hof_bar)
        saved_med = exact_saving(errs_all, groups, median)
        saved_halving, kept = halving(errs_all, groups)
        best2 = set(np.argsort(scores, kind="stable")[:2])
        # who enters the hall of fame (the 10 best so far) with this generation
        after = np.sort(np.concatenate([before, scores]))
        entrants = set(np.nonzero(scores <= after[min(9, len(after) - 1)])[0])
        print(f"generation {gen}: {len(configs)} candidates (replayed scores equal the recorded to {drift:.1e}); "
              f"exact bound saves {saved_hof:.1%} of frames at the hall-of-fame bar ({hof_bar:.4f}), "
              f"{saved_med:.1%} at the generation's median ({median:.4f}); "
              f"successive halving saves {saved_halving:.1%}, keeps the two best: {best2 <= kept}, "
              f"keeps every hall-of-fame entrant ({len(entrants)}): {entrants <= kept}")


if __name__ == "__main__":
    main()

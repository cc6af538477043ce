"""The recommendation bench (issue 24 item 4, bench/recommend.py): its scenarios are fresh (no
named set, no other bench shares a seed) and its paired comparison says what the data say."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bench_scripts import load_bench  # tests/ is on the path (conftest)
from evo.fitness.scenario import REGIMES
from evo.fitness.scenarios import BENCH_LONG_SEED, MOCAP_SEED, scenario_set

rec = load_bench("recommend")


def _named_seeds() -> set[int]:
    seeds: set[int] = set()
    for r in REGIMES:
        for name in ("train", "train-noisy", "heldout", "validation", "train-live"):
            seeds |= {s.seed for s in scenario_set(name, r, count=100)}
        seeds |= {s.seed for s in scenario_set("heldout-long", r, count=100)}
        seeds.add(BENCH_LONG_SEED + list(REGIMES).index(r))
    seeds |= {s.seed for s in scenario_set("sweep", count=100)}
    return seeds | set(range(MOCAP_SEED, MOCAP_SEED + 10_000))


def test_the_fresh_scenarios_share_no_seed_with_any_set_or_each_other():
    fresh = [s for r in rec.REGIMES for s in rec.fresh_specs(r, 100, 10.0)] + rec.mocap_specs(10)
    seeds = [s.seed for s in fresh]
    assert len(seeds) == len(set(seeds))
    assert not set(seeds) & _named_seeds()
    assert all(80_000 <= x < 90_000 for x in seeds)
    assert len({s.label for s in fresh}) == len(fresh)
    with pytest.raises(ValueError, match="per regime"):
        rec.fresh_specs("all", 1, 10.0)


def test_the_clip_draws_alternate_the_mocap_and_the_heldout_noise():
    specs = rec.mocap_specs(2)
    assert {s.noise for s in specs[: len(specs) // 2]} == {rec.TRAIN_NOISE}
    assert {s.noise for s in specs[len(specs) // 2:]} == {rec.HELDOUT_NOISE}


def test_paired_sees_a_consistent_small_lead_and_no_lead_where_there_is_none():
    rng = np.random.default_rng(3)
    base = rng.uniform(0.1, 0.4, 24)
    ahead = rec.paired(base, base + 0.01 + rng.normal(0, 0.002, 24), "other")
    assert ahead.verdict == "ahead" and ahead.wins == 24 and ahead.p < 1e-4
    assert ahead.mean_diff == pytest.approx(0.01, abs=0.002)
    behind = rec.paired(base, base - 0.01, "other")  # the "best" is worse: never "ahead"
    assert behind.verdict == "tie" and behind.wins == 0
    same = rec.paired(base, base, "other")
    assert same.p == 1.0 and same.verdict == "tie"
    with pytest.raises(ValueError):
        rec.paired(np.array([]), np.array([]), "other")


def test_decide_takes_the_lowest_mean_and_pairs_by_scenario():
    rows = []
    for i in range(6):
        rows += [{"scenario": f"s{i}", "contender": "a", rec.RAW: 0.2 + 0.1 * i, rec.STREAM: 0.1},
                 {"scenario": f"s{i}", "contender": "b", rec.RAW: 0.21 + 0.1 * i, rec.STREAM: 0.1}]
    # shuffled rows: the pairing follows the scenario, not the row order
    table = pd.DataFrame(rows).sample(frac=1.0, random_state=1).reset_index(drop=True)
    best, summary, tests = rec.decide(table)
    assert best == "a" and list(summary.index) == ["a", "b"]
    assert tests[0].wins == 6 and tests[0].mean_diff == pytest.approx(0.01)
    assert tests[0].sd_diff == pytest.approx(0.0, abs=1e-12)

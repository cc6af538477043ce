"""bench/peers.py (issue 12 item 1): its core loop on one tiny case, resume from its CSV,
seeded peers, and the paired test of its report; and the CMA-ES strategy's own pieces
(evo/search/cma.py; the shared strategy tests run on it in test_search_strategies.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evo.estimator.climber.space import ClimberSpace
from evo.search.cma import CmaEs, apply_margin, cma_constants

from bench_scripts import load_bench



def load_peers():
    return load_bench("peers")


def test_core_loop_runs_a_tiny_case_and_resumes_from_its_csv(tmp_path, monkeypatch):
    pytest.importorskip("optuna")
    peers = load_peers()
    args = dict(strategies=["cma", "tpe"], regimes=["fast"], seeds=1, budget=16, count=1, duration=1.0,
                n_jobs=1, batch=6, out=tmp_path)
    rows = peers.run_all(**args, log=lambda m: None)
    assert sorted(r["strategy"] for r in rows) == ["cma", "tpe"]
    for r in rows:
        assert len(r["scores"]) == r["evaluations"] == 16
        assert all(math.isfinite(s) and s > 0 for s in r["scores"])
        assert r["best"] == min(r["scores"])
    back = peers.read_rows(tmp_path / "results.csv")
    assert [b["scores"] for b in back] == [r["scores"] for r in rows]   # repr floats read back exactly

    def refuse(*a, **k):
        raise AssertionError("a finished case was run again")

    monkeypatch.setattr(peers, "run_case", refuse)
    again = peers.run_all(**args, log=lambda m: None)
    assert [a["scores"] for a in again] == [r["scores"] for r in rows]


def test_top_configs_are_judged_on_heldout_mocap_and_validation_and_read_back(tmp_path):
    """Issue 28 item 1: each run's top configs (evo: the hall of fame's first K, best first;
    a peer: its best) are scored on held-out, mocap and validation, and the scores equal a
    fresh scoring of the recorded genomes."""
    from evo.fitness.scenarios import scenario_set
    from evo.search.parallel import Evaluator

    peers = load_peers()
    sets = peers.JudgeSets(validation=1, heldout_count=1, heldout_duration=1.0, mocap=False)
    rows = peers.run_all(["default", "de"], ["fast"], 1, 14, 2, 1.0, 1, 6, tmp_path, log=lambda m: None,
                         top=3, judge_sets=sets)
    by = {r["strategy"]: r for r in rows}
    assert len(by["default"]["top"]) == 3 and len(by["de"]["top"]) == 1
    for r in rows:
        assert len(r["heldout"]) == len(r["validation"]) == len(r["top"]) and r["mocap"] == []
    space = ClimberSpace()
    with Evaluator(scenario_set("train", "fast", count=2, duration=1.0)) as ev:
        again = peers.judge(space, ev, [np.array(g) for g in by["default"]["top"]], sets.specs("fast", 1.0))
        train = [x.score for x in ev.evaluate([space.decode(np.array(g)) for g in by["de"]["top"]])]
    assert again["heldout"] == by["default"]["heldout"] and again["validation"] == by["default"]["validation"]
    assert train == [by["de"]["best"]]           # a peer's top config is its best by training score
    back = {r["strategy"]: r for r in peers.read_rows(tmp_path / "results.csv")}
    assert back["default"]["top"] == by["default"]["top"] and back["default"]["heldout"] == by["default"]["heldout"]
    # the default user setup races over the 2 rungs: some of its 14 candidates are raced out (inf)
    assert len(by["default"]["scores"]) == 14 and math.inf in by["default"]["scores"]
    assert math.isfinite(by["default"]["best"]) and math.inf not in by["de"]["scores"]


def test_validation_pick_and_heldout_table():
    peers = load_peers()
    rows = []
    for seed in range(6):
        rows.append({"strategy": "default", "regime": "fast", "seed": seed, "scores": [0.5], "top": [[0], [1]],
                     "heldout": [0.40, 0.30 + seed / 1000], "validation": [0.5, 0.4], "mocap": [0.2, 0.1]})
        rows.append({"strategy": "tpe", "regime": "fast", "seed": seed, "scores": [0.45], "top": [[0]],
                     "heldout": [0.45], "validation": [0.6], "mocap": [0.3]})
    assert peers.pick(rows[0]) == 1 and peers.pick(rows[1]) == 0
    assert peers.pick({"heldout": [0.4, 0.3], "validation": []}) == 0     # no validation: the train pick
    table = {r[1]: r for r in peers.heldout_summary(rows, ["default", "tpe"], ["fast"], "default")}
    d, t = table["default"], table["tpe"]
    assert d[4] == pytest.approx(0.40) and t[4] == pytest.approx(0.45)       # rank 1's held-out
    assert d[11] == pytest.approx(0.3025) and d[12] == pytest.approx(0.1)    # the validation pick's
    assert t[8] == pytest.approx(2 / 64) and t[9] == "default"               # default better on all 6 seeds
    assert d[13] == pytest.approx(0.3025)                                    # the oracle: best of the top
    # the default's export (its validation pick, 0.30x) against each one's rank 1, by seed
    assert t[14:16] == [6, 0] and t[16] == pytest.approx(2 / 64)
    assert d[14:16] == [6, 0] and d[16] == pytest.approx(2 / 64)              # against its own rank 1 (0.40)


def test_a_seeded_peer_repeats_itself():
    pytest.importorskip("optuna")
    from evo.fitness.scenarios import scenario_set
    from evo.search.parallel import Evaluator

    peers = load_peers()
    space = ClimberSpace()
    with Evaluator(scenario_set("train", "fast", count=1, duration=0.5)) as ev:
        a = peers.run_case("tpe", 3, space, ev, 12, 4)
        b = peers.run_case("tpe", 3, space, ev, 12, 4)
        c = peers.run_case("tpe", 4, space, ev, 12, 4)
    assert a == b and a != c


def test_report_pairs_by_seed_and_reads_smaller_budgets_off_the_curve():
    peers = load_peers()
    rows = []
    for seed in range(6):
        rows.append({"strategy": "ga", "regime": "fast", "seed": seed, "scores": [1.0, 0.9, 0.8 + seed / 100]})
        rows.append({"strategy": "pycma", "regime": "fast", "seed": seed, "scores": [1.1, 0.7, 0.7]})
    table = peers.summary(rows, ["ga", "pycma"], ["fast"], [1, 3], "ga")
    by = {(r[1], r[2]): r for r in table}
    assert by[(1, "ga")][5] == 1.0 and by[(1, "pycma")][5] == 1.1
    # pycma better on all 6 paired seeds at budget 3: exact two-sided p = 2 / 2**6
    assert by[(3, "pycma")][8] == pytest.approx(2 / 64) and by[(3, "pycma")][9] == "pycma"
    assert by[(1, "pycma")][9] == "ga"


def test_rows_of_another_results_file_join_the_report_without_replacing_any(tmp_path):
    peers = load_peers()
    row = {"strategy": "ga", "regime": "fast", "seed": 0, "count": 2, "duration": 20.0, "evaluations": 2,
           "wall_s": 1.0, "best": 0.5, "scores": [0.9, 0.5]}
    mine = [row, {**row, "seed": 1}]
    theirs = [{**row, "scores": [0.1, 0.1], "best": 0.1}, {**row, "strategy": "niche", "best": 0.4, "scores": [0.4]}]
    peers.write_rows(tmp_path / "other.csv", theirs)
    merged = peers.merge_rows(mine, [peers.read_rows(tmp_path / "other.csv")])
    assert [(r["strategy"], int(r["seed"]), float(r["best"])) for r in merged] == [
        ("ga", 0, 0.5), ("ga", 1, 0.5), ("niche", 0, 0.4)]


def test_a_missing_also_file_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch):
    peers = load_peers()

    def refuse(*a, **k):
        raise AssertionError("the benchmark ran")

    monkeypatch.setattr(peers, "run_all", refuse)
    assert peers.main(["--out", str(tmp_path / "out"), "--also", str(tmp_path / "nope.csv")]) == 2
    assert "nope.csv: no such results file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_evo_variant_names_set_parameters():
    peers = load_peers()
    assert peers.evo_variant("cma:margin=0:population=24") == ("cma", {"margin": 0, "population": 24})
    assert peers.evo_variant("ga") == ("ga", {})


# --- CMA-ES pieces ----------------------------------------------------------------------

def test_cma_constants_match_hansen_defaults():
    k = cma_constants(10, 10)
    assert len(k.weights) == 5 and k.weights.sum() == pytest.approx(1.0)
    assert np.all(np.diff(k.weights) < 0)
    assert k.mueff == pytest.approx(1 / np.sum(k.weights ** 2))
    assert 0 < k.c1 < 1 and 0 < k.cmu < 1 and k.c1 + k.cmu <= 1


def test_margin_keeps_another_choice_reachable():
    mean = np.array([0.95, 0.95, 0.3])
    std = np.array([0.01, 0.01, 0.01])
    bins = np.array([2.0, 0.0, 3.0])        # a binary gene, a numeric one, a 3-choice gene
    out = apply_margin(mean, std, bins, alpha=0.01)
    z = 2.3263478740408408                  # the 99 % normal quantile
    assert out[0] == pytest.approx(0.5 + z * 0.01)      # pulled to within z std of the edge 0.5
    assert out[1] == 0.95                                # numeric genes are left alone
    assert out[2] == pytest.approx(1 / 3 - z * 0.01)    # nearest inner edge of bin [0, 1/3)
    assert np.array_equal(apply_margin(mean, std, bins, 0.0), mean)


def test_cma_restarts_double_the_population_and_stay_in_the_cube():
    space = ClimberSpace(halvings=(4, 16)).genes
    target = np.random.default_rng(1).random(space.dim)
    s = CmaEs(space, seed=0, population=6, restart_after=2)
    sizes = set()
    for _ in range(30):
        g = s.ask()
        for x in g:
            space.check_genome(x)
        sizes.add(len(g))
        s.tell(g, [float(np.sum((space.to_unit(x) - target) ** 2)) for x in g])
    assert s.restarts >= 1 and {6, 12} <= sizes
    assert np.all((s.mean >= 0) & (s.mean <= 1))


def test_bad_input_is_one_line_and_exit_2_and_writes_nothing(tmp_path, capsys):
    peers = load_peers()
    out = tmp_path / "o"
    assert peers.main(["--strategies", "ga,nope", "--out", str(out)]) == 2
    assert "unknown strategy ['nope']" in capsys.readouterr().err and not out.exists()
    assert peers.main(["--regimes", "warp", "--out", str(out)]) == 2
    assert "--regimes must be among" in capsys.readouterr().err and not out.exists()
    out.mkdir()
    (out / "results.csv").write_text("strategy,regime\nga,fast\n")
    before = (out / "results.csv").read_bytes()
    assert peers.main(["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "results.csv: line 2: not a row bench/peers.py writes" in err and len(err.strip().splitlines()) == 1
    assert (out / "results.csv").read_bytes() == before


def test_the_refresh_and_stability_variants_of_the_default_spend_the_budget_and_judge_on_train(tmp_path):
    """Issue 28 item 2: ``default:refresh=K`` counts its re-evaluations in the budget and is
    judged on the training set the others had; ``default:spread=L`` trains on the stability
    term but its judged scores are the plain objective."""
    from evo.fitness.scenarios import scenario_set
    from evo.search.parallel import Evaluator

    peers = load_peers()
    sets = peers.JudgeSets(validation=0, heldout_count=1, heldout_duration=1.0, mocap=False)
    names = ["default", "default:refresh=1", "default:spread=2"]
    rows = peers.run_all(names, ["fast"], 1, 60, 2, 1.0, 1, 6, tmp_path, log=lambda m: None, top=2, judge_sets=sets)
    by = {r["strategy"]: r for r in rows}
    refreshed = by["default:refresh=1"]
    assert refreshed["evaluations"] <= 60 and refreshed["evaluations"] > len(refreshed["scores"])  # re-scores spent it
    assert by["default"]["evaluations"] == len(by["default"]["scores"]) == 60
    space = ClimberSpace()
    train = scenario_set("train", "fast", count=2, duration=1.0)
    with Evaluator(train) as ev:
        for r in rows:
            fresh = [x.score for x in ev.evaluate([space.decode(np.array(g)) for g in r["top"]])]
            assert r["train"] == fresh                     # plain positions_mae on the training set itself
    assert peers.train_score(refreshed) == refreshed["train"][0]
    assert peers.train_score({"scores": [0.5, 0.3], "train": []}) == 0.3   # rows judged before "train"

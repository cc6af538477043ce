"""Racing (evo/search/racing.py; issue 12 item 3): the lower bound is never above the final
score, a fully scored candidate gets the bits of an unraced evaluation, the exact rule
changes no result where it is exact, stopped candidates stay out of the hall of fame, and a
raced run is the same for any n_jobs and after a SIGKILL and a resume."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evo.cli import main
from evo.errors import ConfigError
from evo.estimator.registry import default_space
from evo.fitness.fitness import Objective
from evo.fitness.scenarios import scenario_set
from evo.search.faults import POINTS
from evo.search.parallel import Evaluator
from evo.search.racing import Racing, lower_bound, race, rungs
from evo.search.run import create_run, run_search
from evo.search.settings import RunSettings
from test_search_fixture import killed_at, without_time  # tests/ is on the path (conftest)

SPACE = default_space("climber")


def _specs(count: int = 2, duration: float = 3.0, regimes=("fast", "slow")) -> list:
    return [s for r in regimes for s in scenario_set("train", r, count=count, duration=duration)]


SPECS = _specs()


def _configs(n: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    return [SPACE.decode(g) for g in SPACE.genes.sample(n, rng)]


def test_rungs_take_the_rth_scenario_of_every_group_in_order():
    assert rungs(["a", "a", "b", "b", "b", "c"]) == [[0, 2, 5], [1, 3], [4]]
    assert rungs(["x"]) == [[0]]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), quantity=st.sampled_from(["positions", "a3", "tip", "aligned_positions"]),
       statistic=st.sampled_from(["mae", "mse"]), aggregate=st.sampled_from(["mean", "worst", "pooled"]))
def test_the_partial_sum_bound_is_never_above_the_final_score(seed, quantity, statistic, aggregate):
    objective = Objective(quantity, statistic)
    ev = Evaluator(SPECS, objective, aggregate)
    configs = _configs(2, seed)
    labels, groups, frames = [s.label for s in SPECS], [s.group for s in SPECS], ev.spec_frames()
    finals = ev.evaluate(configs)
    sums = ev.score_tasks(configs)([(i, list(range(len(SPECS)))) for i in range(len(configs))])
    for final, all_sums in zip(finals, sums):
        seen = []
        for step in rungs(groups):
            seen = sorted(seen + step)
            bound = lower_bound({k: all_sums[k] for k in seen}, labels, groups, frames, objective, aggregate)
            assert bound <= final.score
        assert bound == final.score  # all scenarios scored: the final score's own arithmetic


def _unraced_and_raced(racing: Racing, configs, bar=math.inf, objective=Objective(), aggregate="mean"):
    ev = Evaluator(SPECS, objective, aggregate)
    unraced = ev.evaluate(configs)
    raced = race(len(configs), [s.label for s in SPECS], [s.group for s in SPECS], ev.spec_frames(),
                 ev.score_tasks(configs), objective, aggregate, racing, bar)
    return unraced, raced


@pytest.mark.parametrize("aggregate", ["mean", "worst", "pooled"])
def test_a_fully_scored_candidate_gets_the_bits_of_an_unraced_evaluation(aggregate):
    configs = _configs(6, 7)
    unraced, raced = _unraced_and_raced(Racing("halving", 0.5), configs, aggregate=aggregate)
    complete = [i for i, r in enumerate(raced) if r.complete]
    assert len(complete) == 3  # two rungs: 6 -> 3 after the first
    for i in complete:
        assert raced[i].score == unraced[i].score
        assert raced[i].breakdown == unraced[i].breakdown and raced[i].groups == unraced[i].groups
        assert raced[i].rungs == 2 and raced[i].partial == unraced[i].score


def test_halving_keeps_the_better_part_and_ranks_stopped_ones_after_the_rest():
    configs = _configs(8, 3)
    unraced, raced = _unraced_and_raced(Racing("halving", 0.5), configs)
    stopped = [r for r in raced if not r.complete]
    assert len(stopped) == 4 and all(r.rungs == 1 for r in stopped)
    worst_kept = max(r.partial for r in raced if r.complete)
    # every stopped one was no better than the kept ones on the first rung ...
    assert all(r.partial >= min(k.partial for k in raced if k.complete) for r in stopped)
    # ... and is told a key that ranks it after every fully scored candidate, by its partial score
    assert all(r.score > max(k.score for k in raced if k.complete) for r in stopped)
    order = sorted(stopped, key=lambda r: r.score)
    assert [r.partial for r in order] == sorted(r.partial for r in stopped)
    assert worst_kept > 0


def test_the_bound_rule_stops_only_candidates_that_could_not_enter_the_hall():
    configs = _configs(10, 11)
    unraced = Evaluator(SPECS).evaluate(configs)
    bar = 0.45 * float(np.median([r.score for r in unraced]))  # a first rung is half the frames
    _, raced = _unraced_and_raced(Racing("bound"), configs, bar)
    stopped = [i for i, r in enumerate(raced) if not r.complete]
    assert stopped, "the bar should stop someone"
    for i, r in enumerate(raced):
        if r.complete:
            assert r.score == unraced[i].score
        else:
            assert r.bound > bar and unraced[i].score > bar and r.bound <= unraced[i].score


def test_racing_settings_are_validated():
    with pytest.raises(ConfigError, match="racing"):
        Racing("sometimes")
    with pytest.raises(ConfigError, match="racing_keep"):
        Racing("halving", 0.0)
    with pytest.raises(ConfigError, match="off"):
        race(1, ["a0"], ["a"], [10], lambda tasks: [], Objective(), "mean", Racing())


# --- runs -------------------------------------------------------------------------------

def _evolve(runs: Path, name: str, *extra: str) -> list[str]:
    return ["evolve", "--name", name, "--regime", "all", "--generations", "3", "--population", "6", "--seed", "4",
            "--scenarios-count", "2", "--scenario-duration", "2", "--runs-dir", str(runs), "--quiet", *extra]


def _rows(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(path.open()))


def test_the_exact_rule_changes_no_result_of_a_random_search(tmp_path):
    """random's next genomes do not depend on scores, so with the bound rule every genome,
    every complete score and the whole hall of fame must equal the unraced run's (a hall of
    one and six rungs, so that the bar stops someone)."""
    def run(name: str, racing: str) -> Path:
        s = RunSettings(name=name, strategy="random", strategy_params=(("population", 10),), seed=2, generations=3,
                        scenarios_count=6, scenario_duration=1.0, hall_of_fame=1, n_jobs=1, racing=racing)
        run_search(create_run(s, tmp_path), s, progress=False)
        return tmp_path / name

    plain_dir, raced_dir = run("plain", "off"), run("raced", "bound")
    plain, raced = _rows(plain_dir / "evaluations.csv"), _rows(raced_dir / "evaluations.csv")
    genes = list(SPACE.genes.names)
    assert [[r[g] for g in genes] for r in plain] == [[r[g] for g in genes] for r in raced]
    assert any(r["complete"] == "false" for r in raced), "the bar should stop someone"
    for p, r in zip(plain, raced):
        if r["complete"] == "true":
            assert r["score"] == p["score"]
        else:
            assert float(r["bound"]) <= float(p["score"])
    for f in ("hall_of_fame.csv", "best.toml"):
        a, b = (plain_dir / f).read_text(), (raced_dir / f).read_text()
        assert a.replace("plain", "raced") == b, f


def test_the_hall_of_fame_holds_only_fully_scored_candidates(tmp_path):
    assert main(_evolve(tmp_path, "h", "--racing", "halving", "--n-jobs", "1")) == 0
    rows = {(r["generation"], r["index"]): r for r in _rows(tmp_path / "h" / "evaluations.csv")}
    assert any(r["complete"] == "false" for r in rows.values())
    hall = _rows(tmp_path / "h" / "hall_of_fame.csv")
    assert hall
    for e in hall:
        r = rows[(e["generation"], e["index"])]
        assert r["complete"] == "true" and r["score"] == e["score"]
    history = _rows(tmp_path / "h" / "history.csv")
    for h in history:  # statistics of the fully scored candidates only
        full = [float(r["score"]) for r in rows.values() if r["generation"] == h["generation"]
                and r["complete"] == "true"]
        assert float(h["best"]) == min(full) and float(h["worst"]) == max(full)


def test_a_raced_run_is_the_same_for_one_and_two_workers(tmp_path):
    assert main(_evolve(tmp_path / "one", "r", "--racing", "halving", "--n-jobs", "1")) == 0
    assert main(_evolve(tmp_path / "two", "r", "--racing", "halving", "--n-jobs", "2")) == 0
    for f in ("evaluations.csv", "hall_of_fame.csv", "best.toml"):
        assert (tmp_path / "one" / "r" / f).read_bytes() == (tmp_path / "two" / "r" / f).read_bytes(), f


def test_a_raced_run_is_the_same_on_a_dask_local_cluster(tmp_path):
    pytest.importorskip("distributed")
    assert main(_evolve(tmp_path / "one", "r", "--racing", "halving", "--n-jobs", "1")) == 0
    assert main(_evolve(tmp_path / "dask", "r", "--racing", "halving", "--n-jobs", "2", "--backend", "dask")) == 0
    for f in ("evaluations.csv", "hall_of_fame.csv", "best.toml"):
        assert (tmp_path / "one" / "r" / f).read_bytes() == (tmp_path / "dask" / "r" / f).read_bytes(), f


def assert_resumes_byte_identically(tmp_path: Path, evolve_args, name: str, point: str) -> None:
    """``evo evolve`` of ``evolve_args(runs, name)`` killed (SIGKILL) at ``point`` of generation
    2, then resumed, writes the bytes of an uninterrupted run (the history but its times)."""
    assert main(evolve_args(tmp_path / "ref", name)) == 0
    killed_at(evolve_args(tmp_path, name), f"{point}:2")
    res = subprocess.run([sys.executable, "-m", "evo.cli", "evolve", "--resume", str(tmp_path / name), "--quiet"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    for f in ("evaluations.csv", "hall_of_fame.csv", "best.toml"):
        assert (tmp_path / name / f).read_bytes() == (tmp_path / "ref" / name / f).read_bytes(), f
    assert without_time(tmp_path / name / "history.csv") == without_time(tmp_path / "ref" / name / "history.csv")


@pytest.mark.parametrize("point", POINTS)
def test_a_raced_run_killed_at_any_write_point_resumes_byte_identically(tmp_path, point):
    assert_resumes_byte_identically(
        tmp_path, lambda runs, name: _evolve(runs, name, "--racing", "halving", "--n-jobs", "1"), "r", point)


def test_bad_racing_flags_are_one_clear_line_and_make_no_folder(tmp_path, capsys):
    assert main(_evolve(tmp_path, "bad", "--racing", "often")) == 2
    assert "racing" in capsys.readouterr().err
    assert main(_evolve(tmp_path, "bad", "--racing", "halving", "--racing-keep", "1.5")) == 2
    assert "racing_keep" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_racing_cannot_change_on_resume(tmp_path, capsys):
    assert main(_evolve(tmp_path, "r", "--n-jobs", "1", "--generations", "1")) == 0
    assert main(["evolve", "--resume", str(tmp_path / "r"), "--racing", "halving", "--quiet"]) == 2
    assert "--racing cannot change on --resume" in capsys.readouterr().err


def test_the_side_by_side_benchmark_counts_the_frames_a_raced_run_scored(tmp_path):
    from bench_scripts import load_bench

    bench = load_bench("studies/racing_runs")
    assert main(_evolve(tmp_path, "h", "--racing", "halving", "--n-jobs", "1")) == 0
    assert main(_evolve(tmp_path, "u", "--n-jobs", "1", "--racing", "off")) == 0
    rows = _rows(tmp_path / "h" / "evaluations.csv")
    per_scenario = 2 * len(rows) * 3  # 3 regimes, 2 rungs of one scenario each, same length
    scored = sum(int(r["rungs"]) for r in rows) * 3
    got, full = bench.frames_scored(tmp_path / "h")
    assert got / full == pytest.approx(scored / per_scenario) and got < full
    assert bench.frames_scored(tmp_path / "u")[0] == bench.frames_scored(tmp_path / "u")[1]


def test_runs_from_before_racing_read_as_unraced_and_keep_their_checkpoints():
    from evo.search.callbacks import check_checkpoint
    from evo.search.folder import RunFolder

    assert RunSettings(name="new").racing == "halving"  # the default since issue 12
    rf = RunFolder(Path(__file__).resolve().parents[1] / "runs" / "all")
    assert "racing" not in rf.file("settings.toml").read_text()
    settings = rf.settings()
    assert settings.racing == "off" and settings.scenarios_count == 3
    check_checkpoint(rf.read_checkpoint(), settings, "runs/all")  # its digest still matches

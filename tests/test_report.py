"""evo compare: the side-by-side table, its figures and the hypotheses report (SPEC §6)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib import image as mpimg

from evo.cli import compare as compare_cli
from evo.errors import ConfigError, EvoError, ScenarioError
from evo.estimator.registry import save_config
from evo.fitness.fitness import Fitness, Objective, score
from evo.fitness.metrics import QUANTITIES, STATISTICS
from evo.fitness.scenarios import SWEEP_TIMES, scenario_set
from evo.estimator.climber.handset import HANDSET
from evo.search.folder import RunFolder
from evo.search.settings import RunSettings
from evo.report import figures, hypotheses
from evo.report.compare import CompareSettings, compare, evaluate
from evo.report.contenders import gather, path_contender

HANDSET_DIR = Path(__file__).resolve().parents[1] / "runs" / "handset"
METRICS = [f"{q}_{s}" for q in QUANTITIES for s in STATISTICS]
SMALL = dict(count=1, duration=5.0)


def make_run(folder: Path, regime: str = "slow", generations: int = 6) -> Path:
    """A fake run folder of 'evo evolve': best.toml from a hand-set config, settings, history."""
    folder.mkdir(parents=True)
    cfg = HANDSET["static_smooth"][0].with_term("static", weight=1.5)
    save_config(cfg, folder / "best.toml")
    RunFolder(folder).write_settings(RunSettings(name=folder.name, regime=regime, objective="positions_mae"))
    g = np.arange(generations)
    best = 0.5 + 0.3 * np.exp(-g / 2.0) + 0.01 * np.cos(3 * g)
    pd.DataFrame({"generation": g, "evaluations": 10 * (g + 1), "best": best, "mean": best + 0.1,
                  "median": best + 0.05, "worst": best + 0.4, "elapsed_s": 2.0 * g,
                  "best_so_far": np.minimum.accumulate(best)}).to_csv(folder / "history.csv", index=False)
    return folder


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    return make_run(tmp_path_factory.mktemp("runs") / "slow-fake")


@pytest.fixture(scope="module")
def comparison(run_folder):
    contenders = gather([str(run_folder)], HANDSET_DIR)
    return compare(contenders, CompareSettings(regimes=("slow", "all"), n_jobs=2, **SMALL))


# ---------------------------------------------------------------- the table

def test_table_has_a_finite_row_for_every_set_regime_and_contender(comparison):
    t = comparison.table
    names = [c.name for c in comparison.contenders]
    assert len(names) == 2 + len(HANDSET) + 1
    assert len(t) == 1 * 2 * len(names)
    assert set(map(tuple, t[["set", "regime", "contender"]].to_numpy())) == \
        {("heldout", r, n) for r in ("slow", "all") for n in names}
    assert np.isfinite(t[METRICS + ["score"]].to_numpy(float)).all()
    assert (t["score"] == t["positions_mae"]).all()  # the objective, aggregated by "mean" over one group
    kinds = dict(zip(t["contender"], t["kind"]))
    assert kinds["zeros"] == kinds["gravity"] == "baseline"
    assert all(kinds[n] == "handset" for n in HANDSET)


def test_a_run_folder_is_named_by_its_run_and_knows_its_regime(comparison, run_folder):
    row = comparison.table[comparison.table["contender"] == "slow-fake"]
    assert set(row["kind"]) == {"evolved"}
    assert set(row["evolved_for"]) == {"slow"} and set(row["evolved_from"]) == {"thesis_initial"}
    c = path_contender(str(run_folder))
    assert c.name == "slow-fake" and c.history == run_folder / "history.csv"


def test_tasks_give_the_same_numbers_as_score_and_the_baseline(comparison):
    specs = scenario_set("heldout", "slow", **SMALL)
    fit = Fitness(specs)
    cfg = HANDSET["thesis_initial"][0]
    res, est = evaluate(cfg, fit.scenarios, Objective(), "mean", keep=True)
    assert res.score == score(cfg, fit.scenarios).score == fit.evaluate(cfg).score
    assert len(est) == len(specs) and est[0].shape == (len(fit.scenarios[0]), 7)
    row = comparison.table.query("regime == 'slow' and contender == 'thesis_initial'")
    assert row["score"].iloc[0] == res.score  # the comparison's number is the fitness's number
    zeros, _ = evaluate("zeros", fit.scenarios, Objective(), "mean")
    assert zeros.breakdown == Fitness(specs, aligned=True).baseline("zeros").breakdown  # compare adds aligned metrics


def test_results_do_not_depend_on_the_number_of_workers():
    contenders = gather([], HANDSET_DIR)[:4]
    s = dict(regimes=("fast",), sweep=False, **SMALL)
    one = compare(contenders, CompareSettings(n_jobs=1, **s)).table
    two = compare(contenders, CompareSettings(n_jobs=2, **s)).table
    pd.testing.assert_frame_equal(one, two, check_exact=True)


def test_the_sweep_covers_every_movement_time(comparison):
    sw = comparison.sweep
    assert sorted(set(sw["T"])) == sorted(SWEEP_TIMES)
    assert len(sw) == len(SWEEP_TIMES) * len(comparison.contenders)
    assert set(sw["regime"]) == {f"T{t:g}" for t in SWEEP_TIMES}
    pts = figures.error_vs_t_points(sw, "positions_mae")
    T, y = pts["zeros"]
    assert list(T) == sorted(SWEEP_TIMES)
    expected = sw[sw["contender"] == "zeros"].set_index("T").loc[T, "positions_mae"].to_numpy()
    assert np.array_equal(y, expected)


def test_distribution_errors_are_kept_for_the_chosen_set(comparison):
    e = comparison.errors["zeros"]
    row = comparison.table.query("regime == 'all' and contender == 'zeros'").iloc[0]
    assert e.angles.shape == (row["frames"], 7) and e.ends.shape == (row["frames"], 3)
    assert np.all(np.abs(e.angles) <= math.pi + 1e-12)
    # The stacked per-frame errors are those the table averages.
    assert np.isclose(np.abs(e.angles).mean(), row["angles_mae"])
    assert np.isclose(e.ends[:, 2].mean(), row["tip_mae"])


# ---------------------------------------------------------------- the numbers behind the figures

def test_crossing_is_interpolated_linearly():
    assert hypotheses.crossings([0.25, 0.5, 1.0, 2.0], [0.2, 0.1, -0.1, -0.3]) == pytest.approx([0.75])
    assert hypotheses.crossings([0.5, 1.0], [0.3, -0.1]) == pytest.approx([0.875])
    assert hypotheses.crossings([0.5, 1.0, 1.5], [0.1, 0.0, -0.2]) == [1.0]
    assert hypotheses.crossings([0.5, 1.0, 1.5], [-0.1, -0.2, -0.3]) == []
    assert hypotheses.crossings([0.5, 1.0, 1.5], [-0.1, 0.1, -0.1]) == pytest.approx([0.75, 1.25])


def test_cdf_and_histogram_points():
    x, y = figures.cdf_points(np.array([0.3, 0.1, 0.2, 0.2]))
    assert list(x) == [0.1, 0.2, 0.2, 0.3] and list(y) == [0.25, 0.5, 0.75, 1.0]
    edges, frac = figures.histogram_counts(np.array([-3.0, -0.01, 0.01, 0.02, 3.1]), bins=4)
    assert np.allclose(edges, [-np.pi, -np.pi / 2, 0, np.pi / 2, np.pi])
    assert list(frac) == [0.2, 0.2, 0.4, 0.2]


def _check_png(path: Path, min_w: int = 500, min_h: int = 300) -> np.ndarray:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.shape[1] >= min_w and img.shape[0] >= min_h
    assert img[..., :3].std() > 0.05  # something is drawn
    return img


def test_figures_are_readable_pngs(comparison, run_folder, tmp_path):
    hist = figures.read_history(run_folder / "history.csv")
    _check_png(figures.plot_history(hist, "slow-fake", "positions_mae", tmp_path / "h.png"))
    _check_png(figures.plot_error_vs_t(comparison.sweep, tmp_path / "t.png"), min_w=1000)
    kinds = dict(zip(comparison.table["contender"], comparison.table["kind"]))
    picked = figures.pick_for_distributions(comparison.table, ("heldout", "all"))
    assert picked[:3] == ["zeros", "gravity", "thesis_initial"] and "slow-fake" in picked
    errs = {n: comparison.errors[n] for n in picked}
    _check_png(figures.plot_angle_histograms(errs, kinds, "heldout/all", tmp_path / "a.png"), min_w=1000)
    _check_png(figures.plot_end_cdfs(errs, kinds, "heldout/all", tmp_path / "c.png"), min_w=1000)
    assert not list(tmp_path.glob("*.tmp"))


def test_metric_labels_carry_units():
    assert figures.metric_label("positions_mae") == "end-point mean abs. error (m)"
    assert figures.metric_label("a2_mse") == "a2 mean sq. error (rad²)"


# ---------------------------------------------------------------- hypotheses from hand-made tables

def _table(rows: list[tuple[str, str, str, str, float]], evolved_for: str = "slow") -> pd.DataFrame:
    return pd.DataFrame([{"set": s, "regime": r, "contender": c, "kind": k, "score": v, "objective": "positions_mae",
                          "evolved_for": evolved_for if k == "evolved" else "",
                          "evolved_from": "thesis_initial" if k == "evolved" else ""}
                         for s, r, c, k, v in rows])


def _base_rows(regime: str, zeros: float = 0.6, set_name: str = "heldout") -> list:
    return [(set_name, regime, "zeros", "baseline", zeros), (set_name, regime, "gravity", "baseline", 0.7),
            (set_name, regime, "thesis_initial", "handset", 0.5), (set_name, regime, "base", "handset", 0.45),
            (set_name, regime, "static_smooth", "handset", 0.4), (set_name, regime, "stateless_static", "handset", 0.65)]


def test_s1_s2_hold_when_the_evolved_row_beats_every_handset_row():
    t = _table(_base_rows("slow") + [("heldout", "slow", "evo-slow", "evolved", 0.35)])
    assert hypotheses.s1(t).verdict == hypotheses.HOLDS
    v = hypotheses.s2(t)
    assert v.verdict == hypotheses.HOLDS and "0.350" in v.text and "4 of 4" in v.text


def test_s2_does_not_hold_when_one_handset_row_is_better():
    t = _table(_base_rows("slow") + [("heldout", "slow", "evo-slow", "evolved", 0.42)])
    assert hypotheses.s1(t).verdict == hypotheses.HOLDS  # 0.42 < thesis_initial's 0.5
    v = hypotheses.s2(t)
    assert v.verdict == hypotheses.FAILS and "static_smooth" in v.text and "3 of 4" in v.text
    t2 = _table(_base_rows("slow") + [("heldout", "slow", "evo-slow", "evolved", 0.55)])
    assert hypotheses.s1(t2).verdict == hypotheses.FAILS


def test_s3_counts_the_other_settings():
    rows = _base_rows("slow") + _base_rows("fast") + _base_rows("slow", set_name="train")
    rows += [("heldout", "slow", "e", "evolved", 0.3), ("heldout", "fast", "e", "evolved", 0.6),
             ("train", "slow", "e", "evolved", 0.9)]  # the training setting does not count
    v = hypotheses.s3(_table(rows))
    assert v.verdict == hypotheses.PARTLY and "1 of 2" in v.text and "heldout/fast" in v.text
    rows[-2] = ("heldout", "fast", "e", "evolved", 0.45)
    assert hypotheses.s3(_table(rows)).verdict == hypotheses.HOLDS
    # A run evolved on "all" trained on every regime's train set: none of them counts.
    v_all = hypotheses.s3(_table(rows, evolved_for="all"))
    assert v_all.verdict == hypotheses.HOLDS and "2 of 2" in v_all.text


def test_without_an_evolved_run_s1_to_s3_are_not_tested():
    t = _table(_base_rows("slow"))
    for f in (hypotheses.s1, hypotheses.s2, hypotheses.s3):
        assert f(t).verdict == hypotheses.NOT_TESTED


def test_h2_h3_follow_the_slow_numbers():
    t = _table(_base_rows("slow"))
    assert hypotheses.h2(t).verdict == hypotheses.HOLDS  # static_smooth 0.4 < zeros 0.6
    v3 = hypotheses.h3(t)
    assert v3.verdict == hypotheses.FAILS and "0.650" in v3.text and "0.600" in v3.text
    assert hypotheses.h2(_table(_base_rows("fast"))).verdict == hypotheses.NOT_TESTED


def test_h1_reports_the_crossing_movement_time():
    T = [0.25, 0.5, 1.0, 2.0]
    est = [0.8, 0.7, 0.5, 0.3]
    zeros = [0.6, 0.6, 0.6, 0.6]
    sweep = pd.DataFrame([{"T": t, "contender": c, "kind": k, "score": v}
                          for c, k, vals in (("zeros", "baseline", zeros), ("best", "handset", est),
                                             ("worse", "handset", [0.9] * 4))
                          for t, v in zip(T, vals)])
    v = hypotheses.h1(_table(_base_rows("all")), sweep)
    # est - zeros: 0.2, 0.1, -0.1, -0.3 -> crossing at 0.75 s; it wins at 1 and 2 s.
    assert v.verdict == hypotheses.PARTLY and "0.75 s" in v.text and "`best`" in v.text and "slower" in v.text
    always = sweep.assign(score=np.where(sweep["contender"] == "best", 0.1, sweep["score"]))
    assert hypotheses.h1(_table(_base_rows("all")), always).verdict == hypotheses.HOLDS
    assert hypotheses.h1(_table(_base_rows("all")), None).verdict == hypotheses.NOT_TESTED


def test_hypotheses_survive_a_round_trip_through_csv(comparison, tmp_path):
    comparison.table.to_csv(tmp_path / "c.csv", index=False)
    back = pd.read_csv(tmp_path / "c.csv")
    assert [v.verdict for v in hypotheses.all_verdicts(back, comparison.sweep)] == \
        [v.verdict for v in hypotheses.all_verdicts(comparison.table, comparison.sweep)]


# ---------------------------------------------------------------- bad input

def test_bad_contenders_name_the_path(tmp_path):
    txt = tmp_path / "notes.txt"
    txt.write_text("x")
    with pytest.raises(ConfigError, match="notes.txt"):
        path_contender(str(txt))
    with pytest.raises(ConfigError, match="no-such-run"):
        path_contender(str(tmp_path / "no-such-run"))
    (tmp_path / "empty-run").mkdir()
    with pytest.raises(ConfigError, match="empty-run.*best.toml"):
        path_contender(str(tmp_path / "empty-run"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[static]\nweight = -1\n")
    with pytest.raises(ConfigError, match="bad.toml"):
        path_contender(str(bad))


def test_unknown_sets_and_regimes_are_refused_before_any_work():
    with pytest.raises(ScenarioError, match="nosuchset"):
        compare(gather([], HANDSET_DIR), CompareSettings(sets=("nosuchset",), **SMALL))
    with pytest.raises(ScenarioError, match="glacial"):
        CompareSettings(regimes=("glacial",))
    with pytest.raises(ScenarioError, match="sweep"):
        CompareSettings(sets=("sweep",))


def test_a_history_without_the_needed_columns_is_refused(tmp_path):
    p = tmp_path / "history.csv"
    p.write_text("generation,best\n0,1.0\n")
    with pytest.raises(ConfigError, match=r"history.csv.*mean, best_so_far"):
        figures.read_history(p)


def test_contender_names_stay_unique_and_handset_files_are_not_doubled(tmp_path):
    a = tmp_path / "a" / "cfg.toml"
    b = tmp_path / "b" / "cfg.toml"
    for p in (a, b):
        p.parent.mkdir()
        save_config(HANDSET["base"][0], p)
    cs = gather([str(a), str(b), str(HANDSET_DIR / "base.toml")], HANDSET_DIR)
    names = [c.name for c in cs]
    assert len(names) == len(set(names)) == 2 + len(HANDSET) + 2
    assert names[-2:] == ["cfg", "cfg_2"] and names.count("base") == 1


# ---------------------------------------------------------------- the command

def _parse(argv: list[str]) -> argparse.Namespace:
    # evo/cli/__init__.py is not this module's to edit: build the subcommand's own parser.
    p = argparse.ArgumentParser(prog="evo")
    compare_cli.register(p.add_subparsers(dest="command", required=True))
    return p.parse_args(argv)


def test_evo_compare_writes_the_report(run_folder, tmp_path, capsys):
    out = tmp_path / "cmp"
    args = _parse(["compare", str(run_folder), "--regimes", "slow", "--count", "1", "--duration", "5",
                   "--handset", str(HANDSET_DIR), "--n-jobs", "2", "-o", str(out)])
    assert args.run(args) == 0
    table = pd.read_csv(out / "compare.csv")
    assert len(table) == 2 + len(HANDSET) + 1 and set(table["regime"]) == {"slow"}
    assert "slow-fake" in set(table["contender"])
    report = (out / "report.md").read_text()
    for png in ("fitness_slow-fake.png", "error_vs_T.png", "angle_errors.png", "end_point_cdf.png"):
        assert f"]({png})" in report
        _check_png(out / png)
    # The verdicts printed and reported are those computed again from the files written.
    verdicts = {v.key: v.verdict for v in hypotheses.all_verdicts(table, pd.read_csv(out / "sweep.csv"))}
    printed = capsys.readouterr().out
    lines = report.splitlines()
    for key, verdict in verdicts.items():
        assert f"{key}: {verdict}" in printed
        assert any(x.startswith(f"| {key} |") and x.endswith(f"| {verdict} |") for x in lines)
    assert verdicts["S1"] != hypotheses.NOT_TESTED
    assert "evo compare " + str(run_folder) in report and "evo version: 0.1.0" in report
    assert "| slow-fake " in (out / "compare.md").read_text()
    assert not list(out.glob(".*.tmp"))
    # issue 24: the report's raw/aligned table is per stream; compare.csv keeps the per-frame
    # columns where they were and adds per window and per stream after them
    cols = list(table.columns)
    assert cols.index("positions_mse") + 1 == cols.index("aligned_elbow_mae")
    assert cols.index("heading_mse") < cols.index("window_aligned_elbow_mae") < cols.index("stream_aligned_elbow_mae")
    section = report.split("## End-point MAE, raw and heading-aligned per stream")[1].split("\n## ")[0]
    assert "slow raw" in section and "slow stream" in section and "slow window" in section


def test_evo_compare_without_contenders_compares_baselines_and_handset(tmp_path):
    out = tmp_path / "cmp"
    args = _parse(["compare", "--regimes", "fast", "--count", "1", "--duration", "5", "--no-sweep",
                   "--handset", str(tmp_path / "no-such-folder"), "-o", str(out)])
    assert args.run(args) == 0
    table = pd.read_csv(out / "compare.csv")
    assert list(table["contender"]) == ["zeros", "gravity", *HANDSET]
    report = (out / "report.md").read_text()
    assert "No evolved run was given" in report and "error_vs_T.png" not in report
    assert not (out / "sweep.csv").exists()


def test_evo_compare_refuses_bad_arguments_with_one_error(tmp_path):
    for argv, needle in ((["compare", str(tmp_path / "nothing-here")], "nothing-here"),
                         (["compare", "--scenarios", "heldout,bogus"], "bogus"),
                         (["compare", "--regimes", "slow,warp"], "warp"),
                         (["compare", "--distribution", "heldout"], "SET/REGIME")):
        args = _parse([*argv, "--count", "1", "--duration", "5", "-o", str(tmp_path / "o")])
        with pytest.raises(EvoError, match=needle):
            args.run(args)
    assert not (tmp_path / "o").exists()  # nothing written before the error


def test_a_set_that_ignores_the_regime_is_scored_once(monkeypatch):
    # A set like recorded (mocap) motions gives the same scenarios whatever the regime.
    import evo.report.compare as cmp

    real = cmp.scenario_set

    def fake(name, regime="all", **kw):
        return real("heldout", "medium", **kw) if name == "recorded" else real(name, regime, **kw)

    monkeypatch.setattr(cmp, "scenario_set", fake)
    contenders = gather([], HANDSET_DIR)[:3]
    c = compare(contenders, CompareSettings(sets=("recorded", "heldout"), regimes=("slow", "all"),
                                            sweep=False, distribution=("recorded", "slow"), **SMALL))
    assert set(map(tuple, c.table[["set", "regime"]].drop_duplicates().to_numpy())) == \
        {("recorded", "all"), ("heldout", "slow"), ("heldout", "all")}
    assert c.distribution_key == ("recorded", "all") and set(c.errors) == {x.name for x in contenders}


def test_the_evo_command_reports_a_bad_contender_in_one_line(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "evo.cli", "compare", str(tmp_path / "nope.toml"), "-o",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().count("\n") == 0 and "nope.toml" in r.stderr and "Traceback" not in r.stderr

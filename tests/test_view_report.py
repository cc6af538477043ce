"""The compare report's configuration plots and divergence strips (evo.report.config_plot)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from PIL import Image  # noqa: E402

from evo.estimator import Estimator, gravity_only, load_config  # noqa: E402
from evo.fitness.scenario import ScenarioSpec  # noqa: E402
from evo.report.compare import CompareSettings, Comparison  # noqa: E402
from evo.report.config_plot import (compare_figures, configuration_figure, divergence,  # noqa: E402
                                    divergent_frames)
from evo.report.contenders import Contender  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_divergent_frames_are_the_largest_apart_in_time():
    t = np.arange(100) * 0.1
    d = np.zeros(100)
    d[[10, 11, 12, 50, 80]] = [5.0, 4.9, 4.8, 3.0, 1.0]
    assert divergent_frames(t, d, count=3, gap_s=1.0) == [10, 50, 80]  # 11, 12 are too close to 10


def test_divergence_is_the_end_point_distance_and_the_configuration_plot_draws_the_angles():
    sc = ScenarioSpec(seed=2, regime="slow", duration=3.0).simulate()
    f = sc.frames
    a = Estimator(gravity_only(), sc.geometry).run(f.t, f.observed)
    assert np.allclose(divergence(sc, a, a), 0.0)
    b = a.copy()
    b[:, 3] += 0.5  # elbow flexion moves the wrist and the tip, not the elbow
    d = divergence(sc, a, b)
    assert (d > 0.01).all()
    fig = configuration_figure(sc, {"g": a, "moved": b}, marks=(1.0,))
    rows = fig.axes[::-1]  # a1 at the bottom
    assert [ax.get_position().y0 for ax in rows] == sorted(ax.get_position().y0 for ax in rows)
    for i, ax in enumerate(rows):
        lines = ax.get_lines()
        np.testing.assert_array_equal(lines[0].get_ydata(), f.angles[:, i])
        assert lines[0].get_color() == "tab:green" and lines[1].get_color() == "tab:red"
        np.testing.assert_array_equal(lines[2].get_ydata(), b[:, i])
        assert tuple(lines[3].get_xdata()) == (1.0, 1.0)


def test_compare_figures_pick_the_best_evolved_and_handset_per_regime(tmp_path):
    handset = [load_config(ROOT / f"runs/handset/{n}.toml") for n in ("static_smooth", "thesis_initial")]
    evolved = load_config(ROOT / "runs/slow/best.toml")
    contenders = [Contender("static_smooth", "handset", handset[0]), Contender("thesis_initial", "handset", handset[1]),
                  Contender("slow", "evolved", evolved), Contender("zeros", "baseline", baseline="zeros")]
    rows = [("slow", "static_smooth", "handset", 0.3), ("slow", "thesis_initial", "handset", 0.6),
            ("slow", "slow", "evolved", 0.25), ("slow", "zeros", "baseline", 0.1)]
    table = pd.DataFrame([{"set": "heldout", "regime": r, "contender": n, "kind": k, "score": s} for r, n, k, s in rows])
    settings = CompareSettings(sets=("heldout",), regimes=("slow",), count=1, duration=4.0, sweep=False, n_jobs=1)
    c = Comparison(table=table, sweep=None, errors={}, contenders=contenders, settings=settings)
    written = compare_figures(c, tmp_path)
    assert list(written.values()) == ["config_slow.png", "strip_slow.png"]
    assert "best evolved slow vs best hand-set static_smooth" in list(written)[0]
    for name in written.values():
        with Image.open(tmp_path / name) as im:
            im.load()
            assert im.format == "PNG" and im.size[0] > 600


def test_evo_compare_lists_the_configuration_plots_in_its_report(tmp_path):
    import argparse
    import shutil

    from evo.cli import compare as compare_cli

    run = tmp_path / "slow-run"
    run.mkdir()
    shutil.copy(ROOT / "runs/slow/best.toml", run / "best.toml")
    shutil.copy(ROOT / "runs/slow/settings.toml", run / "settings.toml")  # a run folder has its settings
    p = argparse.ArgumentParser(prog="evo")
    compare_cli.register(p.add_subparsers(dest="command", required=True))
    out = tmp_path / "cmp"
    args = p.parse_args(["compare", str(run), "--regimes", "slow", "--count", "1", "--duration", "4", "--no-sweep",
                         "--handset", str(ROOT / "runs/handset"), "--n-jobs", "1", "-o", str(out)])
    assert args.run(args) == 0
    report = (out / "report.md").read_text()
    for png in ("config_slow.png", "strip_slow.png"):
        assert f"]({png})" in report
        with Image.open(out / png) as im:
            im.load()
    assert "best evolved slow-run vs best hand-set" in report

"""``evo view --session``: a recorded session (hardware double, simulated clock) drawn as
``evo replay`` estimates it, without truth; a registered one with its truth; bad sessions
in one line; and ``LogSpec.geometry`` (the true arm, from the registration and metadata)."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from PIL import Image  # noqa: E402

from evo.arm.kinematics import forward_kinematics  # noqa: E402
from evo.arm.sensor import G  # noqa: E402
from evo.cli import build_parser, main  # noqa: E402
from evo.cli.view import source_from_args  # noqa: E402
from evo.estimator import load_config  # noqa: E402
from evo.fitness.scenario import ScenarioSpec  # noqa: E402
from evo.live.frames import device_readings  # noqa: E402
from evo.live.logs import LogSpec  # noqa: E402
from evo.live.session import read_session  # noqa: E402
from evo.live.truth import truth_of_file  # noqa: E402
from evo.view.draw import ViewFigure  # noqa: E402
from evo.view.sources import scene_of  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "runs/all/best_export.toml")


@pytest.fixture(scope="module")
def take(tmp_path_factory) -> Path:
    """4 s of sim:medium:4 played by three virtual WiiMotes, recorded on a simulated clock."""
    folder = tmp_path_factory.mktemp("view_session") / "take"
    assert main(["record", "-o", str(folder), "--virtual", "sim:medium:4", "--sim-clock", "--duration", "4",
                 "--quiet"]) == 0
    return folder


@pytest.fixture(scope="module")
def registered(take, tmp_path_factory) -> Path:
    """The same take registered (evo align --save) against its truth as a CSV of angles."""
    d = tmp_path_factory.mktemp("view_registered")
    folder = d / "take"
    shutil.copytree(take, folder)
    sc = ScenarioSpec(seed=4, regime="medium", duration=4.0, dt=0.01).simulate()
    truth = d / "truth.csv"
    pd.DataFrame({"t": sc.frames.t, **{f"a{i + 1}": sc.frames.angles[:, i] for i in range(7)}}).to_csv(truth, index=False)
    assert main(["align", str(folder), str(truth), "--config", CONFIG, "--save"]) == 0
    return folder


def view_of(argv: list[str]):
    """The source, scene and a drawn Agg ViewFigure, through the command's own source path."""
    args = build_parser().parse_args(["view", *argv])
    source = source_from_args(args)
    targets = {Path(c).stem: load_config(c) for c in args.config} if args.config else {args.baseline: args.baseline}
    scene = scene_of(source, targets)
    fig = Figure(figsize=(9.6, 5.4), dpi=100)
    FigureCanvasAgg(fig)
    return source, scene, fig, ViewFigure(scene, fig)


def test_a_session_is_drawn_as_replay_estimates_it_without_truth(take, tmp_path, capsys):
    source, scene, fig, view = view_of(["--session", str(take), "--config", CONFIG])
    assert not scene.has_truth and source.frames.angles is None
    assert list(view.poses) == ["best_export"]  # no truth skeleton
    # the estimates are exactly what evo replay writes for the same session
    out = tmp_path / "angles.csv"
    assert main(["replay", str(take), "--config", CONFIG, "-o", str(out)]) == 0
    replayed = pd.read_csv(out)
    np.testing.assert_array_equal(replayed["t"].to_numpy(), scene.t)
    np.testing.assert_array_equal(replayed[[f"a{i}" for i in range(1, 8)]].to_numpy(), scene.estimates["best_export"])
    session = read_session(take)
    k = 50
    view.update(k)
    fig.canvas.draw()
    bars = view.sensor.heights("readings")
    for s, role in enumerate(("upper", "fore", "hand")):
        # the bar is that frame's reading: the unit's latest recorded sample at the tick, in g
        log = session.devices[role]
        g = device_readings(log, session.side) / G
        i = np.flatnonzero(np.all(np.isclose(g, bars[s], rtol=0, atol=1e-12), axis=1))
        assert len(i) >= 1 and abs(log.t[i[-1]] - scene.t[k]) < 0.03, role
    # the skeleton is the forward kinematics of that frame's estimate on the session's arm
    p = forward_kinematics(scene.estimates["best_export"][k][None, :], source.geometry)
    drawn = np.array(view.poses["best_export"].bones.get_data_3d()).T
    np.testing.assert_allclose(drawn[1:3], p.ends[0, :2], atol=1e-12)
    # the configuration plot holds the estimate and the cursor only: no truth line
    assert len(view.config.axes[0].lines) == 2
    assert "no truth" in fig._suptitle.get_text()


def test_save_png_of_a_session(take, tmp_path, capsys):
    png = tmp_path / "take.png"
    assert main(["view", "--session", str(take), "--baseline", "gravity", "--save", str(png), "--frame", "30",
                 "--size", "640x360"]) == 0
    assert "frame 30" in capsys.readouterr().out
    with Image.open(png) as im:
        im.load()
        assert im.size == (640, 360)
        assert len(np.unique(np.asarray(im.convert("RGB")).reshape(-1, 3), axis=0)) > 20  # something drawn, not a blank canvas


def test_bad_sessions_are_one_line_and_exit_2(take, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    png = tmp_path / "x.png"
    assert main(["view", "--session", str(tmp_path / "empty"), "--baseline", "gravity", "--save", str(png)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "missing metadata session.json" in err
    bad = tmp_path / "bad"
    shutil.copytree(take, bad)
    lines = (bad / "samples.csv").read_text().split("\n")
    lines[7] = ",".join(lines[7].split(",")[:2] + ["1024", "500", "500"])
    (bad / "samples.csv").write_text("\n".join(lines))
    assert main(["view", "--session", str(bad), "--baseline", "gravity", "--save", str(png)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "line 8" in err and "outside 0..1023" in err
    assert not png.exists()  # a refused command writes nothing
    assert main(["view", "--baseline", "gravity", "--tick", "0.02", "--save", str(png)]) == 2
    assert "--tick" in capsys.readouterr().err and not png.exists()


def test_a_truncated_session_is_viewed_up_to_its_cut(take, tmp_path, capsys):
    cut = tmp_path / "cut"
    shutil.copytree(take, cut)
    data = (cut / "samples.csv").read_bytes()
    (cut / "samples.csv").write_bytes(data[: len(data) - 9])  # a kill mid-line: the reader's warning, not fatal
    png = tmp_path / "cut.png"
    assert main(["view", "--session", str(cut), "--baseline", "gravity", "--save", str(png), "--size", "640x360"]) == 0
    out = capsys.readouterr().out
    assert "warning:" in out and "is truncated" in out and png.exists()


def test_a_registered_session_is_shown_with_its_truth(registered, capsys):
    source, scene, fig, view = view_of(["--session", str(registered), "--baseline", "gravity"])
    assert "registered session" in capsys.readouterr().out
    spec = LogSpec(str(registered))
    sc = spec.simulate()
    assert scene.has_truth and list(view.poses) == ["truth", "gravity"]
    np.testing.assert_array_equal(scene.t, sc.frames.t)
    k = 40
    view.update(k)
    p = forward_kinematics(sc.frames.angles[k][None, :], sc.geometry)
    np.testing.assert_allclose(np.array(view.poses["truth"].bones.get_data_3d()).T[1:3], p.ends[0, :2], atol=1e-12)
    assert main(["view", "--session", str(registered), "--baseline", "gravity", "--side", "right",
                 "--save", str(registered.parent / "r.png")]) == 2
    assert "registered session is drawn on its truth's arm" in capsys.readouterr().err


def test_logspec_geometry_is_the_true_arm_without_simulating(registered, tmp_path):
    spec = LogSpec(str(registered))
    reg = json.loads((registered / "align.json").read_text())
    side = json.loads((registered / "session.json").read_text())["side"]
    truth = truth_of_file(reg["truth"], reg["arm"], spec.geometry)
    assert spec.geometry == replace(truth.geometry, side=side)
    # the protocol's geometry is the true arm; the scenario gives the estimator its nominal()
    assert spec.geometry.nominal() == spec.simulate().geometry
    # read from the registration and the metadata only: no samples needed
    bare = tmp_path / "bare"
    bare.mkdir()
    for f in ("session.json", "align.json"):
        shutil.copy(registered / f, bare / f)
    assert LogSpec(str(bare)).geometry == spec.geometry
    # a clip truth: the clip's fitted arm (as the truth the mocap path builds), on the session's side
    (bare / "align.json").write_text(json.dumps({**reg, "truth": "cmu_02_09_swordplay", "arm": "right"}))
    clip = LogSpec(str(bare)).geometry
    assert clip == replace(truth_of_file("cmu_02_09_swordplay", "right", spec.geometry).geometry, side=side)
    assert clip.upper_arm != spec.geometry.upper_arm  # the clip's bones, not the default arm

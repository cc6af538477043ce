"""The three-part view: what is drawn is the forward kinematics, readings and residuals of
the frame shown, the cursor sits at its time, a right arm is mirrored (headless, Agg)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from evo.arm.kinematics import forward_kinematics, sensor_jets  # noqa: E402
from evo.arm.sensor import G, readings_from_motion  # noqa: E402
from evo.estimator import load_config  # noqa: E402
from evo.fitness.scenario import NoiseSpec, ScenarioSpec  # noqa: E402
from evo.view.blit import Blitter  # noqa: E402
from evo.view.draw import AXIS_LENGTH, ViewFigure, frame_data  # noqa: E402
from evo.view.player import Clock, Player  # noqa: E402
from evo.view.scene import backward_accelerations, expected_readings, skeleton  # noqa: E402
from evo.view.sources import scenario_source, scene_of, session_source  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "runs/handset/static_smooth.toml"


@pytest.fixture(scope="module")
def source():
    return scenario_source(ScenarioSpec(seed=3, regime="medium", duration=3.0, jitter=0.2,
                                        noise=NoiseSpec(idle_noise=0.5)))


@pytest.fixture(scope="module")
def scene(source):
    return scene_of(source, {"static_smooth": load_config(CONFIG), "gravity": "gravity"})


def agg_view(scene, config_plot=True):
    fig = Figure(figsize=(12.8, 7.2), dpi=100)
    FigureCanvasAgg(fig)
    return fig, ViewFigure(scene, fig, config_plot=config_plot)


def chain_from_fk(angles, geometry):
    """Shoulder, elbow, wrist, hand unit, tip straight from forward_kinematics."""
    p = forward_kinematics(angles[None, :], geometry)
    return np.vstack([np.zeros(3), p.ends[0, 0], p.ends[0, 1], p.sensors[0, 2], p.ends[0, 2]]), p


def test_skeleton_lines_hold_forward_kinematics_of_that_frames_truth_and_estimate(scene, source):
    fig, view = agg_view(scene)
    k = 57
    view.update(k)
    fig.canvas.draw()
    angles = {"truth": source.frames.angles[k], **{n: e[k] for n, e in scene.estimates.items()}}
    assert list(view.poses) == ["truth", "static_smooth", "gravity"]
    for name, a in angles.items():
        chain, pose = chain_from_fk(a, source.geometry)
        drawn = np.array(view.poses[name].bones.get_data_3d()).T
        np.testing.assert_allclose(drawn, chain, atol=1e-12)
        np.testing.assert_allclose(np.array(view.poses[name].units.get_data_3d()).T, pose.sensors[0], atol=1e-12)
        for j, line in enumerate(view.poses[name].unit_axes):
            seg = np.array(line.get_data_3d()).T
            np.testing.assert_allclose(seg[1::3], pose.sensors[0] + AXIS_LENGTH * pose.frames[0][:, :, j], atol=1e-12)
            assert np.isnan(seg[2::3]).all()
    # the truth and the estimates differ, so the check above could fail on a mix-up
    assert not np.allclose(view.poses["truth"].bones.get_data_3d(), view.poses["gravity"].bones.get_data_3d())


def test_bars_hold_that_frames_readings_and_residuals(scene, source):
    fig, view = agg_view(scene)
    k, f, geom = 40, source.frames, source.geometry
    view.update(k)
    np.testing.assert_allclose(view.sensor.heights("readings"), f.observed[k] / G)
    for name, est in scene.estimates.items():
        # Independently: the sensor model O^T (g + a) with a backward difference of L_n over k-2..k.
        p = forward_kinematics(est[k - 2:k + 1], geom)
        dt0, dt1 = f.t[k] - f.t[k - 1], f.t[k - 1] - f.t[k - 2]
        acc = ((p.sensors[2] - p.sensors[1]) / dt0 - (p.sensors[1] - p.sensors[0]) / dt1) / (0.5 * (dt0 + dt1))
        expected = np.einsum("kij,ki->kj", p.frames[2], acc + np.array([0, 0, G]))
        np.testing.assert_allclose(view.sensor.heights(name), (f.observed[k] - expected) / G, atol=1e-9)
    assert np.abs(view.sensor.heights("gravity")).max() > 1e-3  # something is drawn


def test_expected_readings_of_the_truth_are_the_simulators_readings():
    # Noise-free slow motion: the view's sensor model on the true angles gives the simulator's
    # exact readings, up to the backward difference's lag (and exactly with exact accelerations).
    src = scenario_source(ScenarioSpec(seed=5, regime="slow", duration=4.0, noise=NoiseSpec(quantise=False)))
    f, g = src.frames, src.geometry
    skel = skeleton(f.angles, g)
    exact = readings_from_motion(skel.axes, sensor_jets(f.angles, f.rates, f.accels, g)[2])
    np.testing.assert_allclose(exact, f.readings, atol=1e-9)
    err = np.abs(expected_readings(f.t, skel)[2:] - f.readings[2:]) / G
    # Hermite movements' accelerations jump where one movement meets the next; the lag shows there.
    assert np.median(err) < 0.01 and np.percentile(err, 90) < 0.05, (np.median(err), np.percentile(err, 90))


def test_backward_accelerations_are_exact_for_quadratics():
    t = np.array([0.0, 0.03, 0.055, 0.09, 0.12])
    x = 3.0 * t ** 2 - t + 2.0
    np.testing.assert_allclose(backward_accelerations(t, x)[2:], 6.0)
    assert (backward_accelerations(t, x)[:2] == 0).all()


def test_cursor_sits_at_the_frames_time_and_angles_are_ordered_a1_at_the_bottom(scene, source):
    fig, view = agg_view(scene)
    k = 71
    view.update(k)
    cfg = view.config
    for i, (ax, cursor) in enumerate(zip(cfg.axes, cfg.cursors)):
        assert tuple(cursor.get_xdata()) == (scene.t[k], scene.t[k])
        truth, first = ax.get_lines()[0], ax.get_lines()[1]
        np.testing.assert_array_equal(truth.get_ydata(), source.frames.angles[:, i])
        assert truth.get_color() == "tab:green" and first.get_color() == "tab:red"
        np.testing.assert_array_equal(first.get_ydata(), scene.estimates["static_smooth"][:, i])
    bottoms = [ax.get_position().y0 for ax in cfg.axes]
    assert bottoms == sorted(bottoms)  # a1 lowest, a7 highest (thesis: shoulder at the bottom)


def test_right_arm_is_drawn_mirrored(source):
    angles = source.frames.angles
    left = scene_of(source, {"zeros": "zeros"})
    right_src = replace(source, geometry=replace(source.geometry, side="right"))
    right = scene_of(right_src, {"zeros": "zeros"})
    _, vl = agg_view(left)
    _, vr = agg_view(right)
    k = 30
    vl.update(k)
    vr.update(k)
    a = np.array(vl.poses["truth"].bones.get_data_3d())
    b = np.array(vr.poses["truth"].bones.get_data_3d())
    np.testing.assert_allclose(b[1], -a[1], atol=1e-12)
    np.testing.assert_allclose(b[[0, 2]], a[[0, 2]], atol=1e-12)
    assert np.abs(a[1]).max() > 0.05  # the arm is off the mirror plane, so the check means something
    assert angles is not None


def test_without_truth_only_estimates_readings_and_residuals(source):
    sc = scene_of(session_source(source.frames, source.geometry, "log"), {"gravity": "gravity"})
    assert not sc.has_truth
    fig, view = agg_view(sc)
    view.update(10)
    assert list(view.poses) == ["gravity"]
    assert all(len(ax.get_lines()) == 2 for ax in view.config.axes)  # the estimate and the cursor
    np.testing.assert_allclose(view.sensor.heights("readings"), source.frames.observed[10] / G)


def test_blitter_redraws_only_the_changing_artists(scene):
    fig, view = agg_view(scene)
    blit = Blitter(fig, view.artists)
    blit.update()
    assert blit.background is not None
    before = np.asarray(fig.canvas.buffer_rgba()).copy()
    view.update(90)
    blit.update()
    after = np.asarray(fig.canvas.buffer_rgba()).copy()
    assert (before != after).any()
    # the blitted frame equals a full redraw of the same frame
    for a in view.artists:
        a.set_animated(False)
    fig.canvas.draw()
    full = np.asarray(fig.canvas.buffer_rgba())

    def changed(a, b):  # pixels off by more than a quarter of the range
        return np.mean(np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 64)
    # Animated artists are drawn over the static ones (grid lines under the translucent
    # residual bars), which shifts shades a little, never by a quarter of the range.
    assert changed(full, after) < 1e-4 and changed(before, after) > 0.005


def test_frame_data_of_a_scene(scene):
    d = frame_data(scene, 5)
    assert d.t == scene.t[5] and set(d.chains) == {"truth", "static_smooth", "gravity"}


def test_clock_keys_and_real_time():
    t = np.arange(100) * 0.03
    c = Clock(t)
    assert c.tick(10.0) == 0
    assert c.tick(10.3) == 10  # 0.3 s of wall time is 0.3 s of stream
    c.key("up")
    assert c.speed == 2.0 and c.tick(10.45) == 20
    c.key(" ")
    assert not c.playing and c.tick(11.0) == 20
    assert c.key("right") and c.frame == 21 and c.key("left") and c.frame == 20
    c.key("down"), c.key("down")
    assert c.speed == 0.5
    c.key("pageup")
    assert c.frame == 99  # 0.6 + 5 s is past the end: the last frame
    c.key("home")
    assert c.frame == 0
    c.key("end")
    c.key(" ")
    assert c.playing and c.frame == 0  # play again from the start
    assert not c.key("q")


def test_player_keys_move_the_drawn_frame_and_the_slider(scene):
    import matplotlib.pyplot as plt

    p = Player(scene, size=(900, 600))
    try:
        p._on_tick()
        assert p._shown == 0 and p.blitter.background is not None

        class Key:
            key = "right"
        p._on_key(Key())
        assert p._shown == 1 and p.view.k == 1 and p.slider.val == scene.t[1]
        assert tuple(p.view.config.cursors[0].get_xdata()) == (scene.t[1], scene.t[1])
        p.slider.set_val(float(scene.t[50]))  # a user's drag
        assert p.view.k == 50 and not p.clock.playing
    finally:
        plt.close(p.fig)


@pytest.mark.skipif(not __import__("os").environ.get("DISPLAY"), reason="needs a display (e.g. Xvfb) for a real window")
def test_a_real_window_plays_and_answers_keys(scene):
    import matplotlib.pyplot as plt
    from matplotlib.backend_bases import KeyEvent

    plt.switch_backend("TkAgg")
    try:
        p = Player(scene)
        seen = []

        def press(key):
            KeyEvent("key_press_event", p.fig.canvas, key)._process()
            seen.append((key, p.clock.playing, p.clock.speed, p._shown))

        for ms, key in ((700, " "), (800, "right"), (900, "up"), (1000, "home")):
            t = p.fig.canvas.new_timer(interval=ms)
            t.single_shot = True
            t.add_callback(press, key)
            t.start()
        closer = p.fig.canvas.new_timer(interval=1300)
        closer.single_shot = True
        closer.add_callback(lambda: plt.close(p.fig))
        closer.start()
        p.run()
        (_, playing, _, paused_at), (_, _, _, stepped), (_, _, speed, _), (_, _, _, home) = seen
        assert not playing and paused_at > 0 and stepped == paused_at + 1 and speed == 2.0 and home == 0
        assert p.redraws >= 3
    finally:
        plt.switch_backend("Agg")

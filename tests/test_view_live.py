"""The live view's seam: a producer pushes every frame with its estimates; the display
redraws at most at its rate and drops display frames, never estimates."""

from __future__ import annotations

import threading
import time

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from evo.arm.sensor import G  # noqa: E402
from evo.estimator import Estimator, ClimberEstimatorConfig, gravity_only  # noqa: E402
from evo.fitness.scenario import ScenarioSpec, simulate  # noqa: E402
from evo.view.live import LiveView  # noqa: E402
from evo.view.scene import build_scene  # noqa: E402


def agg_figure():
    fig = Figure(figsize=(9, 6), dpi=80)
    FigureCanvasAgg(fig)
    return fig


def test_a_fast_producer_loses_no_estimate_and_the_display_keeps_its_rate():
    sc = simulate(ScenarioSpec(seed=4, regime="fast", duration=3.0, dt=0.01))  # 301 frames
    f = sc.frames
    configs = {"initial": ClimberEstimatorConfig(), "gravity": gravity_only()}
    view = LiveView(sc.geometry, list(configs), agg_figure(), display_fps=20.0, label="synthetic")
    estimators = {n: Estimator(c, sc.geometry) for n, c in configs.items()}
    done = threading.Event()

    def producer():  # 300 frames/s, faster than the display
        for k in range(len(f)):
            view.feed(estimators, f.t[k], f.observed[k])
            time.sleep(1 / 300)
        done.set()

    thread = threading.Thread(target=producer)
    t0 = time.perf_counter()
    thread.start()
    polls = 0
    while not done.is_set():
        view.poll()
        polls += 1
        time.sleep(0.002)
    thread.join()
    elapsed = time.perf_counter() - t0
    view.poll(now=time.perf_counter() + 1.0)  # the last frame is shown once the period has passed
    t, obs, est = view.history()
    # Every frame was estimated, exactly as a batch run over the stream.
    assert view.pushed == len(f) and len(t) == len(f)
    for n, c in configs.items():
        np.testing.assert_array_equal(est[n], Estimator(c, sc.geometry).run(f.t, f.observed))
    np.testing.assert_array_equal(obs, f.observed)
    # Display frames were dropped: at most one redraw per display period.
    assert 2 <= view.drawn <= elapsed * 20.0 + 2
    # at most one redraw per poll (the last one after the loop included): a loaded machine
    # may draw at every poll, so 'some polls drew nothing' is not asserted
    assert view.drawn < len(f) and view.drawn <= polls + 1
    assert view.drawn_frames[-1] == len(f) - 1


def test_a_redraw_shows_the_newest_frame_with_its_residuals():
    sc = simulate(ScenarioSpec(seed=6, regime="slow", duration=1.0))
    f = sc.frames
    clock = [0.0]
    view = LiveView(sc.geometry, ["gravity"], agg_figure(), display_fps=10.0, clock=lambda: clock[0])
    est = Estimator(gravity_only(), sc.geometry)
    for k in range(12):
        view.feed({"gravity": est}, f.t[k], f.observed[k])
    assert view.poll() is True
    for k in range(12, 20):
        view.feed({"gravity": est}, f.t[k], f.observed[k])
    clock[0] = 0.05
    assert view.poll() is False  # within the display period: nothing drawn
    clock[0] = 0.11
    assert view.poll() is True and view.drawn_frames == [11, 19]
    # What is drawn is frame 19, as the replay scene of the same frames draws it.
    _, _, hist = view.history()
    replay = build_scene(f.t[:20], f.observed[:20], sc.geometry, {"gravity": hist["gravity"]})
    np.testing.assert_allclose(view.view.sensor.heights("readings"), f.observed[19] / G)
    np.testing.assert_allclose(view.view.sensor.heights("gravity"), replay.residuals["gravity"][19], atol=1e-12)
    np.testing.assert_allclose(np.array(view.view.poses["gravity"].bones.get_data_3d()).T,
                               replay.skeletons["gravity"].chain[19], atol=1e-12)
    # The rolling configuration plot ends now (x = 0) with the newest estimate.
    line = view.config.lines["gravity"][3]
    assert line.get_xdata()[-1] == 0.0 and line.get_ydata()[-1] == hist["gravity"][19, 3]
    assert "truth" not in view.view.poses
    assert view.poll() is False  # nothing new: no redraw


def test_the_rolling_plot_marks_values_outside_its_axes_at_the_edge_they_cross():
    sc = simulate(ScenarioSpec(seed=6, regime="slow", duration=1.0))
    clock = [0.0]
    view = LiveView(sc.geometry, ["a"], agg_figure(), display_fps=10.0, clock=lambda: clock[0])
    lo, hi = view.config.ylim[2]
    inside = np.zeros(7)
    for k, a2 in enumerate((0.5 * (lo + hi), hi + 3.0, lo - 3.0, 0.5 * (lo + hi))):
        est = inside.copy()
        est[2] = a2
        view.push(0.03 * k, sc.frames.observed[k], {"a": est})
    assert view.poll() is True
    marks = view.config.clipped["a"][2]
    np.testing.assert_allclose(marks.get_xdata(), [-0.06, -0.03])  # frames 1 and 2, now at 0
    np.testing.assert_allclose(marks.get_ydata(), [hi, lo])
    assert all(len(view.config.clipped["a"][i].get_xdata()) == 0 for i in range(7) if i != 2)
    assert marks in view.blitter.artists  # redrawn with the lines

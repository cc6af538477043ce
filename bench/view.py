"""Benchmark: frames drawn per second by the view (issue 10).

    python bench/view.py [--frames 300] [--save-frames 60] [--size 1280x720] [--estimates 2]
    python bench/view.py --window 10 [--backend TkAgg]     (a real window; needs a display)

- window update path: :meth:`ViewFigure.update` + :class:`Blitter` (restore the background,
  draw only the changing artists with ``set_data``), on an Agg canvas, which is what a GUI
  canvas renders with before it copies the box to the screen; the player's per-tick work
  (clock and slider) is included by driving :class:`Player` under Agg;
- a full redraw per frame (what blitting avoids), for comparison;
- ``--save``: output frames per second of a GIF and an MP4 (matplotlib's writers redraw
  the whole figure per frame);
- the live view's redraw (:meth:`LiveView.poll`).

Everything runs in this one process (one core). The window keeps real time at 30 frames/s
when the update path draws well above 30 frames/s. Nothing is asserted: read the numbers.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from evo.estimator import ClimberEstimatorConfig, gravity_only  # noqa: E402
from evo.fitness.scenario import ScenarioSpec  # noqa: E402
from evo.view.blit import Blitter  # noqa: E402
from evo.view.live import LiveView  # noqa: E402
from evo.view.player import Player  # noqa: E402
from evo.view.save import DPI, ffmpeg_path, figure, parse_size, save_animation  # noqa: E402
from evo.view.sources import scenario_source, scene_of  # noqa: E402


def rate(fn, n: int, repeats: int = 1) -> float:
    """Frames per second of ``fn`` drawing ``n`` frames: the best of ``repeats`` (machines here are noisy)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n / best


def window(scene, size: tuple[int, int], seconds: float, backend: str) -> None:
    """Play the scene in a real window for ``seconds`` and report the frames drawn per
    second and how far the playback clock is from the wall clock."""
    import matplotlib.pyplot as plt

    plt.switch_backend(backend)
    player = Player(scene, size=size)
    closer = player.fig.canvas.new_timer(interval=int(seconds * 1000))
    closer.single_shot = True
    closer.add_callback(lambda: plt.close(player.fig))
    closer.start()
    t0, c0 = time.perf_counter(), time.process_time()
    player.run()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(f"window ({backend}, {seconds:g} s of playback): {player.redraws / wall:6.1f} frames drawn/s; "
          f"stream time {player.clock.time - scene.t[0]:.2f} s in {wall:.2f} s of wall time; "
          f"this process used {cpu:.2f} s of CPU: {player.redraws / cpu:.1f} frames per CPU second "
          f"(the display server's work not included)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300, help="frames drawn per measurement (default 300)")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--save-frames", type=int, default=60, help="frames per --save measurement (default 60)")
    ap.add_argument("--estimates", type=int, default=2, choices=(1, 2), help="estimates shown (default 2)")
    ap.add_argument("--window", type=float, default=None, metavar="S",
                    help="instead: play S seconds in a real window (needs a display)")
    ap.add_argument("--backend", default="TkAgg", help="the window's backend (default TkAgg)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    size = parse_size(args.size)
    n = args.frames

    source = scenario_source(ScenarioSpec(seed=1, regime="medium", duration=max(20.0, n * 0.03 + 1)))
    targets = {"initial": ClimberEstimatorConfig(), "gravity": gravity_only()}
    targets = dict(list(targets.items())[: args.estimates])
    scene = scene_of(source, targets)
    print(f"scene: {len(scene)} frames, truth + {len(targets)} estimate(s), {size[0]}x{size[1]} px")
    if args.window is not None:
        window(scene, size, args.window, args.backend)
        return

    fig, view = figure(scene, size)
    blit = Blitter(fig, view.artists)
    blit.update()

    def blitted():
        for k in range(n):  # n < the scene's frames, so every update is a new frame
            view.update(k)
            blit.update()

    print(f"window update path (ViewFigure.update + blit): {rate(blitted, n, args.repeats):7.1f} frames/s")

    player = Player(scene, size=size)
    player._on_tick()

    def ticks():
        player.clock.seek(scene.t[0])
        for k in range(n):
            player.clock.step(1)
            player._show()

    print(f"player tick (clock, slider, blit):            {rate(ticks, n, args.repeats):7.1f} frames/s")

    for a in view.artists:
        a.set_animated(False)
    m = max(n // 10, 10)

    def full():
        for k in range(m):
            view.update(k)
            fig.canvas.draw()

    print(f"full redraw per frame (no blitting):          {rate(full, m):7.1f} frames/s")

    with tempfile.TemporaryDirectory() as d:
        idx = list(range(min(args.save_frames, len(scene))))
        gif = Path(d) / "b.gif"
        print(f"--save .gif (PillowWriter):                   "
              f"{rate(lambda: save_animation(scene, idx, gif, 30, size), len(idx)):7.1f} frames/s")
        if ffmpeg_path() is not None and size[0] % 2 == 0 and size[1] % 2 == 0:
            mp4 = Path(d) / "b.mp4"
            print(f"--save .mp4 (FFMpegWriter):                   "
                  f"{rate(lambda: save_animation(scene, idx, mp4, 30, size), len(idx)):7.1f} frames/s")
        else:
            print("--save .mp4: skipped (no ffmpeg, or an odd size)")

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    lfig = Figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
    FigureCanvasAgg(lfig)
    live = LiveView(source.geometry, list(targets), lfig, display_fps=1e6)
    f = source.frames
    for k in range(n):
        live.push(f.t[k], f.observed[k], {name: e[k] for name, e in scene.estimates.items()})

    clock = [0.0]

    def polls():
        for k in range(n):
            live._drawn_len = 0  # force a redraw of the newest frame each time
            clock[0] += 1.0
            live.poll(now=clock[0])

    drawn = live.drawn
    print(f"live view redraw (LiveView.poll):             {rate(polls, n, args.repeats):7.1f} frames/s")
    assert live.drawn - drawn == n * args.repeats  # every poll redrew (a bench that measured nothing would lie)
    print(f"(numbers: {np.__name__} {np.__version__}, matplotlib {matplotlib.__version__})")


if __name__ == "__main__":
    main()

"""The view on a running estimator, for ``evo live --view`` (issue 10 item 4; thesis:
"Live experiment"). There is no truth: the view shows each estimate's skeleton, the readings
with each estimate's residuals, and a rolling configuration plot of the last seconds.

The estimator's loop calls :meth:`LiveView.push` (or :meth:`LiveView.feed`, which steps the
estimators itself) for **every** frame: that only appends to the history under a lock and
never draws, so the estimate never waits for the display. The display side calls
:meth:`LiveView.poll` as often as it likes (a GUI timer, or the same loop between frames):
it redraws only when a display period (1/``display_fps``) has passed and a new frame has
arrived, and then shows the newest frame, so the frames pushed in between are dropped from
the display, never from the estimate. Redrawing blits only the changing artists.

Residuals use the same backward differences as :mod:`evo.view.scene` over the last three
frames, so a live frame looks as it will in a replay of the recording.
"""

from __future__ import annotations

import bisect
import threading
import time as _time
from typing import Callable, Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.gridspec import GridSpec, GridSpecFromSubplotSpec

from evo.arm.geometry import ANGLE_NAMES, ArmGeometry
from evo.arm.sensor import G
from evo.view.blit import Blitter
from evo.report.colours import contender_colours
from evo.view.draw import FrameData, ViewFigure
from evo.view.scene import build_scene, expected_readings, skeleton


class RollingConfigPlot:
    """The configuration plot of a live stream: the last ``window_s`` seconds, now at the right."""

    def __init__(self, fig: Figure, spec, names: Sequence[str], geometry: ArmGeometry, window_s: float) -> None:
        grid = GridSpecFromSubplotSpec(7, 1, subplot_spec=spec, hspace=0.08)
        axes = [fig.add_subplot(grid[row]) for row in range(7)][::-1]  # axes[i] is angle i's, a1 at the bottom
        self.axes, self.window_s = axes, window_s
        self.lines: dict[str, list] = {n: [] for n in names}
        # Values past the axes (an estimate outside its angle's shown range) get a mark at the
        # edge they cross, as the bars' clipped values do: a line leaving the axes says nothing.
        self.clipped: dict[str, list] = {n: [] for n in names}
        lo, hi = geometry.limits.lower, geometry.limits.upper
        self.ylim = [(lo[i] - 0.5, hi[i] + 0.5) for i in range(7)]
        colours = contender_colours(names)
        for i, ax in enumerate(axes):
            for n in names:
                self.lines[n].append(ax.plot([], [], color=colours[n], lw=0.9, label=n)[0])
                self.clipped[n].append(ax.plot([], [], ls="none", marker="|", ms=6, mew=1.6, color=colours[n],
                                               clip_on=False)[0])
            ax.set_xlim(-window_s, 0.0)
            ax.set_ylim(*self.ylim[i])
            ax.set_ylabel(ANGLE_NAMES[i], rotation=0, labelpad=12, fontsize=8, va="center")
            ax.tick_params(labelsize=6, labelbottom=i == 0)
            ax.grid(alpha=0.25)
        axes[0].set_xlabel("t − now (s)", fontsize=8)
        axes[-1].legend(loc="upper right", ncol=len(names), fontsize=6, framealpha=0.85, borderaxespad=0.2,
                        borderpad=0.2)

    @property
    def artists(self) -> list:
        return [line for group in (self.lines, self.clipped) for lines in group.values() for line in lines]

    def show(self, t: np.ndarray, estimates: Mapping[str, np.ndarray]) -> None:
        """Draw the history ``t`` (M,) and estimates (M, 7) ending now; values outside an
        axis's range are marked on its edge."""
        keep = t >= t[-1] - self.window_s
        x = t[keep] - t[-1]
        for n, est in estimates.items():
            for i, line in enumerate(self.lines[n]):
                y = est[keep, i]
                line.set_data(x, y)
                lo, hi = self.ylim[i]
                out = (y < lo) | (y > hi)
                self.clipped[n][i].set_data(x[out], np.where(y[out] > hi, hi, lo))


class LiveView:
    """A live three-part view fed frame by frame.

    Args:
        geometry: the arm the estimators assume.
        names: the estimates' names, in drawing order.
        fig: the figure to draw on (a window's, or a plain ``Figure`` with an Agg canvas).
        display_fps: the most redraws per second.
        window_s: seconds of history in the configuration plot.
        clock: wall clock in seconds (``time.perf_counter``; tests pass their own).
    """

    def __init__(self, geometry: ArmGeometry, names: Sequence[str], fig: Figure, display_fps: float = 30.0,
                 window_s: float = 10.0, clock: Callable[[], float] = _time.perf_counter,
                 label: str = "live") -> None:
        self.geometry, self.names = geometry.nominal(), list(names)
        self.period, self.clock = 1.0 / display_fps, clock
        self._lock = threading.Lock()
        self._t: list[float] = []
        self._obs: list[np.ndarray] = []
        self._est: dict[str, list[np.ndarray]] = {n: [] for n in self.names}
        # A one-frame placeholder scene lays out the poses and bars (no truth).
        layout = build_scene(np.zeros(1), np.zeros((1, 3, 3)), self.geometry,
                             {n: np.zeros((1, 7)) for n in self.names}, label=label)
        self.fig = fig
        self.view = ViewFigure(layout, fig, config_plot=False, fit=False)
        grid = GridSpec(2, 1, figure=fig, height_ratios=(1.15, 1.0), hspace=0.18, left=0.05, right=0.98,
                        top=0.93, bottom=0.06)
        self.config = RollingConfigPlot(fig, grid[1], self.names, self.geometry, window_s)
        self.blitter = Blitter(fig, self.view.artists + self.config.artists)
        self._last_draw = -np.inf
        self._next_draw = -np.inf  # the next display slot (wall clock)
        self._drawn_len = 0
        self.pushed = 0
        self.drawn = 0
        self.drawn_frames: list[int] = []

    # ------------------------------------------------------------------ producer side
    def push(self, t: float, observed: np.ndarray, estimates: Mapping[str, np.ndarray]) -> None:
        """Record one frame: its time, observed readings (3, 3) in m/s² and each estimate (7,)."""
        obs = np.array(observed, dtype=float).reshape(3, 3)
        est = {n: np.array(estimates[n], dtype=float).reshape(7) for n in self.names}
        with self._lock:
            if self._t and not t > self._t[-1]:
                raise ValueError(f"frame times must increase: {t} after {self._t[-1]}")
            self._t.append(float(t))
            self._obs.append(obs)
            for n in self.names:
                self._est[n].append(est[n])
            self.pushed += 1

    def feed(self, estimators: Mapping[str, object], t: float, observed: np.ndarray) -> dict[str, np.ndarray]:
        """Step every estimator (``.step(t, readings)``) on one frame and push the frame."""
        est = {n: estimators[n].step(t, observed) for n in self.names}
        self.push(t, observed, est)
        return est

    # ------------------------------------------------------------------ history
    def history(self) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Every frame pushed: times (M,), observed readings (M, 3, 3), estimates (M, 7) by name."""
        with self._lock:
            return (np.array(self._t), np.array(self._obs).reshape(-1, 3, 3),
                    {n: np.array(v).reshape(-1, 7) for n, v in self._est.items()})

    # ------------------------------------------------------------------ display side
    def frame_data(self) -> tuple[FrameData, np.ndarray, dict[str, np.ndarray]]:
        """The newest frame's data, and the history window for the configuration plot."""
        with self._lock:  # copy out only what is drawn, so the producer waits the least
            m = len(self._t)
            lo = min(max(0, bisect.bisect_left(self._t, self._t[-1] - self.config.window_s) - 1), max(m - 3, 0))
            t = np.array(self._t[lo:])
            obs = self._obs[-1]
            est = {n: np.array(v[lo:]) for n, v in self._est.items()}
        chains, sensors, axes, residuals = {}, {}, {}, {}
        for n, e in est.items():
            s = skeleton(e[-3:], self.geometry)
            chains[n], sensors[n], axes[n] = s.chain[-1], s.sensors[-1], s.axes[-1]
            residuals[n] = (obs - expected_readings(t[-3:], s)[-1]) / G
        data = FrameData(t=float(t[-1]), readings=obs / G, chains=chains, sensors=sensors, axes=axes,
                         residuals=residuals)
        return data, t, est

    def poll(self, now: float | None = None, flush: bool = True) -> bool:
        """Redraw the newest frame if its display slot has come and a frame has come; True if drawn.

        Slots are one display period apart on a fixed grid (a late redraw does not push the
        next one back, which would lower the rate to below ``display_fps`` when the poller's
        own period does not divide it); a redraw a whole period late restarts the grid at
        itself, so there is no burst: redraws in any span T are fewer than T·display_fps + 2. ``flush``: run the GUI's
        pending events (not from a GUI timer, whose event loop does it)."""
        now = self.clock() if now is None else now
        if now < self._next_draw:
            return False
        with self._lock:
            m = len(self._t)
        if m == 0 or m == self._drawn_len:
            return False
        data, t, est = self.frame_data()
        self.view.show(data)
        self.view.clock.set_text(f"t {data.t:.3f} s  #{m - 1}")
        self.config.show(t, est)
        self.blitter.update(flush=flush)
        late = now - self._next_draw
        self._next_draw = (self._next_draw if late < self.period else now) + self.period
        self._last_draw, self._drawn_len = now, m
        self.drawn += 1
        self.drawn_frames.append(m - 1)
        return True

    def start_timer(self) -> object:
        """Poll from the figure's GUI timer at the display rate (for a window); returns the timer."""
        timer = self.fig.canvas.new_timer(interval=5)  # GUI timers re-arm after the callback; poll holds the rate

        def tick() -> None:  # returns None: matplotlib's timers drop a callback that returns 0 or False
            self.poll(flush=False)

        timer.add_callback(tick)
        timer.start()
        return timer

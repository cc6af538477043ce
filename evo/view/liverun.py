"""A live loop with the live view on screen, for ``evo live --view`` (issue 10 item 4; thesis:
"Live experiment"; SPEC §7).

The estimator must not fall behind real time, and a redraw (tens of milliseconds in a
window) is longer than a tick (30 ms). So the acquisition loop (reading the units, one
estimate per tick, pushing each frame to :class:`~evo.view.live.LiveView`) runs in a worker
thread, and the display runs in the main thread (GUI toolkits want it): a window's GUI
timer, or, headless, a plain polling loop. :meth:`LiveView.push` only appends under a
lock, and :meth:`LiveView.poll` redraws the newest frame at most at the display rate, so
display frames are dropped, never estimates.

While the view runs, the interpreter's thread switch interval is shortened (5 ms → 1 ms):
a drawing main thread then hands the GIL to the acquisition thread within a millisecond,
so samples are stamped and ticks estimated on time (CPython's ``sys.setswitchinterval``).
And the objects that exist when the loop starts (the figure's tens of thousands of
matplotlib objects) are moved out of the cyclic garbage collector's reach (``gc.freeze``):
a full collection over them holds the GIL for 100-250 ms, measured under Xvfb, and stalled
the loop for up to 13 ticks once per run.

A :class:`Display` is injectable: :class:`WindowDisplay` (pyplot, for people) and
:class:`PollDisplay` (an Agg canvas polled from a loop, for tests and benchmarks).
"""

from __future__ import annotations

import gc
import sys
import threading
import time as _time
from typing import Callable, Protocol, TypeVar

from matplotlib.figure import Figure

from evo.view.live import LiveView
from evo.view.player import show_until_interrupted

T = TypeVar("T")
#: The thread switch interval while a view runs (s); CPython's default is 0.005.
SWITCH_INTERVAL = 0.001


class Display(Protocol):
    """Where a live view is drawn."""

    def figure(self) -> Figure:
        """A new, empty figure to draw the view on."""

    def prepare(self, view: LiveView) -> None:
        """Show and fully draw the (empty) view, before the loop starts."""

    def run(self, view: LiveView, finished: Callable[[], bool], request_stop: Callable[[], None]) -> None:
        """Show ``view`` until ``finished()`` (the loop ended) or the user asks to stop
        (then call ``request_stop()`` and keep going until ``finished()``)."""


class PollDisplay:
    """An Agg canvas polled every ``interval`` seconds of wall time (headless)."""

    def __init__(self, size: tuple[int, int] = (1280, 720), interval: float = 0.002) -> None:
        self.size, self.interval = size, interval
        self.polls = 0

    def figure(self) -> Figure:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        fig = Figure(figsize=(self.size[0] / 100, self.size[1] / 100), dpi=100)
        FigureCanvasAgg(fig)
        return fig

    def prepare(self, view: LiveView) -> None:
        view.fig.canvas.draw()

    def run(self, view: LiveView, finished: Callable[[], bool], request_stop: Callable[[], None]) -> None:
        while not finished():
            view.poll()
            self.polls += 1
            _time.sleep(self.interval)


class WindowDisplay:
    """A pyplot window (the caller has switched pyplot to a GUI backend): the view's GUI
    timer polls it; the window closes when the loop ends, and closing it stops the loop."""

    def __init__(self, size: tuple[int, int] = (1280, 720)) -> None:
        self.size = size

    def figure(self) -> Figure:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(self.size[0] / 100, self.size[1] / 100), dpi=100)
        fig.canvas.manager.set_window_title("evo live")
        return fig

    def prepare(self, view: LiveView) -> None:
        # Map the window and make its full draws (hundreds of ms) now, not while the loop runs.
        import matplotlib.pyplot as plt

        plt.show(block=False)
        for _ in range(3):
            view.fig.canvas.draw()
            view.fig.canvas.flush_events()

    def run(self, view: LiveView, finished: Callable[[], bool], request_stop: Callable[[], None]) -> None:
        import matplotlib.pyplot as plt

        fig = view.fig
        timer = view.start_timer()
        watch = fig.canvas.new_timer(interval=100)

        def check() -> None:
            if finished():
                watch.stop()
                timer.stop()
                plt.close(fig)

        watch.add_callback(check)
        watch.start()
        fig.canvas.mpl_connect("close_event", lambda _event: request_stop())
        show_until_interrupted(fig)  # Ctrl-C or SIGTERM close the window and stop the loop


def run_with_view(work: Callable[[Callable[[], bool]], T], view: LiveView, display: Display) -> T:
    """Run ``work(stop)`` in a worker thread while ``display`` shows ``view``; return its result.

    ``work`` is the acquisition loop: it pushes every frame to ``view`` and returns when it
    is done or when ``stop()`` turns true (the window was closed, or Ctrl-C). An exception
    in ``work`` is raised here, after the display has closed.
    """
    stop = threading.Event()
    result: list[T] = []
    error: list[BaseException] = []

    def target() -> None:
        try:
            result.append(work(stop.is_set))
        except BaseException as exc:  # handed to the main thread, which reports it
            error.append(exc)

    display.prepare(view)
    previous = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL)
    gc.collect()
    gc.freeze()  # later collections skip everything made so far (the figure): no long GIL holds
    worker = threading.Thread(target=target, name="evo-live-loop", daemon=True)
    worker.start()
    try:
        display.run(view, lambda: not worker.is_alive(), stop.set)
    except KeyboardInterrupt:  # Ctrl-C in the window's event loop: stop the loop as evo live does
        pass
    finally:
        stop.set()
        worker.join()
        sys.setswitchinterval(previous)
        gc.unfreeze()
    if error:
        raise error[0]
    return result[0]

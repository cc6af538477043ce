"""Blitting: redraw only the artists that change over a saved background, and copy only
the boxes that changed to the screen (issue 10's performance: the window keeps real time;
matplotlib's "Faster rendering by using blitting" tutorial is the pattern)."""

from __future__ import annotations

from typing import Sequence

from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox


class Blitter:
    """Redraw only the changing artists over a saved background (matplotlib's blitting
    pattern, "Faster rendering by using blitting" in its docs): a full draw caches the
    background without the animated artists; an update restores it, draws the artists and
    blits the figure's box to the screen.
    """

    def __init__(self, fig: Figure, artists: Sequence[Artist]) -> None:
        self.fig, self.canvas = fig, fig.canvas
        self.artists = list(artists)
        for a in self.artists:
            a.set_animated(True)
        self.background = None
        self._cid = self.canvas.mpl_connect("draw_event", self._on_draw)

    def _on_draw(self, event) -> None:
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        self._draw_artists()

    def _draw_artists(self) -> None:
        for a in self.artists:
            self.fig.draw_artist(a)

    def update(self, boxes: Sequence[Bbox] | None = None, flush: bool = True) -> None:
        """Redraw the animated artists (a full draw first, if there is no background yet)
        and copy ``boxes`` (screen pixels; default the whole figure) to the screen. Copying
        only the boxes that changed matters for GUI canvases, whose copy to the screen
        costs as much as the drawing (TkAgg: about 18 ms for a 1280x720 figure). ``flush``
        runs the GUI's pending events (needed when no event loop runs, as in a producer's
        loop; not from a GUI timer, whose event loop does it after the callback)."""
        if self.background is None:
            self.canvas.draw()  # the draw_event caches the background and draws the artists
            boxes = None
        else:
            self.canvas.restore_region(self.background)
            self._draw_artists()
        for box in [self.fig.bbox] if boxes is None else boxes:
            self.canvas.blit(box)
        if flush:
            self.canvas.flush_events()

"""Watching a run (issue 25 item 5; docs/search.md "Run folders"): what a running or finished
run folder says, read without changing it, and its figure.

A run folder grows by whole generations (docs/reliability.md): ``history.csv`` and
``evaluations.csv`` gain rows, the checkpoint is replaced. Between two appends a reader can
see a last line still being written; :func:`read_run` keeps the complete lines and says how
many it left for the next read. Racing runs are shown as they are: a candidate stopped after
some rungs has only a partial score (its mean over the scenarios it ran), which is drawn
apart from the candidates scored on every scenario, never mixed into one "population" line.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evo.errors import EvoError
from evo.search.folder import RunFolder


@dataclass(frozen=True, eq=False)
class RunView:
    """A run folder as read now.

    Attributes:
        folder: the run folder.
        settings: its :class:`~evo.search.settings.RunSettings`.
        history: one row per finished generation.
        evaluations: one row per evaluated candidate (``complete`` False: raced out).
        genes: the space's gene names; ``unit``: each evaluated genome in [0, 1] per gene.
        niches: per niche of the strategy (if it has any), its (evaluations, best) curve.
        partial: lines still being written when the files were read (read again).
        running: an evo process holds the run's lock now.
        finished: why the run stopped, as its checkpoint says (None: not finished).
    """

    folder: Path
    settings: Any
    history: pd.DataFrame
    evaluations: pd.DataFrame
    genes: tuple[str, ...]
    unit: np.ndarray
    niches: list[tuple[str, np.ndarray]]
    partial: int
    running: bool = False
    finished: str | None = None

    @property
    def generation(self) -> int:
        return int(self.history["generation"].iloc[-1]) if len(self.history) else 0

    @property
    def raced(self) -> bool:
        return "complete" in self.evaluations and not bool(self.evaluations["complete"].all())

    def seconds_per_generation(self) -> np.ndarray:
        return np.diff(np.concatenate([[0.0], self.history["elapsed_s"].to_numpy(float)]))

    def eta(self) -> float | None:
        """Seconds left to the generation limit at the pace of the last five generations (0 once
        finished; a stopping rule such as stagnation or a time budget may end it sooner)."""
        left = self.settings.generations - self.generation
        if self.finished or left <= 0:
            return 0.0
        if not len(self.history):
            return None
        return float(np.mean(self.seconds_per_generation()[-5:]) * left)

    def summary(self) -> str:
        """One line: where the run is."""
        if not len(self.history):
            return f"{self.folder}: no generation finished yet (read again)"
        h = self.history.iloc[-1]
        eta = self.eta()
        if self.finished:
            when = f"finished ({self.finished})"
        elif self.running:
            when = f"running, ETA {eta / 60:.1f} min at most" if eta else "running"
        else:
            when = f"not running and not finished: go on with evo evolve --resume {self.folder}"
        raced = f"; racing: {int((~self.evaluations['complete'].astype(bool)).sum())} of {len(self.evaluations)} " \
                f"candidates stopped early" if self.raced else ""
        return (f"{self.folder}: generation {self.generation} of {self.settings.generations}, "
                f"{int(h['evaluations'])} evaluations, best so far {h['best_so_far']:.6f} "
                f"({self.settings.objective}), {self.seconds_per_generation()[-1]:.1f} s for the last "
                f"generation, {when}{raced}")


def _complete_lines(path: Path) -> tuple[str, int]:
    """The file's text up to its last newline, and 1 if a line was still being written."""
    data = path.read_bytes().decode("utf-8", errors="strict")
    cut = data.rfind("\n") + 1
    return data[:cut], int(cut < len(data))


def _csv(path: Path) -> tuple[pd.DataFrame, int]:
    text, partial = _complete_lines(path)
    if not text.strip():
        raise EvoError(f"{path}: empty (the run is being made; read again)")
    try:
        return pd.read_csv(io.StringIO(text)), partial
    except (ValueError, pd.errors.ParserError) as exc:
        raise EvoError(f"{path}: not a run's table ({str(exc).splitlines()[0]})") from None


def read_run(folder: Path | str) -> RunView:
    """Read a run folder (only reads); an :class:`EvoError` saying what it is otherwise."""
    folder = Path(folder)
    if not folder.is_dir():
        raise EvoError(f"{folder}: no such run folder" if not folder.exists() else f"{folder}: not a folder")
    rf = RunFolder(folder)
    if not rf.exists("settings.toml"):
        raise EvoError(f"{folder}: not a run folder (no settings.toml; evo evolve makes run folders)")
    settings = rf.settings()
    history, p1 = _csv(rf.file("history.csv"))
    evaluations, p2 = _csv(rf.file("evaluations.csv"))
    done = int(history["generation"].max()) if len(history) else 0
    evaluations = evaluations[evaluations["generation"] <= done]  # a generation is shown once it is whole
    genes = tuple(settings.space.genes.names)
    unit = settings.space.genes.to_unit(evaluations[list(genes)].to_numpy(float)) if len(evaluations) else \
        np.zeros((0, len(genes)))
    checkpoint = _checkpoint(rf)
    return RunView(folder, settings, history, evaluations.reset_index(drop=True), genes, unit,
                   _niches(checkpoint), p1 + p2, is_running(folder), _finished(checkpoint))


def is_running(folder: Path | str) -> bool:
    """Whether an evo process holds the run's lock (read-only: the lock file is not made)."""
    return RunFolder(folder).is_locked()


def _checkpoint(rf: RunFolder) -> dict:
    """The checkpoint's payload, read once per look ({} without one, or while it is being
    replaced: the next read has it)."""
    if not rf.exists("checkpoint.json"):
        return {}
    try:
        payload = rf.read_checkpoint()
    except EvoError:
        return {}
    return payload if isinstance(payload, dict) else {}


def _finished(checkpoint: dict) -> str | None:
    """Why the run stopped, as its checkpoint says (None: not finished)."""
    loop = checkpoint.get("loop") or {}
    reason = loop.get("finished") if isinstance(loop, dict) else None
    return str(reason) if reason else None


def _niches(checkpoint: dict) -> list[tuple[str, np.ndarray]]:
    """The niche strategy's per-niche curves from its checkpoint (none for other strategies)."""
    strategy = checkpoint.get("strategy") or {}
    internal = (strategy.get("internal") if isinstance(strategy, dict) else None) or {}
    curves = internal.get("curves") if isinstance(internal, dict) else None
    if not isinstance(curves, list):
        return []
    names = [f"niche {i + 1} ({n['strategy']})" if isinstance(n, dict) and "strategy" in n else f"niche {i + 1}"
             for i, n in enumerate(internal.get("niches") or [])]
    out = []
    for i, c in enumerate(curves):
        arr = np.asarray(c, dtype=float).reshape(-1, 2) if len(c) else np.zeros((0, 2))
        out.append((names[i] if i < len(names) else f"niche {i + 1}", arr))
    return out


def figure(view: RunView, fig: Any = None) -> Any:
    """The watch figure: scores per generation (racing marked), genes over generations,
    niches, time per generation. Draws into ``fig`` (cleared) or a new figure."""
    import matplotlib
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure(figsize=(12, 8))
    fig.clear()
    axes = fig.subplots(2, 2)
    ev, h = view.evaluations, view.history
    ax = axes[0, 0]
    if len(ev):
        full = ev["complete"].astype(bool) if "complete" in ev else pd.Series(True, index=ev.index)
        ax.scatter(ev["generation"][full], ev["score"][full], s=10, color="tab:blue",
                   label="candidate, scored on every scenario")
        if (~full).any():
            rungs = ev["rungs"][~full]
            sc = ax.scatter(ev["generation"][~full], ev["partial_score"][~full], s=12, marker="x", linewidths=0.8,
                            c=rungs, cmap="autumn", label="raced out: partial score over the rungs it ran")
            bar = fig.colorbar(sc, ax=ax, label="rungs run before it was stopped")
            bar.locator = matplotlib.ticker.MaxNLocator(integer=True)
            bar.update_ticks()
        ax.plot(h["generation"], h["best_so_far"], color="tab:red", lw=2, drawstyle="steps-post", label="best so far")
    ax.set_xlabel("generation")
    ax.set_ylabel(view.settings.objective)
    ax.set_title("Scores per generation")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    ax = axes[0, 1]
    if len(ev):
        gens = np.sort(ev["generation"].unique())
        best_idx = ev.groupby("generation")["score"].idxmin()
        grid = view.unit[[ev.index.get_loc(i) for i in best_idx.loc[gens]]].T
        im = ax.imshow(grid, aspect="auto", interpolation="nearest", cmap="viridis", vmin=0, vmax=1,
                       extent=(gens[0] - 0.5, gens[-1] + 0.5, len(view.genes) - 0.5, -0.5))
        fig.colorbar(im, ax=ax, label="gene value, 0 = low bound, 1 = high")
        step = max(1, math.ceil(len(view.genes) / 25))
        ax.set_yticks(range(0, len(view.genes), step), view.genes[::step], fontsize=6)
    ax.set_xlabel("generation")
    ax.set_title("Genes of each generation's best")
    ax = axes[1, 0]
    if view.niches:
        for name, c in view.niches:
            if len(c):
                ax.plot(c[:, 0], c[:, 1], drawstyle="steps-post", label=name)
        ax.legend(fontsize=7)
        ax.set_xlabel("evaluations in the niche")
        ax.set_ylabel("niche best")
        ax.set_title("Niches")
        ax.grid(alpha=0.3)
    else:
        ax.text(0.5, 0.5, f"strategy {view.settings.strategy!r} keeps no niches", ha="center", va="center")
        ax.set_axis_off()
    ax = axes[1, 1]
    if len(h):
        ax.bar(h["generation"], view.seconds_per_generation(), color="tab:gray")
    eta = view.eta()
    ax.set_title("Time per generation" + (f" (ETA {eta / 60:.1f} min)" if eta else ""))
    ax.set_xlabel("generation")
    ax.set_ylabel("s")
    fig.suptitle(view.summary(), fontsize=9)
    fig.tight_layout()
    return fig

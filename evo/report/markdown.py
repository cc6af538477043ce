"""The Markdown of a comparison: the tidy table (``compare.md``) and the report
(``report.md``) with the command, date, version, scenario sets, tables, figures and the
hypotheses (thesis: "Experimental results"; SPEC §6). Pure functions from a
:class:`evo.report.compare.Comparison` to text; writing files is the CLI's job.
"""

from __future__ import annotations

from typing import Mapping

import pandas as pd

from evo.fitness.aligned import KINDS, WINDOW_S
from evo.fitness.scenarios import LONG_DURATION, split_set
from evo.report.compare import ID_COLUMNS, Comparison, raw_aligned_pivot, score_pivot
from evo.report.gyros import drift_markdown, gyros_markdown, hold_markdown, minutes_markdown, unavailable_markdown
from evo.report.hypotheses import hypotheses_markdown, primary_set

#: The metrics shown per regime in the report (all of them are in compare.csv).
#: The observable error (one heading turn per stream) comes first among the aligned ones.
KEY_METRICS: tuple[str, ...] = ("positions_mae", "elbow_mae", "wrist_mae", "tip_mae", "angles_mae", "positions_mse",
                                "stream_aligned_positions_mae", "stream_aligned_tip_mae",
                                "window_aligned_positions_mae", "aligned_positions_mae", "heading_mae",
                                "heading_drift_per_min")
#: The name of the heading-drift figure (written by evo.cli.compare).
DRIFT_FIGURE = "heading_drift.png"


def table_markdown(table: pd.DataFrame, digits: int = 4) -> str:
    """The tidy table as Markdown, numbers rounded."""
    return table.to_markdown(index=False, floatfmt=f".{digits}f") + "\n"


def _bold_best(p: pd.DataFrame, digits: int) -> pd.DataFrame:
    """Numbers as text ("n/a" where a contender could not run), the lowest of each column in
    bold (of a heading-drift column: the nearest 0, a bounded heading)."""
    out = p.map(lambda v: "n/a" if pd.isna(v) else f"{v:.{digits}f}")
    for col in p.columns:
        if p[col].notna().any():
            k = p[col].abs().idxmin() if "drift" in str(col) else p[col].idxmin()
            out.loc[k, col] = f"**{p.loc[k, col]:.{digits}f}**"
    return out


def _sizes(c: Comparison) -> str:
    lines = [f"| {s} | {r} | {n} | {f} |" for (s, r), (n, f) in c.sizes.items()]
    if c.sweep is not None:
        g = c.sweep.drop_duplicates("T").sort_values("T")
        for _, row in g.iterrows():
            lines.append(f"| sweep | T = {row['T']:g} s | {row['scenarios']} | {row['frames']} |")
    return "| set | regime | scenarios | frames |\n|---|---|---|---|\n" + "\n".join(lines) + "\n"


def _contenders(c: Comparison) -> str:
    rows = [{"contender": k.name, "kind": k.kind, "source": k.source or "", "evolved for": k.evolved_for or "",
             "started from": k.evolved_from or "", "trained on": k.trained_on or "",
             "objective": k.objective or ""} for k in c.contenders]
    return pd.DataFrame(rows).to_markdown(index=False) + "\n"


def report_markdown(c: Comparison, figures: Mapping[str, str], command: str, date: str, version: str,
                    digits: int = 3) -> str:
    """The whole report.

    Args:
        c: the comparison.
        figures: caption -> file name (relative to the report) of every figure written.
        command: the command line that made it.
        date: when (ISO format).
        version: evo's version.
        digits: decimals in the report's tables.
    """
    s = c.settings
    t = c.table
    obj = s.objective
    ps = primary_set(t)
    out = [
        "# evo compare report\n",
        f"- command: `{command}`",
        f"- date: {date}",
        f"- evo version: {version}",
        f"- objective: `{obj}` (lower is better), groups aggregated by `{s.aggregate}`",
        f"- scenario sets: {', '.join(s.sets)}; regimes: {', '.join(s.regimes)}; "
        f"{s.count} scenario(s) per regime and variant, {s.duration:g} s each at dt {s.dt:g} s"
        + (f" (heldout-long's streams: {LONG_DURATION:g} s, whatever the duration)"
           if any(split_set(x)[0] == "heldout-long" for x in s.sets) else "")
        + (f"; sweep: {s.sweep_count or s.count} scenario(s) per movement time" if c.sweep is not None else ""),
        f"- scoring wall time: {c.elapsed_s:.1f} s on {s.n_jobs} worker(s)",
        "- full table (every metric): [compare.csv](compare.csv), [compare.md](compare.md)"
        + (", sweep: [sweep.csv](sweep.csv)" if c.sweep is not None else ""),
        "",
        "## Scenarios\n",
        _sizes(c),
        "## Contenders\n",
        _contenders(c),
        f"## Scores: `{obj}` by set and regime\n",
        "Lowest of each column in bold.\n",
        _bold_best(score_pivot(t), digits).to_markdown() + "\n",
        unavailable_markdown(c.unavailable),
    ]
    if "stream_aligned_positions_mae" in t:
        out += ["## End-point MAE, raw and heading-aligned per stream, by set and regime (m)\n",
                "Aligned per stream: the whole estimate turned by one angle about the vertical through the "
                "shoulder onto the truth, the one turn no accelerometer can observe, so this is the observable "
                "error (docs/model.md). Lowest of each column in bold.\n",
                _bold_best(raw_aligned_pivot(t), digits).to_markdown() + "\n",
                f"### End-point MAE by alignment: one turn per stream, per {WINDOW_S:g}-s window, per frame (m)\n",
                "Each finer alignment forgives more: per window also a heading that wanders slowly, per frame any "
                "heading at all (even one that jumps at every frame, which the accelerations would show), so "
                "per frame is a floor, not an observable error. Lowest of each column in bold.\n",
                _bold_best(raw_aligned_pivot(t, kinds=KINDS), digits).to_markdown() + "\n"]
    gyros = gyros_markdown(t, s.sets)
    if gyros:
        out.append(gyros)
    for section in (minutes_markdown(t), hold_markdown(t)):  # long streams; streams with a hold (issue 24)
        if section:
            out.append(section)
    from evo.report.figures import drift_names  # who the drift figure draws

    drift_set = s.drift_set
    drift = drift_markdown(t, c.traces, c.trace_labels, drift_set,
                           DRIFT_FIGURE if DRIFT_FIGURE in figures.values() else None, drift_names(t, drift_set))
    if drift:
        out.append(drift)
    for regime in dict.fromkeys(t.loc[t["set"] == ps, "regime"]):
        part = t[(t["set"] == ps) & (t["regime"] == regime)].set_index("contender")
        metrics = [m for m in KEY_METRICS if m in part]
        out += [f"### {ps} / {regime}: end-point (m, m²) and angle (rad) errors\n",
                _bold_best(part[metrics], digits).to_markdown() + "\n"]
    if c.sweep is not None:
        p = c.sweep.pivot(index="contender", columns="T", values="score")
        p = p.reindex(list(dict.fromkeys(c.sweep["contender"])))
        p.columns = [f"T {x:g} s" for x in p.columns]
        out += [f"## Error against movement time (sweep): `{obj}`\n", _bold_best(p, digits).to_markdown() + "\n"]
    if figures:
        out.append("## Figures\n")
        for caption, name in figures.items():
            out += [f"### {caption}\n", f"![{caption}]({name})\n"]
    out += ["## Hypotheses\n", hypotheses_markdown(t, c.sweep)]
    return "\n".join(out)


def tidy_columns(table: pd.DataFrame) -> list[str]:
    """The id columns first, then the metrics in their breakdown order."""
    return [c for c in ID_COLUMNS if c in table] + [c for c in table.columns if c not in ID_COLUMNS]

"""What gyros buy, in the compare report (issue 13; SPEC §6): each contender's end-point MAE,
raw and heading-aligned by one turn per stream (issue 24), on a scenario set without gyros and
on its ``+gyro`` twin side by side; the heading drift (:mod:`evo.report.drift`) per set and regime; and the contenders that
could not run somewhere, with the reason once; on long streams the error per minute after the
calibration hold, and on streams with a hold the raw error with and without it (issue 24 item 2).

Pure functions from a comparison's table to tables and Markdown text; the figure is
:func:`evo.report.figures.plot_heading_drift`.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from evo.fitness.scenarios import GYRO_SUFFIX, split_set

#: The Gyros table's columns: (label, metric, with gyro?) in order.
GYRO_COLUMNS: tuple[tuple[str, str, bool], ...] = (
    ("raw", "positions_mae", False), ("raw +gyro", "positions_mae", True),
    ("aligned", "stream_aligned_positions_mae", False), ("aligned +gyro", "stream_aligned_positions_mae", True),
    ("heading °", "heading_mae", False), ("heading ° +gyro", "heading_mae", True),
    ("drift °/min", "heading_drift_per_min", False), ("drift °/min +gyro", "heading_drift_per_min", True),
)


def gyro_pairs(sets: Sequence[str]) -> list[tuple[str, str]]:
    """(set, set+gyro) for every compared set whose ``+gyro`` twin is compared too, in order."""
    return [(s, s + GYRO_SUFFIX) for s in sets if not split_set(s)[1] and s + GYRO_SUFFIX in sets]


def _value(table: pd.DataFrame, set_name: str, regime: str, contender: str, metric: str) -> float:
    v = table.loc[(table["set"] == set_name) & (table["regime"] == regime) & (table["contender"] == contender), metric]
    return float(v.iloc[0]) if len(v) and metric in table else float("nan")


def pair_regimes(table: pd.DataFrame, base: str, twin: str) -> list[str]:
    """The regimes scored on both sets of a pair, in the table's order (mocap: "all")."""
    a = dict.fromkeys(table.loc[table["set"] == base, "regime"])
    b = set(table.loc[table["set"] == twin, "regime"])
    return [r for r in a if r in b]


def gyro_table(table: pd.DataFrame, base: str, twin: str, regime: str) -> pd.DataFrame:
    """Contenders down; raw and aligned end-point MAE (m), mean heading error (°) and heading
    drift (°/min) on ``base`` and on ``twin`` side by side (NaN where a contender was n/a)."""
    names = list(dict.fromkeys(table["contender"]))
    data = {label: [_value(table, twin if g else base, regime, n, m) for n in names] for label, m, g in GYRO_COLUMNS}
    return pd.DataFrame(data, index=pd.Index(names, name="contender"))


def _fmt(p: pd.DataFrame, digits: Mapping[str, int], drift: bool = False) -> pd.DataFrame:
    """Numbers as text ("n/a" for NaN), the best of each column in bold: the lowest error, and
    for a drift column (all columns when ``drift``) the growth nearest 0 (a heading that
    shrinks fast is not held either)."""
    out = pd.DataFrame(index=p.index, columns=p.columns, dtype=object)
    for col in p.columns:
        d = digits.get(col, 3)
        growth = drift or "drift" in col
        sign = "+" if growth else ""
        out[col] = [f"{v:{sign}.{d}f}" if np.isfinite(v) else "n/a" for v in p[col]]
        b = _best(p, col, growth)
        if b is not None:
            out.loc[b[0], col] = f"**{b[1]:{sign}.{d}f}**"
    return out


def _best(p: pd.DataFrame, col: str, nearest_zero: bool = False) -> tuple[str, float] | None:
    """The contender with the lowest value of a column (nearest 0 if ``nearest_zero``) and that value."""
    s = p[col].dropna()
    if not len(s):
        return None
    k = s.abs().idxmin() if nearest_zero else s.idxmin()
    return str(k), float(s[k])


def gyros_markdown(table: pd.DataFrame, sets: Sequence[str]) -> str:
    """The report's "Gyros" section ("" when no set is compared together with its +gyro twin)."""
    pairs = gyro_pairs(sets)
    if not pairs:
        return ""
    out = ["## Gyros: accelerometers alone against accelerometers and gyros\n",
           "Each `+gyro` set is its twin with a MotionPlus on every unit and a 1-s calibration lead-in "
           "(the same motions after it, the same accelerometer noise seeds), so an estimator that ignores "
           "gyros differs between the two only by the lead-in. raw / aligned: end-point MAE (m), raw and "
           "heading-aligned by one turn per stream; heading °: mean |heading error|; drift °/min: "
           "least-squares growth of |heading error| per minute (mean over the scenarios). n/a: the contender cannot run on that set "
           "(see under the score table). Lowest of each column in bold (drift: nearest 0).\n"]
    digits = {c: 1 for c, _, _ in GYRO_COLUMNS if "°" in c}
    for base, twin in pairs:
        for regime in pair_regimes(table, base, twin):
            p = gyro_table(table, base, twin, regime)
            out += [f"### {base} vs {twin} / {regime}\n", _fmt(p, digits).to_markdown() + "\n"]
            lines = []
            for col, what in (("raw", "raw end-point MAE"), ("aligned", "aligned end-point MAE")):
                a, b = _best(p, col), _best(p, f"{col} +gyro")
                if a and b:
                    lines.append(f"lowest {what}: `{a[0]}` {a[1]:.3f} m without gyros, `{b[0]}` {b[1]:.3f} m with")
            a, b = _best(p, "heading °"), _best(p, "heading ° +gyro")
            if a and b:
                # The drift of the best-held heading: a drift near 0 at a mean near 90° is a lost heading, not a held one.
                da, db = p.loc[a[0], "drift °/min"], p.loc[b[0], "drift °/min +gyro"]
                lines.append(f"lowest mean heading error: `{a[0]}` {a[1]:.1f}° (drift {da:+.1f} °/min) without gyros, "
                             f"`{b[0]}` {b[1]:.1f}° ({db:+.1f} °/min) with")
            if lines:
                text = "; ".join(lines)
                out.append(text[0].upper() + text[1:] + ".\n")
    return "\n".join(out)


def drift_pivot(table: pd.DataFrame, value: str = "heading_drift_per_min") -> pd.DataFrame:
    """Contenders down, "set/regime" across: the heading drift (°/min) or another value."""
    t = table.assign(where=table["set"] + "/" + table["regime"])
    order = list(dict.fromkeys(t["where"]))
    p = t.pivot(index="contender", columns="where", values=value)[order]
    return p.reindex(list(dict.fromkeys(t["contender"])))


def drift_markdown(table: pd.DataFrame, traces: Mapping[tuple[str, str], Mapping[str, object]],
                   labels: Mapping[tuple[str, str], str], drift_set: str, figure: str | None,
                   names: Sequence[str] | None = None) -> str:
    """The report's "Heading drift" section: the growth per minute of every contender on every
    set and regime, and in words for the scenarios of the figure (for ``names``, default all)."""
    from evo.report.drift import heading_drift

    if "heading_drift_per_min" not in table:
        return ""
    out = ["## Heading drift\n",
           "Growth of |heading error| per minute (°/min): per scenario the least-squares slope of |heading error| "
           "against time, then the mean over the set/regime's scenarios; near 0: the heading error stays bounded, "
           "positive: it grows, negative: it shrinks (from a bad start). A lost heading (mean |heading error| near "
           "90°, the `heading_mae` column) does not grow either: near 0 means held only with a small mean. The heading is what accelerometers "
           "cannot observe (docs/model.md); gyros are what can hold it. Every number is also in compare.csv "
           "(`heading_drift_per_min`; `heading_late_minus_early`: the mean |heading error| over the last 10 s "
           "minus the first 10 s, °, and `heading_late_minus_early_per_min`). Nearest 0 of each column in bold.\n",
           _fmt(drift_pivot(table), {c: 1 for c in drift_pivot(table).columns}, drift=True).to_markdown() + "\n"]
    keys = [k for k in traces if k[0] == drift_set]
    if keys:
        where = "the figure's" if figure else "the"
        w = next(iter(traces[keys[0]].values()))
        window = heading_drift(w).window_s  # type: ignore[arg-type]
        out.append(f"On {where} scenario per regime of `{drift_set}` (its first): slope °/min, and in brackets the "
                   f"mean |heading error| over the last {window:g} s minus the first {window:g} s:\n")
        for k in keys:
            parts, span = [], 0.0
            for name, err in traces[k].items():
                if names is not None and name not in names:
                    continue
                d = heading_drift(err)  # type: ignore[arg-type]
                span = d.duration_s
                parts.append(f"`{name}` {d.slope_per_min:+.1f} °/min ({d.late_minus_early:+.1f}°)")
            if parts:
                out.append(f"- {k[1]} (`{labels.get(k, '?')}`, {span:.0f} s): " + ", ".join(parts))
        out.append("")
    if figure:
        out.append(f"The figure [{figure}]({figure}) (under Figures) draws |heading error| against time on those "
                   "scenarios, one line per contender, its least-squares line dotted.\n")
    return "\n".join(out)


def unavailable_lines(unavailable: Mapping[tuple[str, str, str], str], quote: str = "`") -> list[str]:
    """One line per reason: "`name` on set/regime, ...; `other` on ...: reason" (the sweep's
    movement times count once, as "sweep")."""
    by_reason: dict[str, dict[str, list[str]]] = {}
    for (s, r, name), why in unavailable.items():
        where = by_reason.setdefault(why, {}).setdefault(name, [])
        w = s if s == "sweep" else f"{s}/{r}"
        if w not in where:
            where.append(w)
    return ["; ".join(f"{quote}{n}{quote} on {', '.join(w)}" for n, w in who.items()) + f": {why}"
            for why, who in by_reason.items()]


def unavailable_markdown(unavailable: Mapping[tuple[str, str, str], str]) -> str:
    """Under the score table: every reason once, with the contenders and sets it applies to."""
    if not unavailable:
        return ""
    lines = ["n/a — the contender cannot run on that set:\n"] + [f"- {x}" for x in unavailable_lines(unavailable)]
    return "\n".join(lines) + "\n"


def _where_with(table: pd.DataFrame, column: str) -> list[tuple[str, str]]:
    """The (set, regime) pairs, in table order, where some contender has a value of ``column``."""
    if column not in table:
        return []
    t = table[table[column].notna()]
    return list(dict.fromkeys(zip(t["set"], t["regime"])))


def minutes_table(table: pd.DataFrame, set_name: str, regime: str) -> pd.DataFrame:
    """Contenders down; per minute after the hold the raw end-point MAE ("min k m") and then
    the mean |heading error| ("min k °") on one set and regime (NaN where n/a)."""
    part = table[(table["set"] == set_name) & (table["regime"] == regime)].set_index("contender")
    minutes = sorted({int(c.split("_")[1]) for c in table.columns
                      if c.startswith("minute_") and c.endswith("_positions_mae") and part[c].notna().any()})
    data = {**{f"min {k} m": part[f"minute_{k}_positions_mae"] for k in minutes},
            **{f"min {k} °": part[f"minute_{k}_heading_mae"] for k in minutes}}
    return pd.DataFrame(data).reindex(list(dict.fromkeys(part.index)))


def minutes_markdown(table: pd.DataFrame) -> str:
    """The report's "Error per minute" section ("" when no set has streams of two minutes or more)."""
    where = _where_with(table, "minute_2_positions_mae")
    if not where:
        return ""
    out = ["## Long streams: error per minute\n",
           "Per minute after the calibration hold (minute 1 starts where the hold ends): raw end-point MAE (m) "
           "and mean |heading error| (°), each the mean over the set/regime's streams; a mean over a whole "
           "stream hides a heading that holds for one minute and drifts in the fifth. A minute a stream does "
           "not fill is the part it covers (evo evaluate says which). Every number is also in compare.csv "
           "(`minute_<k>_positions_mae`, `minute_<k>_heading_mae`). Lowest of each column in bold.\n"]
    for s, r in where:
        p = minutes_table(table, s, r)
        out += [f"### {s} / {r}\n", _fmt(p, {c: 1 for c in p.columns if "°" in c}).to_markdown() + "\n"]
    return "\n".join(out)


def hold_table(table: pd.DataFrame) -> pd.DataFrame:
    """Contenders down; per set/regime whose streams start with a calibration hold, the raw
    end-point MAE (m) with the hold's frames and without them."""
    names = list(dict.fromkeys(table["contender"]))
    data = {}
    for s, r in _where_with(table, "no_hold_positions_mae"):
        data[f"{s}/{r} with hold"] = [_value(table, s, r, n, "positions_mae") for n in names]
        data[f"{s}/{r} without"] = [_value(table, s, r, n, "no_hold_positions_mae") for n in names]
    return pd.DataFrame(data, index=pd.Index(names, name="contender"))


def hold_markdown(table: pd.DataFrame) -> str:
    """The report's "With and without the calibration hold" section ("" when no set has a hold)."""
    p = hold_table(table)
    if p.empty:
        return ""
    return "\n".join([
        "## With and without the calibration hold\n",
        "Streams of the `+gyro` sets start with the arm held in the calibration pose, which a filter started from "
        "that pose gets right by construction: raw end-point MAE (m) over every frame (the score tables) and over "
        "the frames after the hold alone (compare.csv: `no_hold_positions_mae`, `no_hold_heading_mae`). "
        "Lowest of each column in bold.\n",
        _fmt(p, {}).to_markdown() + "\n"])

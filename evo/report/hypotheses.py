"""The thesis's hypotheses, decided from the comparison table (thesis: "Expected results"
of "Fitness" and of "Optimal settings"; SPEC §6).

Every function here is pure: tables in, a :class:`Verdict` (or Markdown text) out. Scores are
the objective's (lower is better) and "beats" means a strictly lower score on the same
scenarios. The rules, in short (docs/report.md says more):

- H1: the best estimator (the non-baseline contender with the lowest mean score over the
  sweep) against the all-zeros answer at each fixed movement time T; where the difference
  changes sign, the crossing T is interpolated linearly between the two sweep points.
- H2 / H3: on the slow regime of the held-out set, does ``static_smooth`` (no dynamic term) /
  ``stateless_static`` (no history) beat the zeros answer?
- S1: does each evolved run beat its starting configuration on its own regime (held-out set)?
- S2: does it beat every hand-set configuration there?
- S3: does it beat its starting configuration on every other (set, regime) compared?
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from evo.fitness.metrics import UNITS

HOLDS, PARTLY, FAILS, NOT_TESTED = "holds", "holds in part", "does not hold", "not tested"
H2_CONFIG, H3_CONFIG, ZEROS = "static_smooth", "stateless_static", "zeros"
DEFAULT_START = "thesis_initial"
THESIS_CROSSING_S = 0.5


@dataclass(frozen=True)
class Verdict:
    """One hypothesis: its key ("H1"), what it says, the verdict and the paragraph with the numbers."""

    key: str
    statement: str
    verdict: str
    text: str

    def markdown(self) -> str:
        return f"**{self.key}: {self.statement}** — *{self.verdict}.* {self.text}"


def crossings(T: Sequence[float], diff: Sequence[float]) -> list[float]:
    """Where ``diff`` (estimator minus zeros) changes sign along ascending ``T``, by linear
    interpolation between neighbouring points; a point where ``diff`` is exactly 0 counts
    once, at its own T."""
    t, d = np.asarray(T, dtype=float), np.asarray(diff, dtype=float)
    out: list[float] = []
    for i in range(len(t)):
        if d[i] == 0:
            out.append(float(t[i]))
        elif i + 1 < len(t) and d[i] * d[i + 1] < 0:
            out.append(float(t[i] + (t[i + 1] - t[i]) * d[i] / (d[i] - d[i + 1])))
    return out


def _unit(objective: str) -> str:
    """" in m", " in rad²", ... for an objective's name."""
    quantity, _, stat = objective.rpartition("_")
    u = UNITS.get(quantity, "")
    return f" in {u}²" if (u and stat == "mse") else (f" in {u}" if u else "")


def _objective(table: pd.DataFrame) -> str:
    return str(table["objective"].iloc[0]) if "objective" in table and len(table) else "score"


def primary_set(table: pd.DataFrame) -> str:
    """The set hypotheses are judged on: "heldout" when compared, else the first set."""
    sets = list(dict.fromkeys(table["set"]))
    return "heldout" if "heldout" in sets else sets[0]


def _score(table: pd.DataFrame, set_name: str, regime: str, contender: str) -> float | None:
    v = table.loc[(table["set"] == set_name) & (table["regime"] == regime) & (table["contender"] == contender), "score"]
    return float(v.iloc[0]) if len(v) else None


def _pct(a: float, b: float) -> str:
    """How a compares with b, in words: "47% lower", "3% higher"."""
    if not b:
        return "n/a"
    d = 100 * (b - a) / b
    return f"{abs(d):.0f}% {'lower' if d >= 0 else 'higher'}"


def best_estimator(sweep: pd.DataFrame) -> str:
    """The non-baseline contender with the lowest mean score over the sweep's movement times."""
    est = sweep[sweep["kind"] != "baseline"]
    return str(est.groupby("contender", sort=False)["score"].mean().idxmin())


def h1(table: pd.DataFrame, sweep: pd.DataFrame | None) -> Verdict:
    """H1: the estimator beats the all-zeros answer; where, by movement time, does it stop?"""
    statement = "the estimator beats the all-zeros answer; where by movement time does it stop?"
    obj = _objective(table)
    u = _unit(obj)
    if sweep is None or not len(sweep) or ZEROS not in set(sweep["contender"]) or \
            not (sweep["kind"] != "baseline").any():
        return Verdict("H1", statement, NOT_TESTED, "No sweep with the zeros baseline and an estimator was scored.")
    best = best_estimator(sweep)
    z = sweep[sweep["contender"] == ZEROS].set_index("T")["score"].sort_index()
    e = sweep[sweep["contender"] == best].set_index("T")["score"].reindex(z.index)
    diff = (e - z).to_numpy()
    T = z.index.to_numpy(float)
    cross = crossings(T, diff)
    wins = T[diff < 0]
    pairs = ", ".join(f"T {t:g} s: {a:.3f} vs {b:.3f}" for t, a, b in zip(T, e, z))
    numbers = f"Best estimator over the sweep: `{best}` ({obj}{u}, estimator vs zeros) — {pairs}."
    if len(wins) == len(T):
        verdict, what = HOLDS, f"It beats the zeros answer at every movement time from {T[0]:g} s to {T[-1]:g} s; no crossing."
    elif not len(wins):
        verdict, what = FAILS, f"It never beats the zeros answer between {T[0]:g} s and {T[-1]:g} s."
    else:
        where = " and ".join(f"{c:.2f} s" for c in cross)
        side = "slower" if diff[-1] < 0 else "faster"
        verdict = PARTLY
        what = (f"It beats the zeros answer at T = {', '.join(f'{t:g}' for t in wins)} s ({side} motions) and not "
                f"elsewhere; the error curves cross at T ≈ {where} (linear interpolation between sweep points; "
                f"the thesis saw the crossing near {THESIS_CROSSING_S:g} s).")
    ps = primary_set(table)
    per_regime = [(r, _score(table, ps, r, best), _score(table, ps, r, ZEROS))
                  for r in dict.fromkeys(table.loc[table["set"] == ps, "regime"])]
    extra = "; ".join(f"{r} {a:.3f} vs {b:.3f}" for r, a, b in per_regime if a is not None and b is not None)
    if extra:
        what += f" On the {ps} set by regime ({best} vs zeros): {extra}."
    if best != DEFAULT_START and DEFAULT_START in set(sweep["contender"]):
        ti = sweep[sweep["contender"] == DEFAULT_START].set_index("T")["score"].reindex(z.index)
        c0 = crossings(T, (ti - z).to_numpy())
        what += (f" For comparison, the thesis's own configuration `{DEFAULT_START}` "
                 + (f"crosses the zeros answer at T ≈ {' and '.join(f'{c:.2f} s' for c in c0)}." if c0 else
                    ("beats it at every T." if (ti < z).all() else "never beats it on the sweep.")))
    return Verdict("H1", statement, verdict, f"{what} {numbers}")


def _reduced(table: pd.DataFrame, key: str, config: str, statement: str, what: str) -> Verdict:
    ps = primary_set(table)
    obj = _objective(table)
    u = _unit(obj)
    mine, zeros = _score(table, ps, "slow", config), _score(table, ps, "slow", ZEROS)
    if mine is None or zeros is None:
        missing = "the slow regime" if "slow" not in set(table["regime"]) else f"`{config}` or the zeros baseline"
        return Verdict(key, statement, NOT_TESTED, f"The comparison has no {missing} on the {ps} set.")
    slow = table[(table["set"] == ps) & (table["regime"] == "slow")]
    others = slow[(slow["kind"] != "baseline") & (slow["contender"] != config)]
    best = others.loc[others["score"].idxmin()] if len(others) else None
    verdict = HOLDS if mine < zeros else FAILS
    text = (f"On the slow regime of the {ps} set ({obj}{u}), `{config}` ({what}) scores {mine:.3f} against "
            f"{zeros:.3f} for the zeros answer ({_pct(mine, zeros)}), so it "
            f"{'beats' if mine < zeros else 'does not beat'} it.")
    if best is not None:
        text += f" For scale, the best other estimator there, `{best['contender']}`, scores {best['score']:.3f}."
    return Verdict(key, statement, verdict, text)


def h2(table: pd.DataFrame) -> Verdict:
    """H2: for slow motions, static-only (no dynamic term) is good enough (beats zeros)."""
    return _reduced(table, "H2", H2_CONFIG, "for slow motions, a static-only estimator is good enough",
                    "static term, domain and smoothness, no dynamic term")


def h3(table: pd.DataFrame) -> Verdict:
    """H3: for slow motions, a stateless estimator (no history) is good enough (beats zeros)."""
    return _reduced(table, "H3", H3_CONFIG, "for slow motions, a stateless estimator is good enough",
                    "static term and domain, every frame from the start pose")


def _evolved(table: pd.DataFrame) -> list[tuple[str, str, str]]:
    """(name, regime it was evolved for, its starting configuration) of every evolved run."""
    ev = table[table["kind"] == "evolved"].drop_duplicates("contender")
    def text(v: object, default: str) -> str:
        # Empty cells come back from a CSV as NaN.
        return v if isinstance(v, str) and v else default

    return [(str(r["contender"]), text(r.get("evolved_for"), "all"), text(r.get("evolved_from"), DEFAULT_START))
            for _, r in ev.iterrows()]


def _combine(key: str, statement: str, lines: list[tuple[str, str]]) -> Verdict:
    """One verdict from per-run verdicts: holds if all tested runs hold, not if none does."""
    if not lines:
        return Verdict(key, statement, NOT_TESTED, "No evolved run was given to compare.")
    tested = [v for v, _ in lines if v != NOT_TESTED]
    if not tested:
        verdict = NOT_TESTED
    elif all(v == HOLDS for v in tested):
        verdict = HOLDS
    elif all(v == FAILS for v in tested):
        verdict = FAILS
    else:
        verdict = PARTLY
    return Verdict(key, statement, verdict, " ".join(t for _, t in lines))


def s1(table: pd.DataFrame) -> Verdict:
    """S1: an evolved configuration beats its starting configuration on its own regime."""
    ps, obj = primary_set(table), _objective(table)
    lines = []
    for name, regime, start in _evolved(table):
        mine, theirs = _score(table, ps, regime, name), _score(table, ps, regime, start)
        if mine is None or theirs is None:
            lines.append((NOT_TESTED, f"`{name}` (evolved for {regime}): {regime} or `{start}` was not compared on {ps}."))
            continue
        v = HOLDS if mine < theirs else FAILS
        lines.append((v, f"`{name}` (evolved for {regime}) scores {mine:.3f} on {ps}/{regime} against {theirs:.3f} "
                         f"for its start `{start}` ({_pct(mine, theirs)}): {v}."))
    return _combine("S1", f"an evolved configuration beats its starting configuration on its own regime ({obj})", lines)


def s2(table: pd.DataFrame) -> Verdict:
    """S2: an evolved configuration beats every hand-set configuration on its regime's held-out set."""
    ps, obj = primary_set(table), _objective(table)
    lines = []
    for name, regime, _start in _evolved(table):
        mine = _score(table, ps, regime, name)
        hand = table[(table["set"] == ps) & (table["regime"] == regime) & (table["kind"] == "handset")]
        if mine is None or not len(hand):
            lines.append((NOT_TESTED, f"`{name}`: no hand-set configuration or no {regime} regime on {ps}."))
            continue
        best = hand.loc[hand["score"].idxmin()]
        beaten = int((hand["score"] > mine).sum())
        v = HOLDS if beaten == len(hand) else FAILS
        lines.append((v, f"`{name}` scores {mine:.3f} on {ps}/{regime}; the best hand-set configuration there, "
                         f"`{best['contender']}`, scores {best['score']:.3f}; it beats {beaten} of {len(hand)}: {v}."))
    return _combine("S2", f"an evolved configuration beats every hand-set configuration on its regime's {ps} set ({obj})",
                    lines)


def s3(table: pd.DataFrame) -> Verdict:
    """S3: an evolved configuration still beats its starting configuration elsewhere (it generalises).

    "Elsewhere" is every compared (set, regime) except its training setting: the train set of
    its own regime (every regime for a run evolved on "all", which trains on all of them).
    """
    obj = _objective(table)
    lines = []
    for name, regime, start in _evolved(table):
        rows = []
        for (s, r), part in table.groupby(["set", "regime"], sort=False):
            if s == "train" and (r == regime or regime == "all"):
                continue
            mine, theirs = _score(part, s, r, name), _score(part, s, r, start)
            if mine is None or theirs is None:
                continue
            hand = part.loc[part["kind"] == "handset", "score"]
            rows.append((f"{s}/{r}", mine, theirs, bool(len(hand)) and mine < hand.min()))
        if not rows:
            lines.append((NOT_TESTED, f"`{name}`: no other set or regime with `{start}` was compared."))
            continue
        won = [w for w, a, b, _ in rows if a < b]
        lost = [f"{w} ({a:.3f} vs {b:.3f})" for w, a, b, _ in rows if a >= b]
        best_of_all = sum(1 for *_x, top in rows if top)
        v = HOLDS if len(won) == len(rows) else (FAILS if not won else PARTLY)
        text = (f"`{name}` (evolved for {regime}) beats its start `{start}` on {len(won)} of {len(rows)} "
                f"set/regime combinations other than its training setting "
                f"({'the train set' if regime == 'all' else f'train/{regime}'})" + (f"; not on {', '.join(lost)}" if lost else "") +
                f"; it beats every hand-set configuration on {best_of_all} of them: {v}.")
        lines.append((v, text))
    return _combine("S3", f"an evolved configuration still does better on other regimes and held-out sets ({obj})",
                    lines)


def scored(table: pd.DataFrame | None) -> pd.DataFrame | None:
    """The rows with a score: a contender that could not run on a set (n/a, NaN score) is not
    compared there (a gyro config on a set without gyros)."""
    return table if table is None or "score" not in table else table[table["score"].notna()]


def all_verdicts(table: pd.DataFrame, sweep: pd.DataFrame | None) -> list[Verdict]:
    table, sweep = scored(table), scored(sweep)
    return [h1(table, sweep), h2(table), h3(table), s1(table), s2(table), s3(table)]


def hypotheses_markdown(table: pd.DataFrame, sweep: pd.DataFrame | None) -> str:
    """The hypotheses section of the report: one paragraph per hypothesis, then a verdict summary."""
    verdicts = all_verdicts(table, sweep)
    summary = "\n".join(f"| {v.key} | {v.statement} | {v.verdict} |" for v in verdicts)
    body = "\n\n".join(v.markdown() for v in verdicts)
    return f"{body}\n\n| | hypothesis | verdict |\n|---|---|---|\n{summary}\n"

"""Configs and baselines scored on a named scenario set into evo evaluate's long table (SPEC
§6; thesis: "Experimental results"): every metric per regime (or per clip and pooled for the
mocap and logs sets), the heading drift (:mod:`evo.report.drift`), on long streams the
per-minute and without-hold figures (:mod:`evo.fitness.minutes`, issue 24 item 2), and the
one-line warnings a set calls for (a config taking a hold the streams lack, a unit live tools
would refuse, streams shorter than the aligned window). ``evo evaluate`` prints and writes
what these return; :func:`evo.api.evaluate` returns it.
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd

from evo.estimator import estimate
from evo.fitness.aligned import ALIGNED_QUANTITIES, ALIGNED_UNITS, WINDOW_S, AlignedSums, aligned_error_sums, window_note
from evo.fitness.fitness import Fitness, FitnessResult, Objective, score_estimates
from evo.fitness.metrics import QUANTITIES, UNITS, ErrorSums, error_sums
from evo.fitness.minutes import hold_of, is_long, long_columns, may_be_long, minute_errors, minutes_note
from evo.fitness.scenarios import scenario_set
from evo.report.drift import heading_drift, heading_error


ALL_QUANTITIES = (*QUANTITIES, *ALIGNED_QUANTITIES)
ALL_UNITS = {**UNITS, **ALIGNED_UNITS}


def _drift(scenarios, estimates) -> float:
    """The heading drift (°/min, least-squares slope of |heading error|) averaged over scenarios."""
    return float(np.mean([heading_drift(heading_error(sc.frames.t, sc.frames.angles, e, sc.geometry)).slope_per_min
                          for sc, e in zip(scenarios, estimates)]))


def _short_note(scenarios, window: float, what: str) -> str | None:
    """One line when streams of a set are shorter than the window (each is then one window)."""
    notes = [window_note(sc.frames.t, window) for sc in scenarios]
    short = sum(n is not None for n in notes)
    if not short:
        return None
    return (f"note: {short} of {len(scenarios)} {what} shorter than the {window:g} s aligned window: "
            f"each scored as one window (window_aligned = stream_aligned)")


def _uses_gyro(config: object) -> bool:
    """Whether a config needs gyro rates (a kalman ``needs_gyro``, a climber's ``uses_gyro()``)."""
    needs = getattr(config, "needs_gyro", None)
    if needs is None:
        needs = getattr(config, "uses_gyro", False)
    return bool(needs() if callable(needs) else needs)


def say_missing_hold(estimators: dict[str, object], scenarios: list) -> None:
    """One line on stderr per config that takes a stream's first seconds as the calibration
    hold when the set's streams have none (they move from the first frame): its start, and
    with gyros its zero offsets, come from a wrong reference, so its scores mean little."""
    from evo.fitness.hold import config_hold

    missing = [sc.spec.label for sc in scenarios if getattr(sc.spec, "calibration", 0.0) <= 0]
    if not missing:
        return
    no_gyro = any(getattr(sc.frames, "gyro", None) is None for sc in scenarios)
    for name, est in estimators.items():
        hold, pose = (0.0, False) if isinstance(est, str) else config_hold(est)
        if hold > 0 and not (no_gyro and _uses_gyro(est)):  # a gyro config there is refused in its own line
            what = "the calibration pose and the gyros' zero" if pose else "the gyros' zero"
            print(f"warning: {name} takes the first {hold:g} s of each stream as the calibration hold "
                  f"({what}), but {len(missing)} of {len(scenarios)} streams ({missing[0]}, ...) start moving "
                  f"at once: it starts from a wrong reference (a +gyro set's streams start with the hold)",
                  file=sys.stderr)


def say_unit_faults(estimators: dict[str, object], scenarios: list) -> None:
    """One line on stderr per simulated scenario that ``evo live``/``replay``/``align`` would
    refuse for a config taking a calibration hold (evo.fitness.hold): scored all the same,
    since the truth is known (the ``@FAULT`` sets measure what such a unit costs)."""
    from evo.fitness.hold import check_hold, config_hold

    say_missing_hold(estimators, scenarios)
    holds = {config_hold(est) for est in estimators.values() if not isinstance(est, str)} - {(0.0, False)}
    for hold, pose in sorted(holds):
        for sc in scenarios:
            if getattr(sc.spec, "calibration", 0.0) <= 0:  # a set without a hold (not +gyro): not a unit's fault
                continue
            f = sc.frames
            bad = [x.line() for x in check_hold(f.t, f.observed, sc.geometry, hold, f.gyro, f.counts, f.gyro_counts,
                                                pose=pose) if x.refuse]
            if bad:
                print(f"warning: {sc.spec.label}: {'; '.join(bad)}; evo live, replay and align refuse such a stream "
                      f"(scored here all the same: the truth is known)", file=sys.stderr)


def say_short_minutes(scenarios, what: str) -> None:
    """One line when a long set's streams do not fill their last minute (per-minute figures
    then cover what exists)."""
    if not may_be_long(scenarios):
        return
    per = [minute_errors(sc.frames.t, sc.frames.angles, sc.frames.angles, sc.geometry, hold_of(sc.spec))
           for sc in scenarios]
    if is_long(per):
        note = minutes_note(per, [sc.spec.label for sc in scenarios])
        if note:
            print(f"{note} ({what})")


def evaluate_all(estimators: dict[str, object], set_name: str, regimes: list[str], count: int,
                 duration: float, objective: Objective, window: float = WINDOW_S,
                 long: dict[str, dict[str, dict[str, float]]] | None = None
                 ) -> tuple[pd.DataFrame, dict[str, dict[str, FitnessResult]], dict[str, dict[str, float]]]:
    """Score each estimator (a config or a baseline name) on each regime's scenario set; also
    the heading drift (°/min) per regime and estimator, and into ``long`` (when given) per
    regime and estimator the per-minute and without-hold figures
    (:func:`evo.fitness.minutes.long_columns`)."""
    rows, results, drift = [], {}, {}
    for regime in regimes:
        fitness = Fitness(scenario_set(set_name, regime, count=count, duration=duration), objective, aligned=True)
        results[regime], drift[regime] = {}, {}
        note = _short_note(fitness.scenarios, window, f"{set_name}/{regime} scenarios")
        if note:
            print(note)
        say_unit_faults(estimators, fitness.scenarios)
        say_short_minutes(fitness.scenarios, f"{set_name}/{regime}")
        for name, est in estimators.items():
            # What fitness.evaluate does, keeping the estimates for the drift.
            estimates = [estimate(est, sc) for sc in fitness.scenarios]
            res = score_estimates(fitness.scenarios, estimates, objective, fitness.aggregate, aligned=True,
                                  window=window)
            results[regime][name] = res
            drift[regime][name] = _drift(fitness.scenarios, estimates)
            if long is not None:
                long.setdefault(regime, {})[name] = long_columns(fitness.scenarios, estimates)
            for q in ALL_QUANTITIES:
                rows.append({"set": set_name, "regime": regime, "estimator": name, "quantity": q,
                             "mae": res.breakdown[f"{q}_mae"], "mse": res.breakdown[f"{q}_mse"],
                             "unit": ALL_UNITS[q]})
    return pd.DataFrame(rows), results, drift


def evaluate_mocap(estimators: dict[str, object], folder: str | None,
                   objective: Objective, set_name: str = "mocap", window: float = WINDOW_S,
                   long: dict[str, dict[str, dict[str, float]]] | None = None
                   ) -> tuple[pd.DataFrame, dict[str, FitnessResult], list, dict[str, dict[str, float]]]:
    """Score each estimator on every clip and arm of the mocap set (or every session of the
    logs set): one row per clip (and "pooled") per estimator and quantity; and the heading
    drift (°/min) per clip and pooled (the clips' mean) per estimator; into ``long`` (when
    given) the per-minute and without-hold figures per clip and pooled."""
    scenarios = [spec.simulate() for spec in scenario_set(set_name, folder=folder)]
    say_missing_hold(estimators, scenarios)
    note = _short_note(scenarios, window, "sessions" if set_name == "logs" else "clip arms")
    if note:
        print(note)
    rows, results = [], {}
    drift: dict[str, dict[str, float]] = {}
    for name, est in estimators.items():
        estimates = [estimate(est, sc) for sc in scenarios]
        for sc, e in zip(scenarios, estimates):
            drift.setdefault(sc.spec.label, {})[name] = _drift([sc], [e])
        drift.setdefault("pooled", {})[name] = _drift(scenarios, estimates)
        if long is not None:
            for sc, e in zip(scenarios, estimates):
                long.setdefault(sc.spec.label, {})[name] = long_columns([sc], [e])
            long.setdefault("pooled", {})[name] = long_columns(scenarios, estimates)
        results[name] = score_estimates(scenarios, estimates, objective, "pooled", aligned=True, window=window)
        per = [(sc.spec.label, error_sums(sc.frames.angles, e, sc.geometry),
                aligned_error_sums(sc.frames.angles, e, sc.geometry, sc.frames.t, window))
               for sc, e in zip(scenarios, estimates)]
        total = sum((s for _, s, _ in per), start=ErrorSums(np.zeros(len(QUANTITIES)), np.zeros(len(QUANTITIES)), 0))
        al_total = sum((a for _, _, a in per), start=AlignedSums.zero())
        for label, sums, al in [*per, ("pooled", total, al_total)]:
            for q in ALL_QUANTITIES:
                src = al if q in ALIGNED_QUANTITIES else sums
                rows.append({"set": set_name, "regime": label, "estimator": name, "quantity": q,
                             "mae": src.value(q, "mae"), "mse": src.value(q, "mse"), "unit": ALL_UNITS[q]})
    return pd.DataFrame(rows), results, scenarios, drift

"""``evo evaluate``: every metric of configurations and baselines over named scenario sets
(SPEC §6). The "mocap" set (real motion-capture clips, :mod:`evo.mocap`) is evaluated
once, not per regime, and reported per clip and arm as well as pooled. Next to the mean
heading error it prints the heading drift, the growth of |heading error| per minute
(:mod:`evo.report.drift`, issue 13: what gyros buy). On streams that fill two minutes or more
(heldout-long) it also prints the raw end-point MAE and mean heading error in each minute
after the calibration hold, and on streams that start with a hold (the +gyro sets) the raw
figures without the hold's frames (:mod:`evo.fitness.minutes`, issue 24 item 2)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from evo.cli.common import add_force_arg, check_output, read_config, write_table
from evo.errors import ConfigError, ScenarioError
from evo.outputs import ReadFolder, clips_folder, logs_folder, logs_truths
from evo.estimator import BASELINES
from evo.fitness.fitness import Objective
from evo.fitness.aligned import WINDOW_S, check_window
from evo.fitness.scenario import REGIMES
from evo.fitness.scenarios import FAULTS, SETS, check_set, scenario_set, split_set
from evo.report.evaluation import ALL_QUANTITIES, evaluate_all, evaluate_mocap

def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate", help="score configurations and baselines on named scenario sets",
        description="Simulate the named scenario set for each regime (once), run every given configuration and "
                    "baseline on it and print all metrics: mean absolute (mae) and mean squared (mse) error of "
                    "each angle a1..a7 (rad, wrapped), of the elbow, wrist and tip positions (m), and pooled "
                    "over angles and positions; then the same end-point errors after turning the estimate about the "
                    "vertical onto the truth, and that turn (heading, deg): by one turn per stream (stream_aligned_*: "
                    "the turn accelerometers cannot observe, so the observable error), per --window seconds "
                    "(window_aligned_*) and per frame (aligned_*: forgives any heading; docs/model.md). "
                    "Both baselines are included unless --no-baselines.",
        epilog="Example: evo evaluate --config runs/handset/thesis_initial.toml --regimes slow,fast",
    )
    p.add_argument("--config", action="append", default=[], metavar="TOML",
                   help="an estimator configuration (repeat for several)")
    p.add_argument("--baseline", action="append", default=[], choices=BASELINES,
                   help="a baseline to score (repeat for both; default: both, with any --config)")
    p.add_argument("--no-baselines", action="store_true", help="score only the --config files")
    p.add_argument("--regimes", default=",".join(REGIMES), metavar="LIST",
                   help=f"comma-separated regimes (default: {','.join(REGIMES)})")
    p.add_argument("--scenarios", default="train", metavar="SET", help=f"scenario set: {', '.join(SETS)}; any but logs and train-live "
                   f"also as SET+gyro (with MotionPlus rates), and any simulated one as SET@FAULT with a real unit's fault "
                   f"({', '.join(FAULTS)}; docs/model.md \"Real units\") (default: train)")
    p.add_argument("--count", type=int, default=3, help="scenarios per regime and variant (default: 3)")
    p.add_argument("--duration", type=float, default=60.0, metavar="S", help="seconds per scenario (default: 60)")
    p.add_argument("--mocap-dir", default=None, metavar="DIR",
                   help="mocap set only: the folder of .bvh clips (default: the clips shipped in evo/data/mocap)")
    p.add_argument("--logs-dir", default=None, metavar="DIR",
                   help="logs set only: a folder of sessions registered with 'evo align --save' (docs/live.md)")
    p.add_argument("--objective", default="positions_mae",
                   help="the score line's objective, QUANTITY_STATISTIC: a raw one or an aligned one such as "
                        "stream_aligned_positions_mae, window_aligned_positions_mae, aligned_positions_mae "
                        "(= frame_aligned_positions_mae) (default: positions_mae)")
    p.add_argument("--window", type=float, default=WINDOW_S, metavar="S",
                   help=f"window of the per-window alignment, seconds; a stream shorter than it is one window "
                        f"(default: {WINDOW_S:g})")
    p.add_argument("-o", "--output", metavar="FILE", help="also write the long table (.csv, .parquet or .md)")
    add_force_arg(p, "the -o table")
    p.set_defaults(run=run)


def _regimes(text: str) -> list[str]:
    names = [r.strip() for r in text.split(",") if r.strip()]
    for r in names:
        if r not in REGIMES:
            raise ScenarioError(f"unknown regime {r!r}; known: {', '.join(REGIMES)}")
    if not names:
        raise ScenarioError("--regimes needs at least one regime")
    if len(set(names)) != len(names):
        raise ScenarioError(f"--regimes names a regime twice: {text}")
    return names


def _print_part(table: pd.DataFrame, key: str, estimators: dict[str, object],
                drift: dict[str, float] | None = None) -> None:
    part = table[table.regime == key].pivot(index="quantity", columns="estimator", values=["mae", "mse"])
    part = part.reindex(ALL_QUANTITIES).swaplevel(axis=1).sort_index(axis=1, level=0, sort_remaining=False)
    part = part[[(e, s) for e in estimators for s in ("mae", "mse")]]
    part.columns = [f"{e} {s}" for e, s in part.columns]
    print(part.to_string())
    _print_pairs(table, key, estimators, drift)


def _print_pairs(table: pd.DataFrame, key: str, estimators: dict[str, object],
                 drift: dict[str, float] | None = None) -> None:
    """Raw and heading-aligned end-point MAE side by side (one turn per stream, per window,
    per frame), the heading error and its growth per minute."""
    mae = table[table.regime == key].set_index(["estimator", "quantity"])["mae"]
    pairs = pd.DataFrame({
        "positions_mae raw": [mae[(e, "positions")] for e in estimators],
        "positions_mae aligned stream": [mae[(e, "stream_aligned_positions")] for e in estimators],
        "positions_mae aligned window": [mae[(e, "window_aligned_positions")] for e in estimators],
        "positions_mae aligned frame": [mae[(e, "aligned_positions")] for e in estimators],
        "tip_mae raw": [mae[(e, "tip")] for e in estimators],
        "tip_mae aligned stream": [mae[(e, "stream_aligned_tip")] for e in estimators],
        "heading_mae deg": [mae[(e, "heading")] for e in estimators],
        **({"heading_drift deg/min": [drift[e] for e in estimators]} if drift is not None else {}),
    }, index=pd.Index(list(estimators), name="estimator"))
    print(pairs.to_string())


def print_long(figures: dict[str, dict[str, float]], estimators: dict[str, object]) -> None:
    """The per-minute table (raw end-point MAE m, mean |heading error| deg, minute 1 from the
    hold's end) and the without-hold figures, when the set has them (nothing otherwise)."""
    cols = list(dict.fromkeys(k for e in estimators for k in figures.get(e, {})))
    minutes = sorted({int(k.split("_")[1]) for k in cols if k.startswith("minute_")})
    if minutes:
        rows = {}
        for e in estimators:
            f = figures.get(e, {})
            rows[e] = {**{f"min {k} m": f.get(f"minute_{k}_positions_mae", np.nan) for k in minutes},
                       **{f"min {k} deg": f.get(f"minute_{k}_heading_mae", np.nan) for k in minutes}}
        print("per minute after the calibration hold: raw end-point MAE (m) and mean |heading error| (deg)")
        print(pd.DataFrame.from_dict(rows, orient="index").rename_axis("estimator").to_string())
    if "no_hold_positions_mae" in cols:
        parts = ", ".join(f"{e} {figures[e]['no_hold_positions_mae']:.4f} m / {figures[e]['no_hold_heading_mae']:.1f} deg"
                          for e in estimators if "no_hold_positions_mae" in figures.get(e, {}))
        print(f"without the calibration hold (raw end-point MAE / mean heading error): {parts}")


def run_mocap(args: argparse.Namespace, estimators: dict[str, object], objective: Objective, out) -> int:
    set_name = args.scenarios
    folder = args.logs_dir if set_name == "logs" else args.mocap_dir
    long: dict[str, dict[str, dict[str, float]]] = {}
    table, results, scenarios, drift = evaluate_mocap(estimators, folder, objective, set_name, args.window, long)
    with pd.option_context("display.float_format", "{:.4f}".format, "display.width", 200,
                           "display.max_columns", 100):
        for sc in scenarios:
            label = sc.spec.label
            print(f"\n== {set_name} / {label}: {len(sc)} frames, {sc.frames.t[-1]:.2f} s ==")
            _print_part(table, label, estimators, drift[label])
            scores = ", ".join(f"{e} {results[e].scenarios[label]:.4f}" for e in estimators)
            print(f"{objective.name}: {scores}")
            print_long(long.get(label, {}), estimators)
        frames = sum(len(sc) for sc in scenarios)
        print(f"\n== {set_name} / pooled: {len(scenarios)} {'sessions' if set_name == 'logs' else 'clip arms'}, {frames} frames ==")
        _print_part(table, "pooled", estimators, drift["pooled"])
        print(f"{objective.name}: " + ", ".join(f"{e} {results[e].score:.4f}" for e in estimators))
        print_long(long.get("pooled", {}), estimators)
    if out:
        write_table(table.set_index(["set", "regime", "estimator", "quantity"]), out)
        print(f"\nwrote {len(table)} rows to {out}")
    return 0


def _read_folders(args: argparse.Namespace) -> tuple[tuple[ReadFolder, ...], tuple[str, ...]]:
    """The folders the scenario set reads (a logs or mocap folder) and the truth files its
    sessions name: none of them takes the -o table."""
    folders: list[ReadFolder] = []
    truths: list[str] = []
    if args.logs_dir is not None:
        folders.append(logs_folder(args.logs_dir))
        truths += logs_truths(args.logs_dir)
    if args.mocap_dir is not None or split_set(args.scenarios)[0] == "mocap":
        from evo.mocap.scenario import shipped_dir

        folders.append(clips_folder(args.mocap_dir or shipped_dir()))
    return tuple(folders), tuple(truths)


def run(args: argparse.Namespace) -> int:
    check_set(args.scenarios)
    if args.mocap_dir is not None and split_set(args.scenarios)[0] != "mocap":
        raise ScenarioError("--mocap-dir applies only to --scenarios mocap")
    if args.logs_dir is not None and args.scenarios != "logs":
        raise ScenarioError("--logs-dir applies only to --scenarios logs")
    folders, truths = _read_folders(args)
    out = check_output(args.output, (".csv", ".parquet", ".md"), inputs=(*args.config, *truths), folders=folders,
                       force=args.force)
    regimes = _regimes(args.regimes)
    objective = Objective.parse(args.objective)
    try:
        check_window(args.window)
    except ConfigError as e:
        raise ConfigError(f"--window: {e}") from None
    estimators: dict[str, object] = {}
    for path in args.config:
        # a config is labelled by its file: its stem, or its whole name when the stem is a baseline's
        name = Path(path).name if Path(path).stem in BASELINES else Path(path).stem
        while name in estimators:
            name += "'"
        estimators[name] = read_config(path)
    baselines = args.baseline or ([] if args.no_baselines else list(BASELINES))
    for b in dict.fromkeys(baselines):
        name = b
        while name in estimators:  # a config file may be called zeros.toml
            name += "'"
        estimators[name] = b
    if not estimators:
        raise ScenarioError("nothing to evaluate: give --config and/or --baseline")
    if split_set(args.scenarios)[0] in ("mocap", "logs"):  # mocap+gyro too: its clips, not per regime
        return run_mocap(args, estimators, objective, out)
    long: dict[str, dict[str, dict[str, float]]] = {}
    table, results, drift = evaluate_all(estimators, args.scenarios, regimes, args.count, args.duration, objective,
                                         args.window, long)
    with pd.option_context("display.float_format", "{:.4f}".format, "display.width", 200,
                           "display.max_columns", 100):
        for regime in regimes:
            specs = scenario_set(args.scenarios, regime, count=args.count, duration=args.duration)
            # heldout-long's streams have their own length (--duration does not apply)
            print(f"\n== {args.scenarios} / {regime}: {len(specs)} scenarios of {specs[0].duration:g} s ==")
            _print_part(table, regime, estimators, drift[regime])
            scores = ", ".join(f"{e} {results[regime][e].score:.4f}" for e in estimators)
            print(f"{objective.name}: {scores}")
            print_long(long.get(regime, {}), estimators)
    if out:
        write_table(table.set_index(["set", "regime", "estimator", "quantity"]), out)
        print(f"\nwrote {len(table)} rows to {out}")
    return 0

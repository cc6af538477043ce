"""``evo compare``: configurations, evolved runs, hand-set configurations and baselines side
by side on every regime of named scenario sets, with figures and the hypotheses report
(thesis: "Experimental results", Appendix A and B; SPEC §6)."""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import tempfile
import shlex
import sys
from pathlib import Path

from evo import __version__
from evo.fitness.scenarios import split_set
from evo.errors import ScenarioError
from evo.atomic import atomic_write_text
from evo.outputs import configs_folder, logs_folder, logs_truths, output_folder, run_folder
from evo.fitness.scenario import REGIMES
from evo.report import figures as fig
from evo.fitness.aligned import KINDS, WINDOW_S
from evo.report.compare import CompareSettings, Comparison, compare, raw_aligned_pivot, score_pivot
from evo.report.contenders import gather
from evo.report.hypotheses import all_verdicts
from evo.report.gyros import drift_pivot, unavailable_lines
from evo.report.markdown import DRIFT_FIGURE, report_markdown, table_markdown, tidy_columns


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compare", help="compare configurations, evolved runs, hand-set configs and baselines; write a report",
        description="Score every contender on every regime of the chosen scenario sets (each set simulated once) "
                    "and on the fixed-T sweep, then write OUTDIR/compare.csv and compare.md (every metric), "
                    "sweep.csv, the figures (fitness over generations of each run, error against movement time, "
                    "angle error histograms, end-point error distributions) and report.md with the thesis's "
                    "hypotheses H1-H3 and S1-S3 decided from the numbers. With a set and its +gyro twin (heldout,heldout+gyro) the "
                    "report has a Gyros section (each contender without and with gyros side by side); heading_drift.png "
                    "draws the heading error over time. A contender that cannot run on a set (a gyro config on a set "
                    "without gyros) shows n/a there, with the reason. The two baselines (zeros, gravity) and "
                    "every hand-set configuration (--handset folder) are always included.",
        epilog="Example: evo compare runs/slow-1 runs/all-1 --regimes fast,medium,slow,all -o runs/compare. "
               "With gyros (issue 13): evo compare runs/slow-1 --scenarios heldout,heldout+gyro,mocap,mocap+gyro "
               "-o runs/compare",
    )
    p.add_argument("contenders", nargs="*", metavar="CONFIG_OR_RUN",
                   help="an estimator config (.toml) or a run folder of 'evo evolve' (with best.toml)")
    p.add_argument("--scenarios", default="heldout", metavar="SETS",
                   help="comma-separated scenario sets, e.g. heldout,train (default: heldout)")
    p.add_argument("--regimes", default=",".join(REGIMES), metavar="LIST",
                   help=f"comma-separated regimes (default: {','.join(REGIMES)})")
    p.add_argument("--count", type=int, default=3, help="scenarios per regime and variant, and per T (default: 3)")
    p.add_argument("--duration", type=float, default=60.0, metavar="S", help="seconds per scenario (default: 60)")
    p.add_argument("--dt", type=float, default=0.03, metavar="S", help="frame interval in seconds (default: 0.03)")
    p.add_argument("--objective", default="positions_mae",
                   help="the score's objective, QUANTITY_STATISTIC, raw or heading-aligned (e.g. "
                        "stream_aligned_positions_mae; docs/model.md) (default: positions_mae)")
    p.add_argument("--aggregate", default="mean", choices=("mean", "worst", "pooled"),
                   help="how group scores combine (default: mean)")
    p.add_argument("--sweep-count", type=int, default=None, metavar="N",
                   help="scenarios per movement time in the sweep (default: --count)")
    p.add_argument("--no-sweep", action="store_true", help="skip the fixed-T sweep (no error-against-T figure; H1 not tested)")
    p.add_argument("--distribution", default=None, metavar="SET/REGIME",
                   help="where the error distribution figures are drawn (default: the first set, regime all)")
    p.add_argument("--drift", default=None, metavar="SET",
                   help="the set of the heading-drift figure, its first scenario per regime "
                        "(default: the first +gyro set compared, else the first set)")
    p.add_argument("--handset", default="runs/handset", metavar="DIR",
                   help="folder of hand-set configurations, all included (default: runs/handset; "
                        "evo.estimator.climber.handset's when the folder has none)")
    p.add_argument("--logs-dir", default=None, metavar="DIR",
                   help="the folder of registered sessions for the 'logs' set (evo align --save; docs/live.md)")
    p.add_argument("--n-jobs", type=int, default=2, metavar="N", help="parallel workers (default: 2)")
    p.add_argument("-o", "--output", default="runs/compare", metavar="OUTDIR",
                   help="output folder (default: runs/compare)")
    p.add_argument("--force", action="store_true",
                   help="replace the report an earlier compare wrote to OUTDIR (default: refuse)")
    p.set_defaults(run=run)


def _names(text: str, what: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(x.strip() for x in text.split(",") if x.strip()))
    if not names:
        raise ScenarioError(f"--{what} needs at least one name")
    return names


def settings_from_args(args: argparse.Namespace) -> CompareSettings:
    distribution = None
    if args.distribution:
        s, sep, r = args.distribution.partition("/")
        if not sep:
            raise ScenarioError(f"--distribution must look like SET/REGIME (e.g. heldout/all), got {args.distribution!r}")
        distribution = (s, r)
    if args.count < 1 or (args.sweep_count is not None and args.sweep_count < 1):
        raise ScenarioError("--count and --sweep-count must be at least 1")
    return CompareSettings(sets=_names(args.scenarios, "scenarios"), regimes=_names(args.regimes, "regimes"),
                           count=args.count, duration=args.duration, dt=args.dt, objective=args.objective,
                           aggregate=args.aggregate, sweep=not args.no_sweep, sweep_count=args.sweep_count,
                           distribution=distribution, n_jobs=args.n_jobs, logs_dir=args.logs_dir,
                           drift=args.drift)


def command_line(args: argparse.Namespace, s: CompareSettings) -> str:
    """The command with every option resolved (what reproduces the report)."""
    parts = ["evo", "compare", *args.contenders, "--scenarios", ",".join(s.sets), "--regimes", ",".join(s.regimes),
             "--count", str(s.count), "--duration", f"{s.duration:g}", "--dt", f"{s.dt:g}",
             "--objective", s.objective, "--aggregate", s.aggregate, "--handset", args.handset,
             "--n-jobs", str(s.n_jobs), "-o", args.output]
    if not s.sweep:
        parts.append("--no-sweep")
    elif s.sweep_count:
        parts += ["--sweep-count", str(s.sweep_count)]
    if s.distribution:
        parts += ["--distribution", "/".join(s.distribution)]
    if s.logs_dir:
        parts += ["--logs-dir", s.logs_dir]
    if s.drift:
        parts += ["--drift", s.drift]
    return shlex.join(parts)


def drift_figure(c: Comparison, out: Path) -> tuple[str, str] | None:
    """The heading error over time on the drift set's first scenario per regime (issue 13);
    (caption, file name), or None when nothing could be drawn."""
    set_name = c.settings.drift_set
    names = fig.drift_names(c.table, set_name)
    kinds = dict(zip(c.table["contender"], c.table["kind"]))
    panels = {f"{set_name}/{r}, scenario {c.trace_labels.get((s, r), '?')}": {n: per[n] for n in names if n in per}
              for (s, r), per in c.traces.items() if s == set_name}
    panels = {k: v for k, v in panels.items() if v}
    if not panels:
        return None
    fig.plot_heading_drift(panels, kinds, f"Heading error against time ({set_name}, first scenario per regime)",
                           out / DRIFT_FIGURE)
    return f"Heading error against time, {set_name} (drift; growth per minute in the legend)", DRIFT_FIGURE


def write_figures(c: Comparison, out: Path) -> dict[str, str]:
    """Every figure of a comparison into ``out``; caption -> file name."""
    written: dict[str, str] = {}
    for k in c.contenders:
        history = fig.read_history(k.history) if k.history is not None else None
        if history is not None and len(history):  # a run that has not finished a generation has no curve
            name = f"fitness_{k.name}.png"
            fig.plot_history(history, k.name, k.objective or c.settings.objective, out / name)
            written[f"Fitness over generations: {k.name}"] = name
    if c.sweep is not None:
        fig.plot_error_vs_t(c.sweep, out / "error_vs_T.png")
        written["Error against movement time (thesis Appendix A)"] = "error_vs_T.png"
    key = c.distribution_key
    where = f"{key[0]}/{key[1]}"
    picked = fig.pick_for_distributions(c.table, key)
    errors = {n: c.errors[n] for n in picked if n in c.errors}
    kinds = dict(zip(c.table["contender"], c.table["kind"]))
    if errors:
        fig.plot_angle_histograms(errors, kinds, where, out / "angle_errors.png")
        fig.plot_end_cdfs(errors, kinds, where, out / "end_point_cdf.png")
        written[f"Angle error distributions, {where} (thesis Appendix B)"] = "angle_errors.png"
        written[f"Cumulative end-point error distributions, {where} (thesis Appendix B)"] = "end_point_cdf.png"
    drift = drift_figure(c, out)
    if drift:
        written[drift[0]] = drift[1]
    from evo.report.config_plot import compare_figures  # per regime: configuration plot and stills (issue 10)
    written.update(compare_figures(c, out))
    return written


#: What compare writes into OUTDIR besides its figures: one of them there is an earlier report.
REPORT_FILES: tuple[str, ...] = ("report.md", "compare.csv", "compare.md", "sweep.csv")


def _check_out(args: argparse.Namespace) -> Path:
    """OUTDIR by the output policy (evo/outputs.py), before any scoring: not a folder read
    (a contender run, the hand-set or logs folder) nor holding an input; an earlier report
    only with --force."""
    runs = [c for c in args.contenders if Path(c).is_dir()]
    folders = [run_folder(c) for c in runs] + [configs_folder(args.handset)]
    if args.logs_dir:
        folders.append(logs_folder(args.logs_dir))
    inputs = [*args.contenders, *(logs_truths(args.logs_dir) if args.logs_dir else ())]
    return output_folder(args.output, inputs=inputs, folders=folders, writes=REPORT_FILES, kinds=(".png",),
                         force=args.force)


def run(args: argparse.Namespace) -> int:
    settings = settings_from_args(args)
    out = _check_out(args)
    contenders = gather(args.contenders, Path(args.handset))
    for k in contenders:  # a damaged history is refused before hours of scoring, not after
        if k.history is not None:
            fig.read_history(k.history)
    log = lambda msg: print(f"evo compare: {msg}", file=sys.stderr)  # noqa: E731
    c = compare(contenders, settings, log=log)
    out.mkdir(parents=True, exist_ok=True)
    # Everything is written into a temporary folder first and moved into place only when all
    # of it exists, so a failure (a figure, a full disk) leaves the previous report whole.
    with tempfile.TemporaryDirectory(prefix=".compare-", dir=out) as tmp_name:
        tmp = Path(tmp_name)
        table = c.table[tidy_columns(c.table)]
        atomic_write_text(tmp / "compare.csv", table.to_csv(index=False))
        atomic_write_text(tmp / "compare.md", table_markdown(table))
        if c.sweep is not None:
            atomic_write_text(tmp / "sweep.csv",
                              c.sweep[["T", *tidy_columns(c.sweep.drop(columns="T"))]].to_csv(index=False))
        figures = write_figures(c, tmp)
        date = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
        atomic_write_text(tmp / "report.md", report_markdown(c, figures, command_line(args, settings), date,
                                                            __version__))
        for f in sorted(tmp.iterdir(), key=lambda p: p.name == "report.md"):  # the report last
            os.replace(f, out / f.name)
    print(score_pivot(c.table).to_string(float_format="{:.4f}".format))
    print(f"\nend-point MAE, raw and heading-aligned by one turn per stream, per {WINDOW_S:g}-s window "
          "and per frame (m):")
    print(raw_aligned_pivot(c.table, kinds=KINDS).to_string(float_format="{:.4f}".format))
    if any(split_set(s)[1] for s in c.table["set"].unique()):
        # without gyros the heading is unobservable and its drift is noise: the report still has it
        print("\nheading drift: growth of |heading error| per minute (deg/min; mean over the scenarios):")
        print(drift_pivot(c.table).to_string(float_format="{:+.1f}".format))
    for line in unavailable_lines(c.unavailable, quote=""):
        print(f"n/a: {line}")
    for v in all_verdicts(c.table, c.sweep):
        print(f"{v.key}: {v.verdict}")
    print(f"wrote {out / 'report.md'}, compare.csv, compare.md"
          + (", sweep.csv" if c.sweep is not None else "") + f" and {len(figures)} figure(s) to {out}")
    return 0

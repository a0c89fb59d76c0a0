"""Paired comparison of methods on the same missions (sweep JSONL or crh-result/1 files)."""

from __future__ import annotations

import argparse
from pathlib import Path

from crh_opt.cli.common import emit, seed_value
from crh_opt.render.compare import FORMATS, plot, render
from crh_opt.workflow.compare import AXES, GROUP_AXIS
from crh_opt.workflow.runs import load_runs, parse_where
from crh_opt.workflow.stats import BOOTSTRAP_METHODS, CompareError


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``compare`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("inputs", nargs="+", metavar="FILE",
                        help="sweep JSONL file(s) (crh-opt sweep --out) and/or crh-result/1 "
                        "files (crh-opt simulate --json --out)")
    parser.add_argument("--by", default="auto", metavar="AXIS[,AXIS...]",
                        help=f"axes that make a method ({', '.join(AXES)}); default auto: the "
                        f"axes that vary in the input; {GROUP_AXIS} names the grouping (one "
                        "comparison per family or scenario set, the default)")
    parser.add_argument("--pool", action="store_true",
                        help="compare all missions in one table instead of one per family or "
                        "scenario set")
    parser.add_argument("--baseline", default=None, metavar="NAME",
                        help="method every other one is compared with (default: the first); "
                        "a baseline policy is named by its spec, e.g. routing or "
                        "routing:grouping=search")
    parser.add_argument("--metric", default="reward",
                        help="figure compared (default reward; any numeric sweep-row field, "
                        "e.g. completion_time, reward_ratio)")
    parser.add_argument("--better", choices=("higher", "lower"), default=None,
                        help="which way wins (default: lower for times, reversals and "
                        "distances, else higher)")
    parser.add_argument("--tolerance", type=float, default=1e-9, metavar="EPS",
                        help="absolute differences up to EPS are ties (default 1e-9)")
    parser.add_argument("--confidence", type=float, default=0.95,
                        help="confidence level of the bootstrap interval (default 0.95)")
    parser.add_argument("--resamples", type=int, default=9999, metavar="N",
                        help="bootstrap resamples (default 9999)")
    parser.add_argument("--ci-method", choices=BOOTSTRAP_METHODS, default="BCa",
                        help="bootstrap interval (default BCa)")
    parser.add_argument("--bootstrap-min-n", type=int, default=10, metavar="N",
                        help="fewest pairs that get a bootstrap interval; fewer get the "
                        "Student t interval (default 10)")
    parser.add_argument("--seed", type=seed_value, default=0, metavar="N",
                        help="seed of the bootstrap resamples, an integer >= 0; each method "
                        "and metric gets its own stream from it (default 0)")
    parser.add_argument("--where", action="append", default=[], metavar="KEY=VALUE",
                        help="keep only runs whose field KEY is VALUE (repeatable; one key "
                        "given twice keeps either value)")
    parser.add_argument("--format", choices=FORMATS, default="markdown",
                        help="output format (default markdown)")
    parser.add_argument("--decimals", type=int, default=None, metavar="N",
                        help="digits after the point in Markdown (default 4) and LaTeX "
                        "(default 2); CSV and JSON keep full precision")
    parser.add_argument("--full", action="store_true",
                        help="LaTeX: every column (default: method, n, mean difference, CI, "
                        "W/T/L, Holm p, rank-biserial r)")
    parser.add_argument("--label", default=None, metavar="TEXT",
                        help="LaTeX \\label template; {metric} and {group} are replaced "
                        "(default tab:compare-{metric}-{group})")
    parser.add_argument("--out", default=None, metavar="FILE",
                        help="write the output here (default stdout)")
    parser.add_argument("--plot", default=None, metavar="FILE.png",
                        help="also draw the pairs (PNG)")
    parser.add_argument("--plot-kind", choices=("scatter", "difference"), default="scatter",
                        help="scatter: method against baseline per mission, with y = x; "
                        "difference: method minus baseline per mission (default scatter)")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt compare``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from crh_opt.fileio import check_writable
    from crh_opt.render.compare import TableStyle
    from crh_opt.workflow.compare import compare
    from crh_opt.workflow.stats import StatsOptions

    style = TableStyle(decimals=args.decimals, full=args.full, label=args.label)
    if args.out is not None:
        check_writable(args.out, "--out")
    if args.plot is not None:
        if Path(args.plot).suffix.lower() != ".png":
            raise CompareError(f"--plot {args.plot}: expected a .png file name")
        check_writable(args.plot, "--plot")
    by = None if args.by.strip() == "auto" else [a.strip() for a in args.by.split(",")
                                                  if a.strip()]
    runs = load_runs(args.inputs, args.metric, parse_where(args.where))
    better = None if args.better is None else args.better == "higher"
    options = StatsOptions(tolerance=args.tolerance, confidence=args.confidence,
                           n_resamples=args.resamples, ci_method=args.ci_method,
                           bootstrap_min_n=args.bootstrap_min_n)
    result = compare(runs, metric=args.metric, by=by, baseline=args.baseline,
                     higher_is_better=better, options=options, seed=args.seed,
                     pool=args.pool)
    text = render(result, args.format, args.inputs, style)
    emit(text, args.out)
    if args.plot is not None:
        plot(result, args.plot, args.plot_kind)
    if args.out is not None:
        methods = sum(len(c.pairs) for c in result)
        print(f"compare: {len(result)} group(s), {methods} method comparison(s) against "
              f"{result[0].baseline!r} written to {args.out}")
    return 0

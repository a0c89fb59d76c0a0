"""Run a resumable sweep (families x solvers x formulations x policies x seeds) into JSONL."""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Collection

from crh_opt.errors import OptionError
from crh_opt.plugins import BOUNDS, SOLVERS, policy_names, unknown


def parse_seeds(text: str) -> list[int]:
    """Parse ``A:B`` (A to B-1) or ``a,b,c`` into seeds.

    Parameters
    ----------
    text : str
        The ``--seeds`` value.

    Returns
    -------
    list of int
        The seeds.
    """
    try:
        if ":" in text:
            lo, hi = text.split(":", 1)
            seeds = list(range(int(lo), int(hi)))
        else:
            seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise OptionError(f"--seeds {text!r}: expected A:B or a,b,c") from None
    if not seeds:
        raise OptionError(f"--seeds {text!r}: no seeds")
    return seeds


def _names(values: list[str], registry: Collection[str], what: str) -> list[str]:
    names = [n for v in values for n in v.split(",") if n]
    for n in names:
        if n not in registry:
            raise OptionError(unknown(what, n, list(registry)))
    return names


def _formulations(values: list[str]) -> list[str]:
    from crh_opt.formulations import get_formulation

    # Separated by ';' or repeated flags, since overrides use ',' (turn-cost:turn_weight=3).
    names = [n for v in values for n in (v.split(";") if ":" in v else v.split(",")) if n]
    for n in names:
        get_formulation(n)
    return names


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``sweep`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--family", action="append", required=True,
                        help="scenario family (repeatable or comma-separated; crh_opt.families)")
    parser.add_argument("--seeds", default="0:10", help="A:B or a,b,c (default 0:10)")
    parser.add_argument("--solver", action="append", default=[],
                        help="solver(s); default: each formulation's own (grid; rollout for team)")
    parser.add_argument("--solver-opt", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--formulation", action="append", default=[],
                        help="formulation(s), default paper")
    parser.add_argument("--policy", action="append", default=[],
                        help="crh and/or a baseline policy (crh-opt list)")
    parser.add_argument("--bound", default=None, help="bound method computed per mission")
    parser.add_argument("--out", required=True, help="JSONL file (resumed if it exists)")
    parser.add_argument("--workers", type=int, default=2, help="local processes (0: in process)")
    parser.add_argument("--scheduler", default=None, help="address of a dask.distributed scheduler")
    parser.add_argument("--report", default=None, metavar="PREFIX",
                        help="write PREFIX.md/.json/.png summarising the sweep file")
    parser.add_argument("--title", default="Sweep summary", help="report title")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt sweep``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from crh_opt.families import FAMILIES, FAMILY_ALIASES
    from crh_opt.fileio import check_writable
    from crh_opt.options import parse_pairs
    from crh_opt.solving import solver_description
    from crh_opt.sweep import expand, read_rows, run_sweep
    from crh_opt.sweep_report import write_report

    check_writable(args.out, "--out")
    if args.report:
        check_writable(args.report + ".md", "--report")
    if args.workers < 0:
        raise OptionError("--workers must be >= 0")
    solvers = _names(args.solver, SOLVERS, "solver") or [""]
    options = parse_pairs(args.solver_opt)
    for s in solvers:
        if s:
            solver_description(s, options)  # validate options before any work
    tasks = expand(
        families=_names(args.family, [*FAMILIES, *FAMILY_ALIASES], "family"),
        seeds=parse_seeds(args.seeds),
        solvers=solvers,
        formulations=_formulations(args.formulation or ["paper"]),
        policies=_names(args.policy or ["crh"], policy_names(), "policy"),
        solver_options=options,
        bound=args.bound,
    )
    if args.bound:
        BOUNDS.lookup(args.bound)
    stats = run_sweep(tasks, args.out, workers=args.workers, scheduler=args.scheduler,
                      progress=not args.no_progress)
    line = (f"sweep: {stats.total} tasks, {stats.skipped} already in {args.out}, ran {stats.ran} "
            f"in {stats.elapsed_s:.1f} s ({stats.throughput:.2f} missions/s)")
    print(line)
    if args.report:
        command = "crh-opt sweep " + " ".join(shlex.quote(a) for a in sys.argv[2:])
        write_report(read_rows(args.out), args.report, args.title, command,
                     extra=[f"Throughput of the run that completed this file: {line}."])
    return 0

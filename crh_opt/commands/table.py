"""Table I: reward bound versus CRH reward and time, one row per scenario (MD, LaTeX, CSV, JSON)."""

from __future__ import annotations

import argparse
import shlex
import sys

from crh_opt.commands.common import formulation_name, solver_options


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``table`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    from crh_opt.plugins import FORMULATIONS, SOLVERS

    parser.add_argument("scenarios", nargs="+", metavar="SCENARIO")
    parser.add_argument("--solver", default=None, choices=list(SOLVERS),
                        help="P_k solver (default: the formulation's own)")
    parser.add_argument("--solver-opt", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--formulation", default=None, type=formulation_name,
                        help=f"formulation ({', '.join(FORMULATIONS)}), optional :KEY=VALUE,...")
    parser.add_argument("--bound", default="exhaustive", help="bound method (default exhaustive)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="reports", help="output directory (default reports)")
    parser.add_argument("--stem", default="table1", help="file name stem (default table1)")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt table``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from pathlib import Path

    from crh_opt.errors import OptionError
    from crh_opt.fileio import check_writable
    from crh_opt.plugins import BOUNDS
    from crh_opt.scenario import load_scenario
    from crh_opt.solving import solver_description
    from crh_opt.table import markdown, table_row, write_table

    BOUNDS.lookup(args.bound)
    if not Path(args.out).is_dir():
        raise OptionError(f"--out {args.out}: no such directory")
    check_writable(Path(args.out) / f"{args.stem}.md", "--out")
    opts = solver_options(args)
    if args.solver is not None:
        solver_description(args.solver, opts)
    scenarios = [load_scenario(p) for p in args.scenarios]  # all validated before any work
    rows = [table_row(sc, args.solver, opts, args.formulation, args.bound, args.seed)
            for sc in scenarios]
    command = "crh-opt table " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    write_table(rows, args.out, command, args.stem)
    sys.stdout.write(markdown(rows, command))
    return 0

"""Table I: reward bound versus CRH reward and time, one row per scenario (MD, LaTeX, CSV, JSON).

A progress bar over the missions (scenarios x formulations) goes to stderr when it is a terminal
(not with ``--no-progress``). On Ctrl-C the rows finished so far are written, marked
interrupted, and the command exits 130.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from crh_opt.cli.common import (
    add_progress,
    formulation_name,
    seed_value,
    solver_name,
    solver_options,
)


def formulation_list(text: str) -> list[str]:
    """Validate a ``--formulation`` value that may name several formulations (argparse type).

    Parameters
    ----------
    text : str
        ``NAME``, ``A,B`` or, when a name carries overrides (``:``), ``A:K=V,K2=V2;B``.

    Returns
    -------
    list of str
        The formulations, each valid.
    """
    # As sweep's: ';' separates once overrides (which use ',') appear.
    return [formulation_name(n.strip())
            for n in (text.split(";") if ":" in text else text.split(",")) if n.strip()]


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``table`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    from crh_opt.crh.formulations import FORMULATIONS

    parser.add_argument("scenarios", nargs="+", metavar="SCENARIO")
    parser.add_argument("--solver", default=None, type=solver_name,
                        metavar="NAME[:KEY=VALUE,...]",
                        help="P_k solver, with optional options such as grid:resolution=24 "
                        "(default: the formulation's own)")
    parser.add_argument("--solver-opt", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--formulation", action="extend", default=[], type=formulation_list,
                        metavar="NAME[:KEY=VALUE,...]",
                        help=f"formulation ({', '.join(FORMULATIONS)}), optional :KEY=VALUE,...; "
                        "repeatable or separated by ',' (';' once overrides appear): one column "
                        "group per formulation (default: each scenario's own)")
    parser.add_argument("--bound", default="tightest",
                        help="bound method (default tightest: the exhaustive search where it "
                        "answers, else the least of the other step-model bounds)")
    parser.add_argument("--seed", type=seed_value, default=0, metavar="N",
                        help="the runs' seed, an integer >= 0 (default 0)")
    parser.add_argument("--out", default="reports",
                        help="output directory, created if missing (default reports)")
    parser.add_argument("--stem", default="table1", help="file name stem (default table1)")
    add_progress(parser)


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

    from crh_opt.cli.common import (
        interrupted,
        is_interrupt,
        progress_bar,
        show_progress,
    )
    from crh_opt.crh.solving import solver_spec
    from crh_opt.errors import OptionError
    from crh_opt.fileio import check_writable
    from crh_opt.model import load_scenario
    from crh_opt.render.tables import markdown, write_table
    from crh_opt.workflow.bounding import BOUNDS
    from crh_opt.workflow.table import interrupted_note, multi_row, table_row

    if args.bound != "tightest":
        BOUNDS.lookup(args.bound)
    formulations = list(args.formulation)
    twice = sorted({f for f in formulations if formulations.count(f) > 1})
    if twice:
        raise OptionError(f"--formulation {twice[0]}: given more than once")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {args.out}: exists and is not a directory")
    opts = solver_options(args)
    if args.solver is not None:
        solver_spec(args.solver, opts)
    scenarios = [load_scenario(p) for p in args.scenarios]  # all validated before any work
    out.mkdir(parents=True, exist_ok=True)
    check_writable(out / f"{args.stem}.md", "--out")
    rows: list[dict[str, Any]] = []
    stopped = False
    bar = progress_bar(show_progress(args), total=len(scenarios) * max(1, len(formulations)),
                       unit="mission")
    try:
        for sc in scenarios:
            bar.set_postfix_str(sc.name, refresh=False)
            if len(formulations) > 1:
                rows.append(multi_row(sc, formulations, args.solver, opts, args.bound,
                                      args.seed, on_run=lambda _f: bar.update()))
            else:
                formulation = formulations[0] if formulations else None
                rows.append(table_row(sc, args.solver, opts, formulation, args.bound,
                                      args.seed))
                bar.update()
    except (KeyboardInterrupt, SystemError) as exc:
        if not is_interrupt(exc):
            raise
        stopped = True
    finally:
        bar.close()
    if stopped and not rows:
        return interrupted(f"no scenario was done; nothing written to {out}")
    command = "crh-opt table " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    write_table(rows, args.out, command, args.stem, interrupted=stopped, planned=len(scenarios))
    note = interrupted_note(len(rows), len(scenarios)) if stopped else None
    sys.stdout.write(markdown(rows, command, note))
    if stopped:
        return interrupted(f"wrote the {len(rows)} of {len(scenarios)} table rows done so far "
                           f"to {out / args.stem}.{{md,tex,csv,json,png}}")
    return 0

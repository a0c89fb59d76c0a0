"""Run a resumable sweep (families or scenario files x solvers, formulations, policies, seeds)."""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Callable
from typing import Any

from crh_opt.errors import OptionError
from crh_opt.options import split_specs
from crh_opt.workflow.bounding import BOUNDS

FAMILY_SEEDS = "0:10"
SCENARIO_SEEDS = "0"


def parse_seeds(text: str) -> list[int]:
    """Parse ``A:B`` (A to B-1) or ``a,b,c`` into seeds.

    Every seed is validated as ``--seed`` is (`crh_opt.cli.common.seed_value`: an
    integer >= 0, what ``numpy.random.default_rng`` accepts); ``A:B`` needs A < B, and a seed
    listed twice counts once.

    Parameters
    ----------
    text : str
        The ``--seeds`` value.

    Returns
    -------
    list of int
        The seeds, in the order given.

    Raises
    ------
    OptionError
        One line naming the value and the problem.
    """
    from crh_opt.cli.common import seed_value

    try:
        if ":" in text:
            lo, hi = (seed_value(part) for part in text.split(":", 1))
            if hi <= lo:
                raise OptionError(f"--seeds {text!r}: A:B runs seeds A to B-1, so B must be "
                                  "greater than A")
            seeds = list(range(lo, hi))
        else:
            seeds = [seed_value(s) for s in text.split(",") if s.strip()]
    except argparse.ArgumentTypeError as exc:
        raise OptionError(f"--seeds {text!r}: {exc} (seeds are A:B or a,b,c)") from None
    if not seeds:
        raise OptionError(f"--seeds {text!r}: no seeds (seeds are A:B or a,b,c)")
    return list(dict.fromkeys(seeds))


def _family_values(values: list[str]) -> list[str]:
    # As for every spec list (`split_specs`): m4n16:targets=20,mission_time=300,m2n4.
    return list(dict.fromkeys(n for v in values for n in split_specs(v)))


def _specs(values: list[str], check: Callable[[str], object]) -> list[str]:
    """``NAME`` or ``NAME:key=value,...`` specs, each checked by ``check``.

    Repeated flags or a list: ';' between specs with options, since their options use ','.
    """
    names = [n for v in values for n in split_specs(v)]
    for n in names:
        check(n)
    return names


def _formulations(values: list[str]) -> list[str]:
    from crh_opt.crh.formulations import get_formulation

    # turn-cost:turn_weight=3,action_fraction=0.25,paper: `split_specs`.
    names = [n for v in values for n in split_specs(v)]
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
    parser.add_argument("--family", action="append", default=[],
                        metavar="NAME|NAME:KEY=VALUE,...|FILE.toml",
                        help="scenario family, repeatable or comma-separated (';' between "
                        "families with overrides): a registered one (crh-opt list), one with "
                        "parameters overridden (m4n16:targets=20,mission_time=300) or a TOML file "
                        "of Family parameters")
    parser.add_argument("--scenarios", action="extend", nargs="+", default=[], metavar="FILE",
                        help="scenario files (.json or .toml) to sweep, with or instead of "
                        "--family; a quoted glob ('missions/*.json') is expanded here")
    parser.add_argument("--seeds", default=None,
                        help=f"A:B (A to B-1) or a,b,c, integers >= 0 (default {FAMILY_SEEDS} for "
                        f"families, {SCENARIO_SEEDS} for scenario files, where a seed only seeds "
                        "the solver's or policy's random generator)")
    parser.add_argument("--solver", action="append", default=[],
                        metavar="NAME[:KEY=VALUE,...]",
                        help="solver(s), repeatable or comma-separated (grid:resolution=24,"
                        "refine=2,ipopt); default: each formulation's own (grid; rollout for "
                        "team)")
    parser.add_argument("--solver-opt", action="append", default=[], metavar="KEY=VALUE",
                        help="an option of every solver of the sweep (per-solver options: "
                        "--solver NAME:KEY=VALUE)")
    parser.add_argument("--formulation", action="append", default=[],
                        help="formulation(s); default: each scenario file's own, recommended for "
                        "a family")
    parser.add_argument("--policy", action="append", default=[],
                        metavar="NAME[:KEY=VALUE,...]",
                        help="crh and/or baseline policies (crh-opt list), with optional "
                        "options (routing:grouping=search)")
    parser.add_argument("--bound", default=None, help="bound method computed per mission")
    parser.add_argument("--out", required=True, help="JSONL file (resumed if it exists)")
    parser.add_argument("--workers", type=int, default=2, help="local processes (0: in process)")
    parser.add_argument("--scheduler", default=None, help="address of a dask.distributed scheduler")
    parser.add_argument("--report", default=None, metavar="PREFIX",
                        help="write PREFIX.md/.json/.png summarising the sweep file")
    parser.add_argument("--title", default="Sweep summary", help="report title")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar (it is drawn only when stderr is a terminal)")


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
    from crh_opt.cli.common import check_policy, show_progress
    from crh_opt.crh.solving import solver_spec
    from crh_opt.fileio import check_writable
    from crh_opt.options import parse_pairs
    from crh_opt.render.sweep_report import write_report
    from crh_opt.workflow.families import resolve_family
    from crh_opt.workflow.sweep import changed_sources, read_rows, run_sweep
    from crh_opt.workflow.tasks import ScenarioFile, expand, scenario_paths

    check_writable(args.out, "--out")
    if args.report:
        check_writable(args.report + ".md", "--report")
    if args.workers < 0:
        raise OptionError("--workers must be >= 0")
    if not args.family and not args.scenarios:
        raise OptionError("sweep: give --family and/or --scenarios (what missions to run)")
    seeds = parse_seeds(args.seeds) if args.seeds is not None else None
    # Every family and scenario file is validated here, before any work.
    families = [resolve_family(f) for f in _family_values(args.family)]
    scenarios = [ScenarioFile.load(p) for p in scenario_paths(args.scenarios)]
    options = parse_pairs(args.solver_opt)
    # Every solver, with its own options and the common ones, is checked before any work.
    solvers = _specs(args.solver, lambda s: solver_spec(s, options)) or [""]
    methods: dict[str, Any] = {
        "solvers": solvers,
        # "": each scenario file's own controller.formulation (recommended for families).
        "formulations": _formulations(args.formulation) or [""],
        "policies": _specs(args.policy or ["crh"], check_policy),
        "solver_options": options,
        "bound": args.bound,
    }
    tasks = (expand(families, seeds or parse_seeds(FAMILY_SEEDS), **methods)
             + expand([], seeds or parse_seeds(SCENARIO_SEEDS), scenarios=scenarios, **methods))
    if args.bound:
        BOUNDS.lookup(args.bound)
    for note in changed_sources(tasks, read_rows(args.out)):
        print(f"sweep: {note}")
    stats = run_sweep(tasks, args.out, workers=args.workers, scheduler=args.scheduler,
                      progress=show_progress(args))
    line = (f"sweep: {stats.total} tasks, {stats.skipped} already in {args.out}, ran {stats.ran} "
            f"in {stats.elapsed_s:.1f} s ({stats.throughput:.2f} missions/s)")
    print(line)
    if args.report:
        command = "crh-opt sweep " + " ".join(shlex.quote(a) for a in sys.argv[2:])
        write_report(read_rows(args.out), args.report, args.title, command,
                     extra=[f"Throughput of the run that completed this file: {line}."])
    return 0

"""Reward upper bounds and completion-time bounds of the step model (Section III-B)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from crh_opt.bounding import compute_bound
from crh_opt.commands.common import add_scenario, dumps, emit, scenario
from crh_opt.errors import OptionError
from crh_opt.plugins import BOUNDS


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``bound`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    add_scenario(parser)
    parser.add_argument("--method", default="all", choices=[*BOUNDS, "all"],
                        help="bound method (default: all)")
    parser.add_argument("--time-limit", type=float, default=None, metavar="S",
                        help="seconds for the exhaustive search and for the LP solver before "
                             "they report status time_limit (default: none; searches stop on work "
                             "limits, so results do not depend on the machine's load)")
    parser.add_argument("--feasible-time", type=float, default=None, metavar="S",
                        help="seconds for the feasible-sequence heuristic (default: the "
                             "method's)")
    parser.add_argument("--max-targets", type=int, default=None, metavar="N",
                        help="exhaustive search refuses larger models (default 14)")
    parser.add_argument("--no-prune", action="store_true",
                        help="exhaustive: plain enumeration, no branch and bound")
    parser.add_argument("--json", action="store_true", help="print crh-bound/1 JSON")
    parser.add_argument("--no-timing", action="store_true",
                        help="leave wall-clock fields out of the JSON")


def method_options(args: argparse.Namespace, method: str) -> dict[str, Any]:
    """The options the command line sets for ``method``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.
    method : str
        Method name.

    Returns
    -------
    dict
        Option values for `crh_opt.bounding.compute_bound`.
    """
    limit = args.time_limit
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        raise OptionError(f"--time-limit must be a number of seconds > 0, got {limit:g}")
    out: dict[str, Any] = {}
    if args.feasible_time is not None:
        if not (math.isfinite(args.feasible_time) and args.feasible_time > 0):
            raise OptionError("--feasible-time must be a number of seconds > 0")
        out["feasible_time"] = args.feasible_time
    if method in ("exhaustive", "lp"):
        if limit is not None:
            out["time_limit"] = limit
    if method == "exhaustive":
        if args.max_targets is not None:
            if args.max_targets < 1:
                raise OptionError("--max-targets must be >= 1")
            out["max_targets"] = args.max_targets
        out["prune"] = not args.no_prune
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt bound``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status (0 also when a method reports ``time_limit`` or ``too_large``: the status
        field says so).
    """
    names = list(BOUNDS) if args.method == "all" else [args.method]
    opts = {name: method_options(args, name) for name in names}
    sc = scenario(args)
    shared: dict[str, Any] = {}
    results = [compute_bound(sc, name, opts[name], shared) for name in names]
    timing = not args.no_timing
    if args.method != "all":
        doc = {**results[0].to_dict(timing), "scenario": sc.name}
        text = dumps(doc) if args.json else results[0].summary()
        emit(text, None)
        return 0
    valid = [r for r in results if r.ok]
    best = min(valid, key=lambda r: r.bound if r.bound is not None else math.inf, default=None)
    ex = results[0].to_dict(timing) if results[0].method == "exhaustive" else None
    doc = {
        "format": "crh-bound/1",
        "method": "all",
        "scenario": sc.name,
        "bound": None if best is None else best.bound,
        "bound_method": None if best is None else best.method,
        "completion_time_of_best": None if ex is None else ex["completion_time_of_best"],
        "min_completion_time": None if ex is None else ex["min_completion_time"],
        "sequence": [] if ex is None else ex["sequence"],
        "elapsed_s": sum(r.elapsed_s for r in results) if timing else None,
        # The tightest method's status carries what its model leaves out (emerging targets).
        "status": best.status if best is not None else "failed: no method established a bound",
        "results": [r.to_dict(timing) for r in results],
    }
    if args.json:
        emit(dumps(doc), None)
    else:
        head = (f"{sc.name}: tightest bound {doc['bound']} ({doc['bound_method']})"
                if best is not None else f"{sc.name}: no bound established")
        emit("\n".join([head, *(r.summary() for r in results)]), None)
    return 0

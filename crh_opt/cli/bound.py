"""Reward upper bounds and completion-time bounds of the step model (Section III-B).

With ``--method all`` a progress bar over the methods goes to stderr when it is a terminal (not
with ``--no-progress``). On Ctrl-C the bounds finished so far are printed, marked interrupted
(``"interrupted": true`` and ``"methods_not_run"`` in the JSON), and the command exits 130.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from crh_opt.cli.common import (
    add_progress,
    add_scenario,
    emit,
    interrupted,
    is_interrupt,
    progress_bar,
    scenario,
    show_progress,
)
from crh_opt.errors import OptionError
from crh_opt.fileio import dumps
from crh_opt.workflow.bounding import BOUNDS, bound_names, iter_bounds


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``bound`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    add_scenario(parser)
    parser.add_argument("--method", default="all", choices=[*BOUNDS, "all"],
                        help="bound method (default: all, every step-model method; "
                             "certified and exact, the simulator bounds, by name)")
    parser.add_argument("--time-limit", type=float, default=None, metavar="S",
                        help="seconds for the exhaustive search, the LP solver and the exact "
                             "search before they report status time_limit (default: none; "
                             "searches stop on work limits, so results do not depend on the "
                             "machine's load)")
    parser.add_argument("--feasible-time", type=float, default=None, metavar="S",
                        help="seconds for the feasible-sequence heuristic (default: the "
                             "method's)")
    parser.add_argument("--max-targets", type=int, default=None, metavar="N",
                        help="exhaustive search refuses larger models (default 14)")
    parser.add_argument("--no-prune", action="store_true",
                        help="exhaustive: plain enumeration, no branch and bound")
    parser.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                        help="an option of the method named by --method (repeatable), e.g. "
                             "--method certified --opt slots=1200")
    parser.add_argument("--json", action="store_true", help="print crh-bound/1 JSON")
    parser.add_argument("--no-timing", action="store_true",
                        help="leave wall-clock fields out of the JSON")
    add_progress(parser)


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
        Option values for `crh_opt.workflow.bounding.compute_bound`.
    """
    limit = args.time_limit
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        raise OptionError(f"--time-limit must be a number of seconds > 0, got {limit:g}")
    from crh_opt.options import field_types, parse_pairs
    from crh_opt.workflow.bounding import BOUNDS

    fields = field_types(BOUNDS.lookup(method).options)
    out: dict[str, Any] = {}
    if args.opt:
        if args.method == "all":
            raise OptionError("--opt needs one method (--method NAME), not all")
        out.update(parse_pairs(args.opt, "--opt"))
    if args.feasible_time is not None and "feasible_time" in fields:
        if not (math.isfinite(args.feasible_time) and args.feasible_time > 0):
            raise OptionError("--feasible-time must be a number of seconds > 0")
        out["feasible_time"] = args.feasible_time
    if method in ("exhaustive", "lp", "exact"):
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
        field says so; 130 when interrupted).
    """
    # "all" is every step-model method (their bounds compare); a simulator bound such as
    # ``certified`` bounds another quantity and is asked for by name.
    names = bound_names("step") if args.method == "all" else [args.method]
    opts = {name: method_options(args, name) for name in names}
    sc = scenario(args)
    results: list[Any] = []
    # One method is one unit of work with no progress to show inside it: no bar.
    bar = progress_bar(show_progress(args) and len(names) > 1, total=len(names), unit="method")
    try:
        bar.set_postfix_str(names[0])
        for result in iter_bounds(sc, names, opts):
            results.append(result)
            bar.update()
            if len(results) < len(names):
                bar.set_postfix_str(names[len(results)])
    except (KeyboardInterrupt, SystemError) as exc:
        if not is_interrupt(exc):
            raise
    finally:
        bar.close()
    not_run = names[len(results):]
    if not results:
        return interrupted(f"no bound method finished ({', '.join(not_run)}); nothing printed")
    timing = not args.no_timing
    if args.method != "all":
        doc = {**results[0].to_dict(timing), "scenario": sc.name}
        emit(dumps(doc) if args.json else format_method(doc), None)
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
    if not_run:
        doc.update(interrupted=True, methods_not_run=not_run)
    emit(dumps(doc) if args.json else format_all(doc), None)
    if not_run:
        return interrupted(f"printed the {len(results)} of {len(names)} bounds finished so far "
                           f"(not run: {', '.join(not_run)})")
    return 0


# -- text output ---------------------------------------------------------------------------------
# Three completion-time figures are mission time; only the wall time is seconds. `crh-opt
# table` (crh_opt.workflow.table) reports min_completion_time as its "ES time lower bound",
# so the text says so.
ES_TIME = ("least completion time over all visiting sequences: the ES time lower bound of "
           "`crh-opt table`")
BEST_TIME = "last visit of the bound's best sequence (not a bound)"
TREE_TIME = "spanning-tree completion-time lower bound, valid for any N"
TABLE_LEGEND = [
    "Times are mission time, except wall s (seconds of computation).",
    f"ES time LB: {ES_TIME} (exhaustive only).",
    f"best seq time: {BEST_TIME}.",
    f"tree time LB: {TREE_TIME}.",
]


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.6g}"


def _wall(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def _aligned(header: list[str], rows: list[list[str]], indent: str = "  ") -> list[str]:
    """Columns padded to their widest cell, one line per row.

    The first column is left-aligned and so is a last column named ``status`` (free text); the
    others, numbers, are right-aligned.
    """
    widths = [max(len(r[k]) for r in [header, *rows]) for k in range(len(header))]
    left = {0} | ({len(header) - 1} if header[-1] == "status" else set())

    def line(cells: list[str]) -> str:
        out = [c.ljust(w) if k in left else c.rjust(w)
               for k, (c, w) in enumerate(zip(cells, widths, strict=True))]
        return (indent + "  ".join(out)).rstrip()

    return [line(header), *(line(r) for r in rows)]


def _sequence(doc: dict[str, Any], title: str) -> list[str]:
    if not doc["sequence"]:
        return []
    header = ["target", "lead", "helper", "visit time", "helper distance", "p", "reward"]
    rows = [[v["target"], v["lead"], v["helper"], f"{v['time']:.4f}",
             f"{v['helper_distance']:.4f}", f"{v['probability']:g}", f"{v['reward']:.4f}"]
            for v in doc["sequence"]]
    return ["", f"  {title} ({len(rows)} visits, mission time):", *_aligned(header, rows, "    ")]


def format_method(doc: dict[str, Any]) -> str:
    """One method's ``crh-bound/1`` document as text.

    Parameters
    ----------
    doc : dict
        A method's document (``BoundResult.to_dict``).

    Returns
    -------
    str
        A first line ``METHOD: bound B [STATUS]``, the reward figures, the three
        completion-time figures each saying what it is (and which one `crh-opt table`
        reports), the work done (evaluations, wall seconds), the best sequence (exhaustive
        only) and the model's notes.
    """
    gap = "" if doc["gap"] is None else f"  (gap {doc['gap']:.4g})"
    work = f"{doc['evaluations']} evaluations"
    if doc["elapsed_s"] is not None:
        work += f", {doc['elapsed_s']:.3f} s wall time"
    times = [("ES time lower bound", doc["min_completion_time"], ES_TIME),
             ("completion of best sequence", doc["completion_time_of_best"], BEST_TIME),
             ("tree time lower bound", doc["time_lower_bound"], TREE_TIME)]
    rows = [("reward upper bound", _num(doc["bound"])),
            ("feasible sequence value", _num(doc["feasible_value"]) + gap)]
    rows += [(label, f"{_num(value):<9} mission time; {what}") for label, value, what in times]
    rows.append(("work", work))
    width = max(len(k) for k, _ in rows)
    lines = [f"{doc['method']}: bound {_num(doc['bound'])} [{doc['status']}]"]
    lines += [f"  {k:<{width}}  {v}" for k, v in rows]
    lines += _sequence(doc, "best sequence")
    lines += [f"  note: {n}" for n in doc["notes"]]
    return "\n".join(lines)


def format_all(doc: dict[str, Any]) -> str:
    """The ``--method all`` document as text: one aligned row per method.

    Parameters
    ----------
    doc : dict
        The document ``crh-opt bound --json`` prints for ``--method all``.

    Returns
    -------
    str
        The tightest bound, a table (reward bound, feasible value, gap, the three labelled
        completion-time figures, wall seconds, status), the exhaustive method's best sequence,
        the model's notes and a legend saying which time is which; after Ctrl-C, a line
        naming the methods not run.
    """
    results = doc["results"]
    head = (f"{doc['scenario']}: tightest bound {_num(doc['bound'])} ({doc['bound_method']})"
            if doc["bound"] is not None else f"{doc['scenario']}: no bound established")
    header = ["method", "reward bound", "feasible", "gap", "ES time LB", "best seq time",
              "tree time LB", "wall s", "status"]
    rows = [[r["method"], _num(r["bound"]), _num(r["feasible_value"]),
             "-" if r["gap"] is None else f"{r['gap']:.4g}", _num(r["min_completion_time"]),
             _num(r["completion_time_of_best"]), _num(r["time_lower_bound"]),
             _wall(r["elapsed_s"]), r["status"]] for r in results]
    lines = [head, "", *_aligned(header, rows)]
    if doc.get("interrupted"):
        lines += ["", f"  interrupted (Ctrl-C): not run: {', '.join(doc['methods_not_run'])}; "
                  "the tightest bound is over the methods above"]
    exhaustive = next((r for r in results if r["method"] == "exhaustive"), None)
    if exhaustive is not None:
        lines += _sequence(exhaustive, "best sequence of the exhaustive search")
    notes = list(dict.fromkeys(n for r in results for n in r["notes"]))
    lines += [f"  note: {n}" for n in notes]
    lines += ["", *TABLE_LEGEND]
    return "\n".join(lines)

"""Solve P_0 at the scenario's initial state and print the step's horizon, headings and stats."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from crh_opt.cli.common import add_scenario, add_solver, scenario, solver_options


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``plan`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    add_scenario(parser)
    add_solver(parser)
    parser.add_argument("--json", action="store_true", help="print JSON")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt plan``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from crh_opt.api import plan
    from crh_opt.cli.common import emit
    from crh_opt.fileio import dumps

    sc = scenario(args)
    problem, result = plan(sc, args.solver, solver_options(args), args.formulation, args.seed)
    doc: dict[str, Any]
    if problem is None or result is None:
        doc = {
            "format": "crh-plan/1",
            "scenario": sc.name,
            "status": "idle",
            "reason": "no vehicle alive or no target present at t = 0",
        }
    else:
        doc = {
            "format": "crh-plan/1",
            "scenario": sc.name,
            "solver": result.solver,
            "formulation": problem.formulation,
            "time": problem.time,
            "horizon": problem.horizon,
            "action_horizon": problem.action_horizon,
            "vehicles": [sc.vehicle_ids[i] for i in problem.vehicle_index],
            "headings": [float(u) for u in result.headings],
            "objective": result.objective if math.isfinite(result.objective) else None,
            "evaluations": result.evaluations,
            "elapsed_s": result.elapsed_s,
            "status": result.status,
            "info": _info(problem, result.info),
        }
    emit(dumps(doc) if args.json else format_plan(doc), None)
    return 0


def _info(problem: Any, info: dict[str, Any]) -> dict[str, Any]:
    """The solver's info, plus the team context's build time (``team_context_s``).

    That is the team formulation's cold start (teams, plan, grouping search) at P_0, which
    ``elapsed_s`` (the solve alone) does not count.
    """
    team = getattr(problem, "team", None)
    if team is None:
        return info
    return {**info, "team_context_s": float(team.build_s)}


def _number(value: Any, digits: int = 4) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}f}"


def _seconds(value: float) -> str:
    return f"{value * 1e3:.3f} ms" if value < 1.0 else f"{value:.3f} s"


def _info_value(key: str, value: Any) -> str:
    """One ``info`` entry as text (seconds with their unit, floats to 6 digits)."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return _seconds(value) if key.endswith("_s") else f"{value:.6g}"
    if isinstance(value, (int, str)):
        return str(value)
    return json.dumps(value, separators=(", ", ": "))


def format_plan(doc: dict[str, Any]) -> str:
    """The ``crh-plan/1`` document as an aligned text block.

    Parameters
    ----------
    doc : dict
        What ``crh-opt plan --json`` prints.

    Returns
    -------
    str
        A heading line; solver, formulation, the horizons (mission time units) and the
        objective J; the heading of each vehicle in degrees (counter-clockwise from +x,
        wrapped to [-180, 180]) and as solved, in radians; the solver's stats (evaluations of
        J, wall time, then its own ``info``).
    """
    if doc["status"] == "idle":
        return f"P_0 of {doc['scenario']}: idle ({doc['reason']})"
    rows = [
        ("solver", f"{doc['solver']} (status {doc['status']})"),
        ("formulation", doc["formulation"]),
        ("horizon H", f"{_number(doc['horizon'])} mission time units"),
        ("action horizon h", f"{_number(doc['action_horizon'])} mission time units"),
        ("objective J", _number(doc["objective"])),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"P_0 of {doc['scenario']} at t = {doc['time']:g}"]
    lines += [f"  {k:<{width}}  {v}" for k, v in rows]
    vid = max(len("vehicle"), *(len(v) for v in doc["vehicles"]))
    lines += ["", f"  {'vehicle':<{vid}}  heading (deg)  heading (rad)"]
    for v, u in zip(doc["vehicles"], doc["headings"], strict=True):
        degrees = math.degrees(math.remainder(u, math.tau)) + 0.0  # [-180, 180], never -0
        lines.append(f"  {v:<{vid}}  {degrees:13.2f}  {u:13.4f}")
    stats = [("evaluations of J", str(doc["evaluations"])),
             ("solve time (wall)", _seconds(doc["elapsed_s"]))]
    stats += [(str(k), _info_value(str(k), v)) for k, v in doc["info"].items()]
    width = max(len(k) for k, _ in stats)
    lines += ["", "  solver stats"] + [f"    {k:<{width}}  {v}" for k, v in stats]
    return "\n".join(lines)

"""Solve P_0 at the scenario's initial state and print the step's horizon, headings and stats."""

from __future__ import annotations

import argparse
import math
from typing import Any

from crh_opt.commands.common import add_scenario, add_solver, scenario, solver_options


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
    from crh_opt.commands.common import dumps, emit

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
            "info": result.info,
        }
    if args.json:
        emit(dumps(doc), None)
    else:
        emit("\n".join(f"{k}: {v}" for k, v in doc.items()), None)
    return 0

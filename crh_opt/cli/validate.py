"""Check a scenario file and say what is wrong with it (exit 2), or summarise it (exit 0)."""

from __future__ import annotations

import argparse

from crh_opt.cli.common import add_scenario, scenario
from crh_opt.model import Scenario


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``validate`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    add_scenario(parser)


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt validate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from crh_opt.cli.common import emit

    sc = scenario(args)
    lines = [f"{args.scenario}: ok: {summary(sc)}"]
    lines += [f"{args.scenario}: warning: {w}" for w in warnings(sc)]
    emit("\n".join(lines), None)
    return 0


def summary(sc: Scenario) -> str:
    """One line on what the mission holds, the mission-model features included.

    Parameters
    ----------
    sc : Scenario
        The mission.

    Returns
    -------
    str
        Vehicles (failing, joining), targets (emerging, moving, vanishing, needing teams of b),
        mission time and formulation.
    """
    failing = sum(1 for v in sc.vehicles if v.fails_at is not None)
    joining = sum(1 for v in sc.vehicles if v.appears_at > 0)
    emerging = sum(1 for t in sc.targets if t.appears_at > 0)
    moving = sum(1 for t in sc.targets if t.motion is not None)
    vanishing = sum(1 for t in sc.targets if t.disappears_at is not None)
    sizes = sc.team_sizes
    teams = ", ".join(f"{int((sizes == b).sum())} need {b}" for b in sorted(set(sizes.tolist()))
                      if b != 2)
    vehicles = f"{len(sc.vehicles)} vehicles ({failing} failing" + (
        f", {joining} joining)" if joining else ")")
    extras = [f"{moving} moving"] if moving else []
    extras += [f"{vanishing} vanishing"] if vanishing else []
    extras += [f"teams: {teams}"] if teams else []
    targets = f"{len(sc.targets)} targets ({', '.join([f'{emerging} emerging', *extras])})"
    return (f"{sc.name!r}, {vehicles}, {targets}, mission_time {sc.mission_time:g}, "
            f"formulation {sc.controller.formulation}")


def warnings(sc: Scenario) -> list[str]:
    """What the scenario allows but no controller can use: targets it can never capture.

    Parameters
    ----------
    sc : Scenario
        The mission.

    Returns
    -------
    list of str
        One sentence per problem found.
    """
    out = []
    fleet = len(sc.vehicles)
    for target, b in zip(sc.targets, sc.team_sizes.tolist(), strict=True):
        if b > fleet:
            out.append(f"target {target.id} needs {b} vehicles and the mission has only "
                       f"{fleet}: it can only be visited, at p_min")
        elif target.appears_at >= sc.mission_time:
            out.append(f"target {target.id} appears at {target.appears_at:g}, not before the "
                       f"mission ends at {sc.mission_time:g}")
    return out

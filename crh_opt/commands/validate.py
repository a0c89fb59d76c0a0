"""Check a scenario file and say what is wrong with it (exit 2), or summarise it (exit 0)."""

from __future__ import annotations

import argparse

from crh_opt.commands.common import add_scenario, scenario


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
    from crh_opt.commands.common import emit

    sc = scenario(args)
    emerging = sum(1 for t in sc.targets if t.appears_at > 0)
    failing = sum(1 for v in sc.vehicles if v.fails_at is not None)
    emit(
        f"{args.scenario}: ok: {sc.name!r}, {len(sc.vehicles)} vehicles ({failing} failing), "
        f"{len(sc.targets)} targets ({emerging} emerging), mission_time {sc.mission_time:g}, "
        f"formulation {sc.controller.formulation}",
        None,
    )
    return 0

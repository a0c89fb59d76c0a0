"""Arguments shared by several subcommands."""

from __future__ import annotations

import argparse
from typing import Any

from crh_opt.formulations import FORMULATIONS
from crh_opt.scenario import Scenario, load_scenario


def add_scenario(parser: argparse.ArgumentParser) -> None:
    """Add the positional SCENARIO argument.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file (.json or .toml)")


def add_solver(parser: argparse.ArgumentParser) -> None:
    """Add ``--solver``, ``--solver-opt``, ``--formulation`` and ``--seed``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    from solvers import SOLVERS

    parser.add_argument(
        "--solver", default="grid", choices=list(SOLVERS), help="P_k solver (default: grid)"
    )
    parser.add_argument(
        "--solver-opt",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="solver option, repeatable (see `crh-opt list`)",
    )
    parser.add_argument(
        "--formulation",
        choices=list(FORMULATIONS),
        default=None,
        help="CRH formulation (default: the scenario's, else paper)",
    )
    parser.add_argument("--seed", type=int, default=0, help="the run's one seed (default 0)")


def solver_options(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--solver-opt`` pairs as a dict (validated later against the solver's options).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    dict
        Option name -> raw string value.
    """
    from solvers import parse_pairs

    return dict(parse_pairs(args.solver_opt))


def scenario(args: argparse.Namespace) -> Scenario:
    """Load the scenario named on the command line.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    Scenario
        The validated scenario.
    """
    return load_scenario(args.scenario)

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
        type=formulation_name,
        default=None,
        metavar="NAME[:KEY=VALUE,...]",
        help=f"CRH formulation ({', '.join(FORMULATIONS)}; default: the scenario's, else "
        "paper), with optional overrides such as turn-cost:turn_weight=3",
    )
    parser.add_argument("--seed", type=int, default=0, help="the run's one seed (default 0)")


def formulation_name(text: str) -> str:
    """Validate a ``--formulation`` value (argparse type).

    Parameters
    ----------
    text : str
        ``NAME`` or ``NAME:KEY=VALUE,...``.

    Returns
    -------
    str
        The same text, once it names a valid formulation.
    """
    from crh_opt.errors import OptionError
    from crh_opt.formulations import get_formulation

    try:
        get_formulation(text)
    except OptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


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

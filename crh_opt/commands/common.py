"""Arguments and output helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from crh_opt.options import parse_pairs
from crh_opt.plugins import FORMULATIONS, SOLVERS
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
    parser.add_argument(
        "--solver", default=None, choices=list(SOLVERS),
        help="P_k solver (default: the formulation's own: grid, or rollout for team)"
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
    parser.add_argument("--seed", type=seed_value, default=0, metavar="N",
                        help="the run's one seed, an integer >= 0 (default 0)")


def seed_value(text: str) -> int:
    """Validate a ``--seed`` value (argparse type).

    Parameters
    ----------
    text : str
        The argument.

    Returns
    -------
    int
        The seed.

    Raises
    ------
    argparse.ArgumentTypeError
        Unless ``text`` is a non-negative integer (what ``numpy.random.default_rng`` accepts).
    """
    try:
        seed = int(text.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if seed < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {seed}")
    return seed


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


def emit(text: str, out: str | None) -> None:
    """Write ``text`` to ``out`` atomically, or to stdout when ``out`` is None.

    Parameters
    ----------
    text : str
        The output.
    out : str or None
        Destination file.
    """
    if out is None:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    else:
        from crh_opt.fileio import atomic_write_text

        atomic_write_text(out, text if text.endswith("\n") else text + "\n")


def dumps(doc: Any) -> str:
    """JSON text of ``doc`` (never NaN or infinity).

    Parameters
    ----------
    doc : Any
        A JSON-serialisable value.

    Returns
    -------
    str
        Indented JSON.
    """
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"

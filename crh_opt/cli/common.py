"""Arguments and output helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from crh_opt.crh.formulations import FORMULATIONS
from crh_opt.crh.solving import SOLVERS
from crh_opt.errors import OptionError
from crh_opt.errors import is_interrupt as is_interrupt  # re-exported for the commands
from crh_opt.model import Scenario, load_scenario
from crh_opt.options import parse_pairs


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
        "--solver", default=None, type=solver_name, metavar="NAME[:KEY=VALUE,...]",
        help=f"P_k solver ({', '.join(SOLVERS)}; default: the formulation's own: grid, or "
        "rollout for team), with optional options such as grid:resolution=24"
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


def solver_name(text: str) -> str:
    """Validate a ``--solver`` value (argparse type): ``NAME`` or ``NAME:KEY=VALUE,...``.

    Parameters
    ----------
    text : str
        The argument.

    Returns
    -------
    str
        The same text, once it names a registered solver with valid options.
    """
    from crh_opt.crh.solving import solver_spec
    from crh_opt.errors import OptionError

    try:
        solver_spec(text)
    except OptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def policy_name(text: str) -> str:
    """Validate a ``--policy`` value (argparse type): ``crh``, ``NAME`` or ``NAME:KEY=VALUE,...``.

    Parameters
    ----------
    text : str
        The argument.

    Returns
    -------
    str
        The same text, once it names a policy with valid options.
    """
    from crh_opt.errors import OptionError

    try:
        check_policy(text)
    except OptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def check_policy(text: str) -> None:
    """Refuse an unknown policy or a bad option of a known one, in one line.

    Parameters
    ----------
    text : str
        ``crh``, ``NAME`` or ``NAME:KEY=VALUE,...`` (a registered baseline and its options).
    """
    from crh_opt.options import build_options, split_spec
    from crh_opt.sim.policy import CRH_POLICY, POLICIES

    name, options = split_spec(text, "policy")
    if name == CRH_POLICY:
        if options:
            raise OptionError(f"policy {text!r}: the CRH controller takes its options from "
                              "--solver and --formulation")
        return
    build_options(POLICIES.lookup(name).options, options, f"policy {name}")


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
    from crh_opt.crh.formulations import get_formulation
    from crh_opt.errors import OptionError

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
        The validated scenario. Its ``controller.formulation`` is checked too (formulations
        live above the mission model, so parsing alone does not).
    """
    from crh_opt.api import formulation_of

    sc = load_scenario(args.scenario)
    formulation_of(sc)
    return sc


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


INTERRUPTED = 130
"""Exit status of a command stopped by Ctrl-C (128 + SIGINT), also after writing partial output."""


def add_progress(parser: argparse.ArgumentParser) -> None:
    """Add ``--no-progress``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar (shown on stderr only when it is a terminal)")


def show_progress(args: argparse.Namespace) -> bool:
    """Whether to draw a progress bar: stderr is a terminal and ``--no-progress`` is not given.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (with ``no_progress`` from `add_progress`).

    Returns
    -------
    bool
        True to show the bar.
    """
    if getattr(args, "no_progress", False):
        return False
    isatty = getattr(sys.stderr, "isatty", None)
    try:
        return bool(isatty()) if callable(isatty) else False
    except ValueError:  # a closed stream
        return False


def progress_bar(enabled: bool, **kwargs: Any) -> Any:
    """A tqdm bar on stderr, as `crh_opt.workflow.sweep.run_sweep` draws one.

    Parameters
    ----------
    enabled : bool
        Draw it (`show_progress`); a disabled bar accepts the same calls and prints nothing.
    **kwargs
        Further `tqdm.tqdm` arguments (``total``, ``unit``, ``bar_format``, ...).

    Returns
    -------
    tqdm.tqdm
        The bar; close it before writing to stderr.
    """
    from tqdm import tqdm

    kwargs.setdefault("smoothing", 0.05)
    return tqdm(file=sys.stderr, disable=not enabled, dynamic_ncols=True, **kwargs)


def interrupted(message: str) -> int:
    """Print ``crh-opt: interrupted; MESSAGE`` on stderr and return `INTERRUPTED`.

    Parameters
    ----------
    message : str
        What was written of the work done before Ctrl-C.

    Returns
    -------
    int
        130.
    """
    print(f"crh-opt: interrupted; {message}", file=sys.stderr)
    return INTERRUPTED

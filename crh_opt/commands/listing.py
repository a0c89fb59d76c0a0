"""List the registered solvers (with their options) and formulations."""

from __future__ import annotations

import argparse
import dataclasses


def configure(parser: argparse.ArgumentParser) -> None:
    """``list`` takes no arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt list``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from crh_opt.cli import emit
    from crh_opt.formulations import FORMULATIONS
    from solvers import SOLVERS

    lines = ["solvers (--solver NAME --solver-opt KEY=VALUE):"]
    for name, spec in SOLVERS.items():
        opts = ", ".join(f"{f.name}={f.default}" for f in dataclasses.fields(spec.options))
        lines.append(f"  {name:<12} {spec.summary}; options: {opts or 'none'}")
    lines.append("formulations (--formulation NAME):")
    for name, form in FORMULATIONS.items():
        lines.append(f"  {name:<12} {form.description}")
    emit("\n".join(lines), None)
    return 0

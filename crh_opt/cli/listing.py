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
    from crh_opt.cli.common import emit
    from crh_opt.crh.formulations import FORMULATIONS
    from crh_opt.crh.solving import SOLVERS
    from crh_opt.sim.policy import POLICIES
    from crh_opt.workflow.bounding import BOUNDS
    from crh_opt.workflow.families import FAMILIES

    lines = ["solvers (--solver NAME --solver-opt KEY=VALUE):"]
    for name, spec in SOLVERS.items():
        opts = ", ".join(f"{f.name}={f.default}" for f in dataclasses.fields(spec.options))
        fits = [f for f, form in FORMULATIONS.items() if spec.supports(form)]
        lines.append(f"  {name:<12} {spec.summary}; options: {opts or 'none'}")
        lines.append(f"  {'':<12} formulations: {', '.join(fits) or 'none'}")
    lines.append("formulations (--formulation NAME):")
    for name, form in FORMULATIONS.items():
        lines.append(f"  {name:<12} {form.description} (default solver: {form.default_solver})")
    lines.append("bound methods (crh-opt bound --method NAME):")
    for name, bspec in BOUNDS.items():
        lines.append(f"  {name:<12} {bspec.summary}")
    lines.append("policies (sweep --policy NAME; crh is the CRH controller):")
    lines.append(f"  {'crh':<12} the CRH controller with --solver and --formulation")
    for name, pspec in POLICIES.items():
        opts = ", ".join(f"{f.name}={f.default}" for f in dataclasses.fields(pspec.options))
        lines.append(f"  {name:<12} {pspec.summary}; options: {opts or 'none'}")
    lines.append("families (sweep --family NAME):")
    for name, fam in FAMILIES.items():
        lines.append(f"  {name:<26} M={fam.vehicles}, N={fam.targets}, area {fam.area:g}, "
                     f"T={fam.mission_time:g}, {fam.emerging} emerging, {fam.failures} failing")
    emit("\n".join(lines), None)
    return 0

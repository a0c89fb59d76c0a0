"""Simulate a mission under the CRH controller and report rewards, captures and times."""

from __future__ import annotations

import argparse

from crh_opt.commands.common import add_scenario, add_solver, scenario, solver_options


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``simulate`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    add_scenario(parser)
    add_solver(parser)
    parser.add_argument(
        "--sample",
        action="store_true",
        help="also draw each capture's success and report the realised reward",
    )
    parser.add_argument("--json", action="store_true", help="print the crh-result/1 JSON")
    parser.add_argument(
        "--out", metavar="FILE", help="write the output to FILE instead of stdout (atomically)"
    )
    parser.add_argument("--plot", metavar="FILE", help="trajectory figure (.png or .svg)")
    parser.add_argument("--animate", metavar="FILE.gif", help="animated mission (GIF)")
    parser.add_argument(
        "--no-timing",
        action="store_true",
        help="leave wall-clock fields out of the JSON (byte-identical reruns)",
    )
    parser.add_argument("--max-steps", type=int, default=100_000, help="cap on control steps")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt simulate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from crh_opt.api import simulate
    from crh_opt.commands.common import emit
    from crh_opt.errors import OptionError
    from crh_opt.fileio import check_writable

    if args.out:
        check_writable(args.out, "--out")
    if args.plot:
        from crh_opt.plotting import plot_format

        plot_format(args.plot)
        check_writable(args.plot, "--plot")
    if args.animate:
        if not args.animate.lower().endswith(".gif"):
            raise OptionError(f"--animate {args.animate}: use a .gif file name")
        check_writable(args.animate, "--animate")
    if args.max_steps < 1:
        raise OptionError("--max-steps must be >= 1")
    sc = scenario(args)
    result = simulate(
        sc,
        solver=args.solver,
        solver_options=solver_options(args),
        formulation=args.formulation,
        seed=args.seed,
        sample=args.sample,
        max_steps=args.max_steps,
    )
    text = result.to_json(timing=not args.no_timing) if args.json else result.summary()
    emit(text, args.out)
    if args.plot:
        from crh_opt.plotting import save_figure, trajectory_figure

        save_figure(trajectory_figure(sc, result), args.plot)
    if args.animate:
        from crh_opt.animation import save_animation

        save_animation(sc, result, args.animate)
    return 0

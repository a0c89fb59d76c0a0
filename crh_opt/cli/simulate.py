"""Simulate a mission under the CRH controller and report rewards, captures and times.

A progress bar over mission time goes to stderr when it is a terminal (not with
``--no-progress``). On Ctrl-C the mission so far (``end_reason`` ``interrupted``) is written to
the requested outputs as a finished one would be, and the command exits 130.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from crh_opt.cli.common import (
    add_progress,
    add_scenario,
    add_solver,
    policy_name,
    scenario,
    solver_options,
)

BAR_FORMAT = "{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}{postfix}]"
"""The bar counts mission time (a float), not items."""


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
        "--policy", default="crh", type=policy_name, metavar="NAME[:KEY=VALUE,...]",
        help="crh (the CRH controller, the default) or a baseline policy (crh-opt list), with "
        "optional options such as routing:grouping=search; --solver and --formulation apply "
        "to crh only",
    )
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
    add_progress(parser)


def _step_hook(bar: Any) -> Callable[[float, int], None]:
    """An ``on_step`` callback that moves ``bar`` to mission time ``t`` and shows the steps."""

    def on_step(t: float, steps: int) -> None:
        bar.set_postfix_str(f"{steps} steps", refresh=False)
        bar.update(min(t, bar.total) - bar.n)

    return on_step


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
    from crh_opt.cli.common import (
        emit,
        interrupted,
        is_interrupt,
        progress_bar,
        show_progress,
    )
    from crh_opt.errors import OptionError
    from crh_opt.fileio import check_writable
    from crh_opt.sim import RunControl

    if args.out:
        check_writable(args.out, "--out")
    if args.plot:
        from crh_opt.render.plotting import plot_format

        plot_format(args.plot)
        check_writable(args.plot, "--plot")
    if args.animate:
        if not args.animate.lower().endswith(".gif"):
            raise OptionError(f"--animate {args.animate}: use a .gif file name")
        check_writable(args.animate, "--animate")
    if args.max_steps < 1:
        raise OptionError("--max-steps must be >= 1")
    sc = scenario(args)
    enabled = show_progress(args)
    bar = progress_bar(enabled, total=sc.mission_time, unit="t", bar_format=BAR_FORMAT)
    try:
        result = simulate(
            sc,
            solver=args.solver,
            solver_options=solver_options(args),
            formulation=args.formulation,
            seed=args.seed,
            policy=args.policy,
            sample=args.sample,
            control=RunControl(max_steps=args.max_steps,
                               on_step=_step_hook(bar) if enabled else None),
        )
        # A mission often ends before mission_time: the bar's last line says why.
        bar.set_postfix_str(f"{len(result.steps)} steps, {result.end_reason}", refresh=False)
    except SystemError as exc:
        # Ctrl-C inside a compiled kernel escapes the simulator as a SystemError, and the
        # mission so far with it: only the exit status and message of an interrupt are left.
        if is_interrupt(exc):
            raise KeyboardInterrupt from exc
        raise
    finally:
        bar.close()
    text = result.to_json(timing=not args.no_timing) if args.json else result.summary()
    emit(text, args.out)
    if args.plot:
        from crh_opt.render.plotting import save_figure, trajectory_figure

        save_figure(trajectory_figure(sc, result), args.plot)
    if args.animate:
        from crh_opt.render.animation import save_animation

        save_animation(sc, result, args.animate)
    if result.end_reason == "interrupted":
        files = [f for f in (args.out or "stdout", args.plot, args.animate) if f]
        return interrupted(f"wrote the {len(result.steps)} steps simulated so far (to "
                           f"t={result.end_time:.6g}) to {', '.join(files)}")
    return 0

"""Evaluate J (7)-(9) and its per-target terms at given vehicle positions and time."""

from __future__ import annotations

import argparse
import math

from crh_opt.cli.common import add_scenario, scenario
from crh_opt.errors import OptionError


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``evaluate`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    add_scenario(parser)
    parser.add_argument(
        "--time", type=float, required=True, help="the instant the positions refer to"
    )
    parser.add_argument(
        "--positions",
        required=True,
        metavar='"x1,y1 x2,y2 ..."',
        help="one x,y per vehicle, in file order",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")


def parse_positions(text: str, count: int) -> list[tuple[float, float]]:
    """Parse ``"x1,y1 x2,y2 ..."`` into ``count`` finite points.

    Parameters
    ----------
    text : str
        The ``--positions`` value.
    count : int
        Expected number of points (the scenario's vehicles).

    Returns
    -------
    list of tuple
        The points.
    """
    points = []
    for item in text.split():
        parts = item.split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            x, y = float(parts[0]), float(parts[1])
        except ValueError:
            raise OptionError(f"--positions: {item!r} is not x,y") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise OptionError(f"--positions: {item!r} is not finite")
        points.append((x, y))
    if len(points) != count:
        raise OptionError(
            f"--positions: expected {count} points (one per vehicle), got {len(points)}"
        )
    return points


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt evaluate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from crh_opt.api import expected_reward_terms
    from crh_opt.cli.common import emit
    from crh_opt.fileio import dumps

    sc = scenario(args)
    if not math.isfinite(args.time) or args.time < 0:
        raise OptionError("--time must be a finite number >= 0")
    points = parse_positions(args.positions, len(sc.vehicles))
    terms = expected_reward_terms(sc, args.time, points)
    rows = [
        {
            "target": sc.target_ids[t.target],
            "lead": sc.vehicle_ids[t.lead],
            "helper": None if t.helper is None else sc.vehicle_ids[t.helper],
            "tau": t.tau,
            "distance": t.distance if math.isfinite(t.distance) else None,
            "p": t.probability,
            "R": t.reward,
            "value": t.value,
        }
        for t in terms
    ]
    total = math.fsum(t.value for t in terms)
    if args.json:
        emit(
            dumps(
                {
                    "format": "crh-evaluate/1",
                    "scenario": sc.name,
                    "time": args.time,
                    "J": total,
                    "terms": rows,
                }
            ),
            None,
        )
    else:
        lines = [f"J = {total:.6f} at t = {args.time:g}"]
        for r in rows:
            dist = "-" if r["distance"] is None else f"{r['distance']:.4f}"
            lines.append(
                f"  {r['target']:>6}: lead {r['lead']}, helper {r['helper'] or '-'}, "
                f"tau {r['tau']:.4f}, distance {dist}, p {r['p']:.4f}, R {r['R']:.4f}, "
                f"J_j {r['value']:.4f}"
            )
        emit("\n".join(lines), None)
    return 0

"""Write a family member as a scenario file: the exact mission a sweep ran, to share or edit."""

from __future__ import annotations

import argparse
import json

from crh_opt.cli.common import seed_value
from crh_opt.errors import OptionError


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``family`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("family", metavar="NAME|NAME:KEY=VALUE,...|FILE.toml",
                        help="a registered family (crh-opt list), one with parameters "
                        "overridden (m4n16:targets=20) or a TOML file of Family parameters")
    parser.add_argument("--seed", type=seed_value, default=0, metavar="N",
                        help="the member: the seed a sweep row records (default 0)")
    parser.add_argument("--out", default=None, metavar="FILE.json",
                        help="write the scenario here (default: stdout)")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt family``.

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
    from crh_opt.fileio import check_writable
    from crh_opt.workflow.families import resolve_family

    if args.out is not None:
        if not args.out.lower().endswith(".json"):
            raise OptionError(f"--out {args.out}: family members are written as JSON "
                              "(a .json file name); TOML is read, not written")
        check_writable(args.out, "--out")
    scenario = resolve_family(args.family).generate(args.seed)
    emit(json.dumps(scenario.to_dict(), indent=1, allow_nan=False) + "\n", args.out)
    if args.out is not None:
        print(f"family: {scenario.name} written to {args.out}")
    return 0

"""Print the JSON Schema (draft 2020-12) of a file format: scenario, result or bound."""

from __future__ import annotations

import argparse

from crh_opt.schemas import NAMES


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``schema`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    formats = ", ".join(f"{name} ({fmt})" for name, (fmt, _) in NAMES.items())
    parser.add_argument("name", metavar="NAME", help=f"which schema: {formats}")
    parser.add_argument("--out", metavar="FILE", default=None,
                        help="write the schema to FILE (default: standard output)")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt schema``.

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
    from crh_opt.schemas import schema_text

    text = schema_text(args.name)  # an unknown name fails before --out is looked at
    if args.out is not None:
        check_writable(args.out, "--out")
    emit(text, args.out)
    return 0

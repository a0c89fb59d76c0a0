"""Summarise a sweep's JSONL file into Markdown, JSON and a plot."""

from __future__ import annotations

import argparse


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``sweep-report`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("rows", metavar="JSONL", help="sweep file")
    parser.add_argument("--out", required=True, metavar="PREFIX",
                        help="writes PREFIX.md/.json/.png")
    parser.add_argument("--title", default="Sweep summary")
    parser.add_argument("--command", default=None, help="command to record at the top")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt sweep-report``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    from pathlib import Path

    from crh_opt.errors import OptionError
    from crh_opt.fileio import check_writable
    from crh_opt.render.sweep_report import write_report
    from crh_opt.workflow.sweep import read_rows

    if not Path(args.rows).is_file():
        raise OptionError(f"{args.rows}: no such sweep file")
    check_writable(args.out + ".md", "--out")
    rows = read_rows(args.rows)
    write_report(rows, args.out, args.title, args.command or f"crh-opt sweep-report {args.rows}")
    print(f"{len(rows)} rows summarised into {args.out}.md")
    return 0

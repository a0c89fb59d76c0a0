"""The ``crh-opt`` command line.

Every user-facing error (bad scenario, bad option, unwritable output) becomes one line on stderr
and exit status 2, never a traceback. Output files are checked for writability before any work
starts and are written atomically, so nothing already written is lost.

Subcommands are listed in `COMMANDS`: name -> module exposing ``configure(parser)`` and
``run(args) -> int``. Commands reach solvers, bounds and policies only through their
registries (`crh_opt.plugins`), never by importing those packages.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from crh_opt.errors import CrhError, is_interrupt

COMMANDS: dict[str, str] = {
    "simulate": "crh_opt.cli.simulate",
    "plan": "crh_opt.cli.plan",
    "evaluate": "crh_opt.cli.evaluate",
    "validate": "crh_opt.cli.validate",
    "list": "crh_opt.cli.listing",
    "sweep": "crh_opt.cli.sweep",
    "sweep-report": "crh_opt.cli.sweep_report",
    "table": "crh_opt.cli.table",
    "bound": "crh_opt.cli.bound",
    "compare": "crh_opt.cli.compare",
    "schema": "crh_opt.cli.schema",
    "family": "crh_opt.cli.family",
}


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (``crh-opt: error: ...``) and exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Build the full ``crh-opt`` argument parser.

    Returns
    -------
    argparse.ArgumentParser
        The parser, one subparser per entry of `COMMANDS`.
    """
    parser = _Parser(prog="crh-opt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        doc = (module.__doc__ or name).strip().splitlines()[0]
        cmd = sub.add_parser(name, help=doc, description=doc)
        module.configure(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``crh-opt`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 2 on bad input or options, 130 when interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status: int = args._run(args)
        return status
    except CrhError as exc:
        return fail(str(exc))
    except OSError as exc:
        return fail(f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": "))
    except (KeyboardInterrupt, SystemError) as exc:
        # Ctrl-C inside a compiled kernel surfaces as a SystemError caused by it.
        if not is_interrupt(exc):
            raise
        print("crh-opt: interrupted", file=sys.stderr)
        return 130


def fail(message: str) -> int:
    """Print a one-line error and return exit status 2.

    Parameters
    ----------
    message : str
        What went wrong.

    Returns
    -------
    int
        2.
    """
    print(f"crh-opt: error: {' '.join(message.split())}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())

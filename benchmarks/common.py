"""What every report-writing benchmark shares: its command line, its command, its two files.

A benchmark supplies its options (``configure``) and its work (``run``); `main` parses the
command line (always with ``--out PREFIX``, default ``reports/<name>``), records the command
that produced the report, and writes ``PREFIX.json`` (the document, with ``"command"``) and
``PREFIX.md`` atomically, so an interrupted benchmark never leaves half a report.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crh_opt.fileio import atomic_write_text

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Report:
    """What a benchmark's ``run`` returns.

    Attributes
    ----------
    doc : dict or None
        The JSON document (``"command"`` is added); None writes no report at all (a run that
        only prints).
    markdown : str or None
        The Markdown report, or None to write no ``.md``.
    status : int
        The exit status (0 unless a target the benchmark gates on is missed).
    files : list of str
        Other files it wrote, for the closing line.
    """

    doc: dict[str, Any] | None
    markdown: str | None
    status: int = 0
    files: list[str] = field(default_factory=list)


def main(
    name: str,
    description: str,
    configure: Callable[[argparse.ArgumentParser], None],
    run: Callable[[argparse.Namespace, str], Report],
    argv: Sequence[str] | None = None,
    out: str | None = None,
) -> int:
    """Parse the command line, run the benchmark, write its report.

    Parameters
    ----------
    name : str
        The module's name under ``benchmarks`` (``bench_scale``): the command is
        ``python -m benchmarks.<name>``.
    description : str
        The ``--help`` text (the module docstring).
    configure : callable
        Adds the benchmark's own options to the parser.
    run : callable
        ``run(args, command) -> Report``.
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).
    out : str, optional
        The report's default prefix under ``reports/`` (default ``name``).

    Returns
    -------
    int
        The report's status.
    """
    parser = argparse.ArgumentParser(prog=f"python -m benchmarks.{name}", description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "reports" / (out or name)),
                        help="report prefix: PREFIX.md and PREFIX.json are written")
    configure(parser)
    given = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(given)
    command = " ".join([f"python -m benchmarks.{name}", *given])
    report = run(args, command)
    if report.doc is None:
        return report.status
    prefix = Path(args.out)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    doc = _json_ready({"command": command, **report.doc})
    written = [str(prefix.with_suffix(".json"))]
    atomic_write_text(prefix.with_suffix(".json"),
                      json.dumps(doc, indent=1, allow_nan=False) + "\n")
    if report.markdown is not None:
        atomic_write_text(prefix.with_suffix(".md"), report.markdown)
        written.insert(0, str(prefix.with_suffix(".md")))
    print(f"wrote {', '.join([*written, *report.files])}")
    return report.status


def _json_ready(value: Any) -> Any:
    """``value`` with every non-finite float as None (JSON has no NaN or infinity)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value

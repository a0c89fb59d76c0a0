"""Atomic file output: write to a temporary file beside the target, then rename over it.

An interrupted run therefore leaves either the old file or the complete new one, never a
truncated file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from crh_opt.errors import OptionError


def check_writable(path: str | Path, what: str = "output") -> Path:
    """Fail early, with a one-line error, if ``path`` cannot be written.

    Parameters
    ----------
    path : str or Path
        The file that will be written.
    what : str
        What the file is, for the message (e.g. ``"--out"``).

    Returns
    -------
    Path
        The path.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OptionError(f"{what} {p}: is a directory")
    if not parent.is_dir():
        raise OptionError(f"{what} {p}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise OptionError(f"{what} {p}: directory {parent} is not writable")
    return p


def atomic_write(path: str | Path, writer: Callable[[IO[bytes]], None]) -> None:
    """Write ``path`` atomically; ``writer`` receives a binary file object to fill.

    Parameters
    ----------
    path : str or Path
        Destination.
    writer : callable
        Called with the open temporary file.
    """
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            writer(fh)
            fh.flush()
            os.fsync(fh.fileno())
        publish(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def publish(tmp: str | Path, path: str | Path) -> None:
    """Give a finished temporary file the usual permissions and rename it over ``path``.

    Parameters
    ----------
    tmp : str or Path
        The complete temporary file (``mkstemp`` creates it readable by its owner only).
    path : str or Path
        Destination.
    """
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Parameters
    ----------
    path : str or Path
        Destination.
    text : str
        Content.
    """
    data = text.encode("utf-8")

    def write(fh: IO[bytes]) -> None:
        fh.write(data)

    atomic_write(path, write)


def dumps(doc: Any) -> str:
    """JSON text of ``doc`` (never NaN or infinity).

    Parameters
    ----------
    doc : Any
        A JSON-serialisable value.

    Returns
    -------
    str
        Indented JSON.
    """
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"


# The toolkit's file formats, for messages that say what a file given in the wrong place is.
FORMATS: dict[str, str] = {
    "crh-scenario/1": "a scenario file",
    "crh-result/1": "a mission result (crh-opt simulate --json --out)",
    "crh-sweep-row/1": "a sweep file (crh-opt sweep --out)",
    "crh-bound/1": "a bound document (crh-opt bound --json)",
    "crh-table/1": "a table (crh-opt table)",
    "crh-table-multi/1": "a table (crh-opt table)",
    "crh-compare/1": "a comparison (crh-opt compare --format json)",
    "crh-sweep-summary/1": "a sweep summary (crh-opt sweep-report)",
}


def known_format(text: str) -> str | None:
    """The format of a toolkit file whose text is ``text``, if it is one of `FORMATS`.

    A JSON document's ``format`` field, or the first line's of a JSONL file (a sweep).

    Parameters
    ----------
    text : str
        The file's text.

    Returns
    -------
    str or None
        The format (``"crh-result/1"``, ...), or None.
    """
    for candidate in (text, text.split("\n", 1)[0]):
        try:
            doc = json.loads(candidate)
        except (json.JSONDecodeError, RecursionError):
            continue
        fmt = doc.get("format") if isinstance(doc, dict) else None
        if isinstance(fmt, str) and fmt in FORMATS:
            return fmt
    return None

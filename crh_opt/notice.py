"""One line on stderr when something takes long: compiling kernels on a first run, say.

`waiting` wraps a piece of work that is usually quick but can take long once (numba compiling
kernels into its cache on the first run, which takes up to a minute): if the work is still
running after `AFTER` seconds, one line naming it goes to stderr, so that a first run never
looks like a hang. Nothing is printed for quick work, nothing ever goes to stdout (so
``--json`` output stays clean), and each label is announced at most once per process.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Iterator

AFTER = 2.0
"""Seconds of work after which `waiting` says what it is waiting for."""

_said: set[str] = set()
_lock = threading.Lock()


@contextlib.contextmanager
def waiting(what: str, after: float = AFTER) -> Iterator[None]:
    """Say ``crh-opt: WHAT ...`` on stderr if the block is still running after ``after`` s.

    Parameters
    ----------
    what : str
        What the block does, for the line (``"compiling the team kernels (first run only)"``).
    after : float
        Seconds before the line is printed.

    Yields
    ------
    None
        The block runs in the calling thread; a timer thread only prints.

    Notes
    -----
    Only the first block of a label gets a timer: what can take long (a compile) happens once
    per process, and a thread per call would cost the hot paths that wrap every P_k.
    """
    with _lock:
        first = what not in _said
        _said.add(what)  # announced, or known quick: no timer again
    if not first:
        yield
        return
    printed = threading.Event()

    def say() -> None:
        if not printed.is_set():
            printed.set()
            print(f"crh-opt: {what} ...", file=sys.stderr, flush=True)

    timer = threading.Timer(after, say)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()

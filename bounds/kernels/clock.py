"""The wall clock, callable from compiled code.

Only the opt-in deadlines of the search and the local search read it: by default both stop on
work, so that their results do not depend on the machine's load.
"""

from __future__ import annotations

import time

import numba as nb


@nb.njit(cache=True)
def now() -> float:
    """Wall clock (``time.perf_counter``), callable from compiled code.

    Returns
    -------
    float
        Seconds.
    """
    with nb.objmode(t="float64"):
        t = time.perf_counter()
    return t

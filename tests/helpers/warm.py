"""Compile (or load) the numba kernels once for a whole test run, before the xdist workers start.

numba's ``cache=True`` writes each compiled kernel next to its source (``__pycache__``), and
every later process loads it from there; but two workers that reach the same cold kernel at
once both compile it (numba has no lock), and on a fresh clone the team kernels alone take
about 90 CPU seconds. `tests/conftest.py` therefore runs this module in two processes at once,
one per group below (so the two cores compile different kernels), before the workers start;
on a warm cache each process only loads the kernels, in about 2 s.

The work is the smallest that reaches each kernel with the argument types the toolkit passes:
every formulation on a two-vehicle and a three-vehicle mission (a few control steps each), every
bound method and policy on the two-vehicle one (numba specialises on types, not sizes; kernels
only larger missions reach compile when a test first needs them). A task that fails is left for
the tests to report.

Run as ``python -m helpers.warm GROUP`` (with ``tests`` on the path), GROUP one of `GROUPS`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

Task = Callable[[], object]


def _missions() -> list[object]:
    from crh_opt.workflow.families import get_family

    return [get_family("m2n4").generate(0), get_family("m3n6-failures").generate(0)]


def _formulations(names: tuple[str, ...] | None, exclude: tuple[str, ...] = ()) -> list[Task]:
    import crh_opt
    from crh_opt.crh import FORMULATIONS
    from crh_opt.sim import RunControl

    chosen = [f for f in (names or tuple(FORMULATIONS)) if f in FORMULATIONS and f not in exclude]
    return [lambda f=f, sc=sc: crh_opt.simulate(sc, formulation=f,
                                                 control=RunControl(max_steps=3))
            for f in chosen for sc in _missions()]


def _bounds() -> list[Task]:
    from crh_opt.workflow.bounding import BOUNDS, compute_bound

    return [lambda b=b: compute_bound(_missions()[0], b) for b in BOUNDS]


def _policies() -> list[Task]:
    import crh_opt
    from crh_opt.sim import policy_names

    return [lambda p=p: crh_opt.simulate(_missions()[0], policy=p)
            for p in policy_names() if p != "crh"]


# The team kernels (the team and recommended formulations) are about half the compile work.
TEAM = ("team", "recommended")
GROUPS: dict[str, Callable[[], list[Task]]] = {
    "team": lambda: _formulations(TEAM),
    "rest": lambda: [*_formulations(None, exclude=TEAM), *_bounds(), *_policies()],
}


def main(group: str) -> int:
    """Run every task of ``group``; the number that failed is the exit status (at most 1)."""
    failed = 0
    for task in GROUPS[group]():
        try:
            task()
        except Exception as exc:  # the tests report it properly
            failed = 1
            print(f"warm-up task failed: {type(exc).__name__}: {exc}", file=sys.stderr)
    return failed


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

"""Which features of the objective a problem uses, so fast kernels can refuse what they lack.

Each compiled evaluator in ``solvers`` transcribes a known version of J. Before using one, a
solver asks `unsupported` whether the problem needs anything that evaluator does not model; if
so it falls back to `PkProblem.objective_batch`, the one definition of J, rather than give a
wrong number. Fields of `TargetArrays` or `PkProblem` that this module does not know (added to
the core later) count as unsupported unless they hold their default value.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from crh_opt.crh.problem import PkProblem

KNOWN_TARGET_FIELDS = frozenset({
    "positions", "r_max", "deadline", "alpha", "beta", "size", "capture_offset", "d_star",
    "p_max", "p_min", "decay", "single_p_min", "continuation", "wait", "team_size",
})
KNOWN_PROBLEM_FIELDS = frozenset({
    "time", "horizon", "action_horizon", "positions", "speeds", "headings", "vehicle_index",
    "target_index", "targets", "turn_weight", "formulation", "_evaluations",
})


def features(problem: PkProblem) -> set[str]:
    """The objective features ``problem`` uses.

    Parameters
    ----------
    problem : PkProblem
        The problem.

    Returns
    -------
    set of str
        Some of ``turn_weight``, ``capture_offset``, ``wait``, ``lookahead``, ``teams`` (a
        target needs more than two vehicles), and
        ``unknown:<field>`` for core fields this module does not know that are not at default.
    """
    out: set[str] = set()
    tg = problem.targets
    if problem.turn_weight:
        out.add("turn_weight")
    if np.any(tg.capture_offset != 0.0):
        out.add("capture_offset")
    if getattr(tg, "wait", False):
        out.add("wait")
    if getattr(tg, "continuation", None) is not None:
        out.add("lookahead")
    if getattr(tg, "team_size", None) is not None:
        out.add("teams")
    for obj, known in ((tg, KNOWN_TARGET_FIELDS), (problem, KNOWN_PROBLEM_FIELDS)):
        for f in dataclasses.fields(obj):
            if f.name in known:
                continue
            value = getattr(obj, f.name)
            default = f.default if f.default is not dataclasses.MISSING else None
            if f.default_factory is not dataclasses.MISSING:
                default = f.default_factory()
            if value is not default and not _equal(value, default):
                out.add(f"unknown:{f.name}")
    return out


def unsupported(problem: PkProblem, supported: frozenset[str]) -> set[str]:
    """Features of ``problem`` outside ``supported``.

    Parameters
    ----------
    problem : PkProblem
        The problem.
    supported : frozenset of str
        What the caller's evaluator models.

    Returns
    -------
    set of str
        Empty when the evaluator can be used.
    """
    return features(problem) - supported


def _equal(a: object, b: object) -> bool:
    try:
        return bool(np.all(np.asarray(a) == np.asarray(b)))
    except (TypeError, ValueError):
        return False


__all__ = ["KNOWN_PROBLEM_FIELDS", "KNOWN_TARGET_FIELDS", "features", "unsupported"]

"""The rollout objective of P_k, and the base policy's headings (docs/model.md, *Rollout*).

`rollout_values` scores heading vectors: the expected reward captured while flying them for
one step, as the simulator counts it, plus the plan's value from the state reached.
`plan_headings` are the base policy's headings (every vehicle at its next visit), and
`member_targets` says which target each vehicle flies to.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from crh_opt.notice import waiting
from crh_opt.team import _kernels as kern
from crh_opt.team.arrays import TeamArrays, as_int64_2d, normalized
from crh_opt.team.plan import KERNELS_NOTICE, TeamPlan, routes_for


def rollout_values(
    arrays: TeamArrays,
    teams: np.ndarray,
    routes: np.ndarray,
    headings: np.ndarray,
    step: float,
    prepared: PreparedRollout | None = None,
) -> np.ndarray:
    """Score candidate heading vectors: captures during ``step`` plus the plan's continuation.

    Parameters
    ----------
    arrays : TeamArrays
        The problem at time t.
    teams : numpy.ndarray
        (K, b) local vehicle indices, -1 padded.
    routes : numpy.ndarray
        (K, L) the plan's routes, -1 padded.
    headings : numpy.ndarray
        (B, M) candidate headings in radians (or (M,) for one).
    step : float
        How long each candidate is flown, h >= 0.
    prepared : PreparedRollout, optional
        `prepare_rollout` of the same arrays, teams, routes and step, for many calls on one
        plan (P_k's solver scores hundreds of batches): the same values, with the per-plan
        work done once (``arrays``, ``teams``, ``routes`` and ``step`` are then not read).

    Returns
    -------
    numpy.ndarray
        (B,) in-step expected reward plus `plan_value` from the reached state (module
        docstring).
    """
    if prepared is not None:
        u = np.ascontiguousarray(np.atleast_2d(headings), dtype=np.float64)
        if u.shape[1] != prepared.arrays.positions.shape[0]:
            raise ValueError("headings must have one column per vehicle")
        return _call("rows", kern.rollout_rows, prepared.arrays, prepared.kernel,
                     prepared.routes, u, prepared.step)
    a = normalized(arrays)
    t = as_int64_2d(teams)
    r = routes_for(routes, t.shape[0], a.y.shape[0])
    u = np.ascontiguousarray(np.atleast_2d(headings), dtype=np.float64)
    if u.shape[1] != a.positions.shape[0]:
        raise ValueError("headings must have one column per vehicle")
    if not step >= 0.0:
        raise ValueError("step must be >= 0")
    with waiting(KERNELS_NOTICE):
        return np.asarray(kern.rollout_kernel(a, t, r, u, float(step)))


@dataclass(frozen=True)
class PreparedRollout:
    """`rollout_values`' inputs for one plan and step, checked and gathered once.

    Attributes
    ----------
    arrays : TeamArrays
        The problem, normalized.
    routes : numpy.ndarray
        The plan's routes, (K, L >= 1) int64.
    step : float
        How long candidates are flown.
    kernel : crh_opt.team._kernels.Rollout
        Reachable targets per vehicle and the team tables.
    """

    arrays: TeamArrays
    routes: np.ndarray
    step: float
    kernel: kern.Rollout


# Kernels called at least once in this process: later calls skip `waiting`, whose timer
# thread would cost more than a batch of rollouts (P_k's solver calls hundreds per step).
_READY: set[str] = set()


def _call(name: str, kernel: Callable[..., Any], *args: Any) -> np.ndarray:
    """``kernel(*args)`` as an array; the first call in a process under `waiting`."""
    if name in _READY:
        return np.asarray(kernel(*args))
    with waiting(KERNELS_NOTICE):
        out = np.asarray(kernel(*args))
    _READY.add(name)
    return out


def prepare_rollout(arrays: TeamArrays, teams: np.ndarray, routes: np.ndarray,
                    step: float) -> PreparedRollout:
    """The part of `rollout_values` that depends on the plan and step only, to reuse.

    Parameters
    ----------
    arrays : TeamArrays
        The problem at time t.
    teams, routes : numpy.ndarray
        The plan, as for `rollout_values`.
    step : float
        How long candidates are flown.

    Returns
    -------
    PreparedRollout
        For ``rollout_values(..., prepared=)``.
    """
    if not step >= 0.0:
        raise ValueError("step must be >= 0")
    a = normalized(arrays)
    t = as_int64_2d(teams)
    r = routes_for(routes, t.shape[0], a.y.shape[0])
    with waiting(KERNELS_NOTICE):
        kernel = kern.rollout_prepare(a, t, r, float(step))
    return PreparedRollout(arrays=a, routes=r, step=float(step), kernel=kernel)


def plan_headings(
    arrays: TeamArrays, plan: TeamPlan, fallback: ArrayLike | None = None
) -> np.ndarray:
    """Headings pointing every vehicle at the next target it is used for (`member_targets`).

    Parameters
    ----------
    arrays : TeamArrays
        The problem.
    plan : TeamPlan
        The plan.
    fallback : array_like, optional
        (M,) headings for vehicles without a next target (default 0).

    Returns
    -------
    numpy.ndarray
        (M,) headings in radians.
    """
    m = arrays.positions.shape[0]
    out = np.zeros(m) if fallback is None else np.array(fallback, dtype=float).reshape(m)
    nxt = member_targets(arrays, plan)
    for i in range(min(m, nxt.size)):
        if nxt[i] >= 0:
            d = np.asarray(arrays.y[nxt[i]], dtype=float) - arrays.positions[i]
            out[i] = math.atan2(d[1], d[0])
    return out


def member_targets(arrays: TeamArrays, plan: TeamPlan) -> np.ndarray:
    """The target each vehicle heads for next under the plan, -1 if none.

    In a team of at most b_j members that is the team's next target (`TeamPlan.next_targets`);
    a spare member of a larger team heads for the first target of the route it is used for
    (the value model's spare rule).

    Parameters
    ----------
    arrays : TeamArrays
        The problem.
    plan : TeamPlan
        The plan.

    Returns
    -------
    numpy.ndarray
        (M,) int64 local target indices.
    """
    a = normalized(arrays)
    t = as_int64_2d(plan.teams)
    r = routes_for(plan.routes, t.shape[0], a.y.shape[0])
    return np.asarray(kern.member_targets(a, t, r))

"""A feasible sequence of the step model, for any N: its value is a lower bound on the optimum.

Every upper bound is reported beside the value of a real sequence, so each report can say how
tight the bound is (``gap = bound / feasible - 1``; the optimum lies in between).

Heuristic (compiled, `bounds.kernels.heuristics`): three greedy constructions (largest reward now;
earliest capture; largest reward per unit of time), each improved by relocation local search (move
one target to another position, re-choosing each later visit's lead and helper greedily, accept any
improvement, until none helps or the time budget ends). The best sequence found is replayed with
`bounds.model.StepModel.replay`. OR-Tools routing was not used: its objectives are additive arc
costs, while the step model's value depends on the absolute visit times and the helper's position,
which only a direct evaluation of the sequence captures.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from bounds.model import StepModel, Visit

RULES = ("reward", "earliest", "rate")


@dataclass(frozen=True)
class Feasible:
    """A feasible sequence and its value.

    Attributes
    ----------
    value : float
        Total reward of the sequence under the step model.
    completion_time : float or None
        Time of its last visit (None when there are no targets).
    visits : tuple of Visit
        The sequence, replayed.
    kernel_sequence : numpy.ndarray
        The same sequence as kernel rows (target, pair index), shape (N, 2).
    earliest_completion : float or None
        Smallest last-visit time among the sequences built (an incumbent for the minimum
        completion time).
    earliest_sequence : numpy.ndarray
        The sequence achieving it, kernel rows.
    elapsed_s : float
        Wall time.
    moves : int
        Relocation moves evaluated.
    start : str
        Which greedy rule the best sequence started from.
    stopped : bool
        True if the local search stopped at the time budget rather than at a local optimum.
    """

    value: float
    completion_time: float | None
    visits: tuple[Visit, ...]
    kernel_sequence: np.ndarray
    earliest_completion: float | None
    earliest_sequence: np.ndarray
    elapsed_s: float
    moves: int
    start: str
    stopped: bool


def feasible_sequence(model: StepModel, time_limit: float = 2.0) -> Feasible:
    """Build a good feasible sequence within ``time_limit`` seconds (module docstring).

    Parameters
    ----------
    model : StepModel
        The model.
    time_limit : float
        Budget for the local search, seconds (the greedy constructions always run).

    Returns
    -------
    Feasible
        The best sequence found.
    """
    from bounds import kernels as K

    K.warm_up()
    started = time.perf_counter()
    n = model.num_targets
    empty = np.zeros((0, 2), dtype=np.int64)
    if n == 0:
        return Feasible(0.0, None, (), empty, None, empty, 0.0, 0, "none", False)
    arrays = model.kernel_arrays()
    deadline = started + time_limit
    starts = []
    for rule in range(len(RULES)):
        seq = K.greedy(arrays, rule)
        value, t_end = K.sequence_value(arrays, seq)
        starts.append((float(value), float(t_end), rule, seq))
    earliest = min(starts, key=lambda s: s[1])
    best = max(starts, key=lambda s: s[0])
    moves = 0
    stopped = False
    # Improve the best start first: if the budget runs out, it is the one that mattered.
    for _value, _t, rule, seq in sorted(starts, key=lambda s: -s[0]):
        if time.perf_counter() >= deadline:
            stopped = True
            break
        new_seq, new_value, tried, hit = K.improve(arrays, seq, deadline)
        moves += int(tried)
        stopped = stopped or bool(hit)
        new_value, t_end = K.sequence_value(arrays, new_seq)
        if new_value > best[0]:
            best = (float(new_value), float(t_end), rule, new_seq)
        if t_end < earliest[1]:
            earliest = (float(new_value), float(t_end), rule, new_seq)
    pairs = model.pairs
    visits = tuple(model.replay([(int(j), int(pairs[q, 0]), int(pairs[q, 1]))
                                 for j, q in best[3]]))
    return Feasible(
        value=best[0],
        completion_time=best[1],
        visits=visits,
        kernel_sequence=np.array(best[3], dtype=np.int64),
        earliest_completion=earliest[1],
        earliest_sequence=np.array(earliest[3], dtype=np.int64),
        elapsed_s=time.perf_counter() - started,
        moves=moves,
        start=RULES[best[2]],
        stopped=stopped,
    )


def shared_feasible(model: StepModel, time_limit: float, shared: dict[str, Any]) -> Feasible:
    """`feasible_sequence`, computed once per model and kept in ``shared["feasible"]``.

    Parameters
    ----------
    model : StepModel
        The model.
    time_limit : float
        Budget if it has to be computed.
    shared : dict
        Cache shared by the methods run on the same model.

    Returns
    -------
    Feasible
        The cached or new feasible sequence.
    """
    cached = shared.get("feasible")
    if isinstance(cached, Feasible):
        return cached
    feas = feasible_sequence(model, time_limit)
    shared["feasible"] = feas
    return feas

"""A feasible sequence of the step model, for any N: its value is a lower bound on the optimum.

Every upper bound is reported beside the value of a real sequence, so each report can say how
tight the bound is (``gap = bound / feasible - 1``; the optimum lies in between).

Heuristic (compiled, `bounds.kernels.heuristics`): three greedy constructions (largest reward now;
earliest capture; largest reward per unit of time), each improved by relocation local search (move
one target to another position, re-choosing each later visit's lead and helper greedily, accept any
improvement, until none helps or the work budget of relocation moves ends). The best sequence
found is replayed with
`bounds.model.StepModel.replay`. OR-Tools routing was not used: its objectives are additive arc
costs, while the step model's value depends on the absolute visit times and the helper's position,
which only a direct evaluation of the sequence captures.

Teams of b > 2 (`bounds.model`): the compiled kernels know pairs only, so a model with such
targets gets the same three greedy rules and relocation search in Python, each visit's lead
chosen as the best for that visit and its helpers the ``b_j - 1`` others nearest the target at
the lead's arrival (ties to the lower index); every sequence it reports is a sequence of the
team model, replayed by `bounds.model.StepModel.replay`, so its value is still a lower bound on
the team model's optimum. ``kernel_sequence`` and ``earliest_sequence`` are then empty.

The budget is work (``max_moves``), never wall-clock time by default, so the same model gives the
same sequence on any machine under any load. A ``time_limit`` can be added; when it is what
stopped the search, `Feasible.limit` is ``"time_limit"`` and the result is not reproducible.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from bounds.model import StepModel, Visit
from bounds.options import FEASIBLE_MOVES

RULES = ("reward", "earliest", "rate")

# Relocation moves for all three starts together (the default budget; its choice is explained
# at `bounds.options.FEASIBLE_MOVES`).
MAX_MOVES = FEASIBLE_MOVES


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
        True if the local search stopped at a budget rather than at a local optimum.
    limit : str
        What stopped it: ``"none"`` (a local optimum), ``"max_moves"`` (the work budget:
        reproducible) or ``"time_limit"`` (the opt-in wall-clock budget: not reproducible).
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
    limit: str = "none"


def feasible_sequence(model: StepModel, time_limit: float | None = None,
                      max_moves: int = MAX_MOVES) -> Feasible:
    """Build a good feasible sequence within ``max_moves`` relocation moves (module docstring).

    Parameters
    ----------
    model : StepModel
        The model.
    time_limit : float, optional
        Wall-clock budget for the local search, seconds, on top of ``max_moves`` (the greedy
        constructions always run). None (the default) keeps the result reproducible.
    max_moves : int
        Relocation moves for the three local searches together (0: until a local optimum).

    Returns
    -------
    Feasible
        The best sequence found.
    """
    from bounds import kernels as K
    from bounds.kernels.heuristics import DEADLINE, MOVE_LIMIT

    started = time.perf_counter()
    n = model.num_targets
    empty = np.zeros((0, 2), dtype=np.int64)
    if n == 0:
        return Feasible(0.0, None, (), empty, None, empty, 0.0, 0, "none", False)
    if model.needs_teams:
        return _team_feasible(model, time_limit, max_moves, started)
    K.warm_up()
    started = time.perf_counter()
    arrays = model.kernel_arrays()
    deadline = math.inf if time_limit is None else started + time_limit
    starts = []
    for rule in range(len(RULES)):
        seq = K.greedy(arrays, rule)
        value, t_end = K.sequence_value(arrays, seq)
        starts.append((float(value), float(t_end), rule, seq))
    earliest = min(starts, key=lambda s: s[1])
    best = max(starts, key=lambda s: s[0])
    moves = 0
    limit = "none"
    # Improve the best start first: if the budget runs out, it is the one that mattered. The
    # sort is stable, so ties keep the rule order and the result stays deterministic.
    for _value, _t, rule, seq in sorted(starts, key=lambda s: -s[0]):
        left = max_moves - moves if max_moves > 0 else 0
        if max_moves > 0 and left <= 0:
            limit = "max_moves"
            break
        if time_limit is not None and time.perf_counter() >= deadline:
            limit = "time_limit"
            break
        new_seq, new_value, tried, stop = K.improve(arrays, seq, deadline, left)
        moves += int(tried)
        if stop == DEADLINE:
            limit = "time_limit"
        elif stop == MOVE_LIMIT and limit == "none":
            limit = "max_moves"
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
        stopped=limit != "none",
        limit=limit,
    )


def _team_feasible(model: StepModel, time_limit: float | None, max_moves: int,
                   started: float) -> Feasible:
    """`feasible_sequence` for a model with teams of b > 2 (module docstring), in Python."""
    deadline = math.inf if time_limit is None else started + time_limit
    starts = []
    for rule in range(len(RULES)):
        order = _team_greedy(model, rule)
        value, t_end = _team_value(model, order)
        starts.append((value, t_end, rule, order))
    earliest = min(starts, key=lambda s: s[1])
    best = max(starts, key=lambda s: s[0])
    moves = 0
    limit = "none"
    for _value, _t, rule, order in sorted(starts, key=lambda s: -s[0]):
        left = max_moves - moves if max_moves > 0 else 0
        if max_moves > 0 and left <= 0:
            limit = "max_moves"
            break
        if time.perf_counter() >= deadline:
            limit = "time_limit"
            break
        new_order, tried, stop = _team_improve(model, order, deadline, left)
        moves += tried
        if stop == "time_limit" or (stop == "max_moves" and limit == "none"):
            limit = stop
        value, t_end = _team_value(model, new_order)
        if value > best[0]:
            best = (value, t_end, rule, new_order)
        if t_end < earliest[1]:
            earliest = (value, t_end, rule, new_order)
    visits = tuple(_team_visits(model, best[3]))
    empty = np.zeros((0, 2), dtype=np.int64)
    return Feasible(
        value=best[0], completion_time=best[1], visits=visits, kernel_sequence=empty,
        earliest_completion=earliest[1], earliest_sequence=empty,
        elapsed_s=time.perf_counter() - started, moves=moves, start=RULES[best[2]],
        stopped=limit != "none", limit=limit)


def _team_best_visit(model: StepModel, pos: np.ndarray, t: float, j: int
                     ) -> tuple[Visit, np.ndarray]:
    """The best visit of target j from ``pos`` at ``t``: most reward, then earliest."""
    m = model.num_vehicles
    b = model.team_size(j)
    y = model.target_positions[j]
    dist = np.sqrt(((pos - y) ** 2).sum(axis=1))
    best: tuple[Visit, np.ndarray] | None = None
    for a in range(m):
        if b == 2:
            choices: list[int | tuple[int, ...]] = [h for h in range(m) if h != a]
        elif b > m:
            choices = [()]
        else:
            flight = dist[a] / model.speeds[a]
            gap = np.maximum(dist - model.speeds * flight, 0.0)
            others = sorted((i for i in range(m) if i != a), key=lambda i: (gap[i], i))
            choices = [tuple(others[: b - 1])]
        for h in choices:
            v, new = model.visit(pos, t, j, a, h)
            if best is None or (v.reward, -v.time) > (best[0].reward, -best[0].time):
                best = (v, new)
    assert best is not None
    return best


def _team_visits(model: StepModel, order: list[int]) -> list[Visit]:
    """The visits of ``order`` (targets), each visit chosen by `_team_best_visit`."""
    pos = np.array(model.vehicle_positions, dtype=float)
    t = model.start_time
    out = []
    for j in order:
        v, pos = _team_best_visit(model, pos, t, j)
        t = v.time
        out.append(v)
    return out


def _team_value(model: StepModel, order: list[int]) -> tuple[float, float]:
    visits = _team_visits(model, order)
    return math.fsum(v.reward for v in visits), (visits[-1].time if visits else model.start_time)


def _team_greedy(model: StepModel, rule: int) -> list[int]:
    """A greedy order: largest reward now, earliest capture, or largest reward per time."""
    left = list(range(model.num_targets))
    pos = np.array(model.vehicle_positions, dtype=float)
    t = model.start_time
    order: list[int] = []
    while left:
        pick: tuple[float, int, Visit, np.ndarray] | None = None
        for j in left:
            v, new = _team_best_visit(model, pos, t, j)
            if rule == 0:
                key = v.reward
            elif rule == 1:
                key = -v.time
            else:
                key = v.reward / max(v.time - t, 1e-12)
            if pick is None or key > pick[0]:
                pick = (key, j, v, new)
        assert pick is not None
        _key, j, v, pos = pick
        t = v.time
        order.append(j)
        left.remove(j)
    return order


def _team_improve(model: StepModel, order: list[int], deadline: float, budget: int
                  ) -> tuple[list[int], int, str]:
    """Relocation local search on the order (first improvement), within ``budget`` moves."""
    value, _t = _team_value(model, order)
    tried = 0
    n = len(order)
    improved = True
    while improved:
        improved = False
        for i in range(n):
            for k in range(n):
                if k == i:
                    continue
                if budget > 0 and tried >= budget:
                    return order, tried, "max_moves"
                if time.perf_counter() >= deadline:
                    return order, tried, "time_limit"
                trial = order[:i] + order[i + 1:]
                trial.insert(k, order[i])
                tried += 1
                v, _t = _team_value(model, trial)
                if v > value + 1e-12:
                    order, value, improved = trial, v, True
                    break
            if improved:
                break
    return order, tried, "none"


def shared_feasible(model: StepModel, time_limit: float | None, shared: dict[str, Any],
                    max_moves: int = MAX_MOVES) -> Feasible:
    """`feasible_sequence`, computed once per model and kept in ``shared["feasible"]``.

    Parameters
    ----------
    model : StepModel
        The model.
    time_limit : float, optional
        Opt-in wall-clock budget if it has to be computed (None: work only).
    shared : dict
        Cache shared by the methods run on the same model.
    max_moves : int
        Work budget if it has to be computed.

    Returns
    -------
    Feasible
        The cached or new feasible sequence.
    """
    cached = shared.get("feasible")
    if isinstance(cached, Feasible):
        return cached
    feas = feasible_sequence(model, time_limit, max_moves)
    shared["feasible"] = feas
    return feas

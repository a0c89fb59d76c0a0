"""The paper's exhaustive-search bound (Section III-B), exact and fast.

The model is `bounds.model`'s: every order of the targets present at t = 0 and every (lead,
helper) choice per visit (the lead alone for M = 2, exactly the paper's search; M (M - 1) ordered
pairs for M > 2, the other vehicles holding position), scored with the step probability. The
bound is the largest total over all sequences; ``min_completion_time`` is the smallest last-visit
time over all sequences (the paper's "ES time lower bound").

Both are found by depth-first branch and bound (`bounds.kernels.branch_and_bound.search`),
children ordered most promising first:

- *reward*: a node is pruned when its collected reward plus an upper bound on what the remaining
  targets can add (the maximum-weight assignment of remaining targets to remaining visit
  positions, each position at its earliest possible time; derivation in
  `bounds.kernels.node_bounds`) falls below the incumbent. The first incumbent comes from
  `bounds.feasible`. A partial sequence is also dropped when another one reached the same state
  (the same visited targets, the same vehicle positions, identical vehicles interchangeable) no
  later and with no less reward (`bounds.kernels.memo`: the continuations of the two are the same
  visits, shifted in time, and rewards do not grow with time).
- *completion time*: a separate search, because pruning on reward says nothing about time: a node
  is pruned when a lower bound on its last visit time (``max_j E_j``, the spanning-tree bound
  from the node's state and, for two vehicles of equal speed, the separation tree and the
  shortest Hamiltonian path less the separation) exceeds the earliest completion found so far.

With two vehicles of equal speed, the separation argument (`bounds.kernels.node_bounds`: the
vehicle that did not lead a visit stays within the vehicles' current separation of that visit's
target) also raises the earliest times of the reward bound's visit positions. A child's bound is
computed only as far as needed to prune it (the cheap part first).

Pruning is exact (a relative slack of 1e-9 guards floating point), so it never changes either
result; the tests check it against plain enumeration (``prune=False``).

Emerging targets (``appears_at > 0``) are not in the paper's bound and not in this one; the status
names them. Models it cannot search are refused with status ``unsupported`` and no bound: moving
targets, and targets needing teams of b > 2 vehicles (the search enumerates (lead, helper) pairs;
the relaxations bound teams, `bounds.relaxation`).

Both searches share a work budget, ``max_nodes`` generated nodes: one that cannot
finish within it stops (status ``node_limit``) at the same point on every run, and its result is
null rather than a guess. An opt-in wall-clock ``time_limit`` can stop them too; the status then
starts ``time_limit`` and says the result is not reproducible.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from bounds.feasible import shared_feasible
from bounds.model import StepModel
from bounds.options import ExhaustiveOptions
from bounds.result import BoundResult, unsupported_status, with_model_status
from bounds.timebound import completion_time_lower_bound

CHECK_EVERY = 256
# log2 of the reward search's dominance table slots (`bounds.kernels.memo`): at most this, and
# no more than a model of N targets needs (`memo_bits`). 2**16 slots (4-5 MB at M <= 3) drop as
# many partial sequences at N = 14, M = 2 as 2**20; the completion-time search runs without the
# table (it drops few nodes there and costs more than it saves).
MEMO_BITS = 16


def memo_bits(num_targets: int) -> int:
    """log2 of the reward search's dominance table for N targets: ``min(MEMO_BITS, 2 N + 2)``.

    Parameters
    ----------
    num_targets : int
        N.

    Returns
    -------
    int
        The table's log2 size.
    """
    return min(MEMO_BITS, 2 * num_targets + 2)


def _stopped(stop: int, opts: ExhaustiveOptions, search: str) -> str:
    """Status prefix for a ``search`` that stopped with kernel status ``stop``."""
    from bounds.kernels.branch_and_bound import DEADLINE

    if stop == DEADLINE:
        return (f"time_limit: {search} stopped after {opts.time_limit:g} s (wall clock: not "
                f"reproducible)")
    return f"node_limit: {search} stopped at max_nodes = {opts.max_nodes}"


def sequence_count(num_targets: int, num_vehicles: int) -> int:
    """Number of sequences plain enumeration scores: ``N! (M (M - 1))^N``.

    Parameters
    ----------
    num_targets : int
        N.
    num_vehicles : int
        M.

    Returns
    -------
    int
        The count.
    """
    return math.factorial(num_targets) * (num_vehicles * (num_vehicles - 1)) ** num_targets


def sequence_count_log10(num_targets: int, num_vehicles: int) -> float:
    """``log10`` of `sequence_count`, finite for any size (the count itself overflows floats).

    Parameters
    ----------
    num_targets : int
        N.
    num_vehicles : int
        M.

    Returns
    -------
    float
        ``log10(N!) + N log10(M (M - 1))``.
    """
    pairs = num_vehicles * (num_vehicles - 1)
    if pairs <= 0:
        return 0.0
    return math.lgamma(num_targets + 1) / math.log(10) + num_targets * math.log10(pairs)


def exhaustive(model: StepModel, options: ExhaustiveOptions | None = None,
               shared: dict[str, Any] | None = None) -> BoundResult:
    """Run the exhaustive search (module docstring).

    Parameters
    ----------
    model : StepModel
        The model (targets present at t0).
    options : ExhaustiveOptions, optional
        Work limit (and opt-in time limit), size limit, pruning.
    shared : dict, optional
        Cache shared between methods on the same model (the feasible sequence).

    Returns
    -------
    BoundResult
        ``bound`` = the optimum, ``sequence`` = a best sequence, ``min_completion_time``.
    """
    from bounds import kernels as K

    opts = options or ExhaustiveOptions()
    shared = shared if shared is not None else {}
    jit_s = K.warm_up()
    started = time.perf_counter()
    n, m = model.num_targets, model.num_vehicles
    time_lb = completion_time_lower_bound(model)
    log_count = sequence_count_log10(n, m)
    info: dict[str, Any] = {"jit_s": jit_s, "prune": opts.prune,
                            "unpruned_sequences_log10": log_count}
    refused = unsupported_status(model, teams=False)
    if refused is not None:
        # The completion-time bound holds for teams of b (`bounds.timebound`), not for moving
        # targets.
        return BoundResult("exhaustive", model, None, refused, time.perf_counter() - started, 0,
                           time_lower_bound=None if model.unsupported else time_lb, info=info)
    if n == 0:
        return BoundResult("exhaustive", model, 0.0,
                           with_model_status("ok: no targets present at the start", model),
                           time.perf_counter() - started, 0, info=info)
    if n > opts.max_targets:
        return BoundResult(
            "exhaustive", model, None,
            with_model_status(f"too_large: {n} targets exceed max_targets = {opts.max_targets} "
                              f"(10^{log_count:.1f} sequences); use assignment or lp", model),
            time.perf_counter() - started, 0, time_lower_bound=time_lb, info=info)
    deadline = math.inf if opts.time_limit is None else started + opts.time_limit
    feas = shared_feasible(model, opts.feasible_time, shared, opts.feasible_moves)
    info["incumbent_s"] = feas.elapsed_s
    if feas.limit == "time_limit":
        info["incumbent_not_reproducible"] = True
    arrays = model.kernel_arrays()
    best, seq, leaves, nodes, stop, dropped = K.search(
        arrays, 0, opts.prune, 2 if opts.prune else 0, feas.value, feas.kernel_sequence,
        deadline, CHECK_EVERY, opts.max_nodes, memo_bits(n))
    reward_s = time.perf_counter() - started
    info.update(reward_search_s=reward_s, reward_nodes=int(nodes), reward_sequences=int(leaves),
                reward_dominated=int(dropped))
    pairs = model.pairs
    visits = tuple(model.replay([(int(j), int(pairs[q, 0]), int(pairs[q, 1])) for j, q in seq]))
    value = float(best)
    replayed = math.fsum(v.reward for v in visits)
    info["replayed_value"] = replayed
    status = "ok"
    min_time = None
    evaluations = int(leaves)
    if stop:
        status = (f"{_stopped(stop, opts, 'the reward search')}; feasible_value is the best "
                  f"sequence found, not a bound")
    elif opts.min_time:
        t_seq = feas.earliest_sequence
        t_inc = math.inf if feas.earliest_completion is None else feas.earliest_completion
        if visits[-1].time < t_inc:
            t_seq, t_inc = np.array(seq, dtype=np.int64), visits[-1].time
        # The budget is shared: the time search gets what the reward search left (at least one
        # node, since 0 would mean no limit).
        left = max(opts.max_nodes - int(nodes), 1)
        key, _tseq, tleaves, tnodes, tstop, tdropped = K.search(
            arrays, 1, opts.prune, 0, -t_inc, t_seq, deadline, CHECK_EVERY, left, 0)
        evaluations += int(tleaves)
        info.update(time_search_s=time.perf_counter() - started - reward_s,
                    time_nodes=int(tnodes), time_sequences=int(tleaves),
                    time_dominated=int(tdropped))
        if tstop:
            status = (f"{_stopped(tstop, opts, 'the minimum-completion-time search')}; the "
                      f"reward bound is exact")
        else:
            min_time = float(-key)
    return BoundResult(
        method="exhaustive",
        model=model,
        bound=None if stop else value,
        status=with_model_status(status, model),
        elapsed_s=time.perf_counter() - started,
        evaluations=evaluations,
        sequence=() if stop else visits,
        completion_time_of_best=None if stop else visits[-1].time,
        min_completion_time=min_time,
        time_lower_bound=time_lb,
        feasible_value=value if not stop else max(value, feas.value),
        feasible_completion_time=visits[-1].time,
        info=info,
    )


"""The paper's exhaustive-search bound (Section III-B), exact and fast.

Over every order of the targets present at t = 0 and every (lead, helper) choice per visit (the
step model, `bounds.model`), the bound is the largest total and ``min_completion_time`` the
smallest last-visit time (the paper's "ES time lower bound"). Both are found by depth-first
branch and bound (`bounds.kernels.branch_and_bound.search`): nodes are pruned by exact node
bounds (`bounds.kernels.node_bounds`) and dominated partial sequences dropped
(`bounds.kernels.memo`), which never changes either result; the tests check it against plain
enumeration (``prune=False``). Moving targets and teams of b > 2 are refused (``unsupported``).
Both searches share a work budget, ``max_nodes``: one that cannot finish within it stops
(``node_limit``) at the same point on every run, with a null result; an opt-in ``time_limit``
can stop them too (not reproducible). Derivation: docs/bounds.md, *The exhaustive search*.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from bounds.feasible import Feasible, shared_feasible
from bounds.model import KernelArrays, StepModel, Visit
from bounds.options import ExhaustiveOptions
from bounds.result import BoundResult, unsupported_status, with_model_status
from bounds.timebound import completion_time_lower_bound

if TYPE_CHECKING:
    from bounds.kernels.branch_and_bound import SearchResult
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
    """Run the exhaustive search (docs/bounds.md, *The exhaustive search*).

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
    early = unsupported_status(model, teams=False) if model.unsupported else None
    if early is not None:  # nothing to search: answer before compiling any kernel
        return BoundResult("exhaustive", model, None, early, 0.0, 0, info={"jit_s": 0.0})
    jit_s = K.warm_up()
    started = time.perf_counter()
    n, m = model.num_targets, model.num_vehicles
    time_lb = completion_time_lower_bound(model)
    log_count = sequence_count_log10(n, m)
    info: dict[str, Any] = {"jit_s": jit_s, "prune": opts.prune,
                            "unpruned_sequences_log10": log_count}
    refused = _refused(model, opts, time_lb, info, started)
    if refused is not None:
        return refused
    deadline = math.inf if opts.time_limit is None else started + opts.time_limit
    feas = shared_feasible(model, opts.feasible_time, shared, opts.feasible_moves)
    info["incumbent_s"] = feas.elapsed_s
    if feas.limit == "time_limit":
        info["incumbent_not_reproducible"] = True
    arrays = model.kernel_arrays()
    found = K.search(arrays, K.SearchOptions(
        K.REWARD, bool(opts.prune), 2 if opts.prune else 0, float(deadline),
        max_nodes=int(opts.max_nodes), memo_bits=memo_bits(n)), float(feas.value),
        feas.kernel_sequence)
    reward_s = time.perf_counter() - started
    info.update(reward_search_s=reward_s, reward_nodes=int(found.nodes),
                reward_sequences=int(found.leaves), reward_dominated=int(found.dominated))
    pairs = model.pairs
    visits = tuple(model.replay([(int(j), int(pairs[q, 0]), int(pairs[q, 1]))
                                 for j, q in found.sequence]))
    value = float(found.best)
    info["replayed_value"] = math.fsum(v.reward for v in visits)
    status, min_time, evaluations, stop = "ok", None, int(found.leaves), found.status
    if stop:
        status = (f"{_stopped(stop, opts, 'the reward search')}; feasible_value is the best "
                  f"sequence found, not a bound")
    elif opts.min_time:
        timed = _time_search(arrays, opts, feas, visits, found, deadline)
        evaluations += int(timed.leaves)
        info.update(time_search_s=time.perf_counter() - started - reward_s,
                    time_nodes=int(timed.nodes), time_sequences=int(timed.leaves),
                    time_dominated=int(timed.dominated))
        status, min_time = _time_status(timed, opts)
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


def _refused(model: StepModel, opts: ExhaustiveOptions, time_lb: float | None,
             info: dict[str, Any], started: float) -> BoundResult | None:
    """The result without a search: a model it cannot search, no targets, or too many."""
    n = model.num_targets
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
        log_count = info["unpruned_sequences_log10"]
        return BoundResult(
            "exhaustive", model, None,
            with_model_status(f"too_large: {n} targets exceed max_targets = {opts.max_targets} "
                              f"(10^{log_count:.1f} sequences); use assignment or lp", model),
            time.perf_counter() - started, 0, time_lower_bound=time_lb, info=info)
    return None


def _time_status(timed: SearchResult, opts: ExhaustiveOptions) -> tuple[str, float | None]:
    """The status after the completion-time search, and the minimum it found (None: stopped)."""
    if timed.status:
        return (f"{_stopped(timed.status, opts, 'the minimum-completion-time search')}; the "
                f"reward bound is exact"), None
    return "ok", float(-timed.best)


def _time_search(arrays: KernelArrays, opts: ExhaustiveOptions, feas: Feasible,
                 visits: tuple[Visit, ...], found: SearchResult, deadline: float
                 ) -> SearchResult:
    """The minimum-completion-time search, after the reward search ``found``.

    Its incumbent is the earlier of the feasible heuristic's earliest sequence and the reward
    search's best (``visits``). The node budget is shared: this search gets what the reward
    search left (at least one node, since 0 would mean no limit).
    """
    from bounds import kernels as K

    t_seq = feas.earliest_sequence
    t_inc = math.inf if feas.earliest_completion is None else feas.earliest_completion
    if visits[-1].time < t_inc:
        t_seq, t_inc = np.array(found.sequence, dtype=np.int64), visits[-1].time
    left = max(opts.max_nodes - int(found.nodes), 1)
    return K.search(arrays, K.SearchOptions(K.COMPLETION, bool(opts.prune), 0, float(deadline),
                                            max_nodes=left), -float(t_inc), t_seq)

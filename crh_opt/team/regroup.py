"""Regrouping: a local search over *which* vehicles form the teams of a team plan.

`crh_opt.team.plan.form_teams` groups vehicles by distance alone, and the team formulation keeps
its teams from step to step. Which vehicles fly together also decides which targets each team
can reach early, so the grouping is worth searching over with the routes. `regroup` does that
by first-improvement local search over two moves between two nearby teams p and q:

- *swap*: member u of p and member w of q change teams, each team keeping its route (for pairs
  the four swaps of two teams are their two other pairings, each with both assignments of the
  two routes);
- *move*: a member of p beyond the team size (a spare: the odd vehicle after a failure or a
  join) goes to q.

Each candidate grouping is scored by `crh_opt.team.plan.plan_routes` over the whole plan,
warm-started from the current routes (local search, no ruin-and-recreate rounds), and taken
when its plan value is higher by more than a relative 1e-10. So the plan's value never
decreases, which keeps the rollout's guarantee over its base plan (`crh_opt.team.context`).
Team pairs are tried nearest first (the least distance between their members), each team with its
``neighbours`` nearest teams; the scan goes round until a whole round of pairs gains nothing or
``evaluations`` candidates have been scored: bounded by work, not time, and deterministic. When
the grouping changed, a last `plan_routes` with ``restarts`` ruin-and-recreate rounds polishes
the routes.

Scoring the two teams alone, on the sub-problem of their members, their targets and the
unserved ones, would make a candidate cost a two-team plan whatever the fleet, but it cannot
take targets from the other teams, and it gave less: mean mission reward over the distance
grouping +2.3 % against +2.6 % on m10n50 seeds 0-9. The team formulation regroups only when its
plan starts cold (`crh_opt.team.context`), so a whole-plan score is paid once per mission.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from crh_opt.team import _kernels as kern
from crh_opt.team.arrays import TeamArrays, normalized
from crh_opt.team.config import TeamConfig
from crh_opt.team.plan import TeamPlan, focused, plan_routes


def _team_pairs(teams: np.ndarray, positions: np.ndarray, neighbours: int) -> list[tuple[int, int]]:
    """Pairs (p, q), p < q, each team with its ``neighbours`` nearest teams, nearest first."""
    k = teams.shape[0]
    pos = np.asarray(positions, dtype=float).reshape(-1, 2)
    m = pos.shape[0]
    # gap[p, q]: the least member-to-member distance, over every slot pair at once (a padding
    # slot points at an extra row and column of inf).
    dist = np.full((m + 1, m + 1), np.inf)
    dist[:m, :m] = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    slots = np.where(teams >= 0, teams, m)
    gap = np.full((k, k), np.inf)
    for a in range(slots.shape[1]):
        for b in range(slots.shape[1]):
            gap = np.minimum(gap, dist[slots[:, a][:, None], slots[:, b][None, :]])
    np.fill_diagonal(gap, np.inf)
    chosen: set[tuple[int, int]] = set()
    for p in range(k):
        for q in np.argsort(gap[p], kind="stable")[: min(neighbours, k - 1)]:
            chosen.add((min(p, int(q)), max(p, int(q))))
    return sorted(chosen, key=lambda pq: (gap[pq], pq))


def _candidates(mp: list[int], mq: list[int], team_size: int) -> list[tuple[list[int], list[int]]]:
    """Member lists of p and q one swap or one spare move away."""
    out = [([w if i == u else i for i in mp], [u if i == w else i for i in mq])
           for u in mp for w in mq]
    if len(mp) > team_size:
        out += [([i for i in mp if i != u], [*mq, u]) for u in mp]
    if len(mq) > team_size:
        out += [([*mp, w], [i for i in mq if i != w]) for w in mq]
    return out


def _rows(groups: list[list[int]]) -> np.ndarray:
    """Team rows: members ascending, -1 padded."""
    out = np.full((len(groups), max(len(g) for g in groups)), -1, dtype=np.int64)
    for k, g in enumerate(groups):
        out[k, : len(g)] = sorted(g)
    return out


def regroup(
    arrays: TeamArrays,
    plan: TeamPlan,
    config: TeamConfig,
    *,
    size: int | None = None,
    neighbours: int = 3,
) -> TeamPlan:
    """Improve the plan's grouping of vehicles into teams (module docstring).

    Parameters
    ----------
    arrays : TeamArrays
        The problem (`crh_opt.team.plan.team_arrays`).
    plan : TeamPlan
        The plan to start from (its teams and routes).
    config : TeamConfig
        ``regroup``: most candidate groupings scored (0: the plan is returned as it is);
        ``passes``, ``tolerance``, ``ruin``: the `crh_opt.team.plan.plan_routes` settings for
        scoring a candidate; ``restarts``: ruin-and-recreate rounds of a last plan search over
        the whole plan, run when the grouping changed.
    size : int, optional
        Members a team needs (default ``config.size``); only members beyond it may move to
        another team.
    neighbours : int
        Nearest teams each team is paired with.

    Returns
    -------
    TeamPlan
        The best plan found, never worse than ``plan``; its ``evaluations`` add the moves of
        every scoring local search.
    """
    team_size = config.size if size is None else size
    evaluations = config.regroup
    scoring = dataclasses.replace(config, restarts=0, cold_restarts=0)
    if neighbours < 1:
        raise ValueError("neighbours must be >= 1")
    if plan.teams.shape[0] < 2 or evaluations == 0:
        return plan
    groups = [[int(i) for i in row if i >= 0] for row in plan.teams]
    teams, routes, value = plan.teams, plan.routes, plan.value
    work, used = plan.evaluations, 0
    pairs = _team_pairs(plan.teams, arrays.positions, neighbours)
    # One problem for every candidate: its target distances are computed once. Above
    # FOCUS_ABOVE a candidate's search looks only at the moves next to the two teams it changes
    # (the others' routes are the current plan's, already improved).
    dd = kern.target_distances(normalized(arrays))
    focus = focused(arrays)
    idle, at = 0, 0
    while idle < len(pairs) and used < evaluations:
        p, q = pairs[at]
        gained = False
        for gp, gq in _candidates(groups[p], groups[q], team_size):
            if used >= evaluations:
                break
            trial_groups = [gp if k == p else gq if k == q else g for k, g in enumerate(groups)]
            live = None
            if focus:
                live = np.zeros(len(trial_groups), dtype=np.bool_)
                live[[p, q]] = True
            trial = plan_routes(arrays, _rows(trial_groups), routes, scoring, live=live,
                                distances=dd)
            used += 1
            work += trial.evaluations
            if trial.value > value + 1e-10 * abs(value):
                groups, teams, routes, value = trial_groups, trial.teams, trial.routes, trial.value
                gained = True
                break
        # A gain re-tries the same pair (its members moved); a round of pairs without one ends.
        idle = 0 if gained else idle + 1
        if not gained:
            at = (at + 1) % len(pairs)
    if config.restarts and value > plan.value:
        # The whole plan once more: targets may now move between any two teams.
        full = plan_routes(arrays, teams, routes, dataclasses.replace(config, cold_restarts=0),
                           distances=dd)
        return TeamPlan(teams=full.teams, routes=full.routes, value=full.value,
                        evaluations=work + full.evaluations)
    return TeamPlan(teams=teams, routes=routes, value=value, evaluations=work)

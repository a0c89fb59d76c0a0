"""The team formulation's part of P_k: teams, a warm-started team plan, and its rollout.

Under a formulation with ``team=True``, `build_problem` attaches a `TeamContext`: the vehicles
grouped in teams of ``team_size`` (`crh_opt.team.plan.form_teams`, keeping the previous step's
teams whose members are all alive), a plan of routes improved by local search from the previous
step's plan (`crh_opt.team.plan.plan_routes`: bounded by work, deterministic), and the step h_k.
At the first step the grouping itself is searched (`crh_opt.team.regroup`, ``team_regroup``
candidates): which vehicles fly together decides which targets each team reaches early.
The objective of P_k is then the rollout value (`crh_opt.team.plan.rollout_values`): the expected
reward captured while flying the headings for h_k, exactly as the simulator counts it, plus the
value of following the plan from the state reached. A heading set that flies every vehicle at
the next target of its team's route it is used for scores the plan's own value whenever nobody
reaches a disk within h_k (sequential consistency, `crh_opt.team.plan`), so the best heading set
found among candidates that include those headings never scores below the plan: the rollout
improves on its base plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from crh_opt.team.arrays import TeamArrays
from crh_opt.team.config import TeamConfig
from crh_opt.team.grouping import form_teams
from crh_opt.team.plan import TeamPlan, focused, plan_routes, remap_routes
from crh_opt.team.regroup import regroup as regroup_teams
from crh_opt.team.rollout import PreparedRollout, plan_headings, prepare_rollout, rollout_values


@dataclass(frozen=True, eq=False)
class TeamContext:
    """What the team objective needs at one t_k.

    Attributes
    ----------
    arrays : TeamArrays
        The decision vehicles and active targets at t_k.
    plan : TeamPlan
        Teams (local vehicle indices) and their routes (local target indices).
    step : float
        h_k: how long candidate headings are flown before the plan takes over.
    vehicle_index : numpy.ndarray
        Scenario index of each local vehicle (to carry the plan to the next step).
    target_index : numpy.ndarray
        Scenario index of each local target.
    build_s : float
        Wall-clock seconds `team_context` took to build it (teams, plan and, from cold, the
        grouping search; the kernels' first load or compile included): part of posing P_k.
    """

    arrays: TeamArrays
    plan: TeamPlan
    step: float
    vehicle_index: np.ndarray
    target_index: np.ndarray
    build_s: float = 0.0
    # The rollout's per-plan tables, gathered on the first `values` call and reused.
    _rollout: list[PreparedRollout] = field(default_factory=list, repr=False, compare=False)

    def values(self, headings: np.ndarray) -> np.ndarray:
        """Rollout values of heading vectors, shape (B, M) -> (B,).

        Parameters
        ----------
        headings : numpy.ndarray
            Candidate headings of the decision vehicles.

        Returns
        -------
        numpy.ndarray
            In-step expected reward plus the plan's value from the state reached.
        """
        if not self._rollout:
            self._rollout.append(prepare_rollout(self.arrays, self.plan.teams, self.plan.routes,
                                                 self.step))
        return rollout_values(self.arrays, self.plan.teams, self.plan.routes, headings, self.step,
                              prepared=self._rollout[0])

    def plan_headings(self, fallback: np.ndarray) -> np.ndarray:
        """Headings that fly every vehicle at its next target under the plan (the base policy).

        Parameters
        ----------
        fallback : numpy.ndarray
            (M,) headings of vehicles whose team has no target left.

        Returns
        -------
        numpy.ndarray
            (M,) headings.
        """
        return plan_headings(self.arrays, self.plan, fallback)


def team_context(
    arrays: TeamArrays,
    vehicle_index: np.ndarray,
    target_index: np.ndarray,
    config: TeamConfig,
    previous: TeamContext | None = None,
) -> TeamContext:
    """Form teams and plan their routes at t_k, warm-started from the previous step's plan.

    Parameters
    ----------
    arrays : TeamArrays
        The decision vehicles and active targets at t_k (`crh_opt.team.plan.team_arrays`).
    vehicle_index, target_index : numpy.ndarray
        Scenario indices of the decision vehicles and active targets.
    config : TeamConfig
        Team size b, step h_k, the plan search's budget and the grouping search's
        (``regroup``: candidate groupings scored when the plan starts cold, 0: never).
    previous : TeamContext, optional
        The previous step's context (its teams and routes seed this step's).

    Returns
    -------
    TeamContext
        The context.
    """
    started = time.perf_counter()
    team_size = config.size
    if arrays.need.size:
        # Teams at least as large as the largest b_j, so every target can be served.
        team_size = max(team_size, int(arrays.need.max()))
    prev_teams = warm = live = None
    if previous is not None:
        vmap = {int(v): i for i, v in enumerate(vehicle_index)}
        old = previous.plan.teams
        prev_teams = np.array([[vmap.get(int(previous.vehicle_index[x]), -1) if x >= 0 else -1
                                for x in row] for row in old], dtype=np.int64).reshape(old.shape)
    teams = form_teams(arrays.positions, arrays.speeds, team_size, previous=prev_teams)
    if previous is not None and prev_teams is not None:
        tmap = {int(t): j for j, t in enumerate(target_index)}
        target_map = np.array([tmap.get(int(t), -1) for t in previous.target_index],
                              dtype=np.int64)
        warm = remap_routes(prev_teams, previous.plan.routes, teams, target_map)
        if focused(arrays):
            live = _changed_teams(prev_teams, previous.plan.routes, teams, target_map,
                                  arrays.y.shape[0])
    plan = plan_routes(arrays, teams, warm, config, live=live)
    if config.regroup and previous is None:
        # Only from cold: regrouping again at appearances or failures gained nothing
        # measurable (docs/model.md, the team formulation), and it searches many whole plans.
        plan = regroup_teams(arrays, plan, config, size=team_size)
    return TeamContext(arrays=arrays, plan=plan, step=float(config.step),
                       vehicle_index=np.array(vehicle_index), target_index=np.array(target_index),
                       build_s=time.perf_counter() - started)


def _changed_teams(prev_teams: np.ndarray, prev_routes: np.ndarray, teams: np.ndarray,
                   target_map: np.ndarray, targets: int) -> np.ndarray | None:
    """Teams whose plan changed since the previous step, for a search focused on them.

    A team is unchanged when the previous step had a team of the same members and every target
    of its route is still present; a new team, or a route that lost a target, is changed. A
    target that appeared (more targets now than the previous step's still present) returns
    None: the whole plan is searched.
    """
    if targets > int((target_map >= 0).sum()):
        return None
    rows = {frozenset(int(i) for i in row if i >= 0): p for p, row in enumerate(prev_teams)}
    live = np.ones(teams.shape[0], dtype=np.bool_)
    for k, row in enumerate(teams):
        p = rows.get(frozenset(int(i) for i in row if i >= 0))
        if p is None:
            continue
        route = prev_routes[p][prev_routes[p] >= 0]
        live[k] = bool((target_map[route[route < target_map.size]] < 0).any()) or not route.size
    return live

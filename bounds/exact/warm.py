"""A first incumbent from the toolkit's best online controller (the team formulation).

The team formulation's simulated captures give an event sequence (target, lead, helper in
capture order); `bounds.exact.leaf.solve_sequence` then finds that sequence's best plan in (R),
which is at least as good as the simulated mission (the simulated trajectory is one of its
plans). Only the search's speed depends on it, never the validity of its bound.
"""

from __future__ import annotations

from bounds.exact.cheap import Event
from bounds.exact.kernels.scalars import EXCESS_MAX, FREE
from bounds.exact.leaf import LeafLimits, solve_sequence
from bounds.exact.mission import Mission
from bounds.exact.socp import Plan
from crh_opt.model import Scenario
from crh_opt.sim import MissionResult

# The warm start's leaf is solved tighter than the search's own (it is solved once).
WARM_LIMITS = LeafLimits(rel_tol=1e-5, max_boxes=300)


def sequence_from_result(mission: Mission, result: MissionResult) -> tuple[Event, ...]:
    """The event sequence of a simulated mission.

    Parameters
    ----------
    mission : Mission
        The mission.
    result : MissionResult
        Its simulation.

    Returns
    -------
    tuple
        (target, lead, helper or FREE) per capture, in capture order.
    """
    vid, tid = list(result.vehicles), list(result.targets)
    dstar = mission.helper_radius()
    events = []
    for c in result.captures:
        j, a = tid.index(c.target), vid.index(c.lead)
        h = FREE if c.helper is None else vid.index(c.helper)
        if c.distance is not None and c.distance > dstar[j] + EXCESS_MAX:
            h = FREE
        events.append((j, a, h))
    return tuple(events)


def team_incumbent(scenario: Scenario, mission: Mission, seed: int = 0
                   ) -> tuple[Plan | None, float]:
    """Best plan of the team formulation's capture sequence, and the team's simulated reward.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    mission : Mission
        Its arrays.
    seed : int
        Seed of the simulation.

    Returns
    -------
    tuple
        (plan or None, the team formulation's total expected reward).
    """
    from crh_opt.api import simulate

    result = simulate(scenario, formulation="team", seed=seed)
    events = sequence_from_result(mission, result)
    if not events:
        return None, float(result.total_reward)
    leaf = solve_sequence(mission, events, WARM_LIMITS)
    return leaf.plan, float(result.total_reward)

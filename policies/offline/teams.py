"""Fixed teams (``pairing=fixed``): the team formulation's grouping, searched at t = 0.

The team formulation (`crh_opt.team`) groups the vehicles present at the start into teams by a
search over its own plan (docs/model.md, *The team formulation*); ``pairing=fixed`` keeps that
grouping for the whole mission, so that the free planner can be compared with a plan that
re-pairs nobody. A vehicle not in any team at t = 0 (it joins later, or nothing is present
yet) is a team of its own, which makes it an orphan: it may capture with anyone, as may a
vehicle whose team mates have all failed (`policies.offline.problem`).
"""

from __future__ import annotations

from crh_opt import build_problem, initial_state
from crh_opt.crh import get_formulation
from crh_opt.model import Scenario


def initial_teams(scenario: Scenario) -> list[list[int]]:
    """The team formulation's teams at t = 0, every vehicle in one (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    list of list of int
        Teams as scenario vehicle indices, in the formulation's order, then one team per
        vehicle left out.
    """
    problem = build_problem(scenario, initial_state(scenario), get_formulation("team"),
                            scenario.controller.commit_range)
    teams: list[list[int]] = []
    if problem is not None and problem.team is not None:
        vi = problem.vehicle_index
        teams = [[int(vi[x]) for x in row if x >= 0] for row in problem.team.plan.teams]
        teams = [row for row in teams if row]
    placed = {i for row in teams for i in row}
    return teams + [[i] for i in range(len(scenario.vehicles)) if i not in placed]

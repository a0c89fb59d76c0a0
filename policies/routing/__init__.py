"""Team-orienteering baseline ("estimate and plan" with a real routing solver), ``routing``.

At every event (start, capture, target appearing, vehicle failing; `policies.replan`) the
policy

1. forms teams (`policies.routing.teams`): pairs of the alive vehicles by a minimum-weight
   perfect matching of their distances, an odd vehicle out joining its nearest team; teams
   whose members are all still alive are kept, so a plan is not thrown away because someone
   else failed;
2. poses the team orienteering problem with decaying rewards of the targets present now and
   solves it with OR-Tools routing (`policies.routing.model`), once per secant horizon of the
   post-deadline linearisation (``variants``); each route set is scored with the exact reward
   (5)-(2) within ``mission_time`` (`policies.routing.scoring`), and the best, also compared
   with the previous plan kept as it was, is flown. Every search is limited by work, never wall
   time, so a mission and seed give byte-identical results however loaded the machine is;
3. flies the plan (`policies.routing.flying`): every member of a team heads for the team's next
   target, the first to arrive loitering on a hold circle until its partner will be close
   enough for p_max. A team with nothing to do circles where it is. With one vehicle alive the
   same plan is made for it alone, with p = p_min.

The plan's exact score, the solver's work (solutions found) and its status are the decision's
stats; the teams, the routes, the chosen variant and the OR-Tools statuses are in its
``info``. Options: `RoutingOptions` (``routing:key=value``).

The rest of the mission model (`policies.tracking`):

- re-plans also happen when a target changes course, disappears, or a vehicle joins (it is
  placed in a team at once, as an odd one out or in a regrouping);
- moving targets are planned as fixed points where the controller puts them
  (``controller.target_motion``: where they are now, or where the nearest vehicle can meet
  them); a team flying to a moving target re-aims every ``loiter_step``;
- a target that disappears is worth nothing from then on, in the plan's exact score and in the
  solver's penalties (a target no team can reach in time is not a candidate);
- targets needing b_j > 2 vehicles: teams have at least ``max b_j`` members over the targets
  present, and a team's convergence and probability on such a target count b_j members
  (`policies.routing.teams`); flying such a visit, every member but the one that will be ready
  last holds until that one is close enough.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from crh_opt.model import Scenario
from crh_opt.sim import PolicySpec
from policies.routing.options import RoutingOptions
from policies.routing.policy import RoutingPolicy
from policies.routing.teams import searched_teams

__all__ = ["SPEC", "RoutingOptions", "RoutingPolicy", "searched_teams"]


def _make(scenario: Scenario, options: Any, rng: np.random.Generator) -> RoutingPolicy:
    return RoutingPolicy(scenario, options)


SPEC = PolicySpec(
    RoutingOptions, _make,
    "estimate and plan: pairs, team orienteering with decaying rewards by OR-Tools routing, "
    "re-planned at events",
)

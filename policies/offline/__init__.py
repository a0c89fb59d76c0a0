"""Offline whole-mission planner with free re-pairing, flown in the simulator: ``offline``.

A best-known plan (a feasible, simulated *lower bound* on the optimum) for missions whose
targets are known ahead. At its first decision the policy searches the whole mission's capture
plan, every capture choosing its lead and helper(s) among all vehicles, and then flies it:

1. the mission as flat arrays (`policies.offline.problem`), free re-pairing or the team
   formulation's fixed grouping (`policies.offline.teams`, ``pairing=fixed``);
2. warm starts from the captures of three simulated causal controllers
   (`policies.offline.warm`);
3. annealed ruin-and-recreate over plans (`policies.offline.search`) under an exact timing
   model (`policies.offline.plan`, compiled in `policies.offline.kernels`): captures in a
   precedence order, waits for the helper, helpers parked where their next leg starts;
4. the plan as timed trajectories at full speed, detoured around disks, waits flown by
   shuttling (`policies.offline.flight`, `policies.offline.geometry`), re-timed with the flown
   lengths, and flown by `OfflinePolicy` (`policies.offline.policy`; the whole procedure is
   `policies.offline.planner.plan_mission`).

The mission's reward is the simulator's; the planner's own value is the first decision's
objective, and its ``info`` compares the re-timed value with it. The search is bounded by work
(iterations), never wall time, and draws all randomness from the factory's generator, so a
mission and seed give byte-identical results. Emerging targets, failures and joining vehicles
are refused unless ``clairvoyant=true`` (the plan would know them in advance); moving targets
are refused. Options: `OfflineOptions` (``offline:key=value``).

With ``pairing=fixed`` the plan keeps the team formulation's initial pairs, so ``free`` against
``fixed`` measures what re-pairing is worth; ``fixed_start=true`` starts the free search also
from a fixed plan searched first.
"""

from __future__ import annotations

from crh_opt.sim import PolicySpec
from policies.offline.options import OfflineOptions
from policies.offline.planner import Planned, plan_mission
from policies.offline.policy import OfflinePolicy, check_scenario, hindsight, make_policy

__all__ = ["SPEC", "OfflineOptions", "OfflinePolicy", "Planned", "check_scenario", "hindsight",
           "make_policy", "plan_mission"]

SPEC = PolicySpec(
    OfflineOptions, make_policy,
    "offline whole-mission plan with free re-pairing (annealed ruin and recreate, warm-started "
    "from team and routing), flown in the simulator; a best-known lower bound",
)

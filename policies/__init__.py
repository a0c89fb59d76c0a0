"""Control policies other than the CRH controller: the baselines a CRH result is compared with.

Each policy implements `crh_opt.sim.Policy` (mission state in, `crh_opt.sim.Decision` out) and
is registered in the ``crh_opt.policies`` entry-point group, so the core runs it by name without
importing this package. Both baselines are "estimate and plan": they re-plan at events and fly
the plan in between, through the one decision cycle of `policies.replan`.

- ``assignment`` (`policies.assignment`): the step model's best visiting sequence (from
  ``bounds``), flown straight;
- ``routing`` (`policies.routing`): teams, and a team orienteering plan with decaying rewards
  solved by OR-Tools routing;
- `policies.tracking`: what both know of the mission model (moving targets, when to re-plan,
  where to wait, who captures).

Policies sit downstream of ``bounds`` and ``solvers`` and of the core.
"""

"""Distributed CRH (issue 27), ``distributed``: each vehicle decides from what it knows and hears.

Every alive vehicle keeps its own knowledge (`policies.distributed.radio.Knowledge`): its own
state exactly, the targets it has sensed within r_s or heard of, and the last message of every
vehicle it has heard within r_c (position, heading, the end of its action horizon, and its
intent: under the team formulation its team and the team's route). At each round it poses its
own P_k with the chosen formulation on that local view (`policies.distributed.view`), solves it
with the formulation's solver and applies only its own heading; a team pairing is kept only when
the partners' intents confirm it. Messages are broadcast at every decision, delayed by tau and
lost with probability q (drawn from the mission's generator). Sending, delivery and sensing are
events of the exact simulator (`policies.distributed.policy`). The semantics are in
docs/model.md, "Distributed CRH"; options in `DistributedOptions` (``distributed:key=value``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from crh_opt.crh import Solver, check_supported, get_formulation, make_solver, solver_spec
from crh_opt.errors import OptionError
from crh_opt.model import Scenario
from crh_opt.sim import PolicySpec
from policies.distributed.options import OWNER, DistributedOptions
from policies.distributed.policy import DistributedPolicy

__all__ = ["SPEC", "DistributedOptions", "DistributedPolicy"]

FALLBACK_SOLVER = "grid"


def _make(scenario: Scenario, options: Any, rng: np.random.Generator) -> DistributedPolicy:
    opt: DistributedOptions = options
    opt.check_mission(scenario.mission_time)
    try:
        form = get_formulation(opt.formulation)
        name, solver_options = solver_spec(opt.solver or form.default_solver)
        check_supported(name, form)
    except OptionError as exc:
        raise OptionError(f"{OWNER}: {exc}") from None
    # The solver gets the generator as the CRH controller's does; losses draw from a child.
    solver: Solver = make_solver(name, solver_options, rng)
    fallback = make_solver(FALLBACK_SOLVER) if name != FALLBACK_SOLVER else None
    return DistributedPolicy(scenario, opt, form, (solver, fallback), rng.spawn(1)[0])


SPEC = PolicySpec(
    DistributedOptions, _make,
    "distributed CRH: each vehicle solves its own P_k from what it senses (r_s) and hears "
    "(r_c, delay tau, loss q), team intents confirm pairings",
)

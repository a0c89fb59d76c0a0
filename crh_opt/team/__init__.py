"""The team formulation: teams of b, a warm-started team plan, and the rollout over it.

`TeamConfig` holds its knobs; `team_context` forms the teams at t_k (`crh_opt.team.grouping`)
and plans their routes (`crh_opt.team.plan`, on `crh_opt.team.arrays.TeamArrays`, compiled
kernels in `crh_opt.team._kernels`), searching the grouping from cold (`crh_opt.team.regroup`);
`TeamContext.values` is the rollout objective of P_k (`crh_opt.team.rollout`). The
model, moves and guarantees are in docs/model.md (*The team formulation*).

Only `TeamConfig` is imported eagerly: the rest loads numba and networkx, which the command
line and the other formulations never need, so those names are resolved on first use.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from crh_opt.team.config import TeamConfig

if TYPE_CHECKING:
    from crh_opt.team.arrays import TeamArrays, team_arrays
    from crh_opt.team.context import TeamContext, team_context
    from crh_opt.team.grouping import form_teams
    from crh_opt.team.plan import TeamPlan, plan_routes, plan_value
    from crh_opt.team.regroup import regroup
    from crh_opt.team.rollout import rollout_values

_LAZY = {
    "TeamContext": "crh_opt.team.context",
    "team_context": "crh_opt.team.context",
    "TeamArrays": "crh_opt.team.arrays",
    "team_arrays": "crh_opt.team.arrays",
    "form_teams": "crh_opt.team.grouping",
    "TeamPlan": "crh_opt.team.plan",
    "plan_routes": "crh_opt.team.plan",
    "plan_value": "crh_opt.team.plan",
    "rollout_values": "crh_opt.team.rollout",
    "regroup": "crh_opt.team.regroup",
}

__all__ = [
    "TeamArrays",
    "TeamConfig",
    "TeamContext",
    "TeamPlan",
    "form_teams",
    "plan_routes",
    "plan_value",
    "regroup",
    "rollout_values",
    "team_arrays",
    "team_context",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'crh_opt.team' has no attribute {name!r}")

"""The team formulation's knobs: one frozen, validated `TeamConfig`, its defaults written once.

The same configuration drives the team formulation (`crh_opt.crh.formulations`, its ``team``
part) and the routing baseline's searched grouping (``routing:grouping=search``), so both fly
teams formed and planned by the same rules.
"""

from __future__ import annotations

from dataclasses import dataclass

from crh_opt.errors import OptionError


@dataclass(frozen=True)
class TeamConfig:
    """How the team formulation forms teams, plans their routes and rolls the plan out.

    Attributes
    ----------
    size : int
        b, the vehicles per team (2: pairs); teams grow to the largest b_j present.
    step : float
        The action horizon h_k (time units; events end it earlier).
    passes : int
        Local-search improvement passes per plan (a work bound: results never depend on load).
    tolerance : float
        Targets that can pay at most this before their reward is spent are left out of plans.
    restarts : int
        Ruin-and-recreate rounds of the plan per step (`crh_opt.team.plan.plan_routes`).
    cold_restarts : int
        Extra rounds when the plan starts cold (no warm route).
    ruin : int
        Most targets removed per round (>= 1).
    regroup : int
        Most candidate groupings scored by the grouping search (`crh_opt.team.regroup`) when
        the plan starts cold; 0 keeps the distance-based grouping. 200 is enough for the
        search to stop on its own at m10n50, where 1000 gives the same missions.
    """

    size: int = 2
    # Replanning every 0.5 rather than 1.0 time units gains 0.3-0.7 % of mission reward on the
    # families from m2n1 to m10n50 (most on the worst missions and with failures), for twice
    # the steps.
    step: float = 0.5
    passes: int = 50
    tolerance: float = 1e-6
    restarts: int = 24
    cold_restarts: int = 128
    ruin: int = 8
    regroup: int = 200

    def __post_init__(self) -> None:
        checks = (
            (self.size >= 2, "size must be >= 2"),
            (self.step > 0.0, "step must be > 0"),
            (self.passes >= 0, "passes must be >= 0"),
            (self.tolerance >= 0.0, "tolerance must be >= 0"),
            (self.restarts >= 0, "restarts must be >= 0"),
            (self.cold_restarts >= 0, "cold_restarts must be >= 0"),
            (self.ruin >= 1, "ruin must be >= 1"),
            (self.regroup >= 0, "regroup must be >= 0"),
        )
        for ok, problem in checks:
            if not ok:
                raise OptionError(f"team configuration: {problem}")

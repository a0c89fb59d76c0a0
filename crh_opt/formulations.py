"""CRH formulations: how P_k is posed (objective variant, planning and action horizons).

A formulation is a small frozen parameter set, validated on construction; the registry
`crh_opt.plugins.FORMULATIONS` (entry-point group ``crh_opt.formulations``) holds the
``--formulation`` choices and the scenario's ``controller.formulation`` values. ``paper`` is
the seed paper's rules, unchanged: J (7)-(9) with the capture timed at the lead's arrival at
y_j, H_k by (11), h_k by (13).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from crh_opt.errors import OptionError
from crh_opt.options import convert, field_types
from crh_opt.plugins import FORMULATIONS


@dataclass(frozen=True)
class Formulation:
    """Parameters of one CRH formulation.

    Attributes
    ----------
    name : str
        Registry name.
    description : str
        One line for listings and reports.
    capture_timing : {"center", "boundary"}
        Where J times the capture: at the lead's arrival at the target point y_j (the paper's
        (8)-(9)) or on entering the disk of radius s_j (what the simulator counts as a visit).
    turn_weight : float
        Direction-change cost, in reward units per unit of ``1 - cos`` of each vehicle's heading
        change (reference [10] of the paper); 0 disables it.
    strategy : {"straight", "wait"}
        What J assumes after t_k + H_k: both vehicles fly straight at the target and the capture
        happens on the lead's arrival (the paper), or the lead may wait at the target until the
        helper is within d* (the paper's suggested future work), whichever scores more.
    action_fraction : float
        h_k = action_fraction * H_k when H_k >= r, else H_k: (13) uses 1/2.
    lookahead : bool
        Score the best first target plus the continuation value of the rest
        (`crh_opt.continuation`) instead of the paper's sum over targets.
    lookahead_exact : int
        Targets the continuation enumerates visiting orders over (nearest first).
    discount : float
        Weight of the continuation value in the lookahead objective.
    in_horizon : bool
        With the lookahead: a target that a vehicle's planned segment enters before
        t_k + H_k is captured then, so it must be the first target scored. Without this the
        lookahead can plan a route straight through another target's disk and lose it.
    min_step : float
        Smallest action horizon the controller applies (time units). With (11) and (13) the step is
        already at least ``min(r / 2, s_min / V_max)`` away from targets; this floor guarantees
        termination for any formulation (see docs on the termination guarantee).
    team : bool
        Pose P_k as a rollout over a team plan (`crh_opt.team`): teams of ``team_size``, their
        routes by local search warm-started from the previous step, and J = what the headings
        capture over h_k = ``team_step`` plus the plan's value from there.
    team_size : int
        b, the vehicles per team (2: pairs).
    team_step : float
        The team formulation's action horizon h_k (time units; events end it earlier).
    team_passes : int
        Local-search passes per step (a work bound, so results never depend on machine load).
    team_tolerance : float
        Targets that can pay at most this before their reward is spent are left out of plans.
    team_restarts : int
        Ruin-and-recreate rounds of the team plan per step (`crh_opt.teamplan.plan_routes`).
    team_cold_restarts : int
        Extra rounds when the plan starts cold (no warm route).
    team_ruin : int
        Most targets removed per round (>= 1).
    team_regroup : int
        Most candidate groupings scored by the search over which vehicles form the teams
        (`crh_opt.regroup`) when the plan starts cold; 0 keeps the distance-based grouping.
    default_solver : str
        The solver used when none is named (``rollout`` for the team formulation).
    """

    name: str
    description: str
    capture_timing: Literal["center", "boundary"] = "center"
    turn_weight: float = 0.0
    strategy: Literal["straight", "wait"] = "straight"
    action_fraction: float = 0.5
    lookahead: bool = False
    lookahead_exact: int = 5
    discount: float = 1.0
    in_horizon: bool = False
    min_step: float = 1e-6
    team: bool = False
    team_size: int = 2
    # 0.5 (was 1.0): replanning twice as often gains 0.3-0.7 % of mission reward on m2n1 to
    # m10n50 (most on the worst missions, and with failures) for twice the P_k count.
    team_step: float = 0.5
    team_passes: int = 50
    team_tolerance: float = 1e-6
    team_restarts: int = 24
    team_cold_restarts: int = 128
    team_ruin: int = 8
    team_regroup: int = 0
    default_solver: str = "grid"

    def __post_init__(self) -> None:
        if self.capture_timing not in ("center", "boundary"):
            raise OptionError(
                f"formulation {self.name}: capture_timing must be 'center' or 'boundary', "
                f"got {self.capture_timing!r}"
            )
        if self.strategy not in ("straight", "wait"):
            raise OptionError(
                f"formulation {self.name}: strategy must be 'straight' or 'wait', "
                f"got {self.strategy!r}"
            )
        if not self.turn_weight >= 0.0:
            raise OptionError(f"formulation {self.name}: turn_weight must be >= 0")
        if not 0.0 < self.action_fraction <= 1.0:
            raise OptionError(f"formulation {self.name}: action_fraction must be in (0, 1]")
        if not 1 <= self.lookahead_exact <= 7:
            raise OptionError(f"formulation {self.name}: lookahead_exact must be in [1, 7]")
        if not 0.0 <= self.discount <= 1.0:
            raise OptionError(f"formulation {self.name}: discount must be in [0, 1]")
        if not self.min_step > 0.0:
            raise OptionError(f"formulation {self.name}: min_step must be > 0")
        if self.team_size < 2:
            raise OptionError(f"formulation {self.name}: team_size must be >= 2")
        if not self.team_step > 0.0:
            raise OptionError(f"formulation {self.name}: team_step must be > 0")
        if self.team_passes < 0:
            raise OptionError(f"formulation {self.name}: team_passes must be >= 0")
        if not self.team_tolerance >= 0.0:
            raise OptionError(f"formulation {self.name}: team_tolerance must be >= 0")
        if self.team_restarts < 0:
            raise OptionError(f"formulation {self.name}: team_restarts must be >= 0")
        if self.team_cold_restarts < 0:
            raise OptionError(f"formulation {self.name}: team_cold_restarts must be >= 0")
        if self.team_ruin < 1:
            raise OptionError(f"formulation {self.name}: team_ruin must be >= 1")
        if self.team_regroup < 0:
            raise OptionError(f"formulation {self.name}: team_regroup must be >= 0")

    def action_horizon(self, horizon: float, commit_range: float) -> float:
        """Action horizon h_k from the planning horizon H_k, rule (13).

        Parameters
        ----------
        horizon : float
            Planning horizon H_k.
        commit_range : float
            The commit range r: below it the vehicles commit for the whole horizon.

        Returns
        -------
        float
            h_k, never below `min_step`.
        """
        h = self.action_fraction * horizon if horizon >= commit_range else horizon
        return max(h, self.min_step)


# The built-in formulations. Each is registered as an entry point of the group
# ``crh_opt.formulations`` in pyproject.toml, as a plugin's would be (`crh_opt.plugins`).
PAPER = Formulation(
    "paper",
    "Seed paper: J (7)-(9) timed at the target point, H_k by (11), h_k by (13).",
)
CONSISTENT = Formulation(
    "consistent",
    "Paper rules, but J times the capture at the disk boundary, as the simulator does.",
    capture_timing="boundary",
)
TURN_COST = Formulation(
    "turn-cost",
    "Consistent J minus a direction-change cost of 1 per unit of (1 - cos) (ref. [10]).",
    capture_timing="boundary",
    turn_weight=1.0,
)
WAIT = Formulation(
    "wait",
    "Consistent J where the lead may wait at the target for the helper (Sec. II-B).",
    capture_timing="boundary",
    strategy="wait",
)
LOOKAHEAD = Formulation(
    "lookahead",
    "Best first target plus the value of visiting the rest afterwards; boundary timing.",
    capture_timing="boundary",
    lookahead=True,
)
LOOKAHEAD_VISITS = Formulation(
    "lookahead-visits",
    "Lookahead that also counts the visits made on the way (no route through a disk).",
    capture_timing="boundary",
    lookahead=True,
    in_horizon=True,
)
TEAM = Formulation(
    "team",
    "Rollout over a team plan: pairs (their grouping searched at the start) with routes by "
    "warm-started local search; J = what the headings capture over h_k plus the plan's value "
    "from there (crh_opt.team).",
    capture_timing="boundary",
    team=True,
    # 200 candidate groupings: enough for the search to stop on its own at m10n50 (1000 gives
    # the same missions); under 1 s once per mission there and about 4 s at m50n200.
    team_regroup=200,
    default_solver="rollout",
)
# The toolkit's best formulation, chosen by measurement: `team` since it beat `lookahead-visits`
# on 2-vehicle families against the exhaustive bound and holds at team scale
# (reports/scale.md; reports/formulations.md has the earlier study that chose lookahead-visits).
RECOMMENDED = dataclasses.replace(
    TEAM,
    name="recommended",
    description="The toolkit's best measured formulation: currently `team` "
    "(see reports/scale.md).",
)


def get_formulation(name: str) -> Formulation:
    """Look up a formulation: a registered name, optionally with overrides.

    ``NAME:key=value,key=value`` derives a formulation from a registered one, e.g.
    ``turn-cost:turn_weight=3`` or ``lookahead:discount=0.9,lookahead_exact=4``; the result is
    validated like any formulation and named by the whole string.

    Parameters
    ----------
    name : str
        A registered formulation (`crh_opt.plugins.FORMULATIONS`), optionally followed by ``:``
        and overrides.

    Returns
    -------
    Formulation
        The formulation.
    """
    base_name, _, overrides = name.partition(":")
    base = FORMULATIONS.lookup(base_name)
    if base.name != base_name:
        raise OptionError(f"formulation {base_name!r}: its plugin names it {base.name!r}")
    if not overrides:
        return base
    kinds = field_types(Formulation)
    changes: dict[str, object] = {"name": name}
    for item in overrides.split(","):
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or key not in kinds or key in ("name", "description"):
            allowed = ", ".join(k for k in kinds if k not in ("name", "description"))
            raise OptionError(f"formulation {name!r}: bad override {item!r} (KEY=VALUE with KEY "
                              f"one of {allowed})")
        changes[key] = convert(raw.strip(), kinds[key], f"formulation {name!r}: {key}")
    return dataclasses.replace(base, **changes)  # type: ignore[arg-type]

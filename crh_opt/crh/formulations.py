"""CRH formulations: how P_k is posed, as a few typed parts, and the registry of them.

A `Formulation` is a name, a description and four parts, each a frozen dataclass validated
on construction: `Scoring` (what J counts and when it times a capture), `Horizons` (rules
(11) and (13) for H_k and h_k), an optional `Lookahead` (score the best first target plus the
value of the rest) and an optional `crh_opt.team.TeamConfig` (pose P_k as a rollout over a
team plan). ``paper`` is the seed paper's rules, unchanged. The registry `FORMULATIONS`
(entry-point group ``crh_opt.formulations``) holds the ``--formulation`` choices.

``NAME:key=value,...`` derives a formulation from a registered one by the flat keys of
`OVERRIDES` (``turn-cost:turn_weight=3``, ``team:team_regroup=0``), see `get_formulation`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

from crh_opt.errors import OptionError
from crh_opt.options import convert, field_types
from crh_opt.plugins import Registry
from crh_opt.team.config import TeamConfig


@dataclass(frozen=True)
class Scoring:
    """What the objective counts for one heading vector.

    Attributes
    ----------
    capture_timing : {"center", "boundary"}
        Where J times the capture: at the lead's arrival at the target point y_j (the paper's
        (8)-(9)) or on entering the disk of radius s_j (what the simulator counts as a visit).
    strategy : {"straight", "wait"}
        What J assumes after t_k + H_k: both vehicles fly straight at the target and the capture
        happens on the lead's arrival (the paper), or the lead may wait at the target until the
        helper is within d* (the paper's suggested future work), whichever scores more.
    turn_weight : float
        Direction-change cost, in reward units per unit of ``1 - cos`` of each vehicle's heading
        change (reference [10] of the paper); 0 disables it.
    in_horizon : bool
        Count the visits the headings make before t_k + H_k: a target that a vehicle's planned
        segment enters is captured then, so (with the lookahead) it is the first target scored.
        Without it the lookahead can plan a route straight through another target's disk.
    """

    capture_timing: Literal["center", "boundary"] = "center"
    strategy: Literal["straight", "wait"] = "straight"
    turn_weight: float = 0.0
    in_horizon: bool = False

    def __post_init__(self) -> None:
        if self.capture_timing not in ("center", "boundary"):
            raise OptionError(f"capture_timing must be 'center' or 'boundary', "
                              f"got {self.capture_timing!r}")
        if self.strategy not in ("straight", "wait"):
            raise OptionError(f"strategy must be 'straight' or 'wait', got {self.strategy!r}")
        if not self.turn_weight >= 0.0:
            raise OptionError("turn_weight must be >= 0")


@dataclass(frozen=True)
class Horizons:
    """The planning and action horizons: H_k by (11), h_k by (13).

    Attributes
    ----------
    action_fraction : float
        h_k = action_fraction * H_k when H_k >= r, else H_k: (13) uses 1/2.
    min_step : float
        Smallest action horizon the controller applies (time units). With (11) and (13) the step
        is already at least ``min(r / 2, s_min / V_max)`` away from targets; this floor
        guarantees termination for any formulation (docs/model.md, *Termination guarantee*).
    """

    action_fraction: float = 0.5
    min_step: float = 1e-6

    def __post_init__(self) -> None:
        if not 0.0 < self.action_fraction <= 1.0:
            raise OptionError("action_fraction must be in (0, 1]")
        if not self.min_step > 0.0:
            raise OptionError("min_step must be > 0")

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


@dataclass(frozen=True)
class Lookahead:
    """Score the best first target plus the value of visiting the rest afterwards.

    Attributes
    ----------
    exact : int
        Targets the continuation (`crh_opt.objective.continuation`) enumerates visiting orders
        over, nearest first.
    discount : float
        Weight of the continuation value.
    """

    exact: int = 5
    discount: float = 1.0

    def __post_init__(self) -> None:
        if not 1 <= self.exact <= 7:
            raise OptionError("lookahead_exact must be in [1, 7]")
        if not 0.0 <= self.discount <= 1.0:
            raise OptionError("discount must be in [0, 1]")


@dataclass(frozen=True)
class Formulation:
    """One CRH formulation: how P_k is posed.

    Attributes
    ----------
    name : str
        Registry name.
    description : str
        One line for listings and reports.
    scoring : Scoring
        What J counts.
    horizons : Horizons
        H_k and h_k.
    lookahead : Lookahead or None
        The lookahead objective instead of the paper's sum over targets.
    team : TeamConfig or None
        Pose P_k as a rollout over a team plan (`crh_opt.team`): teams of ``team.size``, their
        routes by warm-started local search, J = what the headings capture over h_k =
        ``team.step`` plus the plan's value from there.
    default_solver : str
        The solver used when none is named (``rollout`` for the team formulation).
    """

    name: str
    description: str
    scoring: Scoring = field(default_factory=Scoring)
    horizons: Horizons = field(default_factory=Horizons)
    lookahead: Lookahead | None = None
    team: TeamConfig | None = None
    default_solver: str = "grid"

    def action_horizon(self, horizon: float, commit_range: float) -> float:
        """Action horizon h_k from H_k by (13) (`Horizons.action_horizon`).

        Parameters
        ----------
        horizon : float
            Planning horizon H_k.
        commit_range : float
            The commit range r.

        Returns
        -------
        float
            h_k.
        """
        return self.horizons.action_horizon(horizon, commit_range)

    def derive(self, name: str, **overrides: Any) -> Formulation:
        """A formulation like this one with some flat keys (`OVERRIDES`) changed.

        Parameters
        ----------
        name : str
            The new formulation's name.
        **overrides : Any
            Flat keys and values (strings are converted by the field's type): a part's field
            (``turn_weight=3``, ``team_regroup=0``), ``lookahead`` or ``team`` (true adds the
            part with its defaults, false removes it), ``description`` or ``default_solver``.

        Returns
        -------
        Formulation
            The derived formulation, validated.
        """
        parts: dict[str, Any] = {"name": name}
        for key, raw in overrides.items():
            if key in ("description", "default_solver"):
                parts[key] = str(raw)
                continue
            if key in ("lookahead", "team"):
                on = convert(raw, bool, f"formulation {name!r}: {key}")
                current = parts.get(key, getattr(self, key))
                parts[key] = (current or PARTS[key]()) if on else None
                continue
            if key not in OVERRIDES:
                allowed = ", ".join(("lookahead", "team", *OVERRIDES, "default_solver"))
                raise OptionError(f"formulation {name!r}: bad override {key!r} (KEY=VALUE with "
                                  f"KEY one of {allowed})")
            part_name, attr = OVERRIDES[key]
            part = parts.get(part_name, getattr(self, part_name))
            if part is None:
                raise OptionError(f"formulation {name!r}: {key} needs the {part_name} part "
                                  f"({self.name!r} has none; add {part_name}=true first)")
            value = convert(raw, field_types(type(part))[attr], f"formulation {name!r}: {key}")
            try:
                parts[part_name] = dataclasses.replace(part, **{attr: value})
            except OptionError as exc:
                raise OptionError(f"formulation {name!r}: {exc}") from None
        return dataclasses.replace(self, **parts)


# The part classes by attribute, and every flat override key as (part, field). The team keys
# carry a ``team_`` prefix, as the command line has always spelt them.
PARTS: dict[str, type] = {"scoring": Scoring, "horizons": Horizons, "lookahead": Lookahead,
                          "team": TeamConfig}
OVERRIDES: dict[str, tuple[str, str]] = {
    **{f.name: ("scoring", f.name) for f in dataclasses.fields(Scoring)},
    **{f.name: ("horizons", f.name) for f in dataclasses.fields(Horizons)},
    "lookahead_exact": ("lookahead", "exact"),
    "discount": ("lookahead", "discount"),
    **{f"team_{f.name}": ("team", f.name) for f in dataclasses.fields(TeamConfig)},
}

BOUNDARY = Scoring(capture_timing="boundary")

# The built-in formulations. Each is registered as an entry point of the group
# ``crh_opt.formulations`` in pyproject.toml, as a plugin's would be (`crh_opt.plugins`).
PAPER = Formulation(
    "paper",
    "Seed paper: J (7)-(9) timed at the target point, H_k by (11), h_k by (13).",
)
CONSISTENT = Formulation(
    "consistent",
    "Paper rules, but J times the capture at the disk boundary, as the simulator does.",
    scoring=BOUNDARY,
)
TURN_COST = Formulation(
    "turn-cost",
    "Consistent J minus a direction-change cost of 1 per unit of (1 - cos) (ref. [10]).",
    scoring=Scoring(capture_timing="boundary", turn_weight=1.0),
)
WAIT = Formulation(
    "wait",
    "Consistent J where the lead may wait at the target for the helper (Sec. II-B).",
    scoring=Scoring(capture_timing="boundary", strategy="wait"),
)
LOOKAHEAD = Formulation(
    "lookahead",
    "Best first target plus the value of visiting the rest afterwards; boundary timing.",
    scoring=BOUNDARY,
    lookahead=Lookahead(),
)
LOOKAHEAD_VISITS = Formulation(
    "lookahead-visits",
    "Lookahead that also counts the visits made on the way (no route through a disk).",
    scoring=Scoring(capture_timing="boundary", in_horizon=True),
    lookahead=Lookahead(),
)
TEAM = Formulation(
    "team",
    "Rollout over a team plan: pairs (their grouping searched at the start) with routes by "
    "warm-started local search; J = what the headings capture over h_k plus the plan's value "
    "from there (crh_opt.team).",
    scoring=BOUNDARY,
    team=TeamConfig(),
    default_solver="rollout",
)
# The toolkit's best formulation, chosen by measurement (reports/scale.md): `team`.
RECOMMENDED = dataclasses.replace(
    TEAM,
    name="recommended",
    description="The toolkit's best measured formulation: currently `team` "
    "(see reports/scale.md).",
)

FORMULATIONS: Registry[Formulation] = Registry(
    "formulation", "crh_opt.formulations",
    ("paper", "consistent", "turn-cost", "wait", "lookahead", "lookahead-visits", "recommended",
     "team"))


def get_formulation(name: str) -> Formulation:
    """Look up a formulation: a registered name, optionally with overrides.

    ``NAME:key=value,key=value`` derives a formulation from a registered one
    (`Formulation.derive`), e.g. ``turn-cost:turn_weight=3`` or
    ``lookahead:discount=0.9,lookahead_exact=4``; the result is validated like any
    formulation and named by the whole string.

    Parameters
    ----------
    name : str
        A registered formulation (`FORMULATIONS`), optionally followed by ``:`` and overrides.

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
    changes: dict[str, str] = {}
    for item in overrides.split(","):
        key, sep, raw = item.partition("=")
        if not sep or not key.strip() or key.strip() in ("name", "description"):
            raise OptionError(f"formulation {name!r}: bad override {item!r} (KEY=VALUE with KEY "
                              f"one of {', '.join(('lookahead', 'team', *OVERRIDES))})")
        changes[key.strip()] = raw.strip()
    return base.derive(name, **changes)

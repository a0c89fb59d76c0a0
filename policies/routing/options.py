"""The options of the ``routing`` policy (``routing:key=value``), validated on construction."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from ortools.constraint_solver import routing_enums_pb2

from crh_opt.errors import OptionError

OWNER = "policy routing"
GROUPINGS = ("distance", "search")


@dataclass(frozen=True)
class RoutingOptions:
    """Options of the ``routing`` policy (`policies.routing.RoutingPolicy`).

    Attributes
    ----------
    team_size : int
        Vehicles per team (2: pairs by minimum-weight matching; more: greedy grouping).
    solution_limit : int
        Solutions the descent to a local optimum may find per solve (its work limit).
    gls_solutions : int
        Solutions the metaheuristic may find after that descent (its work limit), spent only on
        plans made with new information (the first plan, new targets, failures); 0: none.
    gls_failures : int
        Rejected neighbours after which the metaheuristic stops even short of
        ``gls_solutions`` (on tiny models it may find no new solution at all).
    first_solution : str
        OR-Tools ``FirstSolutionStrategy`` name.
    metaheuristic : str
        OR-Tools ``LocalSearchMetaheuristic`` name of the search after the descent.
    gls_lambda : float
        Guided local search penalty coefficient.
    variants : tuple of float
        Secant horizons ``k`` (in units of ``1 / beta``) of the post-deadline linearisation; each
        is solved and scored exactly. ``0`` is the tangent at the deadline. On the command line:
        values separated by ``/`` (``variants=0.5/1/2``).
    arc_weight : float
        Arc cost per unit travel time, as a fraction of the mean reward slope (a small arc cost
        gives guided local search features to penalise; 0 turns it off).
    warm_start : bool
        Start each solve from the previous plan (what is left of it) when it is still valid.
    margin : float
        A capture is aimed at a partner distance of ``(1 - margin) d*``, in [0, 1).
    loiter_step : float
        Longest time between heading updates while a vehicle loiters for its partner.
    neighbors : int
        Nearest neighbours each local-search operator tries per node (``0``: all nodes; a
        bound keeps a move's cost independent of the number of targets).
    grouping : str
        How the first teams are formed: ``distance`` (matching by distance) or ``search``: the
        grouping the team formulation searches at its start (`crh_opt.team.regroup` over the
        team-of-b model of `crh_opt.team.plan`), so that the two can be compared with the same
        teams. Teams formed later (after a failure or a join) are grouped by distance.
    """

    team_size: int = 2
    solution_limit: int = 1000
    gls_solutions: int = 10
    gls_failures: int = 20_000
    first_solution: str = "LOCAL_CHEAPEST_COST_INSERTION"
    metaheuristic: str = "GUIDED_LOCAL_SEARCH"
    gls_lambda: float = 0.1
    variants: tuple[float, ...] = (1.0,)
    arc_weight: float = 0.1
    warm_start: bool = True
    margin: float = 0.25
    loiter_step: float = 0.5
    neighbors: int = 0
    grouping: str = "distance"

    def __post_init__(self) -> None:
        if self.grouping not in GROUPINGS:
            raise OptionError(f"{OWNER}: grouping must be 'distance' or 'search', "
                              f"got {self.grouping!r}")
        if self.team_size < 2:
            raise OptionError(f"{OWNER}: team_size must be >= 2")
        if self.solution_limit < 1 or self.gls_solutions < 0 or self.gls_failures < 1:
            raise OptionError(f"{OWNER}: solution_limit and gls_failures must be >= 1, "
                              "gls_solutions >= 0")
        variants = _variants(self.variants)
        if not variants:
            raise OptionError(f"{OWNER}: variants must not be empty")
        if not 0.0 <= self.margin < 1.0:
            raise OptionError(f"{OWNER}: margin must be in [0, 1)")
        if self.neighbors < 0:
            raise OptionError(f"{OWNER}: neighbors must be >= 0")
        if self.first_solution not in routing_enums_pb2.FirstSolutionStrategy.Value.keys():
            raise OptionError(f"{OWNER}: unknown first_solution {self.first_solution!r}")
        if self.metaheuristic not in routing_enums_pb2.LocalSearchMetaheuristic.Value.keys():
            raise OptionError(f"{OWNER}: unknown metaheuristic {self.metaheuristic!r}")
        # Typed values from here on, whatever the caller passed (an int weight, say).
        for name, kind in (("team_size", int), ("solution_limit", int), ("gls_solutions", int),
                           ("gls_failures", int), ("gls_lambda", float), ("arc_weight", float),
                           ("warm_start", bool), ("margin", float), ("loiter_step", float),
                           ("neighbors", int)):
            object.__setattr__(self, name, kind(getattr(self, name)))
        object.__setattr__(self, "variants", variants)

    @property
    def first_solution_strategy(self) -> int:
        """The OR-Tools enum value of ``first_solution``."""
        return int(routing_enums_pb2.FirstSolutionStrategy.Value.Value(self.first_solution))

    @property
    def metaheuristic_value(self) -> int:
        """The OR-Tools enum value of ``metaheuristic``."""
        return int(routing_enums_pb2.LocalSearchMetaheuristic.Value.Value(self.metaheuristic))

    def as_info(self) -> dict[str, Any]:
        """The options as a JSON-like dict (``variants`` a list), recorded in each new plan.

        Returns
        -------
        dict
            Option name -> value, in field order.
        """
        info = asdict(self)
        info["variants"] = list(self.variants)
        return info


def _variants(value: Any) -> tuple[float, ...]:
    """``variants`` as floats, from a sequence or a ``/``-separated string."""
    try:
        if isinstance(value, str):
            return tuple(float(x) for x in value.split("/") if x.strip())
        return tuple(float(k) for k in value)
    except (TypeError, ValueError):
        raise OptionError(f"{OWNER}: variants must be numbers separated by '/', "
                          f"got {value!r}") from None


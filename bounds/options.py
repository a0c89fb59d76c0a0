"""Options of the bound methods: frozen dataclasses validated on construction.

Every search stops on work by default (nodes, relocation moves), so that a bound and its
feasible value depend on the model alone, not on the machine's load. Wall-clock limits are
opt-in (``time_limit``, ``feasible_time``: None, or infinite for the LP solver); a result that
one of them actually cut short says ``not reproducible`` in its status.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from crh_opt.errors import OptionError
from crh_opt.options import build_options

T = TypeVar("T")

# Nodes the exhaustive search may generate (reward and completion-time searches together). The
# shipped paper scenarios need under 1,500 and the test suite's cases at most 0.4 million. A node
# costs 0.5 us (M = 2) to 6 us (M = 10, its assignment bound), so 50 million is 25 s to 5 min:
# the order of the old 60 s time limit, so the sizes that finished within it still do.
MAX_NODES = 50_000_000
# Relocation moves of the feasible-sequence heuristic, its three local searches together. At the
# paper's sizes (N <= 14) they reach a local optimum far below it (N = 14, M = 10: about 2,400),
# so those results are unchanged; at N = 50, M = 10 a move costs about 0.1 ms.
FEASIBLE_MOVES = 20_000

_OFF = ("", "none", "off", "null")


def _positive_time(value: float, name: str, method: str) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)) or not (
        value > 0 and (math.isfinite(value) or value == math.inf)
    ):
        raise OptionError(f"bound {method}: {name} must be a number > 0 (seconds), got {value!r}")


def optional_seconds(value: Any, name: str, owner: str) -> float | None:
    """Validate an opt-in wall-clock limit: None (off) or a number of seconds > 0.

    Strings come unconverted from ``KEY=VALUE`` options (the field's type is a union):
    ``none``/``off`` mean None, anything else must parse as a number.

    Parameters
    ----------
    value : Any
        The option's value.
    name : str
        Option name, for the message.
    owner : str
        Its owner (``"bound exhaustive"``, ``"policy assignment"``), for the message.

    Returns
    -------
    float or None
        The limit in seconds, or None.
    """
    if isinstance(value, str):
        if value.strip().lower() in _OFF:
            return None
        try:
            value = float(value)
        except ValueError:
            raise OptionError(f"{owner}: {name} must be a number of seconds > 0 or none, got "
                              f"{value!r}") from None
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
        value > 0 and not math.isnan(value)
    ):
        raise OptionError(f"{owner}: {name} must be a number of seconds > 0 or none, got "
                          f"{value!r}")
    return float(value)


def positive_count(value: Any, name: str, owner: str, low: int = 1) -> None:
    """Check that a work limit is an integer >= ``low``.

    Parameters
    ----------
    value : Any
        The option's value.
    name : str
        Option name, for the message.
    owner : str
        Its owner, for the message.
    low : int
        Smallest allowed value.
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise OptionError(f"{owner}: {name} must be an integer >= {low}, got {value!r}")


@dataclass(frozen=True)
class ExhaustiveOptions:
    """Options of the ``exhaustive`` method.

    Attributes
    ----------
    max_nodes : int
        Nodes both searches together (reward, then minimum completion time) may generate; a
        search that cannot finish within them says so in the status (``node_limit``), the same
        on every run.
    time_limit : float or None
        Opt-in wall-clock limit for both searches together, seconds (None: off). A search it
        stops reports ``time_limit: ... not reproducible``.
    max_targets : int
        Refuse (status ``too_large``) models with more targets, without searching.
    prune : bool
        Branch and bound with the exact node bounds of `bounds.kernels.node_bounds`; False is
        plain enumeration of every sequence (for tests and benchmarks).
    min_time : bool
        Also search for the minimum completion time over all sequences.
    feasible_moves : int
        Relocation moves of the heuristic that provides the first incumbent.
    feasible_time : float or None
        Opt-in wall-clock limit of that heuristic, seconds (None: off).
    """

    max_nodes: int = MAX_NODES
    time_limit: float | None = None
    max_targets: int = 14
    prune: bool = True
    min_time: bool = True
    feasible_moves: int = FEASIBLE_MOVES
    feasible_time: float | None = None

    def __post_init__(self) -> None:
        owner = "bound exhaustive"
        for name in ("time_limit", "feasible_time"):
            object.__setattr__(self, name, optional_seconds(getattr(self, name), name, owner))
        positive_count(self.max_nodes, "max_nodes", owner)
        positive_count(self.feasible_moves, "feasible_moves", owner)
        positive_count(self.max_targets, "max_targets", owner)


@dataclass(frozen=True)
class AssignmentOptions:
    """Options of the ``assignment`` method.

    Attributes
    ----------
    feasible_time : float or None
        Opt-in wall-clock limit of the feasible-sequence heuristic that reports the bound's
        tightness, seconds (None: off; the heuristic stops on its move budget,
        `bounds.feasible.MAX_MOVES`).
    """

    feasible_time: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "feasible_time", optional_seconds(
            self.feasible_time, "feasible_time", "bound assignment"))


@dataclass(frozen=True)
class LPOptions:
    """Options of the ``lp`` method.

    Attributes
    ----------
    time_limit : float
        Opt-in wall-clock limit of the LP solver, seconds (``inf``, the default: none; an LP it
        stops has a null bound and a ``time_limit`` status).
    pairs : bool
        Add the pair constraints that make the LP tighter than ``assignment`` (False: the LP
        equals the assignment bound, a cross-check).
    max_grid : int
        Most time-grid points; pair times join the grid only while it stays within this.
    max_targets : int
        Refuse (status ``too_large``) larger models.
    solver : str
        cvxpy solver name (an LP solver that returns duals: HIGHS, CLARABEL, ...).
    feasible_time : float or None
        Opt-in wall-clock limit of the feasible-sequence heuristic, seconds (None: off).
    """

    time_limit: float = math.inf
    pairs: bool = True
    max_grid: int = 400
    max_targets: int = 400
    solver: str = "HIGHS"
    feasible_time: float | None = None

    def __post_init__(self) -> None:
        _positive_time(self.time_limit, "time_limit", "lp")
        object.__setattr__(self, "feasible_time", optional_seconds(
            self.feasible_time, "feasible_time", "bound lp"))
        for name in ("max_grid", "max_targets"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise OptionError(f"bound lp: {name} must be an integer >= 2, got {value!r}")
        if not isinstance(self.solver, str) or not self.solver:
            raise OptionError("bound lp: solver must be a cvxpy solver name")



@dataclass(frozen=True)
class CertifiedOptions:
    """Options of the ``certified`` method (`bounds.certified`).

    Every option trades time for tightness only: the bound is valid for every value.

    Attributes
    ----------
    slots : int
        Time slots K over ``[0, t_c)``; each transition may gain up to one slot length.
    helper_levels : tuple of float
        Fractions of ``D_j(0)`` at which the helper rings end, decreasing in (0, 1) (a string
        ``"0.5/0.2/0.05"`` on the command line); the last one is what a far helper is credited
        for free.
    tail_tolerance : float
        ``t_c`` is the first time the most left to collect falls below this fraction of the
        total (visits after it are bounded as a tail).
    max_iterations : int
        Column generation iterations (work, not time: runs are deterministic).
    gap_tolerance : float
        Stop when the best Lagrangian value is within this fraction of the master LP's.
    smoothing : float
        Dual smoothing (Wentges) in [0, 1): price at ``a * best + (1 - a) * master``.
    ng_size : int
        Neighbours per target in the ng-route memory (0 to 6): more forbids more revisits, at
        ``2^ng_size`` labels per node.
    columns_per_vehicle : int
        Columns each pricing adds per vehicle: its best path from each of its best first
        visits. More columns per round means fewer rounds of the column generation.
    """

    slots: int = 600
    helper_levels: tuple[float, ...] = (0.5, 0.2, 0.05)
    tail_tolerance: float = 1e-3
    max_iterations: int = 300
    gap_tolerance: float = 2e-3
    smoothing: float = 0.5
    ng_size: int = 3
    columns_per_vehicle: int = 5

    def __post_init__(self) -> None:
        owner = "bound certified"
        positive_count(self.ng_size, "ng_size", owner, low=0)
        if self.ng_size > 6:
            raise OptionError(f"{owner}: ng_size must be at most 6, got {self.ng_size!r}")
        positive_count(self.slots, "slots", owner, low=10)
        positive_count(self.max_iterations, "max_iterations", owner)
        positive_count(self.columns_per_vehicle, "columns_per_vehicle", owner)
        levels = self.helper_levels
        if isinstance(levels, str):
            try:
                levels = tuple(float(x) for x in levels.split("/") if x.strip())
            except ValueError:
                raise OptionError(f"{owner}: helper_levels must be fractions separated by '/', "
                                  f"got {self.helper_levels!r}") from None
        levels = tuple(float(x) for x in levels)
        if any(not 0 < x < 1 for x in levels) or any(
                b >= a for a, b in itertools.pairwise(levels)):
            raise OptionError(f"{owner}: helper_levels must decrease within (0, 1), got "
                              f"{levels!r}")
        object.__setattr__(self, "helper_levels", levels)
        for name, low_open, high in (("tail_tolerance", 0.0, 1.0), ("gap_tolerance", 0.0, 1.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    low_open < value < high):
                raise OptionError(f"{owner}: {name} must be in (0, 1), got {value!r}")
        s = self.smoothing
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not 0 <= s < 1:
            raise OptionError(f"{owner}: smoothing must be in [0, 1), got {s!r}")


@dataclass(frozen=True)
class RouteOptions:
    """Options of the ``route`` method.

    Attributes
    ----------
    max_iterations : int
        Pricing rounds of the column generation (each one a valid bound; the least is kept).
    slots : int
        Most time slots of the DP grid.
    max_labels : int
        Most labels (layers x targets x pairs x helper regions x slots) the DP may allocate;
        the grid is coarsened, then the layers capped, to stay within it (20 bytes a label:
        value, predecessor, earliest time).
    max_steps : int
        Most layers (visits) the DP follows; later visits are bounded by the value ceilings.
    max_targets : int
        Largest N the DP runs for (its work grows as N^3 S slots); above it the method returns
        the assignment bound (status says so).
    max_vehicles : int
        Largest M the DP runs for (it tracks the pair of each visit: M (M - 1) pairs); above
        it, and for teams of b > 2, the method returns the assignment bound.
    ng_size : int
        For M >= 4 interchangeable vehicles (`bounds.route.pooled`): each label remembers
        which of the ``ng_size - 1`` targets nearest its own the walk has visited, and does not
        revisit them (labels times ``2^(ng_size - 1)``).
    horizon : float
        The grid ends at ``t0 + horizon * (feasible completion - t0)``; later visits count at
        the last grid point.
    tolerance : float
        Relative gap between the Lagrangian bound and the master LP at which the column
        generation stops.
    time_limit : float or None
        Opt-in wall-clock limit of the column generation, seconds (None: off). The bound stays
        valid when it stops it (the status says ``not reproducible``).
    feasible_time : float or None
        Opt-in wall-clock limit of the feasible-sequence heuristic, seconds (None: off).
    """

    max_iterations: int = 60
    slots: int = 400
    max_labels: int = 12_000_000
    max_steps: int = 40
    max_targets: int = 24
    max_vehicles: int = 3
    ng_size: int = 2
    horizon: float = 1.3
    tolerance: float = 1e-4
    time_limit: float | None = None
    feasible_time: float | None = None

    def __post_init__(self) -> None:
        owner = "bound route"
        for name in ("time_limit", "feasible_time"):
            object.__setattr__(self, name, optional_seconds(getattr(self, name), name, owner))
        positive_count(self.max_iterations, "max_iterations", owner)
        positive_count(self.slots, "slots", owner, low=2)
        positive_count(self.max_labels, "max_labels", owner)
        positive_count(self.max_steps, "max_steps", owner)
        positive_count(self.max_vehicles, "max_vehicles", owner, low=2)
        positive_count(self.ng_size, "ng_size", owner)
        positive_count(self.max_targets, "max_targets", owner)
        for name in ("horizon", "tolerance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value > 0
            ):
                raise OptionError(f"{owner}: {name} must be a finite number > 0, got {value!r}")
        if self.horizon < 1.0:
            raise OptionError(f"{owner}: horizon must be >= 1, got {self.horizon!r}")



# Nodes the exact search (`bounds.exact`) expands by default: every m2n4 and m2n8 mission is
# proven within 800; at M = 3-4 with 8 targets 2,000 nodes take 1-3 minutes and leave 1-5 %.
EXACT_NODES = 2_000
EXACT_STRATEGIES = ("dfs", "best", "hybrid")


@dataclass(frozen=True)
class ExactOptions:
    """Options of the ``exact`` method (`bounds.exact`), the simulator's optimum.

    The bound is valid whatever the options and whenever the search stops; they trade time for
    a smaller gap only.

    Attributes
    ----------
    node_limit : int
        Nodes the sequence search may expand (work, not time: runs are deterministic). A search
        it stops reports ``node_limit`` with its (valid, looser) bound.
    gap : float
        Target relative gap ``bound / incumbent - 1`` in (0, 1); the search stops when proven.
    time_limit : float or None
        Opt-in wall-clock limit of the search, seconds (None: off). A search it stops says
        ``time_limit ... not reproducible``.
    leaf_boxes : int
        SOCPs a leaf (one sequence's spatial branch and bound) may solve per helper assignment.
    leaf_tol : float
        Relative tolerance of a leaf, in (0, gap).
    close_tail : float
        A node whose future can add at most this fraction of the incumbent is solved as a leaf.
    strategy : str
        ``dfs`` (depth first, best child first: early incumbents), ``best`` (largest bound
        first: the open bound falls fastest) or ``hybrid`` (dfs for half the node limit).
    warm_start : bool
        Start from the team formulation's capture sequence, solved as a leaf (it simulates the
        mission once); only the search's speed depends on it.
    max_table_mb : float
        Refuse (``too_large``) missions whose future table (M <= 3: 2^N N T / 0.05 values)
        would need more memory, megabytes.
    max_targets : int
        Refuse (``too_large``) missions with more targets, without searching (at most 62). At
        M >= 4 the node bounds are loose at shallow depth, so larger missions end at the node
        limit far from their optimum (each node costs O(N^2 M^2)).
    """

    node_limit: int = EXACT_NODES
    gap: float = 1e-3
    time_limit: float | None = None
    leaf_boxes: int = 400
    leaf_tol: float = 5e-5
    close_tail: float = 2e-5
    strategy: str = "dfs"
    warm_start: bool = True
    max_table_mb: float = 1024.0
    max_targets: int = 12

    def __post_init__(self) -> None:
        owner = "bound exact"
        positive_count(self.max_targets, "max_targets", owner)
        if self.max_targets > 62:
            raise OptionError(f"{owner}: max_targets must be at most 62, got {self.max_targets!r}")
        object.__setattr__(self, "time_limit", optional_seconds(self.time_limit, "time_limit",
                                                                owner))
        positive_count(self.node_limit, "node_limit", owner)
        positive_count(self.leaf_boxes, "leaf_boxes", owner)
        for name, high in (("gap", 1.0), ("leaf_tol", self.gap), ("close_tail", 1.0),
                           ("max_table_mb", math.inf)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    0.0 < value < high):
                limit = "" if high == math.inf else f" and < {high:g}"
                raise OptionError(f"{owner}: {name} must be a number > 0{limit}, got {value!r}")
        if self.strategy not in EXACT_STRATEGIES:
            raise OptionError(f"{owner}: strategy must be one of {', '.join(EXACT_STRATEGIES)}, "
                              f"got {self.strategy!r}")
        if not isinstance(self.warm_start, bool):
            raise OptionError(f"{owner}: warm_start must be true or false, got "
                              f"{self.warm_start!r}")

def build(cls: type[T], values: Mapping[str, Any] | None, method: str) -> T:
    """Instantiate a method's options dataclass (`crh_opt.options.build_options`).

    Parameters
    ----------
    cls : type
        The options dataclass.
    values : Mapping, optional
        Option values (typed, or strings converted by field type).
    method : str
        Method name, for messages.

    Returns
    -------
    object
        The validated options.
    """
    return build_options(cls, values, f"bound {method}")

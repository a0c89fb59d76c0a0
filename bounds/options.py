"""Options of the bound methods: frozen dataclasses validated on construction."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from crh_opt.errors import OptionError
from crh_opt.options import build_options

T = TypeVar("T")


def _positive_time(value: float, name: str, method: str) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)) or not (
        value > 0 and (math.isfinite(value) or value == math.inf)
    ):
        raise OptionError(f"bound {method}: {name} must be a number > 0 (seconds), got {value!r}")


@dataclass(frozen=True)
class ExhaustiveOptions:
    """Options of the ``exhaustive`` method.

    Attributes
    ----------
    time_limit : float
        Seconds for both searches together (reward, then minimum completion time); a search that
        cannot finish says so in the status.
    max_targets : int
        Refuse (status ``too_large``) models with more targets, without searching.
    prune : bool
        Branch and bound with the exact node bounds of `bounds.kernels.node_bounds`; False is
        plain enumeration of every sequence (for tests and benchmarks).
    min_time : bool
        Also search for the minimum completion time over all sequences.
    feasible_time : float
        Seconds for the heuristic that provides the first incumbent.
    """

    time_limit: float = 60.0
    max_targets: int = 14
    prune: bool = True
    min_time: bool = True
    feasible_time: float = 0.2

    def __post_init__(self) -> None:
        _positive_time(self.time_limit, "time_limit", "exhaustive")
        _positive_time(self.feasible_time, "feasible_time", "exhaustive")
        if isinstance(self.max_targets, bool) or not isinstance(self.max_targets, int) or (
            self.max_targets < 1
        ):
            raise OptionError(f"bound exhaustive: max_targets must be an integer >= 1, got "
                              f"{self.max_targets!r}")


@dataclass(frozen=True)
class AssignmentOptions:
    """Options of the ``assignment`` method.

    Attributes
    ----------
    feasible_time : float
        Seconds for the feasible-sequence heuristic that reports the bound's tightness.
    """

    feasible_time: float = 2.0

    def __post_init__(self) -> None:
        _positive_time(self.feasible_time, "feasible_time", "assignment")


@dataclass(frozen=True)
class LPOptions:
    """Options of the ``lp`` method.

    Attributes
    ----------
    time_limit : float
        Seconds for the LP solver.
    pairs : bool
        Add the pair constraints that make the LP tighter than ``assignment`` (False: the LP
        equals the assignment bound, a cross-check).
    max_grid : int
        Most time-grid points; pair times join the grid only while it stays within this.
    max_targets : int
        Refuse (status ``too_large``) larger models.
    solver : str
        cvxpy solver name (an LP solver that returns duals: HIGHS, CLARABEL, ...).
    feasible_time : float
        Seconds for the feasible-sequence heuristic.
    """

    time_limit: float = 60.0
    pairs: bool = True
    max_grid: int = 400
    max_targets: int = 400
    solver: str = "HIGHS"
    feasible_time: float = 2.0

    def __post_init__(self) -> None:
        _positive_time(self.time_limit, "time_limit", "lp")
        _positive_time(self.feasible_time, "feasible_time", "lp")
        for name in ("max_grid", "max_targets"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise OptionError(f"bound lp: {name} must be an integer >= 2, got {value!r}")
        if not isinstance(self.solver, str) or not self.solver:
            raise OptionError("bound lp: solver must be a cvxpy solver name")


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

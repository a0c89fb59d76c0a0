"""The policy protocol: the mission state in, a `Decision` out; and the registry of baselines.

The simulator drives any `Policy`: at each decision instant it passes the `MissionState` and
applies the returned headings for the returned duration, or until the next event. A decision
carries the policy's own figures for the step (`DecisionStats`), which the simulator records
as they are; it knows nothing of how they were made. The CRH controller (`crh_opt.crh`) is one
policy; baselines (`policies`) are others, found by name in `POLICIES`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from crh_opt.plugins import Registry

if TYPE_CHECKING:
    import numpy as np

    from crh_opt.model import Scenario
    from crh_opt.model.state import MissionState

# The CRH controller's policy name; every other policy is a registered baseline.
CRH_POLICY = "crh"


@dataclass(frozen=True)
class DecisionStats:
    """What a policy reports about one decision (recorded in the step's row of the result).

    Attributes
    ----------
    objective : float or None
        The value the policy's own model gives its decision (None or non-finite: none).
    evaluations : int
        Candidate decisions the policy scored.
    elapsed_s : float
        Wall time of the decision's search, seconds (a wall-clock field).
    pose_s : float
        Wall time spent posing the problem before the search, seconds (a wall-clock field).
    solver : str or None
        What produced the headings (a P_k solver's name, a baseline's).
    horizon : float or None
        The planning horizon the decision looked ahead, when it has one.
    action_horizon : float or None
        The horizon it meant the headings for, when it has one.
    fallback : bool
        Whether a fallback produced the headings because the primary method failed.
    info : dict
        Policy-specific details for the caller (a baseline's goals, say); not recorded.
    record : dict
        Policy-specific JSON-like details the simulator stores in the step's row as they are
        (`StepRecord.record`; written only when non-empty, so results of policies that leave
        it empty are byte-identical to those of earlier versions). Wall-clock values go under
        a `TIMING_KEYS` name (``elapsed_s``) so that ``timing=False`` leaves them out.
    """

    objective: float | None = None
    evaluations: int = 0
    elapsed_s: float = 0.0
    pose_s: float = 0.0
    solver: str | None = None
    horizon: float | None = None
    action_horizon: float | None = None
    fallback: bool = False
    info: dict[str, Any] = field(default_factory=dict)
    record: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Decision:
    """Headings to apply from ``state.time`` and for how long, with the policy's figures.

    Attributes
    ----------
    headings : numpy.ndarray
        Headings of all vehicles, shape (M,); entries of failed vehicles are ignored.
    duration : float
        How long to hold them; ``inf``: until the next event.
    status : str
        ``"ok"``, ``"idle"`` (nothing to decide) or a short reason something failed.
    stats : DecisionStats
        The policy's figures for this step.
    """

    headings: np.ndarray
    duration: float
    status: str = "ok"
    stats: DecisionStats = field(default_factory=DecisionStats)


class Policy(Protocol):
    """A control policy: the mission state in, a `Decision` out.

    A policy may also have a ``report()`` method returning a JSON-like dict: the simulator
    calls it once at the end of the mission and records it as `MissionResult.policy_summary`
    (written only when non-empty; a ``"note"`` string in it is printed by the summary).
    """

    name: str

    def decide(self, state: MissionState) -> Decision:
        """Choose headings at ``state``.

        Parameters
        ----------
        state : MissionState
            The current mission state.

        Returns
        -------
        Decision
            What to apply.
        """
        ...


class PolicyFactory(Protocol):
    """Builds a policy for one mission: ``(scenario, options, rng) -> Policy``."""

    def __call__(self, scenario: Scenario, options: Any, rng: np.random.Generator) -> Policy:
        """Build the policy."""
        ...


@dataclass(frozen=True)
class PolicySpec:
    """A control policy other than the CRH controller (a baseline), by name.

    Attributes
    ----------
    options : type
        Its options dataclass (fields with defaults; ``NAME:key=value`` sets them).
    factory : PolicyFactory
        ``(scenario, options, rng) -> Policy``.
    summary : str
        One line for listings.
    """

    options: type
    factory: PolicyFactory
    summary: str


POLICIES: Registry[PolicySpec] = Registry("policy", "crh_opt.policies", ("routing", "assignment"))


def policy_names() -> list[str]:
    """Every policy name: ``crh`` first, then the registered baselines.

    Returns
    -------
    list of str
        The ``--policy`` choices.
    """
    return [CRH_POLICY, *POLICIES]

"""Simulation and results: the exact event simulator, the policy protocol, `MissionResult`.

`run_mission` drives any `Policy` (the mission state in, a `Decision` out) and advances exactly
to the next event; the outcome is a `MissionResult` (format ``crh-result/1``). Baseline
policies are found by name in `POLICIES`.
"""

from crh_opt.sim.policy import (
    CRH_POLICY,
    POLICIES,
    Decision,
    DecisionStats,
    Policy,
    PolicyFactory,
    PolicySpec,
    policy_names,
)
from crh_opt.sim.result import (
    RESULT_FORMAT,
    TIMING_KEYS,
    Capture,
    MissionResult,
    ResultError,
    StepRecord,
    load_result,
    result_from_dict,
    strip_timing,
)
from crh_opt.sim.simulator import RunControl, RunLabel, run_mission

__all__ = [
    "CRH_POLICY",
    "POLICIES",
    "RESULT_FORMAT",
    "TIMING_KEYS",
    "Capture",
    "Decision",
    "DecisionStats",
    "MissionResult",
    "Policy",
    "PolicyFactory",
    "PolicySpec",
    "ResultError",
    "RunControl",
    "RunLabel",
    "StepRecord",
    "load_result",
    "policy_names",
    "result_from_dict",
    "run_mission",
    "strip_timing",
]

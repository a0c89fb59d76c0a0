"""Same mission, same seed, same result: every solver, policy and bound, at team scale, under load.

Each case runs twice; the second run shares the machine with a CPU-burning subprocess, so a
search that stops on wall-clock time would stop elsewhere and give a different answer. The
results are compared as JSON without their wall-clock fields (``timing=False``). Searches stop
on work by default; the opt-in time limits are checked to say so in the status when they cut a
search short.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from typing import Any

import pytest

import crh_opt
from crh_opt.crh import FORMULATIONS, SOLVERS
from crh_opt.crh.formulations import get_formulation
from crh_opt.model import Scenario
from crh_opt.sim import RunControl, policy_names
from crh_opt.workflow.bounding import BOUNDS, compute_bound
from crh_opt.workflow.families import get_family

SEED = 3
# Control steps of a CRH mission: enough for many re-plans, few enough to keep the file fast.
CRH_STEPS = 40


@cache
def mission(family: str) -> Scenario:
    """Mission 0 of ``family`` (generated once)."""
    return get_family(family).generate(0)


@contextmanager
def under_load() -> Iterator[None]:
    """Keep a CPU busy with another process while the block runs."""
    burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        yield
    finally:
        burner.kill()
        burner.wait()


def twice(run: Callable[[], str]) -> tuple[str, str]:
    """``run()`` once quietly and once under load."""
    first = run()
    with under_load():
        second = run()
    return first, second


def supported_formulation(solver: str) -> str:
    """The first registered formulation ``solver`` supports."""
    spec = SOLVERS[solver]
    return next(f for f in FORMULATIONS if spec.supports(get_formulation(f)))


# Differential evolution takes about 0.1 s a step at m4n16: 12 steps by default (its seeded
# draws start at the first step), the full CRH_STEPS in the slow run.
SLOW_SOLVERS = {"scipy-de": 12}


@pytest.mark.parametrize(("solver", "steps"), [
    *[(s, SLOW_SOLVERS.get(s, CRH_STEPS)) for s in SOLVERS],
    *[pytest.param(s, CRH_STEPS, marks=pytest.mark.slow) for s in SLOW_SOLVERS if s in SOLVERS]])
def test_solver_is_deterministic(solver: str, steps: int) -> None:
    """CRH with each solver (seeded ones included) flies the same mission twice."""
    sc = mission("m4n16")
    form = supported_formulation(solver)

    def run() -> str:
        return crh_opt.simulate(sc, solver=solver, formulation=form, seed=SEED,
                                control=RunControl(max_steps=steps)).to_json(timing=False)

    first, second = twice(run)
    assert first == second


@pytest.mark.parametrize("policy", policy_names())
def test_policy_is_deterministic(policy: str) -> None:
    """Each policy (CRH and the baselines) gives the same mission twice."""
    sc = mission("m4n16")
    steps = CRH_STEPS if policy == "crh" else 100_000

    def run() -> str:
        control = RunControl(max_steps=steps)
        res = crh_opt.simulate(sc, policy=policy, seed=SEED, control=control)
        return res.to_json(timing=False)

    first, second = twice(run)
    assert first == second


BOUND_CASES = [
    *[(name, "m4n16", {}) for name in BOUNDS],
    *[(name, "m2n12", {}) for name in BOUNDS],
    # A search cut short by its work limit must stop at the same node every time.
    ("exhaustive", "m4n16", {"max_targets": 16, "max_nodes": 50_000}),
]


@pytest.mark.parametrize(("method", "family", "options"), BOUND_CASES,
                         ids=[f"{m}-{f}{'-limited' if o else ''}" for m, f, o in BOUND_CASES])
def test_bound_is_deterministic(method: str, family: str, options: dict[str, Any]) -> None:
    """Each bound method gives the same document twice (status, bound and feasible value)."""
    sc = mission(family)

    def run() -> str:
        import json

        return json.dumps(compute_bound(sc, method, options).to_dict(timing=False),
                          sort_keys=True)

    first, second = twice(run)
    assert first == second
    if options:
        assert '"status": "node_limit: the reward search stopped at max_nodes = 50000' in first


@pytest.mark.slow
# The assignment policy's heuristic gets a smaller move budget than its default (1000 against
# 10,000: ~3 s a mission instead of ~22 s); the budget, not the clock, still ends its searches,
# which is what wall-clock stops at 10 vehicles, 50 targets would break.
@pytest.mark.parametrize("policy", ["assignment:max_moves=1000", "routing"])
def test_baseline_policy_is_deterministic_at_m10n50(policy: str) -> None:
    """The baselines at 10 vehicles and 50 targets: the same result twice."""
    sc = mission("m10n50")

    def run() -> str:
        return crh_opt.simulate(sc, policy=policy, seed=SEED).to_json(timing=False)

    first, second = twice(run)
    assert first == second


@pytest.mark.slow
@pytest.mark.parametrize("method", ["assignment", "lp"])
def test_bound_is_deterministic_at_m10n50(method: str) -> None:
    """The relaxations (and their feasible-sequence heuristic) at 10 vehicles, 50 targets."""
    sc = mission("m10n50")
    first, second = twice(lambda: str(compute_bound(sc, method).to_dict(timing=False)))
    assert first == second


def test_no_search_is_limited_by_time_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    """The default searches stop on work, never on the clock: with a wall clock that jumps a
    million seconds at every reading, every default bound and the assignment baseline give
    exactly what they give with the real clock, while an opt-in limit does stop (the
    control: the clock the searches would read is the one patched here)."""
    import itertools
    import time

    sc, small = mission("m2n12"), mission("m2n8")  # searches long enough to read the clock
    methods = ("exhaustive", "assignment", "lp")

    def everything() -> list[str]:
        docs = [json.dumps(compute_bound(sc, m).to_dict(timing=False), sort_keys=True)
                for m in methods]
        return [*docs,
                crh_opt.simulate(small, policy="assignment", seed=SEED).to_json(timing=False)]

    real = everything()
    clock = itertools.count(0.0, 1e6)
    monkeypatch.setattr(time, "perf_counter", lambda: float(next(clock)))
    assert everything() == real
    limited = compute_bound(sc, "exhaustive", {"time_limit": 1.0})
    assert "time_limit" in limited.status


def test_opt_in_time_limit_marks_results_not_reproducible() -> None:
    """A time limit that stops a search says so: in the bound's status and the policy's steps."""
    sc = mission("m4n16")
    res = compute_bound(sc, "exhaustive", {"max_targets": 16, "time_limit": 1e-3})
    assert res.status.startswith("time_limit: the reward search stopped after 0.001 s")
    assert "not reproducible" in res.status and res.bound is None
    mission_result = crh_opt.simulate(sc, policy="assignment:time_limit=1e-6", seed=SEED)
    statuses = [s.status for s in mission_result.steps]
    assert any(s.startswith("time_limit: not reproducible") for s in statuses)
    # "none" switches it off again; the result is then the default one.
    off = crh_opt.simulate(sc, policy="assignment:time_limit=none", seed=SEED)
    default = crh_opt.simulate(sc, policy="assignment", seed=SEED)
    named = off.to_json(timing=False).replace("assignment:time_limit=none", "assignment")
    assert named == default.to_json(timing=False)
    assert not any("not reproducible" in s.status for s in default.steps)


def test_feasible_heuristic_reports_its_work_limit() -> None:
    """The heuristic stops at its move budget (reproducibly) and says which limit stopped it."""
    from bounds.feasible import feasible_sequence
    from bounds.model import step_model

    model = step_model(mission("m10n50"))
    a = feasible_sequence(model, max_moves=500)
    b = feasible_sequence(model, max_moves=500)
    assert a.limit == "max_moves" and a.stopped and a.moves == 500
    assert (a.value, a.kernel_sequence.tolist()) == (b.value, b.kernel_sequence.tolist())
    small = feasible_sequence(step_model(mission("m2n4")))
    assert small.limit == "none" and not small.stopped


@pytest.mark.parametrize(("options", "match"), [
    ({"max_nodes": 0}, "max_nodes must be an integer >= 1"),
    ({"time_limit": "soon"}, "time_limit must be a number of seconds > 0 or none"),
    ({"feasible_moves": -1}, "feasible_moves"),
])
def test_bad_work_limits_are_option_errors(options: dict[str, Any], match: str) -> None:
    """Bad limits are refused with a message naming the option."""
    from crh_opt.errors import OptionError

    with pytest.raises(OptionError, match=match):
        compute_bound(mission("m2n4"), "exhaustive", options)

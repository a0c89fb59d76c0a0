"""Table I of the paper, reproduced and generalised: bound versus CRH, per scenario.

One row per scenario: the reward upper bound (by default the tightest step-model bound that
answers: the exhaustive search where it can, `tightest`), the CRH expected reward, the ES time
lower bound (the least completion time over all visiting sequences), the CRH completion time,
their ratios, the bound's method and status, and the solver's own stats. Written as Markdown,
LaTeX (booktabs), CSV, JSON and a figure.

Several formulations side by side (`multi_row`): the bound figures once per scenario, then one
column group per formulation (its reward, completion time, ratios and solver stats). With one
formulation the table is the single-formulation one (`table_row`).

A table stopped by Ctrl-C holds the rows finished before it (`interrupted_note`): the Markdown
and LaTeX say so in a note, the CSV in a ``#`` comment line, the JSON in ``"interrupted": true``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from crh_opt.model import Scenario
from crh_opt.workflow.bounding import bound_names, compute_bound, iter_bounds
from crh_opt.workflow.metrics import bound_ratios

TIGHTEST = "tightest"
"""The default bound of a table: the least of the step-model bounds that answer (`tightest`)."""

SHARED_KEYS = ("scenario", "bound", "time_lower_bound", "bound_completion_time", "bound_method",
               "bound_status", "bound_elapsed_s", "certified_bound", "certified_status",
               "routing_reward", "best_feasible", "sandwich")
"""Row fields that depend on the scenario only: shown once when formulations sit side by side."""


def sandwich(scenario: Scenario, seed: int = 0) -> dict[str, Any]:
    """The scenario's certified bound and a strong feasible value: what brackets the optimum.

    The certified bound (`bounds.certified`, registered as ``certified``) holds for every
    controller in the simulator; the feasible side is the routing policy (OR-Tools team
    orienteering, re-planned at every event) simulated on the same mission. `finish_row` takes
    the best of it and the CRH rewards of the row.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    seed : int
        The routing run's seed.

    Returns
    -------
    dict
        ``certified_bound`` (None if unsupported), ``certified_status``, ``routing_reward``.
    """
    from crh_opt.api import simulate

    c = compute_bound(scenario, "certified")
    routing = simulate(scenario, seed=seed, policy="routing")
    if routing.end_reason == "interrupted":
        raise KeyboardInterrupt
    return {"certified_bound": c.bound, "certified_status": c.status,
            "routing_reward": routing.total_reward}


def finish_row(row: dict[str, Any], rewards: Sequence[float]) -> dict[str, Any]:
    """Add ``best_feasible`` (routing and every CRH reward of the row) and ``sandwich``.

    Parameters
    ----------
    row : dict
        A row holding the `sandwich` fields.
    rewards : sequence of float
        The row's CRH rewards.

    Returns
    -------
    dict
        The same row.
    """
    best = max([row["routing_reward"], *rewards])
    cert = row["certified_bound"]
    row["best_feasible"] = best
    row["sandwich"] = cert / best if cert is not None and best > 0 else None
    return row
"""The columns of each formulation's group."""


def interrupted_note(done: int, planned: int) -> str:
    """The note an interrupted table carries.

    Parameters
    ----------
    done : int
        Rows (scenarios) finished.
    planned : int
        Rows asked for.

    Returns
    -------
    str
        One sentence.
    """
    return (f"Interrupted (Ctrl-C): {done} of {planned} scenarios done; the table holds those "
            "rows only.")


def table_row(
    scenario: Scenario,
    solver: str | None = None,
    solver_options: Mapping[str, Any] | None = None,
    formulation: str | None = None,
    bound_method: str = TIGHTEST,
    seed: int = 0,
    bound: Any = None,
    bracket: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Simulate one scenario and bound it: one row of the table.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    solver : str
        P_k solver.
    solver_options : Mapping, optional
        Its options.
    formulation : str, optional
        CRH formulation (the scenario's by default).
    bound_method : str
        Registered bound method, or `TIGHTEST` (the default: `tightest`); the row records the
        method that gave the bound.
    seed : int
        The run's seed.
    bound : object, optional
        The scenario's bound result by ``bound_method`` (`compute_bound`), when already
        computed.
    bracket : Mapping, optional
        The scenario's `sandwich` fields, when already computed.

    Returns
    -------
    dict
        The row (see the module docstring).

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, also when the simulator caught it and returned an interrupted mission.
    """
    from crh_opt.api import simulate

    result = simulate(scenario, solver, solver_options, formulation, seed)
    if result.end_reason == "interrupted":
        # The simulator returns the mission so far on Ctrl-C; a row of it would pass for a
        # finished one, so the interrupt goes on to the caller.
        raise KeyboardInterrupt
    b = _bound(scenario, bound_method) if bound is None else bound
    reward, done = result.total_reward, result.completion_time
    bracket = sandwich(scenario, seed) if bracket is None else bracket
    return finish_row({
        "scenario": scenario.name,
        "bound": b.bound,
        "reward": reward,
        **bound_ratios(reward, done, b),
        "time_lower_bound": b.min_completion_time,
        "completion_time": done,
        "bound_completion_time": b.completion_time_of_best,
        "bound_method": getattr(b, "method", bound_method),
        "bound_status": b.status,
        "bound_elapsed_s": b.elapsed_s,
        "all_visited": result.all_visited,
        "solver": result.solver,
        "formulation": result.formulation,
        "problems_solved": result.problems_solved,
        "solve_time_s": result.solve_time_s,
        "evaluations": sum(s.evaluations for s in result.steps),
        **bracket,
    }, [reward])


def tightest(scenario: Scenario) -> Any:
    """The tightest step-model bound that answers on ``scenario``.

    The exhaustive search is the step model's optimum, so when it answers nothing is tighter
    and no other method runs; otherwise every other step-model method runs (sharing the step
    model) and the least finite bound is kept. With none answering, the first method's result
    (its status says why) is returned.

    Parameters
    ----------
    scenario : Scenario
        The mission.

    Returns
    -------
    object
        The chosen method's result (its ``method`` names it).
    """
    names = bound_names("step")
    results = []
    for result in iter_bounds(scenario, names):
        results.append(result)
        if result.method == "exhaustive" and result.bound is not None:
            return result
    answered = [r for r in results if r.bound is not None and r.bound == r.bound]
    return min(answered, key=lambda r: r.bound) if answered else results[0]


def _bound(scenario: Scenario, method: str) -> Any:
    return tightest(scenario) if method == TIGHTEST else compute_bound(scenario, method)


def multi_row(
    scenario: Scenario,
    formulations: Sequence[str],
    solver: str | None = None,
    solver_options: Mapping[str, Any] | None = None,
    bound_method: str = TIGHTEST,
    seed: int = 0,
    *,
    on_run: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """One row of a table with several formulations side by side.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    formulations : sequence of str
        The formulations, in column-group order (distinct).
    solver : str, optional
        P_k solver (each formulation's own by default).
    solver_options : Mapping, optional
        Its options.
    bound_method : str
        Registered bound method or `TIGHTEST` (computed once for the scenario).
    seed : int
        The runs' seed (the same for every formulation).
    on_run : callable, optional
        Called with each formulation's name once its mission is done (progress display).

    Returns
    -------
    dict
        The `SHARED_KEYS` fields, then ``formulations``: formulation -> the other fields of
        its `table_row`.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C (the row is then not made: a partial row would not fit the table).
    """
    b = _bound(scenario, bound_method)
    bracket = sandwich(scenario, seed)
    row: dict[str, Any] = {}
    groups: dict[str, dict[str, Any]] = {}
    for f in formulations:
        full = table_row(scenario, solver, solver_options, f, bound_method, seed, bound=b,
                         bracket=bracket)
        row.update({k: full[k] for k in SHARED_KEYS})
        groups[f] = {k: v for k, v in full.items() if k not in SHARED_KEYS}
        if on_run is not None:
            on_run(f)
    row["formulations"] = groups
    return finish_row(row, [g["reward"] for g in groups.values()])



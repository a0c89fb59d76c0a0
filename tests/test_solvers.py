"""P_k solvers: every fast evaluator equals J, every solver reports the true J, seeds repeat,
failures fall back, options are validated."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import SCENARIOS, make_doc, target, vehicle

from crh_opt.api import simulate
from crh_opt.cli import main as cli_main
from crh_opt.crh import FORMULATIONS, SOLVERS
from crh_opt.crh.formulations import get_formulation
from crh_opt.crh.problem import PkProblem, build_problem
from crh_opt.crh.solving import make_solver
from crh_opt.errors import OptionError
from crh_opt.model import Scenario, parse
from crh_opt.model.state import MissionState
from solvers import pointwise
from solvers.factored import factor_terms, product_best
from solvers.ipopt import IpoptSolver, _compiled
from solvers.smooth import build_model, length_scale

FIG3 = str(SCENARIOS / "paper_fig3.json")


def random_scenario(seed: int, n: int = 5, m: int = 3) -> Scenario:
    """Heterogeneous vehicles and targets: per-target and per-pair capture overrides,
    p_min > 0 somewhere, deadlines short enough that some rewards are past D."""
    rng = np.random.default_rng(seed)
    vehicles = [vehicle(f"v{i}", *rng.uniform(0, 12, 2), speed=float(rng.uniform(0.7, 1.4)),
                        heading=float(rng.uniform(-3, 3))) for i in range(m)]
    targets = []
    for j in range(n):
        t = target(f"t{j}", *rng.uniform(0, 12, 2), reward=float(rng.uniform(10, 60)),
                   deadline=float(rng.uniform(6, 30)), alpha=float(rng.uniform(0.2, 0.9)),
                   beta=float(rng.uniform(0.05, 0.5)), size=0.2)
        if j % 2:
            t["capture"] = {"d_star": float(rng.uniform(0.5, 3)),
                            "p_min": float(rng.uniform(0, 0.3)),
                            "decay": float(rng.uniform(0.5, 3))}
        targets.append(t)
    doc = make_doc(vehicles=vehicles, targets=targets)
    if m >= 2:
        doc["capture"]["pairs"] = [{"vehicles": ["v0", "v1"], "d_star": 2.5, "p_max": 0.9,
                                    "decay": 1.2}]
    doc["capture"]["p_min"] = 0.05
    return parse(doc)


def posed(seed: int, m_alive: int, formulation: str, n: int = 5) -> PkProblem:
    """P_k at a mid-mission state of `random_scenario` with ``m_alive`` of 3 vehicles alive."""
    sc = random_scenario(seed, n=n)
    rng = np.random.default_rng(seed + 100)
    alive = np.zeros(3, dtype=bool)
    alive[rng.choice(3, m_alive, replace=False)] = True
    state = MissionState(time=float(rng.uniform(0, 10)),
                         positions=rng.uniform(0, 12, (3, 2)),
                         headings=rng.uniform(-np.pi, np.pi, 3), alive=alive,
                         active=np.ones(n, dtype=bool))
    problem = build_problem(sc, state, get_formulation(formulation), 0.3)
    assert problem is not None and problem.num_vehicles == m_alive
    return problem


FORMS = sorted(FORMULATIONS)
MS = [1, 2, 3]


@pytest.mark.parametrize("m", MS)
@pytest.mark.parametrize("form", FORMS)
def test_factored_kernel_equals_objective_batch(form: str, m: int) -> None:
    """The grid kernel's value of every cell equals PkProblem.objective_batch (or the kernel
    declines the problem, and then the grid still finds the exact grid optimum)."""
    problem = posed(3, m, form)
    rng = np.random.default_rng(m)
    k = 9 if m == 3 else 16
    # Different, unsorted candidate angles per vehicle: exercises the index bookkeeping.
    angles = rng.uniform(-np.pi, np.pi, (m, k))
    terms = factor_terms(problem, angles)
    cells = np.stack(np.meshgrid(*([np.arange(k)] * m), indexing="ij"), axis=-1).reshape(-1, m)
    truth = problem.objective_batch(angles[np.arange(m), cells])
    if "lookahead" in form or form == "recommended":
        assert not terms.supported  # a max over targets does not factor into the kernel's sum
    if terms.supported:
        choice = np.tile(np.arange(k), (m, 1))
        best, idx, count, values = product_best(terms, choice, np.full(m, k), store=True)
        assert count == k**m
        np.testing.assert_allclose(values, truth, rtol=1e-11, atol=1e-10)
        assert best == pytest.approx(truth.max(), rel=1e-12)
        assert problem.objective(angles[np.arange(m), idx]) == pytest.approx(truth.max(),
                                                                             rel=1e-12)
    res = make_solver("grid", {"resolution": 12}).solve(problem)
    grid = -np.pi + 2 * np.pi * np.arange(12) / 12
    all_cells = np.stack(np.meshgrid(*([grid] * m), indexing="ij"), axis=-1).reshape(-1, m)
    assert res.objective == pytest.approx(problem.objective_batch(all_cells).max(), rel=1e-12)


@pytest.mark.parametrize("m", MS)
@pytest.mark.parametrize("form", FORMS)
def test_pointwise_equals_objective_batch(form: str, m: int) -> None:
    """The compiled pointwise J equals PkProblem.objective_batch at random headings; a
    formulation it does not model (visits on the way: in_horizon) is declined, and `evaluate`
    then returns objective_batch itself."""
    problem = posed(5, m, form)
    fo = get_formulation(form)
    models_it = not (fo.scoring.in_horizon or fo.team is not None)
    assert pointwise.supported(problem) == models_it
    u = np.random.default_rng(9).uniform(-4, 4, (300, m))
    np.testing.assert_allclose(pointwise.evaluate(problem, u), problem.objective_batch(u),
                               rtol=1e-12, atol=1e-10)


def test_kernels_decline_what_they_do_not_model() -> None:
    """Huge distances with a steep decay overflow the factored exponentials: the kernel says so
    and the grid falls back, still exact; an unknown core field disables both kernels."""
    problem = posed(2, 2, "paper")
    far = dataclasses.replace(
        problem, positions=problem.positions * 400.0,
        targets=dataclasses.replace(problem.targets, positions=problem.targets.positions * 400.0,
                                    decay=problem.targets.decay * 5.0))
    assert not factor_terms(far, np.linspace(-3, 3, 8)).supported
    res = make_solver("grid", {"resolution": 16}).solve(far)
    assert res.info["kernel"] == "pointwise"
    grid = -np.pi + 2 * np.pi * np.arange(16) / 16
    cells = np.stack(np.meshgrid(grid, grid, indexing="ij"), axis=-1).reshape(-1, 2)
    assert res.objective == pytest.approx(far.objective_batch(cells).max(), rel=1e-12)

    @dataclasses.dataclass(frozen=True, eq=False)
    class Extended(PkProblem):
        novelty: float = 0.0

    fields = {f.name: getattr(problem, f.name) for f in dataclasses.fields(PkProblem)
              if f.init}
    assert pointwise.supported(Extended(**fields))
    assert not pointwise.supported(Extended(**fields, novelty=1.0))
    assert not factor_terms(Extended(**fields, novelty=1.0), grid).supported


def test_numpy_pattern_search_matches_the_compiled_one() -> None:
    """The pattern search scored by objective_batch (for objectives the compiled J does not
    model) runs the same algorithm: same end points and values as with the compiled J."""
    problem = posed(14, 3, "consistent")
    starts = np.random.default_rng(3).uniform(-np.pi, np.pi, (5, 3))
    u1, v1, c1 = pointwise.pattern_search(problem, starts, 0.3, 6)
    u2, v2, c2 = pointwise.pattern_search(problem, starts.copy(), 0.3, 6, compiled=False)
    np.testing.assert_allclose(u1, u2, atol=1e-12)
    np.testing.assert_allclose(v1, v2, rtol=1e-12)
    np.testing.assert_allclose(v1, problem.objective_batch(u1), rtol=1e-12)
    assert c1 == c2 and np.all(v1 >= pointwise.evaluate(problem, starts))


def test_kernel_ties_go_to_the_first_cell() -> None:
    """Two vehicles at the same point with the same speed: equal cells, the first one wins,
    as objective.py's stable order and the grid's lexicographic order say."""
    doc = make_doc(vehicles=[vehicle("a", 0, 0), vehicle("b", 0, 0)],
                   targets=[target("t", 8, 0)])
    sc = parse(doc)
    state = MissionState(0.0, sc.vehicle_positions.copy(), np.zeros(2), np.ones(2, bool),
                         np.ones(1, bool))
    problem = build_problem(sc, state, get_formulation("paper"), 0.3)
    res = make_solver("grid", {"resolution": 8}).solve(problem)
    grid = -np.pi + 2 * np.pi * np.arange(8) / 8
    cells = np.stack(np.meshgrid(grid, grid, indexing="ij"), axis=-1).reshape(-1, 2)
    values = problem.objective_batch(cells)
    np.testing.assert_array_equal(res.headings, cells[int(np.argmax(values))])


def _supported(name: str, forms: list[str]) -> list[str]:
    return [f for f in forms if SOLVERS[name].supports(get_formulation(f))]


@pytest.mark.parametrize(("name", "form"), [
    (name, form) for name in sorted(SOLVERS)
    for form in _supported(name, ["paper", "consistent", "turn-cost"])])
def test_every_solver_reaches_the_optimum(name: str, form: str) -> None:
    """Every solver's J is within 2 % of a fine, refined grid's (the default grid's 5-degree
    cells cost up to ~1 %) and above the plain starts (current headings, toward the targets),
    which lie 5-15 % below the optimum here; its result is well-formed. (That ``objective`` is
    J at ``headings`` holds by construction: `make_result` scores them.)"""
    for m in (1, 2):
        problem = posed(11, m, form, n=4)
        fine = make_solver("grid", {"resolution": 360 if m == 1 else 120, "refine": 12})
        best = fine.solve(problem).objective
        res = make_solver(name, rng=np.random.default_rng(0)).solve(problem)
        assert res.ok, res.status
        assert res.solver == name and res.evaluations > 0 and res.elapsed_s > 0
        assert np.all((res.headings >= -np.pi) & (res.headings < np.pi))
        assert res.objective >= best - 0.02 * abs(best), (m, res.objective, best)
        starts = problem.objective_batch(np.stack((problem.headings, problem.toward_targets())))
        assert res.objective > starts.max(), (m, res.objective, starts)
        json.dumps(res.info)  # solver info is JSON-serialisable


@pytest.mark.parametrize("seed", [21, 22, 23])
def test_fine_grid_and_multistart_agree(seed: int) -> None:
    """On small instances multistart and a fine refined grid reach the same J (0.1 %)."""
    problem = posed(seed, 2, "consistent", n=3)
    fine = make_solver("grid", {"resolution": 360, "refine": 12}).solve(problem)
    multi = make_solver("multistart", rng=np.random.default_rng(seed)).solve(problem)
    best = max(fine.objective, multi.objective)
    assert abs(fine.objective - multi.objective) <= 1e-3 * abs(best)
    # Neither the grid's best cell nor the refinement may be worse than the coarse grid.
    coarse = make_solver("grid", {"resolution": 36}).solve(problem)
    assert multi.objective >= coarse.objective - 1e-9


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_same_seed_same_result(name: str) -> None:
    """Two solvers built from the same seed give identical results on the same problems."""
    forms = _supported(name, ["paper", "consistent", "team"])
    problems = [posed(31, 2, forms[0], n=4), posed(32, 3, forms[-1], n=3)]
    runs = []
    for _ in range(2):
        solver = make_solver(name, rng=np.random.default_rng(42))
        runs.append([solver.solve(p) for p in problems])
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a.headings, b.headings)
        assert a.objective == b.objective and a.evaluations == b.evaluations
        assert a.status == b.status


@pytest.mark.parametrize(("name", "options"), [
    ("multistart", {"starts": 1, "coarse": 0, "halvings": 0}),  # the Sobol screen's best point
    ("scipy-de", {"popsize": 1, "maxiter": 1, "polish": False}),  # the first population's best
])
def test_seeded_solvers_draw_from_their_generator(name: str, options: dict[str, object]) -> None:
    """With a budget where the random draws alone decide the result, each of four seeds gives
    its own objective, the same seed the same result, and a second solve by the same solver
    draws anew from its generator (it does not replay the first solve's draws)."""
    problem = posed(33, 3, "paper", n=4)
    by_seed = [make_solver(name, options, rng=np.random.default_rng(seed)).solve(problem)
               for seed in (1, 2, 3, 4)]
    assert len({r.objective for r in by_seed}) == 4, [r.objective for r in by_seed]
    solver = make_solver(name, options, rng=np.random.default_rng(1))
    first, second = solver.solve(problem), solver.solve(problem)
    np.testing.assert_array_equal(first.headings, by_seed[0].headings)
    assert first.objective == by_seed[0].objective
    assert second.objective != first.objective


def test_ipopt_failure_falls_back_to_the_grid() -> None:
    """IPOPT stopped after one iteration fails wherever one Newton step is not enough; each such
    step is recorded with IPOPT's status and solved by the grid instead, and the mission ends
    normally."""
    sc = parse(make_doc(vehicles=[vehicle("v1", 0, 0), vehicle("v2", 0, 4)],
                        targets=[target("t1", 8, 1), target("t2", 3, 9)]))
    run = simulate(sc, solver="ipopt", solver_options={"max_iter": "1"})
    solved = [s for s in run.steps if s.horizon is not None]
    fell_back = [s for s in solved if s.fallback]
    assert len(fell_back) >= len(solved) // 2 > 0
    for s in solved:
        if s.fallback:
            assert s.solver == "grid" and s.status == "failed: ipopt Maximum_Iterations_Exceeded"
        else:  # one iteration can suffice (a lone target straight ahead): IPOPT's own answer
            assert s.solver == "ipopt" and s.status == "ok"
    assert run.to_dict()["stats"]["fallbacks"] == len(fell_back)
    assert run.all_visited and run.end_reason == "all_targets_visited"
    direct = make_solver("ipopt", {"max_iter": 1}).solve(posed(1, 2, "paper"))
    assert not direct.ok and "Maximum_Iterations_Exceeded" in direct.status


def test_ipopt_reports_nan_and_unmodelled_formulations() -> None:
    """Non-finite state makes IPOPT fail with a status, not an exception; formulations the
    smoothed J does not model are refused by status (and fall back in the controller)."""
    problem = posed(4, 2, "paper")
    bad = dataclasses.replace(problem, positions=np.full_like(problem.positions, np.nan))
    res = IpoptSolver().solve(bad)
    assert not res.ok and res.status.startswith("failed")
    for form in ("wait", "lookahead"):
        res = make_solver("ipopt").solve(posed(4, 2, form))
        assert not res.ok and form in res.status
        multi = make_solver("multistart", {"local": "ipopt"}).solve(posed(4, 2, form))
        assert not multi.ok
        assert make_solver("multistart").solve(posed(4, 2, form)).ok  # pattern: true J


def test_ipopt_reuses_one_nlpsol_per_structure() -> None:
    """The nlpsol is built once per (M, N): the second problem of a shape does not build."""
    _compiled.cache_clear()
    solver = make_solver("ipopt")
    first = solver.solve(posed(6, 2, "paper", n=4))
    second = solver.solve(posed(7, 2, "consistent", n=4))
    other = solver.solve(posed(8, 2, "paper", n=3))
    assert first.info["built"] and not second.info["built"] and other.info["built"]
    assert _compiled.cache_info().currsize == 2
    for res in (first, second, other):
        assert math.isfinite(res.info["smoothing_gap"])


@pytest.mark.parametrize("form", ["paper", "consistent", "turn-cost"])
def test_smoothed_j_tends_to_true_j(form: str) -> None:
    """As the temperature falls the smoothed J approaches the true J at fixed headings."""
    problem = posed(12, 3, form)
    model = build_model(problem.num_vehicles, problem.num_targets)
    unit_d, unit_t = length_scale(problem)
    u = np.random.default_rng(0).uniform(-np.pi, np.pi, (20, 3))
    truth = problem.objective_batch(u)
    gaps = []
    for temp in (0.3, 0.03, 0.003, 0.0003):
        p = model.parameters(problem, temp * unit_d, temp * unit_t)
        smooth = np.array([float(model.evaluate(x, p)) for x in u])
        gaps.append(np.abs(smooth - truth).max())
    assert gaps[-1] < 0.05 * gaps[0] and gaps[-1] < 0.02 * np.abs(truth).max()


def test_grid_strategies_and_refinement() -> None:
    """Pairwise ascent (large M) ends where no pair of vehicles can improve J on the grid,
    no lower than its starts snapped to the grid; the full product is at least as good;
    refinement never lowers J."""
    problem = posed(13, 3, "consistent")
    ascent = make_solver("grid", {"max_product": 10}).solve(problem)
    assert ascent.info["strategy"] == "pair-coordinate-ascent"
    assert ascent.info["sweeps"] < 50  # converged, not stopped by the sweep limit
    res = ascent.info["resolution"]
    grid = -np.pi + 2 * np.pi * np.arange(res) / res
    snapped = [grid[np.rint((np.asarray(u) + np.pi) / (2 * np.pi / res)).astype(int) % res]
               for u in (problem.headings, problem.toward_targets())]
    tol = 1e-9 * abs(ascent.objective)
    assert ascent.objective >= problem.objective_batch(np.stack(snapped)).max() - tol
    pair_cells = np.stack(np.meshgrid(grid, grid, indexing="ij"), axis=-1).reshape(-1, 2)
    for i, k in [(0, 1), (0, 2), (1, 2)]:
        moved = np.tile(ascent.headings, (len(pair_cells), 1))
        moved[:, [i, k]] = pair_cells
        assert problem.objective_batch(moved).max() <= ascent.objective + tol, (i, k)
    full = make_solver("grid").solve(problem)
    assert full.info["strategy"] == "product" and full.objective >= ascent.objective - 1e-9
    refined = make_solver("grid", {"refine": 6}).solve(problem)
    assert refined.objective >= full.objective
    numpy_grid = make_solver("grid", {"kernel": "false"}).solve(problem)
    assert numpy_grid.info["kernel"] == "objective_batch"
    np.testing.assert_array_equal(numpy_grid.headings, full.headings)


@pytest.mark.parametrize(
    ("name", "options", "words"),
    [
        ("grid", {"resolution": "3"}, ">= 4"),
        ("grid", {"refine": "-1"}, "refine"),
        ("grid", {"kernel": "maybe"}, "kernel"),
        ("ipopt", {"temperature": "0"}, "temperature"),
        ("ipopt", {"final_temperature": "5"}, "final_temperature"),
        ("ipopt", {"start": "random"}, "start"),
        ("ipopt", {"max_iter": "x"}, "max_iter"),
        ("ipopt", {"screen": "2"}, "screen"),
        ("multistart", {"samples": "100"}, "power of 2"),
        ("multistart", {"coarse": "1"}, "coarse"),
        ("multistart", {"local": "newton"}, "local"),
        ("multistart", {"stages": "0"}, "solver multistart: stages"),
        ("scipy-de", {"popsize": "0"}, "popsize"),
        ("scipy-de", {"mutation": "0.5"}, "unknown option"),
    ],
)
def test_bad_options_raise_option_error(name: str, options: dict[str, str], words: str) -> None:
    """Bad or unknown --solver-opt values raise OptionError naming the solver and option."""
    with pytest.raises(OptionError, match=words) as info:
        make_solver(name, options)
    assert name in str(info.value)


def test_options_parse_from_strings() -> None:
    """KEY=VALUE strings reach the typed, frozen option dataclasses."""
    solver = make_solver("multistart", {"starts": "4", "local": "ipopt", "step": "0.1"})
    assert solver.options.starts == 4 and solver.options.step == 0.1  # type: ignore[attr-defined]
    with pytest.raises(dataclasses.FrozenInstanceError):
        solver.options.starts = 5  # type: ignore[attr-defined, misc]


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_cli_plan_and_simulate_accept_every_solver(name: str, capsys: pytest.CaptureFixture[str],
                                                   tmp_path: object) -> None:
    """`crh-opt plan` and `crh-opt simulate` run with every registered solver (under the first
    formulation it supports)."""
    form = _supported(name, ["paper", "team"])[0]
    assert cli_main(["plan", FIG3, "--solver", name, "--formulation", form, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "ok" and doc["solver"] == name
    assert cli_main(["simulate", FIG3, "--solver", name, "--formulation", form,
                     "--max-steps", "3", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["solver"]["name"] == name and run["stats"]["problems_solved"] == 3

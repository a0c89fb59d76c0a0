"""The team formulation's swarm-scale paths: exact shortcuts equal the plain computation, and
the focused search and sparse matching keep their guarantees (docs/model.md)."""

from __future__ import annotations

import numpy as np
import pytest

from crh_opt.model.scenario import Scenario
from crh_opt.objective import targets as targets_mod
from crh_opt.team import _kernels as kern
from crh_opt.team import grouping
from crh_opt.team.arrays import TeamArrays, normalized, team_arrays
from crh_opt.team.config import TeamConfig
from crh_opt.team.grouping import form_teams
from crh_opt.team.plan import plan_routes, plan_value
from crh_opt.team.rollout import prepare_rollout, rollout_values
from crh_opt.workflow.families import get_family


def _arrays(family: str, seed: int = 0) -> tuple[Scenario, TeamArrays]:
    sc = get_family(family).generate(seed)
    tj, vi = np.arange(len(sc.targets)), np.arange(len(sc.vehicles))
    tg = targets_mod.target_arrays(sc, tj, vi)
    return sc, team_arrays(tg, sc.vehicle_positions, sc.speeds, 0.0, sc.mission_time,
                           need=sc.team_sizes, vanish=sc.vanish_times)


def test_nearest_targets_is_the_stable_sort() -> None:
    """nbr rows equal the first g of a stable argsort without the row's own target, ties
    (many zero distances) included."""
    rng = np.random.default_rng(3)
    dd = np.round(rng.random((40, 40)) * 4) / 4  # many ties
    for g in (0, 1, 5, 39):
        nbr = kern.nearest_targets(dd, g)
        for j in range(40):
            order = [b for b in np.argsort(dd[j], kind="mergesort") if b != j][:g]
            assert list(nbr[j]) == order


def test_broadcast_cubes_hold_the_gathered_numbers(monkeypatch: pytest.MonkeyPatch) -> None:
    """Above the threshold the cubes are views with the very numbers the gathered copy has."""
    sc = get_family("m4n16").generate(1)
    tj, vi = np.array([0, 3, 5, 9]), np.array([0, 2, 3])
    gathered = targets_mod.target_arrays(sc, tj, vi)
    monkeypatch.setattr(targets_mod, "BROADCAST_ABOVE", 0)
    viewed = targets_mod.target_arrays(sc, tj, vi)
    for name in ("d_star", "p_max", "p_min", "decay"):
        a, b = getattr(gathered, name), getattr(viewed, name)
        assert b.strides[1:] == (0, 0) and np.array_equal(a, b)
    assert np.array_equal(gathered.single_p_min, viewed.single_p_min)
    compact = normalized(team_arrays(viewed, sc.vehicle_positions[vi], sc.speeds[vi], 0.0,
                                     sc.mission_time))
    assert compact.d_star.shape == (4, 1, 1)


def test_compact_cubes_give_the_same_plan_and_rollout(monkeypatch: pytest.MonkeyPatch) -> None:
    """(N, 1, 1) cubes: the same plan value and rollout values as (N, M, M), bit for bit."""
    _, full = _arrays("m10n50", 2)
    monkeypatch.setattr(targets_mod, "BROADCAST_ABOVE", 0)
    _, small = _arrays("m10n50", 2)
    assert small.d_star.shape[1:] == (1, 1)
    teams = form_teams(full.positions, full.speeds, 2)
    cfg = TeamConfig(restarts=2, cold_restarts=2)
    p1, p2 = plan_routes(full, teams, None, cfg), plan_routes(small, teams, None, cfg)
    assert np.array_equal(p1.routes, p2.routes) and p1.value == p2.value
    u = np.random.default_rng(0).uniform(-np.pi, np.pi, (6, full.positions.shape[0]))
    assert np.array_equal(rollout_values(full, teams, p1.routes, u, 3.0),
                          rollout_values(small, teams, p1.routes, u, 3.0))


def test_prepared_rollout_equals_the_plain_one() -> None:
    """Rows that share most headings with the first (the solver's batches) and rows that do
    not: the prepared, incremental rollout gives the same values to the last bit."""
    _, a = _arrays("m10n50", 4)
    teams = form_teams(a.positions, a.speeds, 2)
    plan = plan_routes(a, teams, None, TeamConfig(restarts=0, cold_restarts=0))
    rng = np.random.default_rng(1)
    base = rng.uniform(-np.pi, np.pi, (a.positions.shape[0],))
    rows = np.repeat(base[None, :], 12, axis=0)
    rows[1:6, 3] = rng.uniform(-np.pi, np.pi, 5)
    rows[6:, :] = rng.uniform(-np.pi, np.pi, (6, base.size))
    for step in (0.5, 8.0, 40.0):  # long steps: captures within the step change the routes
        prep = prepare_rollout(a, teams, plan.routes, step)
        plain = rollout_values(a, teams, plan.routes, rows, step)
        assert np.array_equal(plain, rollout_values(a, teams, plan.routes, rows, step,
                                                    prepared=prep))


def test_focused_search_never_lowers_the_plan() -> None:
    """Focused from the start on two routes, the search keeps the other routes' targets and
    never returns a plan worth less than its warm start."""
    _, a = _arrays("m10n50", 5)
    teams = form_teams(a.positions, a.speeds, 2)
    cfg = TeamConfig(restarts=0, cold_restarts=0)
    warm = plan_routes(a, teams, None, cfg)
    live = np.zeros(teams.shape[0], dtype=np.bool_)
    live[[0, 1]] = True
    swapped = teams.copy()
    swapped[[0, 1], 1] = swapped[[1, 0], 1]
    trial = plan_routes(a, swapped, warm.routes, cfg, live=live)
    assert trial.value >= plan_value(a, swapped, warm.routes) - 1e-9
    rounds = plan_routes(a, teams, warm.routes, TeamConfig(restarts=8, cold_restarts=0),
                         live=np.ones(teams.shape[0], dtype=np.bool_))
    assert rounds.value >= warm.value - 1e-9 * abs(warm.value)


def test_sparse_matching_equals_the_complete_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """On random points, the matching on the nearest-neighbour graph is the exact one."""
    pos = np.random.default_rng(7).uniform(0, 50, (30, 2))
    exact = form_teams(pos, np.ones(30), 2)
    monkeypatch.setattr(grouping, "SPARSE_MATCHING_ABOVE", 10)
    assert np.array_equal(form_teams(pos, np.ones(30), 2), exact)

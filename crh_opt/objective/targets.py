"""Where P_k poses the targets, and their data as `TargetArrays` for the objective.

`target_arrays` gathers the active targets' reward and capture parameters (restricted to the
decision vehicles); `target_positions` says where a moving target is posed (where it is now,
or where the nearest vehicle can meet it). Both are shared by every formulation and by the
baselines that plan on the same picture of the mission.
"""

from __future__ import annotations

import weakref

import numpy as np

from crh_opt.model.scenario import CAPTURE_FIELDS, Scenario, resolve_capture
from crh_opt.model.state import MissionState
from crh_opt.objective.expected import TargetArrays

# Above this many entries per capture-parameter cube (N x M x M) a scenario without pair
# overrides gets its cubes as broadcast views of one value per target: the same numbers, read
# only, without gathering the scenario's (N, M, M) tables (at 200 vehicles and 1000 targets,
# four cubes of 320 MB each). At and below it (every family up to m50n200) the cubes are
# gathered copies as always.
BROADCAST_ABOVE = 1 << 20


def target_arrays(
    scenario: Scenario,
    target_index: np.ndarray,
    vehicle_index: np.ndarray,
    capture_timing: str = "center",
    positions: np.ndarray | None = None,
) -> TargetArrays:
    """Gather the data of some targets, with capture parameters for some vehicles.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    target_index : numpy.ndarray
        Indices of the targets to include.
    vehicle_index : numpy.ndarray
        Indices of the vehicles being evaluated (order of the capture-parameter axes).
    capture_timing : {"center", "boundary"}
        Where J times the capture (`crh_opt.crh.Scoring`).
    positions : numpy.ndarray, optional
        Where to pose the targets, (len(target_index), 2) (moving targets: observed or
        predicted); default the scenario's fixed positions.

    Returns
    -------
    TargetArrays
        Arrays for `evaluate_positions`; ``team_size`` is set only when some target of the
        scenario needs more than two vehicles.
    """
    tj = np.asarray(target_index, dtype=int)
    vi = np.asarray(vehicle_index, dtype=int)
    size = scenario.target_array("size")[tj]
    b = scenario.team_sizes
    if not scenario.pairs and tj.size * vi.size * vi.size > BROADCAST_ABOVE:
        return _broadcast(scenario, tj, vi.size, size, capture_timing, positions)
    table = scenario.capture_table
    sub = np.ix_(tj, vi, vi)
    return TargetArrays(
        positions=scenario.target_positions[tj] if positions is None else positions,
        r_max=scenario.target_array("reward")[tj],
        deadline=scenario.target_array("deadline")[tj],
        alpha=scenario.target_array("alpha")[tj],
        beta=scenario.target_array("beta")[tj],
        size=size,
        capture_offset=size if capture_timing == "boundary" else np.zeros_like(size),
        d_star=table.d_star[sub],
        p_max=table.p_max[sub],
        p_min=table.p_min[sub],
        decay=table.decay[sub],
        single_p_min=table.single_p_min[tj],
        team_size=np.array(b[tj]) if (b != 2).any() else None,
    )


def target_positions(scenario: Scenario, state: MissionState, target_index: np.ndarray,
                     positions: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """Where P_k poses the targets: fixed, observed now, or predicted at interception.

    Under ``controller.target_motion = "observed"`` a moving target is posed where it is at
    t_k; under ``"known"`` at its position when the nearest vehicle (by travel time) could
    reach it: the fixed point of ``t = t_k + min_i |p_i - y_j(t)| / V_i``, taken after 4
    iterations from ``y_j(t_k)`` (it converges when targets are slower than vehicles).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    state : MissionState
        The state at t_k.
    target_index : numpy.ndarray
        The active targets.
    positions, speeds : numpy.ndarray
        The decision vehicles' positions and speeds.

    Returns
    -------
    numpy.ndarray
        (len(target_index), 2) positions.
    """
    tj = np.asarray(target_index, dtype=int)
    if not scenario.moving:
        return scenario.target_positions[tj]
    now = (scenario.target_positions_at(state.time) if state.target_positions is None
           else state.target_positions)[tj]
    if scenario.controller.target_motion != "known":
        return np.array(now)
    y = np.array(now)
    for _ in range(4):
        gap = np.hypot(*(y[None, :, :] - positions[:, None, :]).transpose(2, 0, 1))
        t_hit = np.full(len(scenario.targets), float(state.time))
        t_hit[tj] += (gap / speeds[:, None]).min(axis=0)
        y = scenario.target_positions_at(t_hit)[tj]
    return y


# Each capture parameter per target, resolved once per scenario (P_k is posed every step).
_RESOLVED: dict[int, tuple[weakref.ref[Scenario], dict[str, np.ndarray]]] = {}


def _per_target(scenario: Scenario) -> dict[str, np.ndarray]:
    """Every target's resolved capture parameters, (N_all,) per name, cached per scenario."""
    hit = _RESOLVED.get(id(scenario))
    if hit is not None and hit[0]() is scenario:
        return hit[1]
    values = {name: np.array([resolve_capture(name, t.capture, scenario.capture)
                              for t in scenario.targets], dtype=float)
              for name in CAPTURE_FIELDS}
    key = id(scenario)
    _RESOLVED[key] = (weakref.ref(scenario, lambda _ref: _RESOLVED.pop(key, None)), values)
    return values


def _broadcast(scenario: Scenario, tj: np.ndarray, m: int, size: np.ndarray,
               capture_timing: str, positions: np.ndarray | None) -> TargetArrays:
    """`target_arrays` with each cube a read-only (N, M, M) view of one value per target.

    With no pair overrides, every (lead, helper) entry of target j's cube is the target's own
    resolved value (`crh_opt.model.scenario.Scenario.capture_table`), so the view holds exactly
    the numbers the gathered cube would.
    """
    values = _per_target(scenario)
    cubes = {name: np.broadcast_to(values[name][tj][:, None, None], (tj.size, m, m))
             for name in CAPTURE_FIELDS}
    b = scenario.team_sizes
    return TargetArrays(
        positions=scenario.target_positions[tj] if positions is None else positions,
        r_max=scenario.target_array("reward")[tj],
        deadline=scenario.target_array("deadline")[tj],
        alpha=scenario.target_array("alpha")[tj],
        beta=scenario.target_array("beta")[tj],
        size=size,
        capture_offset=size if capture_timing == "boundary" else np.zeros_like(size),
        d_star=cubes["d_star"],
        p_max=cubes["p_max"],
        p_min=cubes["p_min"],
        decay=cubes["decay"],
        single_p_min=np.array(cubes["p_min"][:, 0, 0]),
        team_size=np.array(b[tj]) if (b != 2).any() else None,
    )

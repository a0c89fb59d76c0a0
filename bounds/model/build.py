"""`step_model`: the step model of a scenario, from its start or from a later state.

Which targets and vehicles the model keeps, and what it says about the rest (the notes, the
relaxed and the unsupported features of docs/bounds.md, *Mission features*), is decided here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from bounds.model.step import StepModel
from crh_opt.errors import ScenarioError
from crh_opt.model import Scenario


def step_model(scenario: Scenario, time: float = 0.0, positions: Any = None,
               targets: Sequence[int] | np.ndarray | None = None,
               vehicles: Sequence[int] | np.ndarray | None = None,
               target_positions: Any = None) -> StepModel:
    """Build the step model of a scenario (default: the paper's, from t = 0).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    time : float
        Start instant t0 (default 0). Vehicles alive at t0 (``fails_at`` unset or > t0) are the
        model's vehicles; later failures are ignored (noted), and vehicles joining after t0 are
        counted from t0 at their joining point (a relaxation, in the status).
    positions : array_like, optional
        Positions of *all* the scenario's vehicles at t0, shape (M, 2); default their initial
        positions.
    targets : sequence of int or numpy.ndarray, optional
        Scenario indices of the targets to include; default every target with
        ``appears_at <= t0``. Targets appearing later are excluded (noted).
    vehicles : sequence of int or numpy.ndarray, optional
        Scenario indices of the vehicles to include (e.g. those in the mission at t0); default
        every vehicle not failed by t0.
    target_positions : array_like, optional
        Where to pose the model's targets, shape (len(targets), 2): a snapshot of moving
        targets (observed or predicted) that the caller wants bounded as fixed points. Default
        the scenario's positions; a scenario target that moves then makes the model
        `StepModel.unsupported`.

    Returns
    -------
    StepModel
        The model.

    Raises
    ------
    ScenarioError
        If fewer than two vehicles are alive at t0 (the rendezvous needs a lead and a helper).
    """
    t0 = float(time)
    if not math.isfinite(t0) or t0 < 0:
        raise ScenarioError("time", f"start time must be finite and >= 0, got {time!r}")
    tj = _target_indices(scenario, t0, targets)
    excluded = tuple(scenario.target_ids[k]
                     for k in np.flatnonzero(scenario.target_array("appears_at") > t0))
    vi = _vehicle_indices(scenario, t0, vehicles)
    notes = _failure_notes(scenario, t0, vi)
    pos = scenario.vehicle_positions if positions is None else np.asarray(positions, dtype=float)
    if pos.shape != (len(scenario.vehicles), 2) or not np.all(np.isfinite(pos)):
        raise ScenarioError("positions", f"must be finite, shape ({len(scenario.vehicles)}, 2)")
    ypos = _target_points(scenario, tj, target_positions)
    unsupported, relaxed = _features(scenario, t0, tj, vi, posed=target_positions is not None)
    cap = scenario.capture_table
    sub = np.ix_(tj, vi, vi)
    b = np.array(scenario.team_sizes[tj], dtype=np.int64)

    def tarr(name: str) -> np.ndarray:
        return np.array(scenario.target_array(name)[tj], dtype=float)

    return StepModel(
        start_time=t0,
        vehicle_positions=np.array(pos[vi], dtype=float),
        speeds=np.array(scenario.speeds[vi], dtype=float),
        target_positions=ypos,
        r_max=tarr("reward"),
        deadline=tarr("deadline"),
        alpha=tarr("alpha"),
        beta=tarr("beta"),
        d_star=np.array(cap.d_star[sub], dtype=float),
        p_max=np.array(cap.p_max[sub], dtype=float),
        p_min=np.array(cap.p_min[sub], dtype=float),
        vehicle_ids=tuple(scenario.vehicle_ids[i] for i in vi),
        target_ids=tuple(scenario.target_ids[k] for k in tj),
        excluded_targets=excluded if targets is None else (),
        notes=notes,
        team_sizes=b if bool(np.any(b != 2)) else None,
        single_p_min=np.array(cap.single_p_min[tj], dtype=float),
        relaxed=relaxed,
        unsupported=unsupported,
    )


def _target_indices(scenario: Scenario, t0: float,
                    targets: Sequence[int] | np.ndarray | None) -> np.ndarray:
    """The scenario indices of the model's targets: those given, or every one present at t0."""
    if targets is None:
        return np.flatnonzero(scenario.target_array("appears_at") <= t0)
    tj = np.asarray(list(targets), dtype=np.int64)
    if tj.size and (tj.min() < 0 or tj.max() >= len(scenario.targets)):
        raise ScenarioError("targets", "target index out of range")
    return tj


def _vehicle_indices(scenario: Scenario, t0: float,
                     vehicles: Sequence[int] | np.ndarray | None) -> np.ndarray:
    """The scenario indices of the model's vehicles (at least two): given, or alive at t0."""
    if vehicles is None:
        vi = np.flatnonzero(scenario.fail_times > t0)
    else:
        vi = np.asarray(list(vehicles), dtype=np.int64)
        if vi.size and (vi.min() < 0 or vi.max() >= len(scenario.vehicles)):
            raise ScenarioError("vehicles", "vehicle index out of range")
    if vi.size < 2:
        raise ScenarioError(
            "vehicles",
            f"the step-model bounds need at least 2 vehicles alive at t = {t0:g} (a lead and a "
            f"helper per visit); got {vi.size}",
        )
    return vi


def _failure_notes(scenario: Scenario, t0: float, vi: np.ndarray) -> tuple[str, ...]:
    """The notes on failures: vehicles already failed (left out) and later ones (ignored)."""
    fail = scenario.fail_times
    notes = []
    failed_now = [scenario.vehicle_ids[i] for i in np.flatnonzero(fail <= t0)]
    if failed_now:
        notes.append(f"vehicles failed by t = {t0:g} are left out: {', '.join(failed_now)}")
    later = [scenario.vehicle_ids[i] for i in vi if math.isfinite(fail[i])]
    if later:
        notes.append(f"later failures are ignored: {', '.join(later)}")
    return tuple(notes)


def _target_points(scenario: Scenario, tj: np.ndarray, target_positions: Any) -> np.ndarray:
    """Where the model's targets are: the scenario's points, or the caller's snapshot."""
    if target_positions is None:
        return np.array(scenario.target_positions[tj], dtype=float).reshape(-1, 2)
    ypos = np.array(target_positions, dtype=float).reshape(-1, 2)
    if ypos.shape != (tj.size, 2) or not np.all(np.isfinite(ypos)):
        raise ScenarioError("target_positions", f"must be finite, shape ({tj.size}, 2)")
    return ypos


def _features(scenario: Scenario, t0: float, tj: np.ndarray, vi: np.ndarray, posed: bool
              ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The mission features the model cannot represent, and those it relaxes.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    t0 : float
        Start time.
    tj, vi : numpy.ndarray
        Scenario indices of the model's targets and vehicles.
    posed : bool
        Whether the caller posed the targets at fixed points (moving targets are then fine).

    Returns
    -------
    tuple
        ``(unsupported, relaxed)``, one phrase each for the result statuses.
    """

    def ids(names: Any) -> str:
        return ", ".join(names)

    unsupported: list[str] = []
    relaxed: list[str] = []
    moving = [scenario.target_ids[k] for k in tj if scenario.targets[k].motion is not None]
    if moving and not posed:
        unsupported.append(f"moving targets {ids(moving)} (the step model visits fixed points)")
    vanish = [scenario.target_ids[k] for k in tj if math.isfinite(scenario.vanish_times[k])]
    if vanish:
        relaxed.append(f"ignores disappearances of {ids(vanish)} (a looser bound)")
    joining = [scenario.vehicle_ids[i] for i in vi if scenario.join_times[i] > t0]
    if joining:
        relaxed.append(f"counts joining vehicles {ids(joining)} from t = {t0:g} (a looser bound)")
    return tuple(unsupported), tuple(relaxed)

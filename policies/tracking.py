"""What the estimate-and-plan baselines share about the mission model.

- *Where to plan on targets* (`plan_positions`): the scenario's fixed points, or for moving
  targets what the controller knows of them (``controller.target_motion``): where they are now
  (``"observed"``, `crh_opt.model.state.MissionState.target_positions`) or where the nearest
  vehicle can meet them (``"known"``, `crh_opt.objective.target_positions`).
- *Where to head* (`aim_point`): the same for the vehicles flying to one target; a plan flown
  straight at a moving target is re-aimed every ``loiter_step`` (`moving_now`), since a target
  that moves on is not where the heading pointed.
- *Where to wait* (`hold_radius`): a vehicle that would reach a target before its partner is
  close enough loiters on a hold circle of radius ``max(2 s_j, d*/2)`` around it, clear of the
  capture disk (entering it captures at once), until going in lands the capture with the
  partner close.
- *When to re-plan* (`event_key`): the policies re-plan when the key changes. It is the
  (alive, active) masks, which change at captures, appearances, disappearances, failures and
  joins, and, when targets move, each target's next change of course, which changes exactly at
  a ``course_change`` event. Scenarios without moving targets keep the two-mask key.
- *Who captures* (`helpers_of`, from `crh_opt.model.capture`): the simulator's own Z_j^b, the
  b_j - 1 others nearest by travel time (stable order), p from the farthest of them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from crh_opt.model import Scenario
from crh_opt.model.capture import helpers_of as helpers_of  # the simulator's Z_j^b
from crh_opt.model.state import MissionState
from crh_opt.objective import target_positions

# The hold circle's radius: this many target sizes, or this fraction of d*, the larger.
HOLD_SIZES = 2.0
HOLD_D_STAR = 0.5


def event_key(scenario: Scenario, state: MissionState) -> tuple[bytes, ...]:
    """The re-plan key of ``state`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    state : MissionState
        The state at t_k.

    Returns
    -------
    tuple of bytes
        ``(alive, active)`` masks, and the targets' next course changes when some move.
    """
    key = (state.alive.tobytes(), state.active.tobytes())
    if not scenario.moving:
        return key
    return (*key, scenario.next_motion_change(float(state.time)).tobytes())


def plan_positions(scenario: Scenario, state: MissionState, active: np.ndarray,
                   vehicles: np.ndarray) -> np.ndarray:
    """Every target's position to plan on, (N, 2) (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    state : MissionState
        The state at t_k.
    active : numpy.ndarray
        Indices of the targets present.
    vehicles : numpy.ndarray
        Indices of the vehicles in the mission (the nearest of them sets a known target's
        predicted position).

    Returns
    -------
    numpy.ndarray
        The scenario's fixed positions (the same array) when no target moves; otherwise a copy
        with the active targets' rows replaced.
    """
    if not scenario.moving:
        return scenario.target_positions
    out = np.array(scenario.target_positions_at(float(state.time)) if state.target_positions
                   is None else state.target_positions, dtype=float)
    if active.size and vehicles.size:
        out[active] = target_positions(scenario, state, active, state.positions[vehicles],
                                       scenario.speeds[vehicles])
    return out


def aim_point(scenario: Scenario, state: MissionState, target: int,
              vehicles: Sequence[int]) -> np.ndarray:
    """Where ``vehicles`` head for ``target`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The mission.
    state : MissionState
        The state at t_k.
    target : int
        The target.
    vehicles : sequence of int
        The vehicles flying to it.

    Returns
    -------
    numpy.ndarray
        A point, (2,).
    """
    if not scenario.moving:
        return scenario.target_positions[target]
    vi = np.asarray(list(vehicles), dtype=int)
    return target_positions(scenario, state, np.array([target]), state.positions[vi],
                            scenario.speeds[vi])[0]


def hold_radius(size: float, d_star: float) -> float:
    """Radius of the hold circle around a target (module docstring).

    Parameters
    ----------
    size : float
        The target's size s_j (its capture disk's radius).
    d_star : float
        d* of the pair (or team) that will capture it.

    Returns
    -------
    float
        ``max(2 s_j, d*/2)``.
    """
    return max(HOLD_SIZES * size, HOLD_D_STAR * d_star)


def moving_now(scenario: Scenario, state: MissionState, targets: Sequence[int]) -> bool:
    """Whether any of ``targets`` is moving at ``state.time``.

    Parameters
    ----------
    scenario : Scenario
        The mission.
    state : MissionState
        The state at t_k.
    targets : sequence of int
        Target indices.

    Returns
    -------
    bool
        True if one of them has a non-zero velocity now.
    """
    if not scenario.moving or not len(targets):
        return False
    v = scenario.target_velocities_at(float(state.time))[np.asarray(list(targets), dtype=int)]
    return bool(np.any(v != 0.0))

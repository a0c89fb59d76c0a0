"""A vehicle's local view of the mission, and the team intents it agrees with.

`local_state` builds the `MissionState` a vehicle poses its own P_k on: its own state exactly,
each vehicle it has heard from where that vehicle's last message puts it now (flown straight on
at its heading: exact while the sender holds the heading it announced), the targets it knows of;
every other vehicle and target is absent. `agree` reconciles the vehicle's previous team plan
with the teams its neighbours announce, so that a pairing is kept only when the partners'
intents confirm it (see docs/model.md, "Distributed CRH").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from crh_opt.crh import PkProblem
from crh_opt.model.state import MissionState
from crh_opt.team.plan import TeamPlan
from policies.distributed.radio import Knowledge, Message


@dataclass(frozen=True)
class Listener:
    """Who is listening, and what it needs to judge which vehicles are still there.

    Attributes
    ----------
    me : int
        Scenario index of the vehicle.
    position : numpy.ndarray
        Its true position now, (2,).
    partners : frozenset of int
        Its team-mates under its last team plan (itself excluded).
    route : tuple of int
        Their team's route under that plan (scenario target indices).
    r_c, grace : float
        Communication radius; silence tolerated after a message's action horizon.
    """

    me: int
    position: np.ndarray
    partners: frozenset[int]
    route: tuple[int, ...]
    r_c: float
    grace: float


def heard_now(knowledge: Knowledge, who: Listener, t: float, targets: np.ndarray,
              sizes: np.ndarray) -> dict[int, Message]:
    """The vehicles a listener counts as present now, with the message that places them.

    A vehicle heard within its last message's ``until + grace`` is present where that message
    puts it. A silent *team-mate* is taken to follow the team's route as the listener's own
    plan has it (dead reckoning by the agreed plan): flown straight from its last position to
    the first target of that route not
    known to be gone, waiting at that disk's edge, as the team-of-b wait model has it; it is
    dropped once that predicted point is within r_c / 2 of the listener (it would be heard
    there). Every other silent vehicle is dropped.

    Parameters
    ----------
    knowledge : Knowledge
        The listener's knowledge.
    who : Listener
        The listener.
    t : float
        Now.
    targets : numpy.ndarray
        Target positions now, (N, 2).
    sizes : numpy.ndarray
        Target sizes, (N,).

    Returns
    -------
    dict
        Sender index -> a message placing it (a predicted one for a silent team-mate).
    """
    out: dict[int, Message] = {}
    for j, m in sorted(knowledge.heard.items()):
        if j == who.me:
            continue
        if t <= m.until + who.grace:
            out[j] = m
            continue
        if j not in who.partners or not who.route:
            continue
        guess = _follow_route(m, who.route, t, knowledge.removed, (targets, sizes))
        if guess is not None and np.hypot(*(np.asarray(guess.position) - who.position)) \
                > who.r_c / 2.0:
            out[j] = guess
    return out


def _follow_route(m: Message, route: tuple[int, ...], t: float, removed: set[int],
                  targets: tuple[np.ndarray, np.ndarray]) -> Message | None:
    """Where a silent vehicle is if it flew straight to its route's next target and waits."""
    goal = next((j for j in route if j not in removed), None)
    if goal is None:
        return None
    positions, sizes = targets
    start = np.asarray(m.position, dtype=float)
    gap = positions[goal] - start
    dist = float(np.hypot(*gap))
    heading = float(np.arctan2(gap[1], gap[0])) if dist > 0.0 else m.heading
    travel = max(dist - float(sizes[goal]), 0.0)
    flown = min(m.speed * (t - m.time), travel)
    where = start + (flown / dist) * gap if dist > 0.0 else start
    return dataclasses.replace(m, time=t, position=(float(where[0]), float(where[1])),
                               heading=heading, until=t)


def local_state(me: int, state: MissionState, heard: dict[int, Message], known: set[int],
                speeds: np.ndarray, excluded: frozenset[int] = frozenset()) -> MissionState:
    """The mission as vehicle ``me`` knows it at ``state.time``.

    Parameters
    ----------
    me : int
        The deciding vehicle.
    state : MissionState
        The true state (only ``me``'s own entries and the target positions are read).
    heard : dict
        The vehicles in its view, with their last messages (`heard_now`).
    known : set of int
        Targets it knows to be present.
    speeds : numpy.ndarray
        Every vehicle's speed, (M,).
    excluded : frozenset of int
        Heard vehicles left out (committed to a team without ``me``: `agree`).

    Returns
    -------
    MissionState
        Its local view.
    """
    t = float(state.time)
    positions = np.array(state.positions, dtype=float)
    headings = np.array(state.headings, dtype=float)
    alive = np.zeros_like(state.alive)
    alive[me] = True
    for j, m in heard.items():
        if j in excluded:
            continue
        dt = t - m.time
        positions[j] = (m.position[0] + speeds[j] * dt * np.cos(m.heading),
                        m.position[1] + speeds[j] * dt * np.sin(m.heading))
        headings[j] = m.heading
        alive[j] = True
    active = np.zeros_like(state.active)
    if known:
        active[sorted(known)] = True
    return MissionState(time=t, positions=positions, headings=headings, alive=alive,
                        active=active, target_positions=state.target_positions)


def intent_of(problem: PkProblem | None, me: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """``me``'s team and the team's route in a team plan (scenario indices), or empty.

    Parameters
    ----------
    problem : PkProblem or None
        The vehicle's last problem.
    me : int
        Its scenario index.

    Returns
    -------
    tuple
        (team members ascending, route targets in order); both empty without a team plan.
    """
    if problem is None or problem.team is None:
        return (), ()
    ctx = problem.team
    for k, row in enumerate(ctx.plan.teams):
        members = tuple(sorted(int(ctx.vehicle_index[x]) for x in row if x >= 0))
        if me in members:
            return members, tuple(int(ctx.target_index[j]) for j in ctx.plan.route(k))
    return (me,), ()


def agree(previous: PkProblem | None, me: int, heard: dict[int, Message]
          ) -> tuple[PkProblem | None, frozenset[int]]:
    """Reconcile ``me``'s previous team plan with the teams its neighbours announce.

    If every heard vehicle announces the team the previous plan gives it, the previous problem
    is returned as it is (so with full communication every vehicle warm-starts exactly as the
    centralised controller does). Otherwise the warm start is rebuilt from the *confirmed*
    teams only: a team is confirmed when every member in the view announces it (``me``
    announcing its own previous team); ``me``'s own team is kept only if confirmed, so a
    partner that has paired elsewhere is let go and the rest are regrouped by distance. A
    confirmed team without ``me`` that has members out of the view is committed elsewhere:
    its members in the view are left out of ``me``'s view (returned as ``excluded``).

    Parameters
    ----------
    previous : PkProblem or None
        ``me``'s last problem.
    me : int
        The deciding vehicle.
    heard : dict
        Its view (`heard_now`).

    Returns
    -------
    tuple
        The previous problem to warm-start from, and the vehicles left out of the view.
    """
    if previous is None or previous.team is None:
        return previous, frozenset()
    ctx = previous.team
    own = {}
    for row in ctx.plan.teams:
        members = frozenset(int(ctx.vehicle_index[x]) for x in row if x >= 0)
        own.update({v: members for v in members})
    view = {me, *heard}
    claim = {j: frozenset(m.team) for j, m in heard.items() if m.team}
    claim[me] = own.get(me, frozenset({me}))
    if all(own.get(j) == team for j, team in claim.items()):
        return previous, frozenset()
    confirmed: list[tuple[frozenset[int], tuple[int, ...]]] = []
    excluded: set[int] = set()
    for team in sorted(set(claim.values()), key=sorted):
        inside = team & view
        if not all(claim.get(j) == team for j in inside):
            continue
        if me not in team and team - view:
            excluded |= inside
            continue
        owner = min(inside)
        route = (tuple(int(ctx.target_index[j]) for j in _route_of(ctx, me)) if owner == me
                 else heard[owner].route)
        confirmed.append((inside, route))
    return _rebuilt(previous, confirmed), frozenset(excluded)


def _route_of(ctx: object, me: int) -> np.ndarray:
    plan, index = ctx.plan, ctx.vehicle_index  # type: ignore[attr-defined]
    for k, row in enumerate(plan.teams):
        if any(x >= 0 and int(index[x]) == me for x in row):
            return np.asarray(plan.route(k))
    return np.zeros(0, dtype=np.int64)


def _rebuilt(previous: PkProblem, teams: list[tuple[frozenset[int], tuple[int, ...]]]
             ) -> PkProblem:
    """``previous`` with its team plan replaced by ``teams`` (members, route) as a warm start."""
    assert previous.team is not None
    vehicles = sorted({v for members, _ in teams for v in members})
    targets = sorted({j for _, route in teams for j in route})
    vmap = {v: i for i, v in enumerate(vehicles)}
    tmap = {j: i for i, j in enumerate(targets)}
    if not teams:
        # One empty row: nothing is kept, and every vehicle in the view is regrouped (an empty
        # plan would start cold and search the grouping again).
        teams = [(frozenset(), ())]
    width = max([len(m) for m, _ in teams] + [1])
    length = max([len(r) for _, r in teams] + [1])
    rows = np.full((len(teams), width), -1, dtype=np.int64)
    routes = np.full((len(teams), length), -1, dtype=np.int64)
    for k, (members, route) in enumerate(teams):
        rows[k, :len(members)] = sorted(vmap[v] for v in members)
        routes[k, :len(route)] = [tmap[j] for j in route]
    plan = TeamPlan(teams=rows, routes=routes, value=float("nan"), evaluations=0)
    ctx = dataclasses.replace(previous.team, plan=plan,
                              vehicle_index=np.array(vehicles, dtype=np.int64),
                              target_index=np.array(targets, dtype=np.int64))
    return dataclasses.replace(previous, team=ctx)

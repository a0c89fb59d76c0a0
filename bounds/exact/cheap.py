"""The cheap bound of a whole event sequence (the recursion and Delta DP without a future).

Used by the leaves (`bounds.exact.leaf`) to shrink a sequence's root box: the plans with some
helper beyond D* + eta, or with an event later than tau, are bounded here and left out of the
SOCP search (docs/bounds.md, *The exact search*, 5.3).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bounds.exact.kernels.nodes import Balls, delta_step, event_times
from bounds.exact.kernels.scalars import FREE, NEG
from bounds.exact.mission import Mission
from bounds.exact.tables import Tables

Event = tuple[int, int, int]


def root_balls(mission: Mission) -> Balls:
    """Every vehicle at its start ball, at time 0, with no ball before it.

    Parameters
    ----------
    mission : Mission
        The mission.

    Returns
    -------
    Balls
        The states before the first event.
    """
    n, m = mission.num_targets, mission.num_vehicles
    return Balls(vb=np.arange(2 * n, 2 * n + m, dtype=np.int64), vt=np.zeros(m), vtf=np.zeros(m),
                 pb=np.full(m, -1, dtype=np.int64), pt=np.zeros(m))


def advance(st: Balls, event: Event, t0: float, tf: float) -> Balls:
    """The states after ``event`` (copies; the parent's are kept).

    Parameters
    ----------
    st : Balls
        States before it.
    event : tuple of int
        (target, lead, helper or FREE).
    t0, tf : float
        Its times.

    Returns
    -------
    Balls
        States after it.
    """
    j, a, h = event
    vb, vt, vtf, pb, pt = (x.copy() for x in st)
    for role, i in ((0, a), (1, h)):
        if i == FREE:
            continue
        pb[i], pt[i] = vb[i], vt[i]
        vb[i], vt[i], vtf[i] = 2 * j + role, t0, tf
    return Balls(vb, vt, vtf, pb, pt)


def run_sequence(mission: Mission, tables: Tables, events: Sequence[Event],
                 force: tuple[int, float] | None = None, big: int | None = None
                 ) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Recursion and Delta DP of a whole sequence (no future term).

    Parameters
    ----------
    mission : Mission
        The mission.
    tables : Tables
        Tables (pass ``tables._replace(L1=..., L2=...)`` for other helper radii).
    events : sequence of tuple
        The sequence.
    force : tuple, optional
        (k, tau): only plans with t_k >= tau (an extra arc of length tau into event k).
    big : int, optional
        Split off the plans in which some event's helper excess is in a class >= ``big``.

    Returns
    -------
    tuple
        (t0 per event, tfar per event, max of V0 (plans without a big class), max of V1).
    """
    st = root_balls(mission)
    G = len(tables.dgrid)
    V0, V1 = np.full(G, NEG), np.full(G, NEG)
    V0[0] = 0.0
    nbig = len(tables.credit) + 1 if big is None else big
    t0s, tfs = np.zeros(len(events)), np.zeros(len(events))
    for k, (j, a, h) in enumerate(events):
        t0, tf = event_times(st, j, a, h, tables)
        if force is not None and force[0] == k:
            t0, tf = max(t0, force[1]), max(tf, force[1])
        t0s[k], tfs[k] = t0, tf
        o0, o1 = np.empty(G), np.empty(G)
        delta_step(V0, V1, t0, tf, j, h == FREE, tables, nbig, o0, o1)
        V0, V1 = o0, o1
        st = advance(st, (j, a, h), t0, tf)
    return t0s, tfs, float(V0.max()), float(V1.max())


def sequence_bound(mission: Mission, tables: Tables, events: Sequence[Event],
                   force: tuple[int, float] | None = None, big: int | None = None) -> float:
    """Cheap bound of a complete sequence (all plans, or only those with a big excess).

    Parameters
    ----------
    mission : Mission
        The mission.
    tables : Tables
        Tables.
    events : sequence of tuple
        The sequence.
    force : tuple, optional
        (k, tau): only plans with t_k >= tau.
    big : int, optional
        Only plans where some event's helper excess is in a class >= ``big``.

    Returns
    -------
    float
        The bound (NEG when no plan qualifies).
    """
    _, _, v0, v1 = run_sequence(mission, tables, events, force=force, big=big)
    return v1 if big is not None else max(v0, v1)


def class_index(tables: Tables, eta: float) -> int:
    """First credit class whose lower edge is >= eta (eta must be an edge).

    Parameters
    ----------
    tables : Tables
        Tables.
    eta : float
        Helper excess.

    Returns
    -------
    int
        Class index.
    """
    return int(np.searchsorted(tables.credit, eta - 1e-12)) + 1

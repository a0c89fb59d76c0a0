"""Experiment: how much does synchronising a capture's lead and helpers tighten the certified bound?

Command: ``python -m benchmarks.exp_sync_lp [--targets 3,4,8,12] [--slots 150] [--seed 0]``, or
``--family m4n16 --slots 100`` for one registered family's mission (about 20 minutes there,
both LPs).
Prints one row per mission; nothing is written to ``reports/``. This is a measurement for
``docs/bounds.md`` (*How tight it is*), not a shipped bound: it does not scale (below).

The certified bound (`bounds.certified`) lets every vehicle fly its own relaxed path and
collect lead or helper *credits* at any time; nothing ties a capture's lead to its helper. This
script poses, from the same `bounds.certified.relaxation` (nodes = target x ring, slots, start
slots, flight offsets, tail), a compact LP with that tie:

- per vehicle, a flow on a time-expanded graph with two copies of every (node, slot): *waiting*
  (arrived, may wait to the next slot) and *served* (took a role here, may fly on). A role
  (lead at the disk node, helper at a ring node) is the flow from the waiting to the served
  copy; flights go from served copies to waiting copies of another target's nodes, ``offset``
  slots later (0 only towards a higher target index, as in the pricing DP). So every visit
  takes a role: a vehicle cannot pass through a ring without one (rings would become hubs that
  shorten every flight), and there are no arcs between two rings of one target (a hop from the
  outer ring to the disk in one slot);
- at most one role per vehicle and target; each vehicle's source at most 1;
- ``y[j, t, q]``: a capture of j in slot t with its farthest helper in ring q (or none within
  the last ring), worth ``R_j(theta_t) (pm_j + D_j(r_{q-1}))`` (Step 1 of `bounds.certified`,
  the whole capture, not split into credits); lead roles of j in slot t equal the captures
  there, helper roles at ring q equal ``b_j - 1`` times the ring-q captures; each target at
  most once.

Every real mission maps to a feasible point exactly as in `bounds.certified` Steps 1-3, with
both roles of a capture in one slot. The reported value is the Lagrangian at HiGHS's duals (a
valid bound whatever the solver's accuracy: every variable is boxed in [0, 1]) plus the tail,
capped by the simple bound. It is not tested against simulated missions as the shipped bounds
are (`tests/test_certified.py`): a measurement of how much synchronising can add, resting on
the argument above. ``--no-sync`` drops the capture variables and pays the credits of
`bounds.certified` instead (same rows as its master), to separate what synchronising adds from
what the flow formulation changes.

The LP has about M (N L)^2 K arcs (L nodes per target): 0.9 million variables at M = 3, N =
12, K = 150, and about 60 million at m10n50, so it is a measurement, not a method.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from bounds.certified import certified, probability_profile, relaxation
from bounds.options import CertifiedOptions
from crh_opt.model import Scenario, reward
from crh_opt.workflow.families import get_family
from crh_opt.workflow.family import Family


def _capture_factors(sc: Scenario, nt: np.ndarray, nr: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per node its ring's capture factor ``pm + D(r_{q-1})``, per target the lone factor."""
    n = len(sc.targets)
    pm, lift = probability_profile(sc)
    first = np.searchsorted(nt, np.arange(n + 1))
    fac = np.zeros(nt.size)
    for a in range(nt.size):
        if a > first[nt[a]]:
            inner = 0.0 if a == first[nt[a]] + 1 else float(nr[a - 1])
            fac[a] = pm[nt[a]] + lift(np.full((n, 1), inner))[nt[a], 0]
    lone = np.zeros(n)
    for j in range(n):
        rings = np.arange(first[j], first[j + 1])
        outer = float(nr[rings[-1]]) if rings.size > 1 else 0.0
        if rings.size:
            lone[j] = pm[j] + lift(np.full((n, 1), outer))[j, 0]
    return fac, lone, first


def sync_lp(sc: Scenario, slots: int, sync: bool = True) -> dict[str, Any]:
    """The compact LP of the module docstring for one scenario (vehicles of one speed class).

    Parameters
    ----------
    sc : Scenario
        A mission with more than two vehicles (two use another relaxation) and fixed targets.
    slots : int
        Time slots K.
    sync : bool
        Synchronised captures (True) or the certified bound's split credits (False).

    Returns
    -------
    dict
        ``bound`` (valid), ``lp`` (HiGHS's value), ``variables``, ``seconds``.
    """
    started = time.perf_counter()
    rel = relaxation(sc, CertifiedOptions(slots=slots))
    nt, nr, k = rel.node_target, rel.node_radius, slots
    n, nn = len(sc.targets), rel.node_target.size
    fac, lone, first = _capture_factors(sc, nt, nr)
    theta = rel.delta * np.arange(k)
    appear = sc.target_array("appears_at")
    close = np.minimum(sc.vanish_times, float(sc.mission_time))
    rj = [sc.target_array(q) for q in ("reward", "deadline", "alpha", "beta")]
    rew = reward(np.maximum(theta[:, None], appear[None, :]), *(a[None, :] for a in rj))
    allowed = (theta[:, None] + rel.delta > appear[None, :]) & (theta[:, None] <= close[None, :])
    m = sum(c.vehicles.size for c in rel.classes)
    nsl = nn * k
    # Row blocks: waiting and served conservation per (vehicle, node, slot); one role per
    # (vehicle, target); sources; then the sync equalities per (node, slot) and one row per
    # target (sync), or the certified bound's capacity rows (no sync).
    r_wait, r_served = 0, m * nsl
    r_role, r_src = 2 * m * nsl, 2 * m * nsl + m * n
    r_tie, r_once = r_src + m, r_src + m + nsl
    rows = r_once + (n if sync else rel.row_cap.size)
    ri: list[np.ndarray] = []
    ci: list[np.ndarray] = []
    vals: list[np.ndarray] = []
    obj: list[np.ndarray] = []
    col = 0

    def add(count: int, entries: list[tuple[np.ndarray, np.ndarray]], cost: np.ndarray) -> None:
        nonlocal col
        cols = col + np.arange(count)
        col += count
        for r, v in entries:
            ri.append(r)
            ci.append(cols)
            vals.append(v)
        obj.append(cost)

    t_idx = np.arange(k)
    credit = rel.credit.T.reshape(-1)
    v = 0
    for cls in rel.classes:
        offsets, last, members, starts = cls.offsets, cls.end_slot, cls.vehicles, cls.starts
        src, dst = [], []
        for a in range(nn):
            for b in range(nn):
                if nt[a] == nt[b]:
                    continue
                o = int(offsets[a, b])
                o = 1 if o == 0 and nt[a] > nt[b] else o
                if o < last:
                    src.append(a * k + t_idx[: last - o])
                    dst.append(b * k + t_idx[: last - o] + o)
        fly_a, fly_b = np.concatenate(src), np.concatenate(dst)
        wait = np.concatenate([a * k + t_idx[: last - 1] for a in range(nn)])
        slot_ok = np.flatnonzero(np.tile(t_idx < last, nn) & np.isfinite(credit))
        for r, _i in enumerate(members):
            base = v * nsl
            one = np.ones
            add(fly_a.size, [(r_served + base + fly_a, one(fly_a.size)),
                             (r_wait + base + fly_b, -one(fly_a.size))], np.zeros(fly_a.size))
            add(wait.size, [(r_wait + base + wait, one(wait.size)),
                            (r_wait + base + wait + 1, -one(wait.size))], np.zeros(wait.size))
            ok = np.flatnonzero(starts[r] < last)
            into = base + ok * k + starts[r][ok]
            add(ok.size, [(r_wait + into, -one(ok.size)), (np.full(ok.size, r_src + v),
                                                           one(ok.size))], np.zeros(ok.size))
            node = slot_ok // k
            entries = [(r_wait + base + slot_ok, one(slot_ok.size)),
                       (r_served + base + slot_ok, -one(slot_ok.size)),
                       (r_role + v * n + nt[node], one(slot_ok.size))]
            if sync:
                entries.append((r_tie + slot_ok, -one(slot_ok.size)))
                add(slot_ok.size, entries, np.zeros(slot_ok.size))
            else:
                entries.append((r_once + rel.node_row[node], one(slot_ok.size)))
                add(slot_ok.size, entries, credit[slot_ok])
            v += 1
    if sync:
        team = sc.team_sizes
        for j in range(n):
            nodes = np.arange(first[j], first[j + 1])
            ts = np.flatnonzero(allowed[:, j])
            if not nodes.size or not ts.size:
                continue
            for a in [*nodes[1:], None]:
                entries = [(np.full(ts.size, r_once + j), np.ones(ts.size)),
                           (r_tie + nodes[0] * k + ts, np.ones(ts.size))]
                if a is not None:
                    entries.append((r_tie + a * k + ts, np.full(ts.size, float(team[j] - 1))))
                add(ts.size, entries, rew[ts, j] * (lone[j] if a is None else fac[a]))
    a_mat = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(ri), np.concatenate(ci))),
                              shape=(rows, col))
    rhs = np.zeros(rows)
    rhs[r_role:r_src + m] = 1.0
    rhs[r_once:] = 1.0 if sync else rel.row_cap
    eq = np.zeros(rows, dtype=bool)
    eq[r_tie:r_once] = sync
    c = np.concatenate(obj)
    res = linprog(-c, A_ub=a_mat[~eq], b_ub=rhs[~eq], A_eq=a_mat[eq] if sync else None,
                  b_eq=rhs[eq] if sync else None, bounds=(0, 1), method="highs")
    if res.status != 0:
        raise RuntimeError(f"HiGHS: {res.message}")
    # Weak duality at the returned multipliers, every variable in [0, 1]: valid as computed.
    lam = np.maximum(-np.asarray(res.ineqlin.marginals), 0.0)
    reduced = c - a_mat[~eq].T @ lam
    value = float(rhs[~eq] @ lam)
    if sync:
        mu = -np.asarray(res.eqlin.marginals)
        reduced -= a_mat[eq].T @ mu
        value += float(rhs[eq] @ mu)
    value += float(np.maximum(reduced, 0.0).sum())
    return {"bound": min(value + rel.tail, rel.simple), "lp": float(-res.fun),
            "variables": int(col), "seconds": time.perf_counter() - started}


def main(argv: list[str] | None = None) -> int:
    """Print the synchronised LP, the same LP without synchronisation and the certified bound."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", default="3,4,8,12", help="comma-separated N (M = 3)")
    ap.add_argument("--slots", type=int, default=150)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--family", help="a registered family instead of the 3-vehicle missions")
    args = ap.parse_args(argv)
    print("| N | certified | flow LP, no sync | flow LP, sync | sync / certified | variables | "
          "sync s |")
    print("|---|---|---|---|---|---|---|")
    families = ([get_family(args.family)] if args.family else [
        Family(vehicles=3, targets=n, mission_time=150.0, area=20.0 * float(np.sqrt(max(n, 4) / 4)))
        for n in (int(x) for x in args.targets.split(","))])
    for fam in families:
        n = fam.targets
        sc = fam.generate(args.seed)
        cert = certified(sc, CertifiedOptions(slots=args.slots)).bound or float("nan")
        free = sync_lp(sc, args.slots, sync=False)
        tied = sync_lp(sc, args.slots, sync=True)
        print(f"| {n} | {cert:.1f} | {free['bound']:.1f} | {tied['bound']:.1f} | "
              f"{tied['bound'] / cert:.3f} | {tied['variables']} | {tied['seconds']:.0f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

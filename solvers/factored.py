"""J factored per vehicle, and a compiled kernel that scores products of candidate headings.

The terms of J (crh_opt/objective.py) split per vehicle. For vehicle i at candidate heading u and
target j, everything but the pair coupling depends on (i, u, j) alone:

- distance ``d`` and travel time ``d / V_i`` (which decide lead and helper, (3));
- the lead's travel ``lt = max(d - c_j, 0) / V_i`` and the reward ``R_j(T + lt)``, (2) and (8)
  (the reward depends on the lead only, so it is tabulated once per (i, u, j));
- the turn cost ``w (1 - cos(u - u_i^0))``.

The only coupling is the helper distance ``hd = d_b - V_b lt_a`` of (8) inside (5)/(12). The
threshold test ``hd < d*`` is arithmetic, and the exponential splits into a lead factor and a
helper factor::

    exp(-k (hd - d*)) = exp(k (V_b lt_a + d* - ref)) * exp(-k (d_b - ref))

for any reference ``ref``; ``ref`` is set per (lead, helper, target) to the middle of the range of
both exponents so neither factor overflows. The pair loop then needs no transcendental call.

The ``wait`` strategy (the lead may wait for the helper to come within d*) factors too: R is
non-increasing, so the waited reward ``R(T + max(lt_a, (d_b - d*)^+ / V_b))`` is
``min(R(T + lt_a), R(T + (d_b - d*)^+ / V_b))``, a lead table and a helper table, and the term is
``max(R p, R_wait p_max)`` (objective.py waits exactly when that is larger).

`factor_terms` reports a problem as unsupported (the caller then falls back to
`PkProblem.objective_batch`) when an exponent would exceed `MAX_EXPONENT` (distances of hundreds
of d*-widths at a steep decay, where the factored form would lose the number), or when the
problem uses a feature outside `SUPPORTED` (the ``lookahead`` formulations' max over targets does
not decompose into this sum).

The kernel `product_best` walks the product of per-vehicle candidate lists in lexicographic
order (last vehicle fastest). For each combination of the first M-1 vehicles it finds, per
target, their lead and helper; the last vehicle then only changes a target's term if it is
strictly faster than one of them (ties go to the vehicle listed first, as in (3)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from crh_opt.kernels import reward_scalar
from crh_opt.problem import PkProblem
from solvers.features import unsupported

SUPPORTED = frozenset({"turn_weight", "capture_offset", "wait"})

# exp(600) ~ 4e260: far from overflow, and a product of two such factors stays finite.
MAX_EXPONENT = 600.0


@dataclass(frozen=True)
class FactoredTerms:
    """Per-vehicle tables of J at candidate headings (see the module docstring).

    Arrays are indexed [vehicle, target, candidate] or [lead, helper, target, candidate] (the
    candidate axis last, so the kernel's inner loop is contiguous); all vehicles share the
    candidate count K (``angles`` has shape (M, K)).
    """

    angles: np.ndarray
    travel: np.ndarray
    dist: np.ndarray
    lead_time: np.ndarray
    reward: np.ndarray
    cost: np.ndarray
    glead: np.ndarray
    ghelp: np.ndarray
    rwait: np.ndarray
    speeds: np.ndarray
    d_star: np.ndarray
    p_max: np.ndarray
    p_min: np.ndarray
    single_p_min: np.ndarray
    supported: bool
    wait: bool = False

    @property
    def num_vehicles(self) -> int:
        """M."""
        return int(self.angles.shape[0])

    @property
    def num_candidates(self) -> int:
        """K, candidate headings per vehicle."""
        return int(self.angles.shape[1])


def factor_terms(problem: PkProblem, angles: np.ndarray) -> FactoredTerms:
    """Tabulate the per-vehicle factors of J for candidate headings ``angles`` (M, K).

    Parameters
    ----------
    problem : PkProblem
        The problem.
    angles : numpy.ndarray
        Candidate headings, shape (M, K) (row i: vehicle i's candidates), or (K,) for all.

    Returns
    -------
    FactoredTerms
        The tables; ``supported`` is False when the factored exponentials could overflow.
    """
    m = problem.num_vehicles
    ang = np.asarray(angles, dtype=float)
    if ang.ndim == 1:
        ang = np.broadcast_to(ang, (m, ang.size))
    ang = np.ascontiguousarray(ang)
    tg = problem.targets
    v = np.ascontiguousarray(problem.speeds, dtype=float)
    # Same expressions as PkProblem.project, so positions (and then lead choices) match bit for
    # bit; everything after them is tabulated by one compiled pass (`_tables`).
    w = problem.positions[:, None, :] + (
        np.stack((np.cos(ang), np.sin(ang)), axis=-1) * problem.reach[:, None, None]
    )
    if problem.turn_weight:
        cost = problem.turn_weight * (1.0 - np.cos(ang - problem.headings[:, None]))
    else:
        cost = np.zeros(ang.shape)
    # Pair tables [a, b, ...] (lead a, helper b) from the (N, M, M) capture arrays.
    d_star = np.ascontiguousarray(np.transpose(tg.d_star, (1, 2, 0)))
    p_max = np.ascontiguousarray(np.transpose(tg.p_max, (1, 2, 0)))
    p_min = np.ascontiguousarray(np.transpose(tg.p_min, (1, 2, 0)))
    decay = np.ascontiguousarray(np.transpose(tg.decay, (1, 2, 0)))
    wait = bool(getattr(tg, "wait", False)) and m >= 2
    dist, travel, lead_time, rew, glead, ghelp, rwait, largest = _tables(
        np.ascontiguousarray(w), v, np.ascontiguousarray(tg.positions, dtype=float),
        np.ascontiguousarray(tg.capture_offset, dtype=float),
        float(problem.time + problem.horizon), _f(tg.r_max), _f(tg.deadline), _f(tg.alpha),
        _f(tg.beta), d_star, decay, wait)
    supported = not unsupported(problem, SUPPORTED) and bool(m < 2 or largest <= MAX_EXPONENT)
    return FactoredTerms(
        angles=ang,
        travel=travel,
        dist=dist,
        lead_time=lead_time,
        reward=rew,
        cost=np.ascontiguousarray(cost),
        glead=glead,
        ghelp=ghelp,
        rwait=rwait,
        speeds=v,
        d_star=d_star,
        p_max=p_max,
        p_min=p_min,
        single_p_min=np.ascontiguousarray(tg.single_p_min, dtype=float),
        supported=supported,
        wait=wait,
    )


def _f(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float).reshape(-1)


@nb.njit(cache=True)
def _tables(w, v, y, offset, t_end, r_max, deadline, alpha, beta, d_star, decay,
            wait):  # pragma: no cover - compiled
    """Per-vehicle and per-pair tables, [.., target, candidate] (module docstring).

    Returns (dist, travel, lead_time, reward, glead, ghelp, rwait, largest |exponent|). The
    reference of the split exponential, per (lead a, helper b, target j), is the middle of the
    range over candidates of both ``s = V_b lt_a + d*`` and ``d_b``.
    """
    m, k = w.shape[0], w.shape[1]
    n = y.shape[0]
    dist = np.empty((m, n, k))
    travel = np.empty((m, n, k))
    lead_time = np.empty((m, n, k))
    rew = np.empty((m, n, k))
    for i in range(m):
        for j in range(n):
            for u in range(k):
                dx = w[i, u, 0] - y[j, 0]
                dy = w[i, u, 1] - y[j, 1]
                d = math.sqrt(dx * dx + dy * dy)
                dist[i, j, u] = d
                travel[i, j, u] = d / v[i]
                lt = max(d - offset[j], 0.0) / v[i]
                lead_time[i, j, u] = lt
                rew[i, j, u] = reward_scalar(t_end + lt, r_max[j], deadline[j], alpha[j],
                                             beta[j])
    glead = np.empty((m, m, n, k))
    ghelp = np.empty((m, m, n, k))
    rwait = np.zeros((m, m, n, k))
    largest = 0.0
    for a in range(m):
        for b in range(m):
            for j in range(n):
                ds = d_star[a, b, j]
                lo = math.inf
                hi = -math.inf
                for u in range(k):
                    sv = v[b] * lead_time[a, j, u] + ds
                    db = dist[b, j, u]
                    lo = min(lo, sv, db)
                    hi = max(hi, sv, db)
                ref = 0.5 * (lo + hi)
                kap = decay[a, b, j]
                for u in range(k):
                    el = kap * ((v[b] * lead_time[a, j, u] + ds) - ref)
                    eh = -kap * (dist[b, j, u] - ref)
                    largest = max(largest, abs(el), abs(eh))
                    glead[a, b, j, u] = math.exp(min(el, MAX_EXPONENT))
                    ghelp[a, b, j, u] = math.exp(min(eh, MAX_EXPONENT))
                    if wait:
                        # Helper-side waited reward R(T + (d_b - d*)^+ / V_b).
                        wt = max(dist[b, j, u] - ds, 0.0) / v[b]
                        rwait[a, b, j, u] = reward_scalar(t_end + wt, r_max[j], deadline[j],
                                                          alpha[j], beta[j])
    return dist, travel, lead_time, rew, glead, ghelp, rwait, largest


def product_best(
    terms: FactoredTerms, choice: np.ndarray, counts: np.ndarray, store: bool = False
) -> tuple[float, np.ndarray, int, np.ndarray]:
    """Best combination of the product of candidate lists (lexicographically first on ties).

    Parameters
    ----------
    terms : FactoredTerms
        Tables from `factor_terms` (must be ``supported``).
    choice : numpy.ndarray
        int64 (M, L): row i lists vehicle i's candidate indices (into ``terms.angles[i]``).
    counts : numpy.ndarray
        int64 (M,): how many entries of each row are used.
    store : bool
        Also return every combination's value, in lexicographic order (for tests).

    Returns
    -------
    tuple
        ``(best value, best candidate indices (M,), combinations scored, values or empty)``.
    """
    m = terms.num_vehicles
    choice = np.ascontiguousarray(choice, dtype=np.int64)
    counts = np.ascontiguousarray(counts, dtype=np.int64)
    total = int(np.prod(counts))
    if m == 1:
        per = terms.single_p_min @ terms.reward[0] - terms.cost[0]
        vals = per[choice[0, : counts[0]]]
        k = int(np.argmax(vals))
        return float(vals[k]), np.array([choice[0, k]]), total, vals if store else vals[:0]
    out = np.empty(total if store else 0)
    best_idx = np.zeros(m, dtype=np.int64)
    value = _product_kernel(
        choice, counts, terms.travel, terms.dist, terms.lead_time, terms.reward, terms.cost,
        terms.glead, terms.ghelp, terms.rwait, terms.speeds, terms.d_star, terms.p_max,
        terms.p_min, best_idx, out, terms.wait,
    )
    return float(value), best_idx, total, out


@nb.njit(cache=True)
def _product_kernel(choice, counts, travel, dist, lead_time, rew, cost, glead, ghelp, rwait,
                    speeds, d_star, p_max, p_min, best_idx, out,
                    wait):  # pragma: no cover - compiled
    m = travel.shape[0]
    n = travel.shape[1]
    last = m - 1
    kl = counts[last]
    store = out.shape[0] > 0
    # The last vehicle's rows, gathered once so the inner loop runs over contiguous memory.
    cl = choice[last, :kl]
    tr_l = np.empty((n, kl))
    di_l = np.empty((n, kl))
    lt_l = np.empty((n, kl))
    rw_l = np.empty((n, kl))
    gl_l = np.empty((m, n, kl))  # glead[last, b]: the last vehicle leads, b helps
    gh_l = np.empty((m, n, kl))  # ghelp[a, last]: a leads, the last vehicle helps
    rw_h = np.empty((m, n, kl))  # rwait[a, last]: a leads, the last vehicle helps
    for j in range(n):
        for c in range(kl):
            u = cl[c]
            tr_l[j, c] = travel[last, j, u]
            di_l[j, c] = dist[last, j, u]
            lt_l[j, c] = lead_time[last, j, u]
            rw_l[j, c] = rew[last, j, u]
            for i in range(m):
                gl_l[i, j, c] = glead[last, i, j, u]
                gh_l[i, j, c] = ghelp[i, last, j, u]
                rw_h[i, j, c] = rwait[i, last, j, u]
    acc = np.empty(kl)
    pos = np.zeros(max(m - 1, 1), dtype=np.int64)  # odometer over the first m-1 vehicles
    head = np.zeros(m, dtype=np.int64)
    v_l = speeds[last]
    best = -np.inf
    k = 0
    while True:
        prefix_cost = 0.0
        for i in range(m - 1):
            head[i] = choice[i, pos[i]]
            prefix_cost -= cost[i, head[i]]
        for c in range(kl):
            acc[c] = prefix_cost - cost[last, cl[c]]
        for j in range(n):
            # Lead a and helper b of target j among the first m-1 vehicles (ties: lower index).
            t1 = np.inf
            t2 = np.inf
            a = -1
            b = -1
            for i in range(m - 1):
                t = travel[i, j, head[i]]
                if t < t1:
                    t2 = t1
                    b = a
                    t1 = t
                    a = i
                elif t < t2:
                    t2 = t
                    b = i
            ua = head[a]
            lt_a = lead_time[a, j, ua]
            rw_a = rew[a, j, ua]
            d_a = dist[a, j, ua]
            v_a = speeds[a]
            base = 0.0
            if b >= 0:
                ub = head[b]
                hd = dist[b, j, ub] - speeds[b] * lt_a
                if hd < 0.0:
                    hd = 0.0
                if hd < d_star[a, b, j]:
                    p = p_max[a, b, j]
                else:
                    p = p_min[a, b, j] + (p_max[a, b, j] - p_min[a, b, j]) * (
                        glead[a, b, j, ua] * ghelp[a, b, j, ub])
                base = rw_a * p
                if wait:
                    base = max(base, min(rw_a, rwait[a, b, j, ub]) * p_max[a, b, j])
            # Last vehicle leads (a helps): constants of the pair (last, a).
            ds1 = d_star[last, a, j]
            px1 = p_max[last, a, j]
            pn1 = p_min[last, a, j]
            gh1 = ghelp[last, a, j, ua]
            rwt1 = rwait[last, a, j, ua]
            # a leads, last vehicle helps: constants of the pair (a, last).
            ds2 = d_star[a, last, j]
            px2 = p_max[a, last, j]
            pn2 = p_min[a, last, j]
            gl2 = glead[a, last, j, ua]
            # Branch-free over the candidates so the loop vectorises; both cases are computed.
            # Two copies: without waiting, max(R p, 0) = R p, and the loop skips that work.
            if wait:
                for c in range(kl):
                    hd1 = d_a - v_a * lt_l[j, c]
                    hd1 = hd1 if hd1 > 0.0 else 0.0
                    g1 = pn1 + (px1 - pn1) * (gl_l[a, j, c] * gh1)
                    v1 = rw_l[j, c] * (px1 if hd1 < ds1 else g1)
                    v1 = max(v1, min(rw_l[j, c], rwt1) * px1)
                    hd2 = di_l[j, c] - v_l * lt_a
                    hd2 = hd2 if hd2 > 0.0 else 0.0
                    g2 = pn2 + (px2 - pn2) * (gl2 * gh_l[a, j, c])
                    v2 = rw_a * (px2 if hd2 < ds2 else g2)
                    v2 = max(v2, min(rw_a, rw_h[a, j, c]) * px2)
                    t = tr_l[j, c]
                    acc[c] += v1 if t < t1 else (v2 if t < t2 else base)
            else:
                # 1-D rows: plain strided loads, which LLVM vectorises more readily.
                lt_r, rw_r, di_r, tr_r = lt_l[j], rw_l[j], di_l[j], tr_l[j]
                gl_r, gh_r = gl_l[a, j], gh_l[a, j]
                for c in range(kl):
                    hd1 = d_a - v_a * lt_r[c]
                    hd1 = hd1 if hd1 > 0.0 else 0.0
                    v1 = rw_r[c] * (px1 if hd1 < ds1 else pn1 + (px1 - pn1) * (gl_r[c] * gh1))
                    hd2 = di_r[c] - v_l * lt_a
                    hd2 = hd2 if hd2 > 0.0 else 0.0
                    v2 = rw_a * (px2 if hd2 < ds2 else pn2 + (px2 - pn2) * (gl2 * gh_r[c]))
                    t = tr_r[c]
                    acc[c] += v1 if t < t1 else (v2 if t < t2 else base)
        for c in range(kl):
            if store:
                out[k] = acc[c]
            if acc[c] > best:
                best = acc[c]
                for i in range(m - 1):
                    best_idx[i] = head[i]
                best_idx[last] = cl[c]
            k += 1
        # Advance the odometer (vehicle m-2 fastest); done when it wraps.
        i = m - 2
        while i >= 0:
            pos[i] += 1
            if pos[i] < counts[i]:
                break
            pos[i] = 0
            i -= 1
        if i < 0:
            break
    return best


def warm_up() -> None:
    """Load (or compile) the kernel now, on a dummy 2 x 2 product, not inside the first solve.

    numba compiles on the first call (or loads its on-disk cache, about 0.3 s); solvers call this
    when they are built so that per-solve times measure solving.
    """
    one = np.ones((2, 1, 2))
    pair = np.ones((2, 2, 1, 2))
    flat = np.ones((2, 2, 1))
    _product_kernel(np.zeros((2, 2), dtype=np.int64), np.full(2, 2, dtype=np.int64), one, one,
                    one, one, np.zeros((2, 2)), pair, pair, pair, np.ones(2), flat, flat, flat,
                    np.zeros(2, dtype=np.int64), np.empty(0), False)
    _tables(np.zeros((2, 1, 2)), np.ones(2), np.zeros((1, 2)), np.zeros(1), 0.0, np.ones(1),
            np.ones(1), np.ones(1) * 0.5, np.ones(1), flat, flat, False)

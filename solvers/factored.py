"""J factored per vehicle, and a compiled kernel that scores products of candidate headings.

The terms of J (`crh_opt.objective.expected`) split per vehicle. For vehicle i at candidate
heading u and target j, everything but the pair coupling depends on (i, u, j) alone:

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
``max(R p, R_wait p_max)`` (`crh_opt.objective.expected` waits exactly when that is larger).

`factor_terms` reports a problem as unsupported (the caller then falls back to
`PkProblem.objective_batch`) when an exponent would exceed `MAX_EXPONENT` (distances of hundreds
of d*-widths at a steep decay, where the factored form would lose the number), or when the
problem uses a feature outside `SUPPORTED` (the ``lookahead`` formulations' max over targets does
not decompose into this sum).

`product_best` walks the product of per-vehicle candidate lists in lexicographic order (last
vehicle fastest), lexicographically first on ties. The loops are compiled kernels in
`solvers.kernels.factored`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crh_opt.crh.problem import PkProblem
from crh_opt.notice import waiting
from solvers.features import unsupported
from solvers.kernels.factored import (
    MAX_EXPONENT,
    ProductArrays,
    TableInputs,
    pair_product,
    product,
    tables,
)

__all__ = ["MAX_EXPONENT", "SUPPORTED", "FactoredTerms", "factor_terms", "product_best",
           "warm_up"]

SUPPORTED = frozenset({"turn_weight", "capture_offset", "wait"})


@dataclass(frozen=True)
class FactoredTerms:
    """Per-vehicle tables of J at candidate headings (see the module docstring).

    Attributes
    ----------
    angles : numpy.ndarray
        Candidate headings, (M, K): all vehicles share the candidate count K.
    arrays : ProductArrays
        The tables the product kernel reads, indexed [vehicle, target, candidate] or by vehicle
        pair, [lead, helper, target, candidate] (``glead``) or [helper, lead, target,
        candidate] (``ghelp``, ``rwait``): the candidate axis last, so the kernel's inner loop
        is contiguous.
    single_p_min : numpy.ndarray
        Probability of a capture without a helper, (N,) (the one-vehicle case).
    supported : bool
        Whether the tables represent the problem (no feature outside `SUPPORTED`, no exponent
        above `MAX_EXPONENT`).
    """

    angles: np.ndarray
    arrays: ProductArrays
    single_p_min: np.ndarray
    supported: bool

    @property
    def num_vehicles(self) -> int:
        """M."""
        return int(self.angles.shape[0])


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
    # bit; everything after them is tabulated by one compiled pass (`tables`).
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
    tab = tables(TableInputs(
        ends=np.ascontiguousarray(w), speeds=v,
        targets=np.ascontiguousarray(tg.positions, dtype=float),
        offset=np.ascontiguousarray(tg.capture_offset, dtype=float),
        t_end=float(problem.time + problem.horizon), r_max=_flat(tg.r_max),
        deadline=_flat(tg.deadline), alpha=_flat(tg.alpha), beta=_flat(tg.beta),
        d_star=d_star, decay=decay, wait=wait))
    supported = not unsupported(problem, SUPPORTED) and bool(m < 2 or tab.largest <= MAX_EXPONENT)
    arrays = ProductArrays(
        travel=tab.travel, dist=tab.dist, lead_time=tab.lead_time, reward=tab.reward,
        cost=np.ascontiguousarray(cost), glead=tab.glead, ghelp=tab.ghelp, rwait=tab.rwait,
        speeds=v, d_star=d_star, p_max=p_max, p_min=p_min, wait=wait)
    return FactoredTerms(angles=ang, arrays=arrays,
                         single_p_min=np.ascontiguousarray(tg.single_p_min, dtype=float),
                         supported=supported)


def _flat(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float).reshape(-1)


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
        per = terms.single_p_min @ terms.arrays.reward[0] - terms.arrays.cost[0]
        vals = per[choice[0, : counts[0]]]
        k = int(np.argmax(vals))
        return float(vals[k]), np.array([choice[0, k]]), total, vals if store else vals[:0]
    out = np.empty(total if store else 0)
    best_idx = np.zeros(m, dtype=np.int64)
    # The full M = 2 grid has a faster walk (the same values); NaN: it does not apply.
    value = pair_product(choice, counts, terms.arrays, best_idx, out) if m == 2 else np.nan
    if np.isnan(value):
        value = product(choice, counts, terms.arrays, best_idx, out)
    return float(value), best_idx, total, out


GRID_NOTICE = "preparing the grid kernels (numba compiles them on the first run only)"


def warm_up() -> None:
    """Load (or compile) the kernels now, on a dummy 2 x 2 product, not inside the first solve.

    numba compiles on the first call (or loads its on-disk cache, about 0.3 s); solvers call this
    when they are built so that per-solve times measure solving.
    """
    with waiting(GRID_NOTICE):
        _warm_up()


def _warm_up() -> None:
    one = np.ones((2, 1, 2))
    pair = np.ones((2, 2, 1, 2))
    flat = np.ones((2, 2, 1))
    arrays = ProductArrays(one, one, one, one, np.zeros((2, 2)), pair, pair, pair, np.ones(2),
                           flat, flat, flat, False)
    full = np.tile(np.arange(2, dtype=np.int64), (2, 1))
    for kernel in (product, pair_product):
        kernel(full, np.full(2, 2, dtype=np.int64), arrays, np.zeros(2, dtype=np.int64),
               np.empty(0))
    tables(TableInputs(np.zeros((2, 1, 2)), np.ones(2), np.zeros((1, 2)), np.zeros(1), 0.0,
                       np.ones(1), np.ones(1), np.ones(1) * 0.5, np.ones(1), flat, flat, False))

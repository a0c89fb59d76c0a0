"""Maximum-weight perfect assignment (Hungarian method), compiled, on preallocated scratch.

Written by hand because it runs inside the compiled branch and bound (one call per node, on
scratch arrays, no Python round trip); outside compiled code the bounds use OR-Tools
(`bounds.assignment`) or ``scipy.optimize.linear_sum_assignment``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

INF = np.inf


@nb.njit(cache=True)
def hungarian_max(c: np.ndarray, n: int, u: np.ndarray, v: np.ndarray, p: np.ndarray,
                  way: np.ndarray, minv: np.ndarray, used: np.ndarray) -> float:
    """Maximum-weight perfect assignment of the n x n block of ``c`` (Hungarian method).

    Parameters
    ----------
    c : numpy.ndarray
        Weights, at least (n, n); rows are assigned to columns.
    n : int
        Size of the block used.
    u, v, minv : numpy.ndarray
        Float scratch, length >= n + 1.
    p, way : numpy.ndarray
        Integer scratch, length >= n + 1.
    used : numpy.ndarray
        Boolean scratch, length >= n + 1.

    Returns
    -------
    float
        The maximum total weight.
    """
    for i in range(n + 1):
        u[i] = 0.0
        v[i] = 0.0
        p[i] = 0
        way[i] = 0
    for i in range(1, n + 1):
        p[0] = i
        j0 = 0
        for jj in range(n + 1):
            minv[jj] = INF
            used[jj] = False
        while True:
            used[j0] = True
            i0 = p[j0]
            delta = INF
            j1 = 0
            for jj in range(1, n + 1):
                if not used[jj]:
                    cur = -c[i0 - 1, jj - 1] - u[i0] - v[jj]
                    if cur < minv[jj]:
                        minv[jj] = cur
                        way[jj] = j0
                    if minv[jj] < delta:
                        delta = minv[jj]
                        j1 = jj
            for jj in range(n + 1):
                if used[jj]:
                    u[p[jj]] += delta
                    v[jj] -= delta
                else:
                    minv[jj] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while True:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
            if j0 == 0:
                break
    total = 0.0
    for jj in range(1, n + 1):
        total += c[p[jj] - 1, jj - 1]
    return total

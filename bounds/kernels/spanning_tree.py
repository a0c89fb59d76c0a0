"""Prim's minimum spanning tree over a root and some targets, compiled, on preallocated scratch.

Written by hand because it runs at every node of the compiled branch and bound; the one-off tree
of the whole model uses networkx (`bounds.model.StepModel.tree_length`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

INF = np.inf


@nb.njit(cache=True)
def root_tree_length(rdist: np.ndarray, dtt: np.ndarray, idx: np.ndarray, nr: int,
                     key: np.ndarray, done: np.ndarray) -> float:
    """Length of the MST over a root (distances ``rdist``) and the targets ``idx[:nr]``.

    Parameters
    ----------
    rdist : numpy.ndarray
        Root-to-target distances, indexed like ``idx`` (length >= nr).
    dtt : numpy.ndarray
        Target-to-target distances, (N, N).
    idx : numpy.ndarray
        Target indices; the first ``nr`` are in the tree.
    nr : int
        Number of targets.
    key : numpy.ndarray
        Float scratch, length >= nr.
    done : numpy.ndarray
        Boolean scratch, length >= nr.

    Returns
    -------
    float
        The tree length.
    """
    return shifted_tree_length(rdist, dtt, idx, nr, 0.0, key, done)


@nb.njit(cache=True)
def shifted_tree_length(rdist: np.ndarray, dtt: np.ndarray, idx: np.ndarray, nr: int,
                        shift: float, key: np.ndarray, done: np.ndarray) -> float:
    """Tree over a root (edges ``rdist``) and targets ``idx[:nr]``: edges ``max(d - shift, 0)``.

    Parameters
    ----------
    rdist : numpy.ndarray
        Root-to-target distances, indexed like ``idx``.
    dtt : numpy.ndarray
        Target-to-target distances, (N, N).
    idx : numpy.ndarray
        Target indices; the first ``nr`` are in the tree.
    nr : int
        Number of targets.
    shift : float
        Subtracted from every target-to-target edge (floored at 0).
    key, done : numpy.ndarray
        Float and boolean scratch, length >= nr.

    Returns
    -------
    float
        The tree length.
    """
    for k in range(nr):
        key[k] = rdist[k]
        done[k] = False
    total = 0.0
    for _ in range(nr):
        best = INF
        kb = -1
        for k in range(nr):
            if not done[k] and key[k] < best:
                best = key[k]
                kb = k
        done[kb] = True
        total += best
        jb = idx[kb]
        for k in range(nr):
            if not done[k]:
                d = dtt[jb, idx[k]] - shift
                if d < 0.0:
                    d = 0.0
                if d < key[k]:
                    key[k] = d
    return total

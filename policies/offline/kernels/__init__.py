"""The offline planner's compiled kernels (numba), and the small state they share.

- `policies.offline.kernels.timing`: the timing model, a plan's value in full and incrementally;
- `policies.offline.kernels.edits`: plan edits and the kernels' random draws;
- `policies.offline.kernels.insertion`: best insertion of a capture, greedy re-creation, clean-up;
- `policies.offline.kernels.passes`: first-improvement local passes.

Kernels take the problem (`policies.offline.problem.OfflineProblem`), the plan and its schedule
(`policies.offline.plan`) as named tuples of arrays, and a `Work` counter; importing this
package does not import numba, its modules do.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Work(NamedTuple):
    """What the kernels count and draw from.

    Attributes
    ----------
    evaluations : numpy.ndarray
        (1,) int64 plan evaluations made (the search's unit of work).
    rng : numpy.ndarray
        (1,) uint64 xorshift state of the kernels' own draws (seeded from the search's
        generator).
    """

    evaluations: np.ndarray
    rng: np.ndarray

    @classmethod
    def seeded(cls, seed: int) -> Work:
        """A counter at 0 and a draw state ``seed``.

        Parameters
        ----------
        seed : int
            A non-zero 64-bit seed.

        Returns
        -------
        Work
            The counter and state.
        """
        return cls(np.zeros(1, dtype=np.int64), np.array([seed], dtype=np.uint64))


class InsertionConfig(NamedTuple):
    """How widely `policies.offline.kernels.insertion.best_insertion` looks.

    Attributes
    ----------
    k_lead : int
        Lead slots kept after screening.
    k_help : int
        Helper slots kept after screening.
    n_exact : int
        Teams evaluated exactly per insertion.
    blink : float
        Probability of skipping a screened team (diversification).
    """

    k_lead: int
    k_help: int
    n_exact: int
    blink: float

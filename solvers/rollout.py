"""Rollout over target-pointing headings: the team formulation's solver (any formulation works).

Event-driven CRH after Khazaeni and Cassandras: instead of a continuous search, each vehicle's
heading is chosen from a few candidates that mean something, namely

- its base heading: the team plan's (toward its team's next target) under a team formulation,
  else toward its nearest target by travel time;
- its current heading;
- toward each of its ``candidates`` nearest targets by travel time;
- the two tangents (base heading +- 90 degrees): loitering, so that an early lead can wait
  outside a disk for its helper instead of capturing alone.

The heading vector starts at the base headings and improves one vehicle at a time (multiagent
rollout, Bertsekas): for each vehicle in turn every candidate is scored with the others fixed,
and the best is kept if it beats the current vector strictly; ``passes`` sweeps at most, fewer
when a sweep changes nothing. Since the base headings are scored first and a change is kept
only when it scores more, the result never scores below the base policy, and with a team
formulation the base headings score the plan's own value whenever nobody reaches a disk in the
step (sequential consistency, `crh_opt.team.plan`): the rollout is never worse than its base
plan on the objective. Cost: at most ``passes * M * (candidates + 4)`` evaluations, each a
linear-time rollout; no randomness.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from typing_extensions import override

from crh_opt.crh.problem import PkProblem
from crh_opt.crh.solving import Solver, SolveResult, make_result
from solvers.options import require


@dataclass(frozen=True)
class RolloutOptions:
    """Options of the ``rollout`` solver.

    Attributes
    ----------
    candidates : int
        Nearest targets (by travel time) each vehicle may head for.
    passes : int
        Most sweeps of one-vehicle-at-a-time improvement.
    loiter : bool
        Include the two tangent headings (hold near a target for the partner).
    """

    # 8 candidates and 4 passes collect 0.6 % more mission reward at m10n50 than 4 and 2 for no
    # measurable time: a sweep that changes nothing ends the search (reports/scale.md,
    # default-solver table).
    candidates: int = 8
    passes: int = 4
    loiter: bool = True

    def __post_init__(self) -> None:
        require(self.candidates >= 0, "rollout", "candidates must be >= 0")
        require(self.passes >= 1, "rollout", "passes must be >= 1")


class RolloutSolver(Solver):
    """One-vehicle-at-a-time rollout over target-pointing headings (module docstring).

    Parameters
    ----------
    options : RolloutOptions, optional
        Candidate set and sweeps.
    """

    name = "rollout"

    def __init__(self, options: RolloutOptions | None = None) -> None:
        self.options = options or RolloutOptions()

    @override
    def solve(self, problem: PkProblem) -> SolveResult:
        """Solve P_k by rollout; ``info`` has ``base_objective``, ``sweeps`` and ``changes``."""
        started = time.perf_counter()
        start_evals = problem.evaluations
        base = self.base_headings(problem)
        cands = self.candidates(problem, base)
        u = base.copy()
        best = float(problem.objective_batch(u[None, :])[0])
        base_value, sweeps, changes = best, 0, 0
        for _ in range(self.options.passes):
            sweeps += 1
            changed = False
            for i in range(problem.num_vehicles):
                rows = np.repeat(u[None, :], cands[i].size, axis=0)
                rows[:, i] = cands[i]
                values = problem.objective_batch(rows)
                k = int(np.argmax(values))
                if values[k] > best:
                    best, u[i] = float(values[k]), float(cands[i][k])
                    changed, changes = True, changes + 1
            if not changed:
                break
        return make_result(problem, u, solver=self.name, started=started,
                           evaluations=problem.evaluations - start_evals,
                           info={"base_objective": base_value, "sweeps": sweeps,
                                 "changes": changes})

    @staticmethod
    def base_headings(problem: PkProblem) -> np.ndarray:
        """The base policy's headings: the team plan's, else toward the nearest target.

        Parameters
        ----------
        problem : PkProblem
            The problem.

        Returns
        -------
        numpy.ndarray
            (M,) headings.
        """
        toward = problem.toward_targets()
        if problem.team is not None:
            return np.asarray(problem.team.plan_headings(toward), dtype=float)
        return toward

    def candidates(self, problem: PkProblem, base: np.ndarray) -> list[np.ndarray]:
        """Each vehicle's candidate headings (module docstring), base heading first.

        Parameters
        ----------
        problem : PkProblem
            The problem.
        base : numpy.ndarray
            (M,) base headings.

        Returns
        -------
        list of numpy.ndarray
            One array of candidate headings per vehicle.
        """
        diff = problem.targets.positions[None, :, :] - problem.positions[:, None, :]
        dist = np.hypot(diff[..., 0], diff[..., 1])
        k = min(self.options.candidates, problem.num_targets)
        # argsort with a stable kind: ties go to the target listed first, run after run.
        order = np.argsort(dist / problem.speeds[:, None], axis=1, kind="stable")[:, :k]
        out = []
        for i in range(problem.num_vehicles):
            d = diff[i, order[i]]
            toward = np.arctan2(d[:, 1], d[:, 0])
            extra = [base[i] + np.pi / 2, base[i] - np.pi / 2] if self.options.loiter else []
            c = np.concatenate(([base[i], problem.headings[i]], toward, extra))
            out.append(c)
        return out

"""The plan representation: per-vehicle appointment sequences and per-target capture teams.

A `Plan` holds ``seq`` (M, L) / ``slen`` (M,) (each vehicle's targets in visiting order) and
``mem`` (N, B) / ``nmem`` (N,) (each planned target's lead, then its helpers). The two views are
kept consistent by every edit: target j is in the sequence of vehicle i exactly when i is a
member of j's capture. A `Schedule` is the evaluation of a plan under the timing model
(`policies.offline.kernels.timing`). Both are named tuples of arrays, which is how the compiled
kernels take them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import NamedTuple

import numpy as np

from policies.offline.kernels.timing import evaluate as _evaluate
from policies.offline.problem import OfflineProblem


class Schedule(NamedTuple):
    """Times and places of a plan's captures, and its value.

    Attributes
    ----------
    tau : numpy.ndarray
        (N,) capture time per target (inf: not planned).
    val : numpy.ndarray
        (N,) value per target (0: not planned or worth nothing).
    arr : numpy.ndarray
        (M, L) per appointment: when the vehicle is ready there (before any wait).
    postx : numpy.ndarray
        (M, L) per appointment: x of where the vehicle is after the capture.
    posty : numpy.ndarray
        (M, L) per appointment: y of where the vehicle is after the capture.
    total : numpy.ndarray
        (1,) the plan's total expected reward (-inf: the plan deadlocks).
    """

    tau: np.ndarray
    val: np.ndarray
    arr: np.ndarray
    postx: np.ndarray
    posty: np.ndarray
    total: np.ndarray

    @property
    def value(self) -> float:
        """The plan's total expected reward (-inf: the plan deadlocks)."""
        return float(self.total[0])

    def copy(self) -> Schedule:
        """A deep copy.

        Returns
        -------
        Schedule
            Arrays copied.
        """
        return Schedule(*(a.copy() for a in self))


class Plan(NamedTuple):
    """Appointment sequences and capture teams (module docstring).

    Attributes
    ----------
    seq : numpy.ndarray
        (M, L) int64 targets per vehicle in order, -1 padded.
    slen : numpy.ndarray
        (M,) int64 sequence lengths.
    mem : numpy.ndarray
        (N, B) int64 members per target (lead first), -1 padded.
    nmem : numpy.ndarray
        (N,) int64 member counts (0: not planned).
    """

    seq: np.ndarray
    slen: np.ndarray
    mem: np.ndarray
    nmem: np.ndarray

    @classmethod
    def empty(cls, m: int, n: int, width: int) -> Plan:
        """A plan with no capture.

        Parameters
        ----------
        m : int
            Vehicles.
        n : int
            Targets.
        width : int
            Largest team size B.

        Returns
        -------
        Plan
            The empty plan.
        """
        return cls(seq=np.full((m, max(n, 1)), -1, dtype=np.int64),
                   slen=np.zeros(m, dtype=np.int64),
                   mem=np.full((n, max(width, 1)), -1, dtype=np.int64),
                   nmem=np.zeros(n, dtype=np.int64))

    @classmethod
    def from_captures(cls, m: int, n: int, width: int,
                      captures: Iterable[tuple[int, Sequence[int]]]) -> Plan:
        """A plan flying ``captures`` in the order given (a time-ordered capture list).

        Parameters
        ----------
        m : int
            Vehicles.
        n : int
            Targets.
        width : int
            Largest team size B.
        captures : iterable of (int, sequence of int)
            Target and members (lead first); a target listed twice keeps its first capture,
            one with a repeated member is left out.

        Returns
        -------
        Plan
            The plan (every vehicle's appointments in list order: it cannot deadlock).
        """
        plan = cls.empty(m, n, width)
        for j, members in captures:
            if plan.nmem[j] or len(set(members)) != len(members) or len(members) > width:
                continue
            for k, i in enumerate(members):
                plan.mem[j, k] = i
                plan.seq[i, plan.slen[i]] = j
                plan.slen[i] += 1
            plan.nmem[j] = len(members)
        return plan

    def copy(self) -> Plan:
        """A deep copy.

        Returns
        -------
        Plan
            Arrays copied.
        """
        return Plan(*(a.copy() for a in self))

    def assign(self, other: Plan) -> None:
        """Overwrite this plan's arrays with ``other``'s, in place.

        Parameters
        ----------
        other : Plan
            A plan of the same shapes.
        """
        for mine, theirs in zip(self, other, strict=True):
            mine[...] = theirs

    def planned(self) -> np.ndarray:
        """Indices of the planned targets.

        Returns
        -------
        numpy.ndarray
            Target indices, increasing.
        """
        return np.flatnonzero(self.nmem > 0)

    def captures(self) -> list[tuple[int, list[int]]]:
        """Every planned capture, by target index.

        Returns
        -------
        list of (int, list of int)
            Target and members, lead first.
        """
        return [(int(j), [int(i) for i in self.mem[j, : self.nmem[j]]])
                for j in self.planned()]

    def widened(self, width: int) -> Plan:
        """The plan with room for teams of ``width`` (itself if it has room).

        Parameters
        ----------
        width : int
            Largest team size B.

        Returns
        -------
        Plan
            A plan sharing ``seq``, ``slen`` and ``nmem``.
        """
        if self.mem.shape[1] >= width:
            return self
        mem = np.full((self.mem.shape[0], width), -1, dtype=np.int64)
        mem[:, : self.mem.shape[1]] = self.mem
        return Plan(self.seq, self.slen, mem, self.nmem)

    def consistent(self) -> bool:
        """Whether the two views agree (module docstring).

        Returns
        -------
        bool
            True when every sequence holds distinct targets whose captures list the vehicle,
            and every member of a capture has it in its sequence.
        """
        for i in range(self.seq.shape[0]):
            row = self.seq[i, : self.slen[i]]
            if (row < 0).any() or len(set(row.tolist())) != row.size:
                return False
            if (self.seq[i, self.slen[i]:] != -1).any():
                return False
            if any(i not in self.mem[j, : self.nmem[j]] for j in row):
                return False
        return all(j in self.seq[i, : self.slen[i]]
                   for j in self.planned() for i in self.mem[j, : self.nmem[j]])


def new_schedule(plan: Plan) -> Schedule:
    """Allocate a schedule for ``plan``'s shapes.

    Parameters
    ----------
    plan : Plan
        The plan.

    Returns
    -------
    Schedule
        Uninitialised times, value -inf.
    """
    m, length = plan.seq.shape
    n = plan.mem.shape[0]
    return Schedule(tau=np.full(n, np.inf), val=np.zeros(n), arr=np.zeros((m, length)),
                    postx=np.zeros((m, length)), posty=np.zeros((m, length)),
                    total=np.full(1, -np.inf))


def evaluate(problem: OfflineProblem, plan: Plan, out: Schedule | None = None) -> Schedule:
    """Evaluate ``plan`` under the timing model (`policies.offline.kernels.timing.evaluate`).

    Parameters
    ----------
    problem : OfflineProblem
        The mission.
    plan : Plan
        The plan.
    out : Schedule, optional
        Arrays to fill (allocated if None).

    Returns
    -------
    Schedule
        The schedule, value -inf when the plan deadlocks.
    """
    s = new_schedule(plan) if out is None else out
    _evaluate(problem, plan, s)
    return s

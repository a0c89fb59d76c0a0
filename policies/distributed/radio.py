"""Messages, what each vehicle knows, and the radio that carries messages between vehicles.

A vehicle broadcasts one `Message` at every decision. The `Radio` makes one copy per alive
vehicle within r_c of the sender at that instant; each copy is lost with probability q (one draw
from the mission's generator per copy, senders and receivers in index order, so the same seed
gives the same losses) or else delivered ``tau`` later, to a receiver still alive then (a copy
whose receiver has failed by then counts as lost). Every copy ends up delivered, lost, or in
flight when the mission ends, so for each sender ``delivered + lost + in_flight == copies``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# Two delivery instants this close (relative) are the same: a delivery due "now" is processed.
TIME_RTOL = 1e-12


@dataclass(frozen=True)
class Message:
    """What a vehicle tells the vehicles in range when it decides.

    Attributes
    ----------
    sender : int
        Scenario index of the sender.
    time : float
        When it was sent.
    position : tuple of float
        The sender's position then.
    heading : float
        The heading it flies from then on (held until ``until``, unless an event comes first).
    speed : float
        Its speed.
    until : float
        The end of the sender's own action horizon: its heading holds at least that long.
    team : tuple of int
        Its intent under a team formulation: the scenario indices of its team (itself
        included, ascending); empty under the other formulations.
    route : tuple of int
        The team's planned route, scenario target indices in visiting order.
    known : frozenset of int
        Targets the sender knows to be present (scenario indices).
    removed : frozenset of int
        Targets the sender knows to be gone (captured or vanished).
    """

    sender: int
    time: float
    position: tuple[float, float]
    heading: float
    speed: float
    until: float
    team: tuple[int, ...] = ()
    route: tuple[int, ...] = ()
    known: frozenset[int] = frozenset()
    removed: frozenset[int] = frozenset()


@dataclass
class Knowledge:
    """One vehicle's knowledge: the targets it knows of and the last message of each vehicle heard.

    Attributes
    ----------
    known : set of int
        Targets known to be present (not known to be gone).
    removed : set of int
        Targets known to be gone; a target once gone never returns, so merging is a union.
    heard : dict
        Sender index -> the latest `Message` received from it (by send time).
    """

    known: set[int] = field(default_factory=set)
    removed: set[int] = field(default_factory=set)
    heard: dict[int, Message] = field(default_factory=dict)

    def receive(self, message: Message) -> None:
        """Take in a message: the sender's state and intent, and its knowledge of targets.

        Parameters
        ----------
        message : Message
            The delivered message.
        """
        old = self.heard.get(message.sender)
        if old is None or message.time >= old.time:
            self.heard[message.sender] = message
        self.removed |= message.removed
        self.known |= message.known - self.removed

    def sense(self, present: np.ndarray, gone: np.ndarray) -> None:
        """Record targets seen present and targets seen gone (scenario indices).

        Parameters
        ----------
        present, gone : numpy.ndarray
            Target indices.
        """
        self.removed |= {int(j) for j in gone}
        self.known -= self.removed
        self.known |= {int(j) for j in present} - self.removed


@dataclass
class Counts:
    """Message counts of one vehicle.

    Attributes
    ----------
    sent : int
        Broadcasts it made (one per decision).
    copies : int
        Copies of its broadcasts that reached a vehicle in range (one per receiver).
    delivered, lost : int
        Of those copies, delivered to their receiver / lost (drawn, or receiver failed).
    received : int
        Copies delivered to it.
    """

    sent: int = 0
    copies: int = 0
    delivered: int = 0
    lost: int = 0
    received: int = 0


@dataclass(order=True)
class _Copy:
    due: float
    sender: int
    receiver: int
    message: Message = field(compare=False)


class Radio:
    """Broadcasts within r_c, delays of tau, losses with probability q.

    Parameters
    ----------
    vehicles : int
        M, the scenario's vehicle count.
    r_c, tau, q : float
        Radius, delay and loss probability.
    rng : numpy.random.Generator
        Draws the losses.
    """

    def __init__(self, vehicles: int, r_c: float, tau: float, q: float,
                 rng: np.random.Generator) -> None:
        self.r_c, self.tau, self.q, self.rng = r_c, tau, q, rng
        self.counts = [Counts() for _ in range(vehicles)]
        self.flight: list[_Copy] = []

    def broadcast(self, messages: list[Message], positions: np.ndarray,
                  alive: np.ndarray) -> tuple[list[tuple[int, int]], int]:
        """Send one message per sender to the alive vehicles in range; return links and losses.

        Parameters
        ----------
        messages : list of Message
            One per sender, in sender order.
        positions : numpy.ndarray
            True positions of all vehicles, (M, 2).
        alive : numpy.ndarray
            Alive mask, (M,).

        Returns
        -------
        tuple
            The (sender, receiver) pairs in range, and how many of those copies were lost.
        """
        links: list[tuple[int, int]] = []
        lost = 0
        receivers = np.flatnonzero(alive)
        for m in messages:
            i = m.sender
            self.counts[i].sent += 1
            d = np.hypot(*(positions[receivers] - positions[i]).T)
            for j in receivers[(d <= self.r_c) & (receivers != i)]:
                j = int(j)
                links.append((i, j))
                self.counts[i].copies += 1
                if self.q > 0.0 and self.rng.random() < self.q:
                    self.counts[i].lost += 1
                    lost += 1
                    continue
                self.flight.append(_Copy(m.time + self.tau, i, j, m))
        self.flight.sort()
        return links, lost

    def deliver(self, t: float, alive: np.ndarray, knowledge: list[Knowledge]) -> tuple[int, int]:
        """Deliver every copy due by ``t`` to its receiver (lost if the receiver has failed).

        Parameters
        ----------
        t : float
            Now.
        alive : numpy.ndarray
            Alive mask, (M,).
        knowledge : list of Knowledge
            Every vehicle's knowledge, updated in place.

        Returns
        -------
        tuple of int
            Copies delivered and copies lost now.
        """
        tol = TIME_RTOL * max(1.0, abs(t))
        due = [c for c in self.flight if c.due <= t + tol]
        self.flight = [c for c in self.flight if c.due > t + tol]
        delivered = lost = 0
        for c in due:
            if alive[c.receiver]:
                knowledge[c.receiver].receive(c.message)
                self.counts[c.sender].delivered += 1
                self.counts[c.receiver].received += 1
                delivered += 1
            else:
                self.counts[c.sender].lost += 1
                lost += 1
        return delivered, lost

    def next_due(self) -> float:
        """The next delivery instant (``inf`` if nothing is in flight).

        Returns
        -------
        float
            Mission time.
        """
        return self.flight[0].due if self.flight else math.inf

    def in_flight(self, sender: int) -> int:
        """Copies of ``sender``'s broadcasts not yet delivered.

        Parameters
        ----------
        sender : int
            Scenario index.

        Returns
        -------
        int
            The count.
        """
        return sum(1 for c in self.flight if c.sender == sender)

"""The options of the ``distributed`` policy (``distributed:key=value``), validated."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from crh_opt.errors import OptionError

OWNER = "policy distributed"


@dataclass(frozen=True)
class DistributedOptions:
    """Options of the ``distributed`` policy (`policies.distributed.DistributedPolicy`).

    Attributes
    ----------
    r_c : float
        Communication radius: a broadcast reaches the alive vehicles within r_c of the sender
        when it is sent (``inf``: every vehicle; 0: nobody, every vehicle acts alone).
    r_s : float
        Sensing radius: a vehicle learns of a present target, or that a target it knew of is
        gone, when it comes within r_s of it (never less than the target's own size s_j), and
        from its neighbours' messages; ``inf``: every vehicle knows every present target
        (the centralised controller's knowledge of targets).
    tau : float
        Delay of every message, >= 0 and at most the mission time.
    q : float
        Probability that a message to one receiver is lost, in [0, 1] (drawn per receiver
        from the mission's generator).
    formulation : str
        The CRH formulation each vehicle poses its own P_k with (``NAME`` of a registered
        formulation: ``team``, ``paper``, ``consistent``, ...).
    solver : str
        The P_k solver (empty: the formulation's own, ``rollout`` for team, else ``grid``).
    grace : float
        A heard vehicle stays in a receiver's view until its last message's own action
        horizon has passed plus ``grace`` (then it is taken to be gone: failed, out of range,
        or its messages lost), >= 0. A silent team-mate is kept, where its announced route
        puts it, until the listener comes within r_c / 2 of that point.
    briefed : bool
        Whether the launch state (every vehicle present at t = 0, where it starts and its
        heading) is common knowledge, as a mission briefing would make it; otherwise a vehicle
        knows only the vehicles it has heard (at t = 0 their hellos, within r_c).
    """

    r_c: float = math.inf
    r_s: float = math.inf
    tau: float = 0.0
    q: float = 0.0
    formulation: str = "team"
    solver: str = ""
    grace: float = 1.0
    briefed: bool = False

    def __post_init__(self) -> None:
        for name in ("r_c", "r_s", "tau", "q", "grace"):
            try:
                value = float(getattr(self, name))
            except (TypeError, ValueError):
                raise OptionError(f"{OWNER}: {name} must be a number, "
                                  f"got {getattr(self, name)!r}") from None
            if math.isnan(value):
                raise OptionError(f"{OWNER}: {name} must be a number, got nan")
            object.__setattr__(self, name, value)
        for name, what in (("r_c", "radius"), ("r_s", "radius"), ("tau", "delay"),
                           ("grace", "time")):
            if getattr(self, name) < 0.0:
                raise OptionError(f"{OWNER}: {name} must be >= 0 (a {what}), "
                                  f"got {getattr(self, name):g}")
        if not math.isfinite(self.tau) or not math.isfinite(self.grace):
            raise OptionError(f"{OWNER}: tau and grace must be finite")
        if not 0.0 <= self.q <= 1.0:
            raise OptionError(f"{OWNER}: q must be in [0, 1] (a probability), got {self.q:g}")
        object.__setattr__(self, "formulation", str(self.formulation).strip())
        object.__setattr__(self, "solver", str(self.solver).strip())
        object.__setattr__(self, "briefed", bool(self.briefed))
        if not self.formulation:
            raise OptionError(f"{OWNER}: formulation must name a formulation")

    def check_mission(self, mission_time: float) -> None:
        """Refuse a delay longer than the mission (no message could ever arrive).

        Parameters
        ----------
        mission_time : float
            The scenario's T.
        """
        if self.tau > mission_time:
            raise OptionError(f"{OWNER}: tau must be <= the mission time {mission_time:g}, "
                              f"got {self.tau:g}")

    def as_info(self) -> dict[str, Any]:
        """The options as a JSON-safe dict (infinite radii as the string ``"inf"``).

        Returns
        -------
        dict
            Option name -> value, in field order.
        """
        return {k: ("inf" if isinstance(v, float) and math.isinf(v) else v)
                for k, v in asdict(self).items()}

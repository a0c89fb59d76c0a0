"""The options of the ``offline`` policy (``offline:key=value``), validated on construction."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from crh_opt.errors import OptionError
from policies.offline.search import SearchConfig

OWNER = "policy offline"
PAIRINGS = ("free", "fixed")
POLISHES = ("full", "cheap")
ROUTINGS = ("full", "fast")


@dataclass(frozen=True)
class OfflineOptions:
    """Options of the ``offline`` policy (`policies.offline.OfflinePolicy`).

    Attributes
    ----------
    iterations : int
        Ruin-and-recreate iterations per chain: the search's work bound (never wall time).
    chains : int
        Annealing chains, each from the best start; the best plan over all is flown.
    pairing : str
        ``free``: every capture chooses its lead and helper(s) among all vehicles. ``fixed``:
        captures stay within the team formulation's grouping searched at t = 0
        (`policies.offline.teams`); a vehicle whose mates have failed may pair with anyone.
    fixed_start : bool
        With ``pairing=free``: first search a ``pairing=fixed`` plan with the same budget and
        start the free search from it too (twice the work; the free plan is then never worse
        on paper than the fixed one).
    warm : bool
        Start from the captures of ``routing``'s, ``routing:grouping=search``'s and the team
        formulation's simulated missions (else from a greedy construction).
    warm_routing : str
        ``full``: the routing warm starts with routing's default settings; ``fast``: with the
        first-solution setting of the project's large-mission benchmarks
        (`policies.offline.warm.FAST_ROUTING`).
    clairvoyant : bool
        Plan with emerging targets, failures and joining vehicles known from the start, which
        no causal controller knows; without it such a scenario is refused.
    ruin_max : int
        Most captures removed per iteration.
    t_start : float
        Starting annealing temperature as a fraction of a target's mean R_max (> 0).
    polish : str
        ``full``: new best plans get every local pass; ``cheap``: only role exchange and
        adjacent swaps (the start and the final plan always get every pass).
    """

    iterations: int = 1500
    chains: int = 2
    pairing: str = "free"
    fixed_start: bool = False
    warm: bool = True
    warm_routing: str = "full"
    clairvoyant: bool = False
    ruin_max: int = 25
    t_start: float = 0.02
    polish: str = "full"

    def __post_init__(self) -> None:
        if self.pairing not in PAIRINGS:
            raise OptionError(f"{OWNER}: pairing must be 'free' or 'fixed', got {self.pairing!r}")
        if self.polish not in POLISHES:
            raise OptionError(f"{OWNER}: polish must be 'full' or 'cheap', got {self.polish!r}")
        if self.warm_routing not in ROUTINGS:
            raise OptionError(f"{OWNER}: warm_routing must be 'full' or 'fast', "
                              f"got {self.warm_routing!r}")
        if not float(self.t_start) > 0.0:
            raise OptionError(f"{OWNER}: t_start must be > 0")
        for name in ("iterations", "ruin_max"):
            if int(getattr(self, name)) < 1:
                raise OptionError(f"{OWNER}: {name} must be >= 1")
        if int(self.chains) < 1:
            raise OptionError(f"{OWNER}: chains must be >= 1")
        # Typed values from here on, whatever the caller passed.
        for name, kind in (("iterations", int), ("chains", int), ("fixed_start", bool),
                           ("warm", bool), ("clairvoyant", bool), ("ruin_max", int),
                           ("t_start", float)):
            object.__setattr__(self, name, kind(getattr(self, name)))

    def search_config(self) -> SearchConfig:
        """The search's settings.

        Returns
        -------
        SearchConfig
            Work bounds from these options, the rest at their defaults.
        """
        return SearchConfig(iterations=self.iterations, chains=self.chains,
                            ruin_max=self.ruin_max, t_start=self.t_start,
                            polish_full=self.polish == "full")

    def as_info(self) -> dict[str, Any]:
        """The options as a JSON-like dict, reported with the plan.

        Returns
        -------
        dict
            Option name -> value, in field order.
        """
        return asdict(self)

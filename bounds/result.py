"""What every bound method returns: a frozen `BoundResult` and its ``crh-bound/1`` JSON form.

``status`` starts with a code word, optionally followed by ``": "`` and a detail:

- ``ok``: ``bound`` is established (for ``exhaustive`` it is the step model's optimum);
- ``time_limit``: the method stopped at its time limit; whatever it could not finish is null
  (``bound`` when the reward search stopped, ``min_completion_time`` when the time search did);
- ``too_large``: the method refuses the instance up front (e.g. too many targets for exhaustive
  search), so nothing hangs;
- ``failed``: the solver behind a relaxation did not return an optimum;
- ``unsupported``: the mission has a feature the method cannot model (moving targets, for every
  method; targets needing teams of b > 2 vehicles, for the exhaustive search). ``bound`` is
  None: no number is given that might not be a bound. The detail names the feature and the
  targets (``unsupported: moving targets t1 (the step model visits fixed points)``).

Targets that appear after t = 0 are never in the model; when there are any, ``status`` says so
(``ok: excludes emerging targets t7, t8``) and they are listed in ``excluded_targets``. Features
the model relaxes (the bound stays valid but looser: vanishing targets, vehicles that join
later) are named the same way (``ok: ignores disappearances of t3 (a looser bound)``); see
`bounds.model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from bounds.model import StepModel, Visit

FORMAT = "crh-bound/1"


@dataclass(frozen=True, eq=False)
class BoundResult:
    """One bound method's answer on one step model, with its own stats.

    Attributes
    ----------
    method : str
        Registry name of the method.
    model : StepModel
        The model bounded (ids, excluded targets, notes).
    bound : float or None
        Upper bound on the step model's best total reward; None if not established.
    status : str
        See the module docstring.
    elapsed_s : float
        Wall time of the method, seconds (compile/cache-load time of compiled kernels excluded,
        reported in ``info["jit_s"]``).
    evaluations : int
        Work done: complete sequences scored (exhaustive), assignment arcs (assignment), LP
        nonzeros (lp).
    sequence : tuple of Visit
        The best sequence (exhaustive only).
    completion_time_of_best : float or None
        Time of the best sequence's last visit.
    min_completion_time : float or None
        Smallest last-visit time over all sequences (exhaustive only: the paper's "ES time
        lower bound").
    time_lower_bound : float or None
        `bounds.timebound.completion_time_lower_bound`: valid for any N.
    feasible_value : float or None
        Value of a feasible sequence (heuristic, or the exhaustive incumbent): a lower bound on
        the step model's optimum, so ``bound / feasible_value`` says how tight ``bound`` is.
    feasible_completion_time : float or None
        Last-visit time of that feasible sequence.
    info : dict
        Method-specific details, JSON-serialisable.
    """

    method: str
    model: StepModel
    bound: float | None
    status: str
    elapsed_s: float
    evaluations: int
    sequence: tuple[Visit, ...] = ()
    completion_time_of_best: float | None = None
    min_completion_time: float | None = None
    time_lower_bound: float | None = None
    feasible_value: float | None = None
    feasible_completion_time: float | None = None
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when ``bound`` is established (``status`` starts with ``ok``)."""
        return self.status.split(":", 1)[0] == "ok" and self.bound is not None

    @property
    def gap(self) -> float | None:
        """``bound / feasible_value - 1`` (how far the bound may be above the optimum)."""
        if self.bound is None or not self.feasible_value:
            return None
        return self.bound / self.feasible_value - 1.0

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        """The ``crh-bound/1`` document.

        Parameters
        ----------
        timing : bool
            Include wall-clock fields (``elapsed_s`` and ``info`` timings); False gives
            byte-identical reruns.

        Returns
        -------
        dict
            JSON-ready (no NaN or infinity).
        """
        m = self.model
        info = dict(self.info)
        if not timing:
            info = {k: v for k, v in info.items() if not k.endswith("_s")}
        return {
            "format": FORMAT,
            "method": self.method,
            "bound": _num(self.bound),
            "completion_time_of_best": _num(self.completion_time_of_best),
            "min_completion_time": _num(self.min_completion_time),
            "sequence": [v.to_dict(m) for v in self.sequence],
            "elapsed_s": self.elapsed_s if timing else None,
            "status": self.status,
            "evaluations": int(self.evaluations),
            "time_lower_bound": _num(self.time_lower_bound),
            "feasible_value": _num(self.feasible_value),
            "feasible_completion_time": _num(self.feasible_completion_time),
            "gap": _num(self.gap),
            "num_targets": m.num_targets,
            "num_vehicles": m.num_vehicles,
            "start_time": m.start_time,
            "targets": list(m.target_ids),
            "vehicles": list(m.vehicle_ids),
            "excluded_targets": list(m.excluded_targets),
            "notes": list(m.notes),
            "info": info,
        }

    def summary(self) -> str:
        """A few human-readable lines.

        Returns
        -------
        str
            The summary.
        """
        def f(x: float | None) -> str:
            return "-" if x is None else f"{x:.6g}"

        lines = [
            f"{self.method}: bound {f(self.bound)} [{self.status}] in {self.elapsed_s:.3f} s "
            f"({self.evaluations} evaluations)",
            f"  feasible {f(self.feasible_value)} (gap {f(self.gap)}), completion of best "
            f"{f(self.completion_time_of_best)}, min completion {f(self.min_completion_time)}, "
            f"time lower bound {f(self.time_lower_bound)}",
        ]
        for v in self.sequence:
            d = v.to_dict(self.model)
            lines.append(
                f"    {d['target']:>6}: lead {d['lead']}, helper {d['helper']}, t {v.time:.4f}, "
                f"helper at {v.helper_distance:.4f}, p {v.probability:g}, reward {v.reward:.4f}"
            )
        lines.extend(f"  note: {n}" for n in self.model.notes)
        return "\n".join(lines)


def _num(x: float | None) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return float(x)


def with_model_status(status: str, model: StepModel) -> str:
    """Append the model's exclusions to a status (``ok`` -> ``ok: excludes emerging ...``).

    Parameters
    ----------
    status : str
        The method's status.
    model : StepModel
        The model.

    Returns
    -------
    str
        The status naming excluded emerging targets, if any.
    """
    notes = list(model.relaxed)
    if model.excluded_targets:
        notes.insert(0, f"excludes emerging targets {', '.join(model.excluded_targets)}")
    for note in notes:
        status = f"{status}; {note}" if ":" in status else f"{status}: {note}"
    return status


def unsupported_status(model: StepModel, teams: bool = True) -> str | None:
    """The ``unsupported`` status of a method on ``model``, or None if it can bound it.

    Parameters
    ----------
    model : StepModel
        The model.
    teams : bool
        Whether the method bounds targets that need teams of b > 2 vehicles.

    Returns
    -------
    str or None
        ``unsupported: ...`` naming every feature it cannot model, or None.
    """
    reasons = list(model.unsupported)
    if not teams and model.needs_teams:
        assert model.team_sizes is not None
        big = [f"{model.target_ids[j]} (b = {int(b)})" for j, b in enumerate(model.team_sizes)
               if b > 2]
        reasons.append(f"targets needing more than 2 vehicles {', '.join(big)} (this method "
                       f"enumerates pairs; assignment and lp bound teams)")
    if not reasons:
        return None
    return "unsupported: " + "; ".join(reasons)


def early_result(method: str, model: StepModel, started: float) -> BoundResult | None:
    """The result of a relaxation that need not run: a model it cannot bound, or no targets.

    Parameters
    ----------
    method : str
        The method's name.
    model : StepModel
        The model.
    started : float
        ``time.perf_counter()`` when the method started.

    Returns
    -------
    BoundResult or None
        The refusal or the zero bound; None when the method has work to do.
    """
    import time

    refused = unsupported_status(model)
    if refused is not None:
        return BoundResult(method, model, None, refused, time.perf_counter() - started, 0)
    if model.num_targets == 0:
        return BoundResult(method, model, 0.0,
                           with_model_status("ok: no targets present at the start", model),
                           time.perf_counter() - started, 0)
    return None

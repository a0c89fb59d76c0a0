"""`MissionResult`: what a simulated mission produced, self-checking, with JSON output."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crh_opt.errors import CrhError
from crh_opt.fileio import FORMATS, known_format

RESULT_FORMAT = "crh-result/1"


class ResultError(CrhError):
    """A mission result that breaks its invariants, or a ``crh-result/1`` file that is not one."""
# Keys that record wall-clock time; they are the only ones allowed to differ between two runs
# with the same seed, and `to_json(timing=False)` leaves them out.
TIMING_KEYS = frozenset({"elapsed_s", "solve_time_s", "wall_time_s", "pose_s", "pose_time_s"})


@dataclass(frozen=True)
class Capture:
    """One visit: target ``target`` captured at ``time`` by ``lead`` with ``helper`` near.

    ``reward`` is the expected reward R_j(t_c) * p; ``success`` is the drawn outcome (None
    unless the mission was run with sampling). For a target that needs b > 2 vehicles,
    ``team`` lists all b (lead first) and ``helper``/``distance`` are the farthest helper's,
    the one p is computed from.
    """

    target: str
    time: float
    lead: str
    helper: str | None
    distance: float | None
    probability: float
    target_reward: float
    reward: float
    success: bool | None = None
    team: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """Return the capture as the JSON object of ``crh-result/1``.

        ``team`` (lead first, then the helpers by travel time) is set and written only for a
        target that needs more than two vehicles; a pair is (lead, helper).
        """
        out: dict[str, Any] = {
            "target": self.target,
            "time": self.time,
            "lead": self.lead,
            "helper": self.helper,
            "distance": self.distance,
            "probability": self.probability,
            "target_reward": self.target_reward,
            "reward": self.reward,
        }
        if self.success is not None:
            out["success"] = self.success
        if len(self.team) > 2:
            out["team"] = list(self.team)
        return out


@dataclass(frozen=True)
class StepRecord:
    """One control step: the P_k solved at ``time`` (or an idle step) and what was applied.

    ``record`` is the policy's own JSON-like record of the step (`DecisionStats.record`), written
    only when non-empty.
    """

    index: int
    time: float
    trigger: str
    horizon: float | None
    action_horizon: float | None
    applied: float
    headings: tuple[float | None, ...]
    objective: float | None
    evaluations: int
    elapsed_s: float
    status: str
    solver: str | None
    fallback: bool = False
    pose_s: float = 0.0
    record: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Return the step as a JSON object."""
        out = {
            "index": self.index,
            "time": self.time,
            "trigger": self.trigger,
            "horizon": self.horizon,
            "action_horizon": self.action_horizon,
            "applied": self.applied,
            "headings": list(self.headings),
            "objective": self.objective,
            "evaluations": self.evaluations,
            "elapsed_s": self.elapsed_s,
            "pose_s": self.pose_s,
            "status": self.status,
            "solver": self.solver,
            "fallback": self.fallback,
        }
        if self.record:
            out["record"] = self.record
        return out


@dataclass(frozen=True)
class MissionResult:
    """The outcome of one mission.

    Attributes
    ----------
    scenario : str
        Scenario name.
    solver : dict
        Solver name and options.
    formulation : str
        Formulation used.
    seed : int or None
        The seed the run was given.
    sampled : bool
        Whether capture successes were drawn.
    captures : tuple of Capture
        Every visit, in time order.
    end_time : float
        When the mission ended.
    end_reason : str
        ``mission_time``, ``all_targets_visited``, ``no_vehicles``, ``step_limit`` or
        ``interrupted`` (Ctrl-C: the mission so far).
    vehicles : tuple of str
        Vehicle ids (order of the trajectory's position rows).
    targets : tuple of str
        Target ids of the scenario.
    times : tuple of float
        Segment end times of the trajectory (the first is 0).
    positions : tuple
        Per time, per vehicle, ``[x, y]`` or None once the vehicle has failed.
    steps : tuple of StepRecord
        Every control step.
    failures : dict
        Vehicle id -> time it left the mission.
    policy : str
        The policy's name (``crh`` for the CRH controller).
    joins : dict
        Vehicle id -> time it joined, for vehicles that joined under way.
    vanished : dict
        Target id -> time it disappeared unvisited.
    target_tracks : tuple
        Per trajectory time, per target, ``[x, y]`` (only when some target moves; else empty).
    policy_summary : dict
        The policy's own JSON-like summary of the mission (its ``report()``; empty if none).
    """

    scenario: str
    solver: dict[str, Any]
    formulation: str
    seed: int | None
    sampled: bool
    captures: tuple[Capture, ...]
    end_time: float
    end_reason: str
    vehicles: tuple[str, ...]
    targets: tuple[str, ...]
    times: tuple[float, ...]
    positions: tuple[tuple[tuple[float, float] | None, ...], ...]
    steps: tuple[StepRecord, ...]
    failures: dict[str, float] = field(default_factory=dict)
    policy: str = "crh"
    joins: dict[str, float] = field(default_factory=dict)
    vanished: dict[str, float] = field(default_factory=dict)
    target_tracks: tuple[tuple[tuple[float, float], ...], ...] = ()
    policy_summary: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Self-check, kept under ``python -O``: from the simulator a broken result is a bug; from
        # a file (`load_result`) it is bad input, and the message names what is wrong.
        times = [c.time for c in self.captures]
        checks = [
            (times == sorted(times), "captures out of time order"),
            (len({c.target for c in self.captures}) == len(self.captures),
             "a target is captured twice"),
            (all(0.0 <= c.probability <= 1.0 for c in self.captures),
             "a capture probability is outside [0, 1]"),
            (all(math.isfinite(c.reward) for c in self.captures), "a capture reward is not finite"),
            (len(self.times) == len(self.positions),
             "trajectory times and positions differ in length"),
            (all(len(row) == len(self.vehicles) for row in self.positions),
             "a trajectory row does not have one entry per vehicle"),
            (not self.target_tracks or len(self.target_tracks) == len(self.times),
             "target tracks and trajectory times differ in length"),
            (not {c.target for c in self.captures} & set(self.vanished),
             "a target is both captured and vanished"),
        ]
        for ok, message in checks:
            if not ok:
                raise ResultError(f"result {self.scenario}: {message}")

    @property
    def total_reward(self) -> float:
        """Total expected reward: the sum over captures of R_j(t_c) * p."""
        return math.fsum(c.reward for c in self.captures)

    @property
    def realized_reward(self) -> float | None:
        """Sum of R_j(t_c) over successful captures (None unless sampled)."""
        if not self.sampled:
            return None
        return math.fsum(c.target_reward for c in self.captures if c.success)

    @property
    def completion_time(self) -> float | None:
        """Time of the last capture (None if nothing was captured)."""
        return self.captures[-1].time if self.captures else None

    @property
    def all_visited(self) -> bool:
        """True when every target of the scenario was visited."""
        return len(self.captures) == len(self.targets)

    @property
    def solve_time_s(self) -> float:
        """Total wall time spent solving P_k."""
        return math.fsum(s.elapsed_s for s in self.steps)

    @property
    def fallbacks(self) -> int:
        """Steps whose P_k the fallback solver answered because the primary one failed."""
        return sum(1 for s in self.steps if s.fallback)

    @property
    def problems_solved(self) -> int:
        """Number of P_k solved (idle steps excluded)."""
        return sum(1 for s in self.steps if s.horizon is not None)

    def to_dict(self, timing: bool = True) -> dict[str, Any]:
        """Return the ``crh-result/1`` document.

        Parameters
        ----------
        timing : bool
            Include wall-clock fields (``elapsed_s``, ``solve_time_s``); leave them out to get
            output that is byte-identical across runs with the same seed.

        Returns
        -------
        dict
            The JSON document as a dict.
        """
        doc: dict[str, Any] = {
            "format": RESULT_FORMAT,
            "scenario": self.scenario,
            "policy": self.policy,
            "solver": self.solver,
            "formulation": self.formulation,
            "seed": self.seed,
            "total_reward": self.total_reward,
            "realized_reward": self.realized_reward,
            "completion_time": self.completion_time,
            "end_time": self.end_time,
            "end_reason": self.end_reason,
            "all_visited": self.all_visited,
            "targets": list(self.targets),
            "captures": [c.to_dict() for c in self.captures],
            "failures": dict(self.failures),
            "trajectory": {
                "vehicles": list(self.vehicles),
                "times": list(self.times),
                "positions": [
                    [None if p is None else [p[0], p[1]] for p in row] for row in self.positions
                ],
            },
            "stats": {
                "problems_solved": self.problems_solved,
                "steps": len(self.steps),
                "evaluations": sum(s.evaluations for s in self.steps),
                "fallbacks": self.fallbacks,
                "solve_time_s": self.solve_time_s,
                "pose_time_s": sum(s.pose_s for s in self.steps),
            },
            "steps": [s.to_dict() for s in self.steps],
        }
        # Written only when used, so results of scenarios without these features are
        # byte-identical to those of earlier versions.
        if self.joins:
            doc["joins"] = dict(self.joins)
        if self.vanished:
            doc["vanished"] = dict(self.vanished)
        if self.target_tracks:
            doc["trajectory"]["targets"] = [[list(q) for q in row] for row in self.target_tracks]
        if self.policy_summary:
            doc["policy_summary"] = self.policy_summary
        return strip_timing(doc) if not timing else doc

    def to_json(self, timing: bool = True, indent: int | None = 1) -> str:
        """Serialise `to_dict` as JSON (NaN and infinities are never written).

        Parameters
        ----------
        timing : bool
            Include wall-clock fields.
        indent : int or None
            JSON indentation.

        Returns
        -------
        str
            The JSON text.
        """
        return json.dumps(self.to_dict(timing=timing), indent=indent, allow_nan=False) + "\n"

    def summary(self) -> str:
        """A short human-readable report of the mission.

        Returns
        -------
        str
            Several lines: totals, then one line per capture.
        """
        lines = [
            f"scenario {self.scenario}: policy {self.policy}, solver {self.solver['name']}, "
            f"formulation {self.formulation}",
            f"total expected reward {self.total_reward:.4f}"
            + (
                f", realised {self.realized_reward:.4f}" if self.realized_reward is not None else ""
            ),
            f"visits {len(self.captures)}/{len(self.targets)}, expected captures "
            f"{math.fsum(c.probability for c in self.captures):.2f} "
            f"({sum(1 for c in self.captures if c.probability > 0)} with p > 0), completion "
            "time " + ("-" if self.completion_time is None else f"{self.completion_time:.4f}")
            + f", mission ended at {self.end_time:.4f} ({self.end_reason})",
            self._decision_line(),
        ]
        note = self.policy_summary.get("note")
        if isinstance(note, str) and note:
            lines.append(f"policy {self.policy}: {note}")
        for c in self.captures:
            helper = c.helper or "-"
            drawn = "" if c.success is None else ("  success" if c.success else "  failed")
            who = (f"lead {c.lead:>4}  helper {helper:>4}" if len(c.team) <= 2 else
                   f"team {','.join(c.team)} (farthest helper {helper})")
            lines.append(
                f"  t={c.time:9.4f}  {c.target:>6}  {who}  "
                f"p={c.probability:.4f}  R={c.target_reward:9.4f}  E={c.reward:9.4f}{drawn}"
            )
        return "\n".join(lines)

    def _decision_line(self) -> str:
        """How long the policy made the mission wait: posing plus solving (and planning)."""
        decided = [s for s in self.steps if s.status != "idle"]
        pose = math.fsum(s.pose_s for s in decided)
        solve = math.fsum(s.elapsed_s for s in decided)
        what = (f"P_k solved {self.problems_solved}" if self.problems_solved
                else f"{len(decided)} decisions")
        line = f"{what}, decision time {pose + solve:.3f} s"
        if decided:
            line += (f" ({1e3 * (pose + solve) / len(decided):.2f} ms each: posing and "
                     f"planning {pose:.3f} s, solving {solve:.3f} s)")
        if self.fallbacks:
            line += f", {self.fallbacks} solved by the fallback solver after the primary failed"
        return line


def strip_timing(value: Any) -> Any:
    """Recursively drop the wall-clock keys (`TIMING_KEYS`) from a JSON-like value.

    Parameters
    ----------
    value : Any
        A dict, list or scalar.

    Returns
    -------
    Any
        The value without timing fields.
    """
    if isinstance(value, dict):
        return {k: strip_timing(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [strip_timing(v) for v in value]
    return value


def result_from_dict(doc: dict[str, Any], source: str = "result") -> MissionResult:
    """Rebuild a `MissionResult` from its ``crh-result/1`` document (`MissionResult.to_dict`).

    Wall-clock fields left out by ``timing=False`` come back as 0.

    Parameters
    ----------
    doc : dict
        The document.
    source : str
        Where it came from, for messages.

    Returns
    -------
    MissionResult
        The same result that wrote the document.
    """
    if not isinstance(doc, dict) or doc.get("format") != RESULT_FORMAT:
        raise ResultError(f"{source}: format: expected {RESULT_FORMAT!r}")
    try:
        trajectory = doc["trajectory"]
        captures = tuple(
            Capture(target=c["target"], time=float(c["time"]), lead=c["lead"],
                    helper=c["helper"], distance=c["distance"],
                    probability=float(c["probability"]), target_reward=float(c["target_reward"]),
                    reward=float(c["reward"]), success=c.get("success"),
                    team=tuple(c.get("team", ())))
            for c in doc["captures"]
        )
        steps = tuple(
            StepRecord(index=int(s["index"]), time=float(s["time"]), trigger=s["trigger"],
                       horizon=s["horizon"], action_horizon=s["action_horizon"],
                       applied=float(s["applied"]), headings=tuple(s["headings"]),
                       objective=s["objective"], evaluations=int(s["evaluations"]),
                       elapsed_s=float(s.get("elapsed_s", 0.0)),
                       pose_s=float(s.get("pose_s", 0.0)), status=s["status"],
                       solver=s["solver"], fallback=bool(s["fallback"]),
                       record=dict(s.get("record", {})))
            for s in doc["steps"]
        )
        return MissionResult(
            scenario=doc["scenario"],
            solver=dict(doc["solver"]),
            formulation=doc["formulation"],
            seed=doc["seed"],
            sampled=doc.get("realized_reward") is not None,
            captures=captures,
            end_time=float(doc["end_time"]),
            end_reason=doc["end_reason"],
            vehicles=tuple(trajectory["vehicles"]),
            targets=tuple(doc["targets"]),
            times=tuple(float(t) for t in trajectory["times"]),
            positions=tuple(
                tuple(None if p is None else (float(p[0]), float(p[1])) for p in row)
                for row in trajectory["positions"]
            ),
            steps=steps,
            failures={k: float(v) for k, v in doc["failures"].items()},
            policy=doc["policy"],
            joins={k: float(v) for k, v in doc.get("joins", {}).items()},
            vanished={k: float(v) for k, v in doc.get("vanished", {}).items()},
            target_tracks=tuple(tuple((float(q[0]), float(q[1])) for q in row)
                                for row in trajectory.get("targets", ())),
            policy_summary=dict(doc.get("policy_summary", {})),
        )
    except KeyError as exc:
        raise ResultError(f"{source}: missing field {exc.args[0]!r}") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise ResultError(f"{source}: malformed field: {exc}") from None


def load_result(path: str | Path) -> MissionResult:
    """Read a ``crh-result/1`` JSON file back into a `MissionResult`.

    Parameters
    ----------
    path : str or Path
        The file ``crh-opt simulate --json --out`` (or `MissionResult.to_json`) wrote.

    Returns
    -------
    MissionResult
        The result; ``result.to_json()`` reproduces the file when it was written with timing.
    """
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    other = known_format(text)
    if other is not None and other != RESULT_FORMAT:
        raise ResultError(f"{p}: this is {FORMATS[other]}, not a mission result "
                          f"({RESULT_FORMAT})")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultError(f"{p}: not JSON: {exc.msg} (line {exc.lineno})") from None
    return result_from_dict(doc, str(p))

"""The distributed CRH policy (issue 27): centralised equivalence, radio, knowledge, errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from crh_opt.api import make_policy, simulate
from crh_opt.errors import OptionError
from crh_opt.model import Scenario, parse
from crh_opt.render.animation import animation_frames
from crh_opt.render.plotting import LINKS_GID, trajectory_figure
from crh_opt.sim import run_mission
from crh_opt.sim.result import result_from_dict
from policies.distributed import DistributedPolicy


def _mission(vehicles: list[dict[str, Any]], n: int = 5, seed: int = 3,
             mission_time: float = 150.0) -> Scenario:
    rng = np.random.default_rng(seed)
    vs = [{"id": f"v{i + 1}", "speed": 1.0, **v} for i, v in enumerate(vehicles)]
    ts = [{"id": f"t{j + 1}", "position": [float(x) for x in rng.uniform(0, 20, 2)],
           "reward": 50.0, "deadline": float(rng.uniform(20, 50)), "alpha": 0.5, "beta": 0.1,
           "size": 0.1} for j in range(n)]
    return parse({"format": "crh-scenario/1", "name": "dist", "mission_time": mission_time,
                  "vehicles": vs, "targets": ts,
                  "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0}})


def _spread(m: int, seed: int = 1) -> list[dict[str, Any]]:
    rng = np.random.default_rng(seed)
    return [{"position": [float(x) for x in rng.uniform(0, 20, 2)]} for _ in range(m)]


def _captures(result: Any) -> list[tuple[str, float, float]]:
    return [(c.target, c.time, c.reward) for c in result.captures]


@pytest.mark.parametrize("formulation", ["paper", "consistent", "team"])
def test_full_communication_reproduces_the_centralised_controller(formulation: str) -> None:
    sc = _mission(_spread(3), n=5)
    central = simulate(sc, formulation=formulation)
    dist = simulate(sc, policy=f"distributed:formulation={formulation}")
    assert _captures(dist) == _captures(central)
    assert [s.headings for s in dist.steps] == [s.headings for s in central.steps]
    assert dist.policy_summary["messages"]["v1"]["copies"] > 0


def _run(sc: Scenario, spec: str, seed: int = 0) -> tuple[Any, DistributedPolicy]:
    policy = make_policy(sc, spec, np.random.default_rng(seed))
    assert isinstance(policy, DistributedPolicy)
    return run_mission(sc, policy), policy


def test_no_communication_every_vehicle_acts_alone_and_the_mission_ends() -> None:
    sc = _mission(_spread(3), n=4)
    result, policy = _run(sc, "distributed:r_c=0")
    assert result.end_reason in {"mission_time", "all_targets_visited"}
    assert all(not k.heard for k in policy.knowledge)
    assert all(c["copies"] == 0 and c["received"] == 0
               for c in result.policy_summary["messages"].values())
    assert "isolated" in result.policy_summary["note"]
    assert "isolated" in result.summary()
    # Alone with p_min = 0 a vehicle can earn nothing: it heads for the targets' centroid.
    centroid = np.array(sc.target_positions_at(0.0)).mean(axis=0)
    for i, (x, y) in enumerate(sc.vehicle_positions):
        want = math.atan2(centroid[1] - y, centroid[0] - x)
        assert math.isclose(math.cos(result.steps[0].headings[i] - want), 1.0, abs_tol=1e-9)


def test_losses_and_delays_are_deterministic_and_drawn_from_the_seed() -> None:
    sc = _mission(_spread(3), n=4)
    spec = "distributed:q=0.3,tau=0.7,formulation=paper"
    a = simulate(sc, policy=spec, seed=5).to_json(timing=False)
    b = simulate(sc, policy=spec, seed=5).to_json(timing=False)
    c = simulate(sc, policy=spec, seed=6).to_json(timing=False)
    assert a == b
    lost = [json.loads(x)["policy_summary"]["messages"] for x in (a, c)]
    assert lost[0] != lost[1]


def test_message_counts_are_consistent() -> None:
    sc = _mission(_spread(4), n=5)
    result, _ = _run(sc, "distributed:q=0.25,tau=0.5,r_c=12,formulation=paper")
    per = result.policy_summary["messages"]
    for c in per.values():
        assert c["delivered"] + c["lost"] + c["in_flight"] == c["copies"]
    assert sum(c["received"] for c in per.values()) == sum(c["delivered"] for c in per.values())
    for key in ("sent", "copies", "delivered", "lost"):
        assert sum(s.record[key] for s in result.steps) == sum(c[key] for c in per.values())
    assert sum(c["lost"] for c in per.values()) > 0
    assert sum(c["delivered"] for c in per.values()) > 0


def test_a_failed_vehicle_falls_silent() -> None:
    vs = _spread(3)
    vs[1]["fails_at"] = 6.0
    sc = _mission(vs, n=5)
    result, policy = _run(sc, "distributed:formulation=paper")
    assert result.failures == {"v2": 6.0}
    before = [s for s in result.steps if s.time < 6.0]
    after = [s for s in result.steps if s.time >= 6.0]
    assert after and any("v2" in pair for s in before for pair in s.record["links"])
    assert not any("v2" in pair for s in after for pair in s.record["links"])
    # Its hello, then one broadcast per round while it was in the mission; none after.
    assert policy.radio.counts[1].sent == len(before) + 1


def test_a_joining_vehicle_is_heard_and_hears() -> None:
    vs = _spread(3)
    vs[2]["appears_at"] = 4.0
    sc = _mission(vs, n=6, mission_time=200.0)
    result, policy = _run(sc, "distributed:formulation=paper")
    assert result.joins == {"v3": 4.0}
    early = [s for s in result.steps if s.time < 4.0]
    late = [s for s in result.steps if s.time >= 4.0]
    assert early and not any("v3" in pair for s in early for pair in s.record["links"])
    assert any("v3" in pair for s in late for pair in s.record["links"])
    assert 2 in policy.knowledge[0].heard and 0 in policy.knowledge[2].heard
    assert result.policy_summary["messages"]["v3"]["received"] > 0


def test_sensing_radius_makes_sensing_an_event() -> None:
    sc = _mission(_spread(2), n=5)
    result, policy = _run(sc, "distributed:r_s=3,formulation=paper")
    # Knowledge grows only by sensing or hearing: at the start each vehicle knows the targets
    # within 3 of either vehicle (they hear each other at once), no more.
    first = np.array(sc.target_positions_at(0.0))
    near = {j for j, y in enumerate(first)
            if min(np.hypot(*(y - np.array(p))) for p in sc.vehicle_positions) <= 3.0}
    assert len(near) < 5
    # Every capture is of a target the capturing vehicle knew of (no capture is hidden from it).
    known = set().union(*(k.known | k.removed for k in policy.knowledge))
    assert {sc.target_ids.index(c.target) for c in result.captures} <= known
    assert result.end_reason in {"mission_time", "all_targets_visited"}


def test_records_round_trip_and_are_drawn() -> None:
    sc = _mission(_spread(3), n=4)
    result = simulate(sc, policy="distributed:r_c=15,formulation=paper")
    again = result_from_dict(json.loads(result.to_json()))
    assert again.to_json() == result.to_json()
    fig = trajectory_figure(sc, result)
    assert any(c.get_gid() == LINKS_GID for c in fig.axes[0].collections)
    _, draw, times = animation_frames(sc, result, frames=5)
    drawn = [a for k in range(len(times)) for a in draw(k) if a.get_gid() == LINKS_GID]
    assert drawn and len(drawn[0].get_segments()) > 0
    plain = simulate(sc, formulation="paper")
    assert "policy_summary" not in plain.to_dict() and "record" not in plain.to_json()
    assert not any(c.get_gid() == LINKS_GID
                   for c in trajectory_figure(sc, plain).axes[0].collections)


@pytest.mark.parametrize(("spec", "field"), [
    ("distributed:r_c=-1", "r_c"), ("distributed:r_s=-0.5", "r_s"), ("distributed:q=1.5", "q"),
    ("distributed:q=-0.1", "q"), ("distributed:tau=1000", "tau"),
    ("distributed:formulation=nope", "formulation"),
])
def test_bad_parameters_name_the_field(spec: str, field: str) -> None:
    sc = _mission(_spread(2), n=2)
    with pytest.raises(OptionError) as info:
        make_policy(sc, spec, np.random.default_rng(0))
    text = str(info.value)
    assert "\n" not in text and field in text and text.startswith("policy distributed")


def test_bad_parameter_on_the_command_line_is_one_line(tmp_path: Any) -> None:
    sc = _mission(_spread(2), n=2)
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"format": "crh-scenario/1", "name": "m", "mission_time": 50.0,
                                "vehicles": [{"id": v, "position": list(p)} for v, p in
                                             zip(sc.vehicle_ids, sc.vehicle_positions,
                                                 strict=True)],
                                "targets": [{"id": "t1", "position": [1.0, 1.0],
                                             "reward": 10.0, "deadline": 10.0}]}))
    proc = subprocess.run([sys.executable, "-m", "crh_opt", "simulate", str(path), "--policy",
                           "distributed:q=2"], capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "q must be in [0, 1]" in proc.stderr

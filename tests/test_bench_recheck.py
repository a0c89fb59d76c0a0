"""`benchmarks.bench_certified --recheck`: stored simulations checked against a recomputed bound.

The recheck is how a non-default certified-bound setting is tried against thousands of missions
without simulating them again, so it must flag a reward above the recomputed bound.
"""

from __future__ import annotations

import json
from pathlib import Path

from benchmarks import bench_certified
from crh_opt.workflow.bounding import compute_bound
from crh_opt.workflow.families import FAMILIES

FINE = "helper_levels=0.9/0.6/0.3/0.1/0.03,ng_size=4"


def _rows(tmp_path: Path, reward_factor: float) -> tuple[Path, float]:
    """One stored m2n1 row whose single reward is ``reward_factor`` times the fine bound."""
    sc = FAMILIES["m2n1"].generate(0)
    fine = compute_bound(sc, "certified", {"helper_levels": "0.9/0.6/0.3/0.1/0.03",
                                           "ng_size": 4}).bound
    default = compute_bound(sc, "certified").bound
    assert fine is not None and default is not None
    row = {"family": "m2n1", "seed": 0, "bound": default, "status": "ok", "bound_s": 0.0,
           "runs": [{"policy": "crh", "formulation": "team", "solver": None,
                     "reward": fine * reward_factor}]}
    path = tmp_path / "certified_rows.jsonl"
    path.write_text(json.dumps(row) + "\n")
    return path, fine


def test_recheck_passes_a_reward_below_the_bound(tmp_path: Path) -> None:
    """A reward just below the recomputed bound: exit 0, no violation, bound recorded."""
    rows, fine = _rows(tmp_path, 0.999)
    out = str(tmp_path / "recheck")
    assert bench_certified.recheck(rows, FINE, 1, out) == 0
    doc = json.loads(Path(out + ".json").read_text())
    assert doc["violations"] == 0
    assert doc["options"] == FINE
    assert abs(doc["bound_over_default_median"] - fine / json.loads(
        rows.read_text())["bound"]) < 1e-12


def test_recheck_flags_a_reward_above_the_bound(tmp_path: Path) -> None:
    """A reward 1 % above the recomputed bound is a violation and a non-zero exit."""
    rows, _ = _rows(tmp_path, 1.01)
    out = str(tmp_path / "recheck")
    assert bench_certified.recheck(rows, FINE, 1, out) == 1
    assert json.loads(Path(out + ".json").read_text())["violations"] == 1

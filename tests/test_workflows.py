"""The GitHub workflows (.github/workflows): valid against the vendored workflow schema, checked
without the network, and publishing exactly the files benchmarks/ci_suite.py writes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import ROOT

from benchmarks import ci_suite

WORKFLOWS = ROOT / ".github" / "workflows"
CI = WORKFLOWS / "ci.yml"
BENCH = WORKFLOWS / "benchmarks.yml"
BENCHMARK_ACTION = "benchmark-action/github-action-benchmark@v1"

# check-jsonschema run with the network cut off inside its process: every socket connection and
# name lookup raises, so the check passes only if it uses the schema vendored in the package.
OFFLINE = """\
import socket, sys
def refuse(*args, **kwargs):
    raise OSError("network disabled by tests/test_workflows.py")
socket.socket.connect = refuse
socket.socket.connect_ex = refuse
socket.create_connection = refuse
socket.getaddrinfo = refuse
from check_jsonschema import main
sys.argv = ["check-jsonschema", *sys.argv[1:]]
main()
"""


def check_jsonschema(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """Run check-jsonschema offline, with an empty cache directory."""
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "XDG_CACHE_HOME": str(tmp_path)}
    return subprocess.run([sys.executable, "-c", OFFLINE, *args], capture_output=True,
                          text=True, timeout=120, check=False, env=env, cwd=ROOT)


def load(path: Path) -> dict[str, Any]:
    """A workflow file parsed with PyYAML (whose YAML 1.1 reads the ``on`` key as True)."""
    doc: dict[str, Any] = yaml.safe_load(path.read_text())
    if True in doc:
        doc["on"] = doc.pop(True)
    return doc


def steps(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """Every step of every job."""
    return [s for job in doc["jobs"].values() for s in job.get("steps", [])]


def test_workflows_validate_offline(tmp_path: Path) -> None:
    """Both workflows satisfy the vendored GitHub workflow schema, with no network access."""
    files = sorted(WORKFLOWS.glob("*.yml"))
    assert {CI, BENCH} <= set(files)
    proc = check_jsonschema(tmp_path, "--builtin-schema", "vendor.github-workflows",
                            *map(str, files))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "ok -- validation done" in proc.stdout


def test_offline_check_catches_errors_and_has_no_network(tmp_path: Path) -> None:
    """The same check refuses a broken workflow (so it is not vacuous), and a remote schema
    fails to load under it (so the network really is cut off)."""
    broken = tmp_path / "broken.yml"
    broken.write_text(BENCH.read_text().replace("runs-on: ubuntu-latest", "runs_on: ubuntu"))
    proc = check_jsonschema(tmp_path, "--builtin-schema", "vendor.github-workflows", str(broken))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "runs-on" in proc.stdout + proc.stderr
    proc = check_jsonschema(tmp_path, "--schemafile",
                            "https://json.schemastore.org/github-workflow.json", str(CI))
    assert proc.returncode != 0
    assert "network disabled" in proc.stdout + proc.stderr


def test_ci_workflow_runs_ci_run_on_python_311() -> None:
    """ci.yml runs .ci/run on ubuntu with Python 3.11."""
    doc = load(CI)
    assert doc["on"]["push"]["branches"] == ["main"]
    (job,) = doc["jobs"].values()
    assert job["runs-on"].startswith("ubuntu")
    pythons = [s["with"]["python-version"] for s in steps(doc)
               if s.get("uses", "").startswith("actions/setup-python")]
    assert pythons == ["3.11"]
    assert any(".ci/run" in s.get("run", "") for s in steps(doc))


def test_benchmark_workflow_publishes_the_suite_files() -> None:
    """benchmarks.yml runs the suite and publishes exactly its two files: the quality file as
    customBiggerIsBetter and the times file as customSmallerIsBetter, alerting, commenting and
    failing on a regression, and pushing to gh-pages only on a push to main."""
    doc = load(BENCH)
    assert any(s.get("run", "").strip() == "python -m benchmarks.ci_suite" for s in steps(doc))
    publish = [s["with"] for s in steps(doc) if s.get("uses") == BENCHMARK_ACTION]
    written = {ci_suite.QUALITY_FILE.relative_to(ROOT).as_posix(): "customBiggerIsBetter",
               ci_suite.TIMES_FILE.relative_to(ROOT).as_posix(): "customSmallerIsBetter"}
    assert {p["output-file-path"]: p["tool"] for p in publish} == written
    assert len(publish) == len(written) and len({p["name"] for p in publish}) == len(publish)
    for p in publish:
        assert p["alert-threshold"].endswith("%") and float(p["alert-threshold"][:-1]) > 100
        assert p["comment-on-alert"] is True and p["fail-on-alert"] is True
        push = p["auto-push"].replace(" ", "")
        assert "github.event_name=='push'" in push and "github.ref=='refs/heads/main'" in push


def test_suite_writes_its_named_files_and_gates_by_the_baselines_limits(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """ci_suite.main writes the two published files (the paths benchmarks.yml publishes) and
    gates on the limits stored in the baseline: a figure 0.05 below passes under a stored
    tolerance of 0.1 and fails under 0.02; a time ratio 1.8x its baseline fails under a stored
    limit of 1.5 and passes under 2.0."""
    quality = {"case mean": 0.95}
    times = {"reference": 0.1, "mission total": 1.0}  # ratio 10 (gated: >= MIN_GATED)
    monkeypatch.setattr(ci_suite, "run", lambda repeats: (dict(quality), dict(times)))
    for name in ("QUALITY_FILE", "TIMES_FILE", "BASELINE"):
        monkeypatch.setattr(ci_suite, name, tmp_path / f"{name}.json")

    def gate(tolerance: float, time_limit: float, ratio: float) -> int:
        (tmp_path / "BASELINE.json").write_text(json.dumps(
            {"figures": {"case mean": 1.0}, "tolerance": tolerance, "time_limit": time_limit,
             "time_ratios": {"mission total": 10.0 / ratio}}))
        return ci_suite.main([])

    assert gate(0.1, 2.0, 1.8) == 0
    written = json.loads((tmp_path / "QUALITY_FILE.json").read_text())
    assert written == [{"name": "case mean", "unit": "ratio", "value": 0.95}]
    timed = {r["name"]: r["value"] for r in json.loads((tmp_path / "TIMES_FILE.json").read_text())}
    assert timed["time/reference mission total"] == 10.0
    assert gate(0.02, 2.0, 1.8) == 1  # quality 0.05 below, tolerance 0.02
    assert gate(0.1, 1.5, 1.8) == 1  # time ratio 1.8x, limit 1.5x
    capsys.readouterr()

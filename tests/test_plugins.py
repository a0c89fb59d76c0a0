"""Plugins: the core finds solvers, formulations, bounds and policies by entry point, including
a third-party package's (`tests/plugin_example`), and loads a `crh-result/1` file back."""

from __future__ import annotations

import sys
import tomllib
from collections.abc import Iterator
from pathlib import Path

import pytest

import crh_opt
from crh_opt.cli import main
from crh_opt.crh import FORMULATIONS, SOLVERS
from crh_opt.errors import OptionError
from crh_opt.plugins import Registry
from crh_opt.sim import POLICIES
from crh_opt.workflow.bounding import BOUNDS, compute_bound

EXAMPLE = Path(__file__).parent / "plugin_example"
FIG4 = str(Path(__file__).parents[1] / "scenarios" / "paper_fig4.json")
REGISTRIES = (SOLVERS, FORMULATIONS, BOUNDS, POLICIES)


def _install_metadata(root: Path) -> None:
    """Write the example's dist-info (what pip would) from its pyproject's entry points."""
    project = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())["project"]
    info = root / "crh_example_plugin-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    lines = []
    for group, entries in project["entry-points"].items():
        lines.append(f"[{group}]")
        lines += [f"{name} = {target}" for name, target in entries.items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")


@pytest.fixture
def example_plugin(tmp_path: Path) -> Iterator[None]:
    """The example plugin installed for one test, then removed again."""
    _install_metadata(tmp_path)
    sys.path[:0] = [str(tmp_path), str(EXAMPLE)]
    for reg in REGISTRIES:
        reg.refresh()
    try:
        yield
    finally:
        sys.path.remove(str(tmp_path))
        sys.path.remove(str(EXAMPLE))
        sys.modules.pop("crh_example_plugin", None)
        for reg in REGISTRIES:
            reg.refresh()


def test_builtins_are_registered_in_their_order() -> None:
    """The built-in entries come from crh-opt's own entry points, in the documented order."""
    assert list(SOLVERS)[:4] == ["grid", "ipopt", "multistart", "scipy-de"]
    assert list(BOUNDS)[:3] == ["exhaustive", "assignment", "lp"]
    assert "assignment" in POLICIES and "recommended" in FORMULATIONS
    assert FORMULATIONS["paper"].name == "paper"


def test_unknown_names_get_one_message_listing_the_choices() -> None:
    """Every registry's lookup error names the kind, the name and the choices."""
    for reg, kind in ((SOLVERS, "solver"), (BOUNDS, "bound method"), (POLICIES, "policy"),
                      (FORMULATIONS, "formulation")):
        with pytest.raises(OptionError, match=rf"unknown {kind} 'nope' \(choose from .+\)"):
            reg.lookup("nope")


def test_an_empty_group_says_nothing_is_installed() -> None:
    """A group with no entry points (crh-opt not installed) says so instead of listing nothing."""
    with pytest.raises(OptionError, match="none installed"):
        Registry("widget", "crh_opt.no_such_group").lookup("x")


def test_a_broken_plugin_is_reported_as_broken(tmp_path: Path) -> None:
    """An entry point whose module does not import is named, not reported as unknown."""
    info = tmp_path / "broken-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[crh_opt.test_broken]\nbad = no_such_module:X\n")
    sys.path.insert(0, str(tmp_path))
    try:
        with pytest.raises(OptionError, match=r"'bad'.*failed to load.*ModuleNotFoundError"):
            Registry("widget", "crh_opt.test_broken").lookup("bad")
    finally:
        sys.path.remove(str(tmp_path))


@pytest.mark.usefixtures("example_plugin")
def test_a_third_party_package_adds_each_kind(capsys: pytest.CaptureFixture[str]) -> None:
    """With the example installed, its solver, formulation, bound and policy are usable by name
    from Python and listed by ``crh-opt list``; nothing in crh-opt names them."""
    r = crh_opt.simulate(FIG4, solver="toward", formulation="half-step")
    assert r.solver["name"] == "toward" and r.formulation == "half-step"
    assert r.total_reward > 0 and all(s.solver == "toward" for s in r.steps if s.solver)
    sc = crh_opt.load_scenario(FIG4)
    b = compute_bound(sc, "total-reward")
    assert b.bound == pytest.approx(sum(t.reward for t in sc.targets))
    assert r.total_reward <= b.bound
    p = crh_opt.simulate(FIG4, policy="nearest:step=0.5")
    assert p.policy == "nearest" and p.captures
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("toward", "half-step", "total-reward", "nearest"):
        assert name in out


def test_plugins_are_gone_when_uninstalled() -> None:
    """Without the example's metadata its names are unknown again (the fixture cleaned up)."""
    assert "toward" not in SOLVERS and "nearest" not in POLICIES


def test_result_files_round_trip(tmp_path: Path) -> None:
    """`load_result` rebuilds the same `MissionResult` from its JSON, with and without timing,
    for the CRH controller and a baseline policy."""
    for kwargs in ({"sample": True, "seed": 3}, {"policy": "assignment"}):
        r = crh_opt.simulate(FIG4, **kwargs)  # type: ignore[arg-type]
        path = tmp_path / "r.json"
        path.write_text(r.to_json())
        assert crh_opt.load_result(path) == r
        path.write_text(r.to_json(timing=False))
        assert crh_opt.load_result(path).to_json(timing=False) == r.to_json(timing=False)


def test_bad_result_files_get_a_named_error(tmp_path: Path) -> None:
    """A result file that is not JSON, lacks a field, or breaks an invariant raises
    `ResultError` naming the file and the problem (never an assert, so ``-O`` keeps it)."""
    r = crh_opt.simulate(FIG4)
    path = tmp_path / "r.json"
    path.write_text("{")
    with pytest.raises(crh_opt.ResultError, match="not JSON"):
        crh_opt.load_result(path)
    doc = r.to_dict()
    del doc["captures"]
    path.write_text(__import__("json").dumps(doc))
    with pytest.raises(crh_opt.ResultError, match="missing field 'captures'"):
        crh_opt.load_result(path)
    doc = r.to_dict()
    doc["captures"] = doc["captures"][::-1]
    path.write_text(__import__("json").dumps(doc))
    with pytest.raises(crh_opt.ResultError, match="out of time order"):
        crh_opt.load_result(path)

"""The sandwich closed from both sides, and where what is left comes from, per family.

Command: ``python -m benchmarks.bench_gap [--out PREFIX]`` (default ``reports/gap``).

It reads the per-mission rows the other benchmarks store and recomputes nothing but the
step model's exhaustive optimum at M = 2 (seconds):

- ``reports/exact_rows.jsonl`` (`benchmarks.bench_exact`, the ``exact`` bound: the simulator's
  optimum, an upper bound ``upper`` valid for every controller and a flown incumbent
  ``simulated``; proven to a gap <= 0.1 % on m2n4 and m2n8, node-limited at m3n8/m4n8);
- ``reports/certified_rows.jsonl`` (`benchmarks.bench_certified`: the certified bound per
  mission at M = 2);
- ``reports/sandwich.json`` (`benchmarks.bench_sandwich`: certified bound, team formulation and
  routing rewards at m4n16, m10n50, m50n200);
- ``reports/offline.json`` (`benchmarks.bench_offline`: the offline planner with free and with
  fixed pairing, flown in the simulator).

Per mission the *upper* value is the least valid bound that holds for every controller
(certified, and exact where it ran), the *best-known* value the largest simulated feasible
reward (team formulation, routing, offline free and fixed, exact incumbent). Both sides are
simulator values, so ``upper / best-known`` is the most any of them can be off the optimum.
The issue's targets are <= 1.03 (m2n4, m2n8), <= 1.15 (m4n16), <= 1.25 (m10n50) and <= 1.30
(m50n200), medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from benchmarks import common

ROOT = common.ROOT
TARGETS = {"m2n4": 1.03, "m2n8": 1.03, "m4n16": 1.15, "m10n50": 1.25, "m50n200": 1.30}
ORDER = ("m2n4", "m2n8", "m3n8", "m4n8", "m4n16", "m10n50", "m50n200",
         "m4n16-emerging-failures", "m10n50-emerging-failures")


def _jsonl(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _json(path: Path, key: str) -> list[dict[str, Any]]:
    return list(json.loads(path.read_text())[key]) if path.exists() else []


class Missions:
    """Per (family, seed): every stored upper bound and feasible reward."""

    def __init__(self) -> None:
        self.upper: dict[tuple[str, int], dict[str, float]] = {}
        self.feasible: dict[tuple[str, int], dict[str, float]] = {}

    def add(self, family: str, seed: int, upper: dict[str, Any],
            feasible: dict[str, Any]) -> None:
        """Record the finite values of one source for one mission."""
        key = (family, int(seed))
        self.upper.setdefault(key, {}).update(
            {k: float(v) for k, v in upper.items() if v is not None})
        self.feasible.setdefault(key, {}).update(
            {k: float(v) for k, v in feasible.items() if v is not None})

    def keys(self, family: str) -> list[tuple[str, int]]:
        """The family's missions that have both an upper and a feasible value."""
        return sorted(k for k in self.upper if k[0] == family and self.upper[k]
                      and self.feasible.get(k))


def load(root: Path) -> Missions:
    """Every stored source, per mission."""
    m = Missions()
    for r in _jsonl(root / "reports" / "exact_rows.jsonl"):
        m.add(r["family"], r["seed"], {"exact": r.get("upper")},
              {"exact": r.get("simulated"), "team": r.get("team")})
    certified = {(r["family"], int(r["seed"])): r for r in
                 _jsonl(root / "reports" / "certified_rows.jsonl")}
    for key in list(m.upper):
        if key in certified and certified[key].get("bound") is not None:
            m.add(*key, {"certified": certified[key]["bound"]}, {})
    for r in _json(root / "reports" / "sandwich.json", "rows"):
        m.add(r["family"], r["seed"], {"certified": r.get("certified")},
              {"team": r.get("team"), "routing": r.get("routing"),
               "routing_searched": r.get("routing_searched")})
    for r in _json(root / "reports" / "offline.json", "rows"):
        m.add(r["family"], r["seed"], {},
              {"team": r.get("team"), "routing": r.get("routing"),
               "offline_free": (r.get("free") or {}).get("simulated"),
               "offline_fixed": (r.get("fixed") or {}).get("simulated")})
    return m


def _median(xs: Iterable[float]) -> float | None:
    xs = list(xs)
    return statistics.median(xs) if xs else None


def sandwich_rows(m: Missions) -> list[dict[str, Any]]:
    """Per family: median upper / best-known, against the target."""
    out = []
    for family in ORDER:
        keys = m.keys(family)
        if not keys:
            continue
        ratios = [min(m.upper[k].values()) / max(m.feasible[k].values()) for k in keys]
        # Every simulated reward of every source against every bound: a bound is one only if
        # none lies above it.
        above = sum(1 for k in keys for u in m.upper[k].values() for f in m.feasible[k].values()
                    if f > u * (1 + 1e-9))
        sources = sorted({s for k in keys for s in m.upper[k]})
        target = TARGETS.get(family)
        med = _median(ratios)
        out.append({"family": family, "missions": len(keys), "median": med, "max": max(ratios),
                    "above_a_bound": above,
                    "upper_from": sources, "target": target,
                    "met": None if target is None or med is None else med <= target})
    return out


def _ratio(m: Missions, family: str, num: tuple[str, str], den: tuple[str, str]) -> float | None:
    """Median over the family's missions of num / den, each ``(side, source)``."""
    values = []
    for k in sorted(set(m.upper) | set(m.feasible)):
        if k[0] != family:
            continue
        a = (m.upper if num[0] == "upper" else m.feasible).get(k, {}).get(num[1])
        b = (m.upper if den[0] == "upper" else m.feasible).get(k, {}).get(den[1])
        if a is not None and b:
            values.append(a / b)
    return _median(values)


def _best_known_over(m: Missions, family: str, source: str) -> float | None:
    return _median(max(v.values()) / v[source]
                   for k, v in sorted(m.feasible.items()) if k[0] == family and v.get(source))


def step_model_ratio(family: str, root: Path, m: Missions) -> float | None:
    """Median exact simulator optimum / step-model exhaustive optimum (continuous g, M = 2)."""
    from crh_opt.workflow.bounding import compute_bound
    from crh_opt.workflow.families import get_family

    values = []
    for fam, seed in m.keys(family):
        exact = m.upper[(fam, seed)].get("exact")
        if exact is None:
            continue
        es = compute_bound(get_family(fam).generate(seed), "exhaustive").bound
        if es:
            values.append(m.feasible[(fam, seed)]["exact"] / es)
    return _median(values)


def gap_rows(m: Missions, root: Path) -> list[dict[str, Any]]:
    """Per family, the measured parts of what is left between the bound and the controller."""
    out = []
    for family in ORDER:
        if not any(k[0] == family for k in m.feasible):
            continue
        out.append({
            "family": family,
            "exact_over_step_model": (step_model_ratio(family, root, m)
                                      if family in ("m2n4", "m2n8") else None),
            "certified_over_exact": _ratio(m, family, ("upper", "certified"),
                                           ("upper", "exact")),
            "best_known_over_team": _best_known_over(m, family, "team"),
            "exact_over_offline": _ratio(m, family, ("feasible", "exact"),
                                         ("feasible", "offline_free")),
            "free_over_fixed": _ratio(m, family, ("feasible", "offline_free"),
                                      ("feasible", "offline_fixed")),
            "upper_over_best_known": _median(
                min(m.upper[k].values()) / max(m.feasible[k].values())
                for k in m.keys(family)),
        })
    return out


def _fmt(x: Any) -> str:
    return "-" if x is None else f"{x:.3f}" if isinstance(x, float) else str(x)


def markdown(sandwich: list[dict[str, Any]], gaps: list[dict[str, Any]], command: str) -> str:
    """The report."""
    lines = ["# The sandwich, closed from both sides", "", f"Command: `{command}`", "",
             "Upper: the least bound valid for every controller (certified; exact where it ran). "
             "Best-known: the largest simulated reward (team, routing, offline free and fixed, "
             "exact incumbent). Medians over the stored missions.", "",
             "| family | missions | upper / best-known | max | upper from | target | met | "
             "rewards above a bound |",
             "|---|---|---|---|---|---|---|---|"]
    for r in sandwich:
        met = "-" if r["met"] is None else "yes" if r["met"] else "NO"
        lines.append(f"| {r['family']} | {r['missions']} | {_fmt(r['median'])} | "
                     f"{_fmt(r['max'])} | {', '.join(r['upper_from'])} | "
                     f"{_fmt(r['target'])} | {met} | {r['above_a_bound']} |")
    lines += ["", "## Where what is left comes from", "",
              "| family | exact / step-model optimum | certified / exact | best-known / team "
              "| exact / offline | free / fixed pairing | upper / best-known |",
              "|---|---|---|---|---|---|---|"]
    for g in gaps:
        lines.append(f"| {g['family']} | {_fmt(g['exact_over_step_model'])} | "
                     f"{_fmt(g['certified_over_exact'])} | {_fmt(g['best_known_over_team'])} | "
                     f"{_fmt(g['exact_over_offline'])} | {_fmt(g['free_over_fixed'])} | "
                     f"{_fmt(g['upper_over_best_known'])} |")
    lines += ["", "- *exact / step-model optimum*: the simulator's proven optimum over the step "
              "model's (continuous g still pays beyond d*, the helper need not fly straight): "
              "what the step model, and Table I's exhaustive bound, leave out.",
              "- *certified / exact*: the certified relaxation's own slack where the optimum is "
              "proven. It lumps disk entry against the centre, helper timing "
              "(synchronisation) and integrality; these are not measured apart.",
              "- *best-known / team*: online against the best offline plan (the team "
              "formulation's shortfall).",
              "- *exact / offline*: how far the offline planner is from the proven optimum.",
              "- *free / fixed pairing*: what re-pairing from capture to capture is worth "
              "(offline planner both ways).", ""]
    return "\n".join(lines) + "\n"


def configure(parser: argparse.ArgumentParser) -> None:
    """No options beyond ``--out``."""


def run(args: argparse.Namespace, command: str) -> common.Report:
    """Build the tables from the stored rows."""
    m = load(ROOT)
    sandwich = sandwich_rows(m)
    gaps = gap_rows(m, ROOT)
    for r in sandwich:
        print(f"{r['family']:<28} upper / best-known median {_fmt(r['median'])} "
              f"(target {_fmt(r['target'])}, {r['missions']} missions, "
              f"{r['above_a_bound']} rewards above a bound)")
    for g in gaps:
        print(f"{g['family']:<28} " + ", ".join(f"{k} {_fmt(v)}" for k, v in g.items()
                                               if k != "family"))
    md = markdown(sandwich, gaps, command)
    broken = sum(r["above_a_bound"] for r in sandwich)
    return common.Report({"sandwich": sandwich, "gaps": gaps}, md, status=1 if broken else 0)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (`benchmarks.common.main`)."""
    return common.main("gap", __doc__ or "", configure, run, argv)


if __name__ == "__main__":
    raise SystemExit(main())

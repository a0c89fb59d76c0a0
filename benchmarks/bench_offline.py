"""The offline planner (`policies.offline`) against the team formulation: best-known plans.

Command: ``python -m benchmarks.bench_offline [--families F[:K[:V]],...] [--missions K]
[--m50n200 K] [--cache DIR] [--verify N] [--verify-m50n200 N]``. Writes ``reports/offline.md`` and
``reports/offline.json``.

Per mission of each family (`crh_opt.workflow.families`) the warm-start sources are simulated
once (routing, ``routing:grouping=search``, the team formulation with seed 0; m50n200: routing's
first-solution setting), then the planner runs twice with the family's work budget
(`BUDGETS`), each with ``numpy.random.default_rng(0)``: ``pairing=fixed`` (the team
formulation's initial pairs), then ``pairing=free`` started also from the fixed plan. Both plans
are flown in the simulator; the figures are the simulator's total expected rewards, so every
``offline`` value is a feasible reward (a lower bound on the optimum). The emerging-failures
families are planned ``clairvoyant=true``: their ratios compare a hindsight plan with a causal
controller.

``--cache DIR`` reads the stored per-mission rows of the prototype planner
(``DIR/runs/<mission>.<fixed|free>.json``, ``DIR/baselines/<mission>.json``) instead of planning
again. That is only allowed because the port reproduces them bit-for-bit: ``--verify N`` plans
the first N missions of every family afresh and compares planner value, evaluations and
simulated reward exactly with the cached row (a mismatch is reported and makes the exit status
1). The report says which rows came from the cache. Missions planned here are kept in
``PREFIX.rows.jsonl`` and read back by a rerun (resumable; delete it to plan them again).
Times are wall-clock seconds of the search alone (the warm-start simulations are listed
apart), measured on a shared 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import Report, main
from crh_opt.fileio import atomic_write_text
from crh_opt.workflow.families import FAMILIES
from policies.offline import OfflineOptions, plan_mission
from policies.offline.plan import Plan
from policies.offline.policy import fly_plan
from policies.offline.warm import simulate_sources

NAME = "bench_offline"
FAMILIES_RUN = ["m2n8", "m4n16", "m10n50", "m4n16-emerging-failures",
                "m10n50-emerging-failures:3"]
#: The work budget per family size (the prototype's settings; iterations are per chain).
BUDGETS: dict[str, dict[str, Any]] = {
    "m2n8": {"iterations": 3000, "chains": 3},
    "m4n8": {"iterations": 3000, "chains": 3},
    "m4n16": {"iterations": 4000, "chains": 4},
    "m10n50": {"iterations": 6000, "chains": 6, "t_start": 0.05},
    "m50n200": {"iterations": 25000, "chains": 1, "t_start": 0.05, "ruin_max": 40,
                "polish": "cheap", "warm_routing": "fast"},
}
#: The team formulation's seed in the warm-start sources (the prototype's).
WARM_SEED = 0
#: The issue's planner time target at m50n200, seconds a mission.
TIME_TARGET = 600.0


def options_for(family: str, pairing: str) -> OfflineOptions:
    """The planner's options for ``family`` (its size's `BUDGETS`, clairvoyant if it must be)."""
    return OfflineOptions(**BUDGETS[family.split("-")[0]], pairing=pairing,
                          clairvoyant="emerging" in family or "failures" in family)


def plan_row(family: str, seed: int) -> dict[str, Any]:
    """One mission planned afresh both ways and flown (module docstring).

    Parameters
    ----------
    family : str
        Registered family.
    seed : int
        Mission seed.

    Returns
    -------
    dict
        Baseline rewards, per mode (``fixed``, ``free``) the planner's value, evaluations,
        search seconds and simulated reward, and the warm-start simulations' seconds.
    """
    sc = FAMILIES[family].generate(seed)
    t0 = time.perf_counter()
    sources = simulate_sources(sc, WARM_SEED, options_for(family, "fixed").warm_routing == "fast")
    row: dict[str, Any] = {"mission": f"{family}-s{seed}", "family": family, "seed": seed,
                           "source": "planned", "warm_s": time.perf_counter() - t0,
                           "team": sources["team"].total_reward,
                           "routing": max(sources["routing"].total_reward,
                                          sources["routing-search"].total_reward)}
    starts: list[Plan] = []
    for mode in ("fixed", "free"):
        planned = plan_mission(sc, options_for(family, mode), np.random.default_rng(0),
                               warm_seed=WARM_SEED, sources=sources, starts=starts)
        starts = [planned.result.plan]
        row[mode] = {"planner": planned.result.value, "evaluations": planned.result.evaluations,
                     "seconds": planned.result.seconds,
                     "simulated": fly_plan(sc, planned).total_reward}
    return row


def cached_row(cache: Path, family: str, seed: int) -> dict[str, Any] | None:
    """The prototype's stored row of one mission, in `plan_row`'s shape (None: not stored).

    The simulated rewards are those of ``DIR/verify.json``, where the prototype flew its stored
    plans again with its final flight code (the one the port has); the ``simulated`` fields of
    the run rows are from the flight code of the day they were planned.
    """
    name = f"{family}-s{seed}"
    paths = {mode: cache / "runs" / f"{name}.{mode}.json" for mode in ("fixed", "free")}
    base_path = cache / "baselines" / f"{name}.json"
    verify_path = cache / "verify.json"
    if not base_path.exists() or not all(p.exists() for p in paths.values()):
        return None
    flown = {(v["scenario"], v["mode"], v["recorded_planner"]): v["simulated"]
             for v in (json.loads(verify_path.read_text()) if verify_path.exists() else [])}
    base = json.loads(base_path.read_text())
    row: dict[str, Any] = {"mission": name, "family": family, "seed": seed, "source": "cache",
                           "warm_s": sum(b["seconds"] for b in base.values()),
                           "team": base["team"]["total"],
                           "routing": max(base["routing"]["total"],
                                          base["routing_search"]["total"])}
    for mode, path in paths.items():
        r = json.loads(path.read_text())
        simulated = flown.get((name, mode, r["planner"]))
        if simulated is None:
            return None  # never re-flown with the final flight code: not a cache entry
        row[mode] = {"planner": r["planner"], "evaluations": r["evaluations"],
                     "seconds": r["planner_seconds"], "simulated": simulated}
    return row


def _same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two rows agree exactly on every reward, value and evaluation count."""
    keys = ("planner", "evaluations", "simulated")
    return (a["team"] == b["team"] and a["routing"] == b["routing"]
            and all(a[m][k] == b[m][k] for m in ("fixed", "free") for k in keys))


def family_rows(family: str, missions: int, cache: Path | None, verify: int, done: Path
                ) -> tuple[list[dict[str, Any]], list[str]]:
    """Every mission's row of one family, and the verification lines.

    Missions planned here are appended to ``done`` (JSON lines) and read back from it by a
    later run (the planner is deterministic), so an interrupted run resumes.
    """
    rows, checks = [], []
    planned = {}
    if done.exists():
        planned = {r["mission"]: r for r in map(json.loads, done.read_text().splitlines())}
    for seed in range(missions):
        stored = cached_row(cache, family, seed) if cache is not None else None
        if stored is None or seed < verify:
            row = planned.get(f"{family}-s{seed}") or plan_row(family, seed)
            if row["mission"] not in planned:
                with done.open("a") as fh:
                    fh.write(json.dumps(row) + "\n")
            if stored is not None:
                ok = _same(row, stored)
                row["source"] = "planned, equal to the cache" if ok else "planned, NOT the cache"
                checks.append(f"{row['mission']}: {'bit-for-bit' if ok else 'MISMATCH'} "
                              f"(free {row['free']['simulated']!r} vs "
                              f"{stored['free']['simulated']!r})")
        else:
            row = stored
        rows.append(row)
        print(f"{row['mission']}: team {row['team']:.2f} fixed {row['fixed']['simulated']:.2f} "
              f"free {row['free']['simulated']:.2f} planner {row['fixed']['seconds']:.0f} + "
              f"{row['free']['seconds']:.0f} s ({row['source']})", flush=True)
    return rows, checks


def summarise(family: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """A family's medians: offline free and fixed over team, free over fixed, seconds."""
    def med(values: list[float]) -> float:
        return float(statistics.median(values))

    return {
        "family": family, "missions": len(rows),
        "cached": sum(r["source"] == "cache" for r in rows),
        "free_team": med([r["free"]["simulated"] / r["team"] for r in rows]),
        "fixed_team": med([r["fixed"]["simulated"] / r["team"] for r in rows]),
        "free_fixed": med([r["free"]["simulated"] / r["fixed"]["simulated"] for r in rows]),
        "free_routing": med([r["free"]["simulated"] / r["routing"] for r in rows]),
        "min_free_team": min(r["free"]["simulated"] / r["team"] for r in rows),
        "fixed_s": med([r["fixed"]["seconds"] for r in rows]),
        "free_s": med([r["free"]["seconds"] for r in rows]),
        "max_s": max(max(r["fixed"]["seconds"], r["free"]["seconds"]) for r in rows),
        "warm_s": med([r["warm_s"] for r in rows]),
    }


def markdown(doc: dict[str, Any]) -> str:
    """The report (module docstring)."""
    lines = [
        "# Offline planner: best-known feasible plans", "",
        f"Command: `{doc['command']}`", "",
        "Simulated total expected rewards (medians over the missions). *free*: every capture "
        "chooses its lead and helper (started also from the fixed plan); *fixed*: the team "
        "formulation's initial pairs kept; *team*: the team formulation's simulated mission; "
        "*routing*: the better of routing and `routing:grouping=search`. Emerging-failures "
        "families are planned clairvoyant (hindsight). Seconds: the search alone, one mode, "
        "on a shared 2-core machine; *warm s*: the three warm-start simulations.", "",
        "| family | missions (cached) | free / team | min | fixed / team | free / fixed | "
        "free / routing | planner s fixed / free (median) | max s | warm s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in doc["families"]:
        lines.append(
            f"| {s['family']} | {s['missions']} ({s['cached']}) | {s['free_team']:.3f} | "
            f"{s['min_free_team']:.3f} | {s['fixed_team']:.3f} | {s['free_fixed']:.4f} | "
            f"{s['free_routing']:.3f} | {s['fixed_s']:.0f} / {s['free_s']:.0f} | "
            f"{s['max_s']:.0f} | {s['warm_s']:.0f} |")
    lines += ["", f"Cache: {doc['cache'] or 'none (every mission planned here)'}. "
              "*missions (cached)*: how many of the rows were read from it (planner values, "
              "evaluations and seconds from its run rows; simulated rewards from its "
              "`verify.json`, the stored plans flown again with the final flight code, which "
              "the port has); a family none of whose missions was planned here afresh is not "
              "checked against the port.", ""]
    if doc["checks"]:
        lines += ["Missions planned afresh and compared with the cache:", ""]
        lines += [f"- {c}" for c in doc["checks"]] + [""]
    big = [r for r in doc["rows"] if r["family"] == "m50n200"]
    if big:
        per = [r["fixed"]["seconds"] + r["free"]["seconds"] for r in big]
        one = [max(r["fixed"]["seconds"], r["free"]["seconds"]) + r["warm_s"] for r in big]
        checked = sum(r["source"] != "cache" for r in big)
        lines += [f"m50n200 planner time (issue target <= {TIME_TARGET:.0f} s a mission): one "
                  f"mode (warm-start simulations and search, as `--policy offline` runs) "
                  f"median {statistics.median(one):.0f} s, max {max(one):.0f} s "
                  f"({'met' if max(one) <= TIME_TARGET else 'missed at the max'}); fixed then "
                  f"free (the free search started from the fixed plan, this benchmark's "
                  f"procedure) median {statistics.median(per):.0f} s, max {max(per):.0f} s of "
                  f"search. {checked} of its {len(big)} missions were planned here.", ""]
    lines += ["## Per mission", "",
              "| mission | source | team | routing | offline fixed | offline free | free / team |"
              " free / fixed | planner s fixed, free |", "|---|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        fx, fr = r["fixed"]["simulated"], r["free"]["simulated"]
        lines.append(f"| {r['mission']} | {r['source']} | {r['team']:.2f} | {r['routing']:.2f} | "
                     f"{fx:.2f} | {fr:.2f} | {fr / r['team']:.3f} | {fr / fx:.4f} | "
                     f"{r['fixed']['seconds']:.0f}, {r['free']['seconds']:.0f} |")
    return "\n".join([*lines, ""])


def configure(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options (module docstring)."""
    parser.add_argument("--families", default=",".join(FAMILIES_RUN),
                        help="comma-separated families, FAMILY[:K[:V]] for K missions of one "
                        "(V of them verified) (default: %(default)s)")
    parser.add_argument("--missions", type=int, default=10, help="missions per family")
    parser.add_argument("--m50n200", type=int, default=0, metavar="K",
                        help="also K missions of m50n200 (minutes each)")
    parser.add_argument("--cache", type=Path, default=None,
                        help="prototype results directory (runs/, baselines/) read as a cache")
    parser.add_argument("--verify", type=int, default=1,
                        help="with --cache: plan the first N missions per family afresh")
    parser.add_argument("--verify-m50n200", type=int, default=0, metavar="N",
                        help="the same for m50n200 (default 0: its cached rows unchecked)")
    parser.add_argument("--render", action="store_true",
                        help="only re-write PREFIX.md from PREFIX.json (no planning)")


def run(args: argparse.Namespace, command: str) -> Report:
    """Plan (or read) every mission, print and report the figures."""
    if args.render:
        doc = json.loads(Path(args.out).with_suffix(".json").read_text())
        atomic_write_text(Path(args.out).with_suffix(".md"), markdown(doc))
        print(f"wrote {Path(args.out).with_suffix('.md')}")
        return Report(doc=None, markdown=None)
    plan: list[tuple[str, int, int]] = []
    for item in filter(None, args.families.split(",")):
        family, *counts = item.split(":")
        if family not in FAMILIES or family.split("-")[0] not in BUDGETS:
            raise SystemExit(f"bench_offline: --families: no budget for family {family!r}")
        k, v = [*counts, "", ""][:2]
        plan.append((family, int(k) if k else args.missions, int(v) if v else args.verify))
    if args.m50n200:
        plan.append(("m50n200", args.m50n200, args.verify_m50n200))
    rows, checks, summaries = [], [], []
    for family, missions, verify in plan:
        fam_rows, fam_checks = family_rows(family, missions, args.cache, verify,
                                           Path(args.out).with_suffix(".rows.jsonl"))
        rows += fam_rows
        checks += fam_checks
        summaries.append(summarise(family, fam_rows))
        s = summaries[-1]
        print(f"== {family}: free/team {s['free_team']:.3f} fixed/team {s['fixed_team']:.3f} "
              f"free/fixed {s['free_fixed']:.4f} planner s {s['fixed_s']:.0f}/{s['free_s']:.0f} "
              f"({s['cached']} of {s['missions']} from the cache)", flush=True)
    for c in checks:
        print(c)
    if args.cache is not None:
        print(f"cached rows read from {args.cache} (prototype results; reproduced bit-for-bit "
              f"on {sum('bit-for-bit' in c for c in checks)} of {len(checks)} re-planned "
              "missions)")
    doc = {"cache": str(args.cache) if args.cache else None, "families": summaries,
           "checks": checks, "rows": rows}
    return Report(doc=doc, markdown=markdown({"command": command, **doc}),
                  status=int(any("MISMATCH" in c for c in checks)))


if __name__ == "__main__":
    raise SystemExit(main(NAME, __doc__ or "", configure, run, out="offline"))

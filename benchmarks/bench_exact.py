"""The exact optimum of the simulator (`bounds.exact`): proven gaps per family, and at m4n16.

Command: ``python -m benchmarks.bench_exact [--families m2n4,m2n8,m3n8,m4n8] [--missions 10]
[--m4n16 3] [--rerun]``. Writes ``reports/exact.md`` and ``reports/exact.json``.

Per mission the ``exact`` method returns U, a bound on every controller's expected reward, and
L, the simulated reward of its best plan flown in the simulator (a feasible controller). A
mission is *proven* when ``U / L - 1 <= 1e-3``. Per family it prints the proven count, the
median and largest gap, the median search time and the median ``L / team``, the exact optimum
against the team formulation's simulated reward (``crh_opt.simulate(sc, formulation="team")``).
m2n4 and m2n8 are the registered families; m3n8 and m4n8 are the team families' generator
(area 20 sqrt(N/4), T = 400) with 3 and 4 vehicles and 8 targets; they stop at a node limit
(``NODE_LIMITS``) that keeps each under about 3 minutes.

``--m4n16 K`` also runs the first K m4n16 missions with a 60 s wall-clock limit (opt-in, so not
reproducible) and reports ``U / best-known``, best-known being the largest of L, the team
formulation's reward and ``reports/sandwich.json``'s best feasible value.

Rows are cached in ``reports/exact_rows.jsonl`` (one JSON object a mission, keyed by mission and
options): a rerun computes only missions not in it (``--rerun`` recomputes them all). Each row
says where it came from (``provenance``).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path
from typing import Any

from benchmarks import common

FAMILIES = ("m2n4", "m2n8", "m3n8", "m4n8")
# Work limits per family: the two-vehicle families finish long before theirs.
NODE_LIMITS = {"m2n4": 200_000, "m2n8": 200_000, "m3n8": 2_000, "m4n8": 1_000, "m4n16": 200_000}
M4N16_SECONDS = 60.0
CACHE = common.ROOT / "reports" / "exact_rows.jsonl"
PROVEN = 1e-3


def family(name: str) -> Any:
    """The registered family, or the team generator at M vehicles and 8 targets (m3n8, m4n8).

    Parameters
    ----------
    name : str
        Family name.

    Returns
    -------
    Family
        Its mission generator.
    """
    from crh_opt.workflow.families import FAMILIES as REGISTERED
    from crh_opt.workflow.family import Family

    if name in REGISTERED:
        return REGISTERED[name]
    m, n = (int(x) for x in name[1:].split("n"))
    return Family(name, vehicles=m, targets=n, area=20.0 * math.sqrt(n / 4), mission_time=400.0)


def key(name: str, options: dict[str, Any]) -> str:
    """Cache key of a mission run with ``options``."""
    return name + " " + json.dumps(options, sort_keys=True)


def run_one(fam: str, seed: int, options: dict[str, Any]) -> dict[str, Any]:
    """One mission's row.

    Parameters
    ----------
    fam : str
        Family.
    seed : int
        Mission seed.
    options : dict
        ``exact`` options.

    Returns
    -------
    dict
        Status, U, L, gap, work, times and the team formulation's reward.
    """
    from crh_opt.workflow.bounding import compute_bound

    sc = family(fam).generate(seed)
    started, cpu = time.perf_counter(), time.process_time()
    r = compute_bound(sc, "exact", options)
    cpu = time.process_time() - cpu
    info = r.info
    return {"mission": sc.name, "family": fam, "seed": seed, "options": options,
            "status": r.status, "outcome": info.get("outcome"), "upper": r.bound,
            "simulated": r.feasible_value, "incumbent_relaxed": info.get("incumbent_relaxed"),
            "gap": info.get("gap"), "nodes": info.get("nodes"), "socps": info.get("socps"),
            "leaves": info.get("leaves"), "team": info.get("team_reward"),
            "search_s": info.get("search_s"), "total_s": time.perf_counter() - started,
            "cpu_s": cpu,
            "plan": [[e["target"], e["lead"], e["helper"]] for e in info.get("plan", [])],
            "provenance": "benchmarks.bench_exact (bounds.exact)"}


def load_cache(path: Path) -> dict[str, dict[str, Any]]:
    """Cached rows by key (later lines win)."""
    rows: dict[str, dict[str, Any]] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                rows[key(row["mission"], row["options"])] = row
    return rows


def _median(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return statistics.median(xs) if xs else None


def summarise(fam: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-family figures: proven count, gaps, time, exact / team."""
    gaps = [r["gap"] if r["gap"] is not None else math.inf for r in rows]
    return {"family": fam, "missions": len(rows),
            "proven": sum(g <= PROVEN for g in gaps),
            "median_gap": _median(gaps), "max_gap": max(gaps) if gaps else None,
            "median_search_s": _median([r["search_s"] for r in rows]),
            "max_search_s": max((r["search_s"] or 0.0) for r in rows) if rows else None,
            "median_cpu_s": _median([r.get("cpu_s") for r in rows]),
            "median_exact_over_team": _median([r["simulated"] / r["team"] for r in rows
                                               if r.get("team")]),
            "median_upper_over_team": _median([r["upper"] / r["team"] for r in rows
                                               if r.get("team")]),
            "node_limit": rows[0]["options"].get("node_limit") if rows else None}


def best_known(row: dict[str, Any], known: dict[str, dict[str, float]]) -> tuple[float, str]:
    """The best feasible reward known for a mission, and where it comes from.

    Candidates: L, the team formulation's reward, ``reports/sandwich.json``'s best feasible
    value and the offline planner's simulated rewards (``--offline-runs``); all are simulated
    rewards of feasible controllers.
    """
    cands = {"exact L": row.get("simulated") or 0.0, "team": row.get("team") or 0.0}
    for source, values in known.items():
        if row["mission"] in values:
            cands[source] = values[row["mission"]]
    src = max(cands, key=lambda k: cands[k])
    return cands[src], src


def _offline(directory: str | None) -> dict[str, float]:
    """The offline planner's best simulated reward per mission (its ``*.free/fixed.json``)."""
    out: dict[str, float] = {}
    if directory:
        for path in sorted(Path(directory).glob("*.json")):
            doc = json.loads(path.read_text())
            if "simulated" in doc and "scenario" in doc and not doc.get("clairvoyant"):
                out[doc["scenario"]] = max(out.get(doc["scenario"], 0.0), float(doc["simulated"]))
    return out


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the benchmark's options."""
    parser.add_argument("--families", default=",".join(FAMILIES))
    parser.add_argument("--missions", type=int, default=10)
    parser.add_argument("--m4n16", type=int, default=0, metavar="K",
                        help="also run K m4n16 missions with a 60 s time limit")
    parser.add_argument("--cache", default=str(CACHE))
    parser.add_argument("--rerun", action="store_true", help="ignore cached rows")
    parser.add_argument("--cached-only", action="store_true",
                        help="report the cached rows only; missions not in the cache are listed "
                             "as not run")
    parser.add_argument("--offline-runs", default=None, metavar="DIR",
                        help="the offline planner's per-mission results (best-known at m4n16)")


def _rows(args: argparse.Namespace) -> tuple[dict[str, list[dict[str, Any]]], list[str]]:
    """Every requested row, from the cache or computed (and appended to it)."""
    cache_path = Path(args.cache)
    cache = {} if args.rerun else load_cache(cache_path)
    plan = [(f, s, {"node_limit": NODE_LIMITS[f]}) for f in args.families.split(",") if f
            for s in range(args.missions)]
    plan += [("m4n16", s, {"node_limit": NODE_LIMITS["m4n16"], "time_limit": M4N16_SECONDS,
                           "max_targets": 16})
             for s in range(args.m4n16)]
    out: dict[str, list[dict[str, Any]]] = {}
    skipped: list[str] = []
    for fam, seed, options in plan:
        k = key(f"{fam}-s{seed}", options)
        row = cache.get(k)
        if row is None and args.cached_only:
            skipped.append(f"{fam}-s{seed}")
            continue
        if row is None:
            row = run_one(fam, seed, options)
            with cache_path.open("a", encoding="utf-8") as fh:
                fh.write(json.dumps(row) + "\n")
        gap = "-" if row["gap"] is None else f"{row['gap']:.3g}"
        upper = "-" if row["upper"] is None else f"{row['upper']:.3f}"
        print(f"{row['mission']}: U {upper} L {row['simulated']:.3f} gap {gap} nodes "
              f"{row['nodes']} {row['search_s']:.1f} s [{row['outcome']}] ({row['provenance']})",
              flush=True)
        out.setdefault(fam, []).append(row)
    return out, skipped


def _sandwich() -> dict[str, float]:
    path = common.ROOT / "reports" / "sandwich.json"
    if not path.exists():
        return {}
    doc = json.loads(path.read_text())
    return {f"{r['family']}-s{r['seed']}": float(r["best_feasible"]) for r in doc.get("rows", [])}


def _report(args: argparse.Namespace, command: str) -> common.Report:
    rows, skipped = _rows(args)
    fams = [summarise(f, rs) for f, rs in rows.items() if f != "m4n16"]
    for s in fams:
        print(f"{s['family']}: proven {s['proven']}/{s['missions']}, median gap "
              f"{s['median_gap']:.3g}, max gap {s['max_gap']:.3g}, median search "
              f"{s['median_search_s']:.1f} s, median exact / team "
              f"{s['median_exact_over_team']:.4f}")
    known_sets = {"sandwich best feasible": _sandwich(), "offline": _offline(args.offline_runs)}
    big = []
    for r in rows.get("m4n16", []):
        known, src = best_known(r, known_sets)
        big.append({**r, "best_known": known, "best_known_source": src,
                    "upper_over_best_known": r["upper"] / known})
        print(f"{r['mission']}: U / best-known {r['upper'] / known:.3f} (U {r['upper']:.1f}, "
              f"best-known {known:.1f} from {src})")
    doc = {"families": fams, "rows": [r for f, rs in rows.items() if f != "m4n16" for r in rs],
           "m4n16": big, "proven_gap": PROVEN, "node_limits": NODE_LIMITS, "not_run": skipped}
    return common.Report(doc, markdown(doc, command))


def markdown(doc: dict[str, Any], command: str) -> str:
    """The report."""
    def f(x: float | None, spec: str) -> str:
        return "-" if x is None else format(x, spec)

    out = ["# Exact optima of the simulator (`bounds.exact`)", "",
           f"Command: `{command}`. U bounds every controller's expected reward; L is the "
           "simulated reward of the search's best plan flown in the simulator; gap = U / L - 1; "
           f"proven: gap <= {doc['proven_gap']:g}. exact / team = L over the team "
           "formulation's simulated reward. s: the search's wall seconds (warm start and flight "
           "excluded) on a shared 2-core machine that ran at a load of 12-15 during these "
           "runs; CPU s: the whole method's process CPU seconds (warm start and flight "
           "included; not recorded for rows imported from the prototype).", "",
           "| family | missions | node limit | proven | median gap | max gap | median s | "
           "max s | median CPU s | exact / team (median) | U / team (median) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in doc["families"]:
        out.append(f"| {s['family']} | {s['missions']} | {s['node_limit']} | {s['proven']} | "
                   f"{f(s['median_gap'], '.2e')} | {f(s['max_gap'], '.2e')} | "
                   f"{f(s['median_search_s'], '.1f')} | {f(s['max_search_s'], '.1f')} | "
                   f"{f(s['median_cpu_s'], '.1f')} | "
                   f"{f(s['median_exact_over_team'], '.4f')} | "
                   f"{f(s['median_upper_over_team'], '.4f')} |")
    if doc["not_run"]:
        out += ["", f"Not run (not in the cache, `--cached-only`): {', '.join(doc['not_run'])}."]
    out += ["", "## Missions", "",
            "| mission | outcome | U | L | gap | nodes | SOCPs | s | team | provenance |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        out.append(f"| {r['mission']} | {r['outcome']} | {r['upper']:.3f} | "
                   f"{r['simulated']:.3f} | {f(r['gap'], '.2e')} | {r['nodes']} | {r['socps']} "
                   f"| {f(r['search_s'], '.1f')} | {f(r['team'], '.3f')} | {r['provenance']} |")
    if doc["m4n16"]:
        out += ["", f"## m4n16 with a {M4N16_SECONDS:g} s limit (not reproducible)", "",
                "| mission | outcome | U | L | best-known (source) | U / best-known | nodes | "
                "CPU s |", "|---|---|---|---|---|---|---|---|"]
        for r in doc["m4n16"]:
            out.append(f"| {r['mission']} | {r['outcome']} | {r['upper']:.1f} | "
                       f"{r['simulated']:.1f} | {r['best_known']:.1f} ({r['best_known_source']})"
                       f" | {r['upper_over_best_known']:.3f} | {r['nodes']} | "
                       f"{f(r.get('cpu_s'), '.0f')} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark."""
    return common.main("bench_exact", __doc__ or "", configure, _report, argv, out="exact")


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the distributed CRH policy (issue 27): the targets table, curves, decision times.

Usage: python -m benchmarks.bench_distributed [--missions N] [--large-missions N] [--workers W]
                                              [--out PREFIX]  (default reports/distributed)

Missions: /work/scratch/scenarios-style files ``m4n16-s<k>.json`` and ``m10n50-s<k>.json`` (made
by ``crh-opt family m4n16 --seed k``; written under ``PREFIX.missions/`` when missing), seeds
0..N-1. The issue asks 30 missions per family; on 2 shared cores a distributed mission at
m10n50 with partial communication costs about M times a centralised one (every vehicle solves
its own P_k), so the defaults are 10 (m4n16) and 3 (m10n50), at m10n50 only the centralised
team and full communication unless ``--large-all``, and every run is cached in
``PREFIX.runs.jsonl``: a rerun with ``--missions 30`` only computes the missing runs.

Baselines: the centralised team formulation (rollout), the centralised paper formulation (grid),
routing, and the distributed policy with no communication (r_c = 0), unbriefed and briefed.
Ratios are of means over the same missions. Decision time per vehicle: every vehicle's posing +
solving time per decision (`DecisionStats.record` ``elapsed_s``), r_c = r_s = 10 at the
families' fixed density (4 vehicles per 40 x 40), the first ``--timing-steps`` rounds of each
mission, M = 4, 10, 50; the exponent is the least-squares slope of log(median) on log(M).
Every figure is printed whether its target is met or not.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import common

FAMILIES = {"m4n16": 40.0, "m10n50": 70.71067811865476, "m50n200": 141.4213562373095}
NOTES = [
    "## Notes", "",
    "- *full*: r_c = r_s = inf, tau = 0, q = 0 (team formulation, rollout). Every vehicle's view "
    "is then the true state and it poses the centralised P_k: the rewards equal the centralised "
    "team's mission for mission (tests/test_distributed.py checks it for paper, consistent, team).",
    "- *r_c = side / 4*: unbriefed, a vehicle knows at t = 0 only the vehicles within r_c (their "
    "hellos); *briefed*: the launch state is common knowledge, so all vehicles compute the same "
    "first plan and follow it by dead reckoning while out of range (docs/model.md, Distributed "
    "CRH). The q, tau curves vary one parameter from *full*.",
    "- *r_c = 0*: no message is ever delivered; with p_min = 0 a lone vehicle earns nothing, so "
    "unbriefed vehicles earn (almost) nothing; briefed ones fly the shared launch plan open-loop.",
    "- tau = h_k: the team formulation's action horizon, 0.5.",
    "- Decision time: every vehicle's posing + solving time of its own P_k (r_c = r_s = 10).",
    "",
]
CENTRAL = {"team": ("crh", "team"), "paper": ("crh", "paper"), "routing": ("routing", None)}


def _configs(family: str) -> dict[str, str]:
    """Label -> distributed policy spec for one family (quarter = a quarter of the side)."""
    quarter = FAMILIES[family] / 4.0
    d = "distributed"
    out = {"full": d, f"r_c={quarter:g}": f"{d}:r_c={quarter:g}",
           f"r_c={quarter:g},briefed": f"{d}:r_c={quarter:g},briefed=true",
           "q=0.2": f"{d}:q=0.2", "tau=0.5": f"{d}:tau=0.5",
           "r_c=0": f"{d}:r_c=0", "r_c=0,briefed": f"{d}:r_c=0,briefed=true"}
    if family == "m4n16":
        out |= {"r_c=20": f"{d}:r_c=20", "q=0.4": f"{d}:q=0.4"}
    return out


def _mission(folder: Path, family: str, seed: int) -> Path:
    shared = Path("/work/scratch/scenarios") / f"{family}-s{seed}.json"
    if shared.is_file():
        return shared
    path = folder / f"{family}-s{seed}.json"
    if not path.is_file():
        import subprocess
        import sys

        folder.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "crh_opt", "family", family, "--seed", str(seed),
                        "--out", str(path)], check=True)
    return path


def _run(task: tuple[str, str, str | None, int]) -> dict[str, Any]:
    """One mission: (scenario path, policy spec, formulation, step cap) -> its figures."""
    from crh_opt.api import simulate
    from crh_opt.sim import RunControl

    path, policy, formulation, steps = task
    result = simulate(path, formulation=formulation, seed=0, policy=policy,
                      control=RunControl(max_steps=steps))
    times = [x for s in result.steps for x in s.record.get("elapsed_s", []) if x is not None]
    summary = result.policy_summary.get("messages", {})
    return {"key": _key(task), "scenario": result.scenario, "policy": policy,
            "formulation": formulation, "reward": result.total_reward,
            "steps": len(result.steps), "end_reason": result.end_reason,
            "decision_s": times, "messages": summary,
            "deterministic": result.to_json(timing=False)}


def _key(task: tuple[str, str, str | None, int]) -> str:
    return f"{Path(task[0]).stem}|{task[1]}|{task[2]}|{task[3]}"


def _run_all(tasks: list[tuple[str, str, str | None, int]], cache: Path,
             workers: int) -> dict[str, dict[str, Any]]:
    done: dict[str, dict[str, Any]] = {}
    if cache.is_file():
        for line in cache.read_text(encoding="utf-8").splitlines():
            row = json.loads(line)
            done[row["key"]] = row
    todo = [t for t in tasks if _key(t) not in done]
    print(f"{len(tasks)} runs, {len(todo)} to compute ({cache})", flush=True)
    with ProcessPoolExecutor(max_workers=max(1, workers)) as pool, cache.open("a") as fh:
        for row in pool.map(_run, todo):
            deterministic = row.pop("deterministic")
            row["digest"] = _digest(deterministic)
            done[row["key"]] = row
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            print(f"  {row['key']}: {row['reward']:.2f}", flush=True)
    return done


def _digest(text: str) -> str:
    import hashlib

    return hashlib.sha256(text.encode()).hexdigest()[:16]


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the benchmark's options."""
    parser.add_argument("--missions", type=int, default=10, help="m4n16 missions (issue: 30)")
    parser.add_argument("--large-missions", type=int, default=3, help="m10n50 missions")
    parser.add_argument("--timing-missions", type=int, default=2)
    parser.add_argument("--timing-steps", type=int, default=30)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--large-all", action="store_true",
                        help="every configuration at m10n50 too (default: team and full only)")


def run(args: argparse.Namespace, command: str) -> common.Report:
    """Run (or read from the cache) every mission and write the report."""
    prefix = Path(args.out)
    folder = prefix.parent / (prefix.name + ".missions")
    counts = {"m4n16": args.missions, "m10n50": args.large_missions}
    tasks: list[tuple[str, str, str | None, int]] = []
    plan: dict[str, dict[str, list[str]]] = {}
    for family, n in counts.items():
        paths = [str(_mission(folder, family, s)) for s in range(n)]
        specs: dict[str, tuple[str, str | None]] = {k: (p, f) for k, (p, f) in CENTRAL.items()}
        specs |= {k: (p, None) for k, p in _configs(family).items()}
        if family != "m4n16" and not args.large_all:
            # Partial communication at m10n50 costs about M times a centralised mission.
            specs = {k: specs[k] for k in ("team", "full")}
        if n == 0:
            continue
        plan[family] = {}
        for label, (policy, form) in specs.items():
            plan[family][label] = [_key((p, policy, form, 100_000)) for p in paths]
            tasks += [(p, policy, form, 100_000) for p in paths]
    # Determinism: one lossy, delayed run twice (the cache holds the first; run it again).
    det = (str(_mission(folder, "m4n16", 0)), "distributed:r_c=10,q=0.2,tau=0.5", None, 100_000)
    timing: dict[int, list[str]] = {}
    for family in FAMILIES:
        m = int(family[1:].split("n")[0])
        paths = [str(_mission(folder, family, s)) for s in range(args.timing_missions)]
        t_tasks = [(p, "distributed:r_c=10,r_s=10", None, args.timing_steps) for p in paths]
        timing[m] = [_key(t) for t in t_tasks]
        tasks += t_tasks
    rows = _run_all([*tasks, det], prefix.parent / (prefix.name + ".runs.jsonl"), args.workers)
    again = _run(det)
    same = _digest(again.pop("deterministic")) == rows[_key(det)]["digest"]
    doc, md = _tables(plan, rows, timing, same, command)
    files = _curves(plan, rows, prefix)
    return common.Report(doc=doc, markdown=md, files=files)


def _mean(rows: dict[str, dict[str, Any]], keys: list[str]) -> float:
    return statistics.fmean(rows[k]["reward"] for k in keys)


def _tables(plan: dict[str, dict[str, list[str]]], rows: dict[str, dict[str, Any]],
            timing: dict[int, list[str]], same: bool, command: str) -> tuple[dict[str, Any], str]:
    lines = ["# Distributed CRH (issue 27)", "", f"Command: `{command}`", "",
             "## Mean reward per family", "", "| policy | " + " | ".join(plan) + " |",
             "|---|" + "---|" * len(plan)]
    means = {f: {label: _mean(rows, keys) for label, keys in p.items()} for f, p in plan.items()}
    labels = list(dict.fromkeys(label for p in plan.values() for label in p))
    for label in labels:
        cells = [f"{means[f][label]:.1f}" if label in means[f] else "-" for f in plan]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    sizes = ", ".join(f"{f} {len(next(iter(p.values())))}" for f, p in plan.items())
    lines += ["", f"Missions: {sizes} (the issue asks 30; see the benchmark's docstring).", "",
              "## Targets", "", "| target | family | figure | limit | met |",
              "|---|---|---|---|---|"]
    targets: list[dict[str, Any]] = []

    def target(name: str, family: str, value: float, limit: float, low: bool = False) -> None:
        met = value <= limit if low else value >= limit
        targets.append({"target": name, "family": family, "value": value, "limit": limit,
                        "met": met})
        lines.append(f"| {name} | {family} | {value:.3f} | {'<=' if low else '>='} {limit:g} | "
                     f"{'yes' if met else 'NO'} |")

    for f, m in means.items():
        quarter = f"r_c={FAMILIES[f] / 4.0:g}"
        for name, label, base, limit in (
                ("full communication / centralised team", "full", "team", 0.97),
                (f"{quarter} / centralised team", quarter, "team", 0.90),
                (f"{quarter} briefed / centralised team", quarter + ",briefed", "team", 0.90),
                ("q = 0.2 / q = 0", "q=0.2", "full", 0.95),
                ("tau = h_k (0.5) / tau = 0", "tau=0.5", "full", 0.95)):
            if label in m:
                target(name, f, m[label] / m[base], limit)
            else:
                lines.append(f"| {name} | {f} | not run (--large-all) | >= {limit:g} | - |")
    ms = sorted(timing)
    med = [statistics.median([x for k in timing[m] for x in rows[k]["decision_s"]]) for m in ms]
    slope = float(np.polyfit(np.log(ms), np.log(med), 1)[0])
    target("decision time per vehicle: exponent in M", "m4n16..m50n200", slope, 0.2, low=True)
    target("median decision time per vehicle at m50n200, ms", "m50n200", 1e3 * med[-1], 10.0,
           low=True)
    verdict = ("identical", "yes") if same else ("DIFFERENT", "NO")
    lines.append(f"| same seed twice, same bytes (lossy, delayed run) | m4n16 | {verdict[0]} | "
                 f"identical | {verdict[1]} |")
    lines += ["", "Decision time per vehicle (median ms, r_c = r_s = 10): "
              + ", ".join(f"M={m}: {1e3 * v:.2f}" for m, v in zip(ms, med, strict=True)), ""]
    lines += NOTES
    doc = {"means": means, "targets": targets, "deterministic": same,
           "timing_median_s": dict(zip(ms, med, strict=True)), "exponent": slope,
           "runs": {k: {x: v for x, v in r.items() if x != "decision_s"} for k, r in rows.items()}}
    return doc, "\n".join(lines) + "\n"


def _curves(plan: dict[str, dict[str, list[str]]], rows: dict[str, dict[str, Any]],
            prefix: Path) -> list[str]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    files = []
    for axis in ("r_c", "q"):
        fig = Figure(figsize=(6, 4))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        for f, p in plan.items():
            pts = []
            for label, keys in p.items():
                if label == "full":
                    x = math.inf if axis == "r_c" else 0.0
                elif label.startswith(axis + "=") and "briefed" not in label:
                    x = float(label.split("=")[1])
                else:
                    continue
                pts.append((x, _mean(rows, keys) / _mean(rows, p["team"])))
            pts.sort()
            finite = [x for x, _ in pts if math.isfinite(x)]
            if len(pts) < 2 or not finite:
                continue  # a family run at one setting only has no curve
            xs = [x if math.isfinite(x) else 1.5 * max(finite) for x, _ in pts]
            ax.plot(xs, [y for _, y in pts], "o-", label=f)
        ax.set_xlabel(axis + (" (rightmost point: infinite)" if axis == "r_c" else ""))
        ax.set_ylabel("mean reward / centralised team")
        ax.legend()
        ax.grid(alpha=0.3)
        path = prefix.parent / f"{prefix.name}_{axis}.png"
        fig.savefig(path, dpi=110)
        files.append(str(path))
    return files


if __name__ == "__main__":
    raise SystemExit(common.main("bench_distributed", __doc__ or "", configure, run,
                                 out="distributed"))

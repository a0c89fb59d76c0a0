"""Swarm scale: the team formulation at 200 vehicles and 1000 targets (issue 26).

Writes ``reports/swarm.md`` and ``reports/swarm.json``. Every figure comes from a fresh
subprocess (its own peak RSS by ``resource.getrusage``, its CPU seconds beside the wall time:
the machine is shared, and wall time on a loaded machine overstates the work):

- *first plan*: ``crh-opt plan SCENARIO --formulation recommended --json`` as a user runs it,
  wall time from outside the process (import, kernel load, the team's cold start, the solve);
- *P_k*: pose plus solve of each step along a mission (the team context's build is part of the
  pose), median over the steps after the first (the first is the cold start above);
- *mission*: with ``--steps`` a mission runs that many steps and its wall time is extrapolated
  to the whole mission by mission time (later steps have fewer targets and cost less, so the
  extrapolation overstates); ``--steps 0`` runs whole missions;
- *exponent*: least-squares slope of log median P_k against log M x N over m4n16, m10n50,
  m50n200 and m200n1000;
- *routing*: the routing baseline at its first-solution setting on the same mission.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import common

FAMILY = "m200n1000"
LADDER = ("m4n16", "m10n50", "m50n200", FAMILY)
ROUTING = "routing:solution_limit=1,gls_solutions=0,neighbors=10"
LIMITS = {"pk_ms": 300.0, "first_plan_s": 10.0, "mission_s": 15 * 60.0, "peak_mb": 2048.0,
          "exponent": 0.8}

# Run in a fresh interpreter: a mission of ``steps`` control steps (0: whole), timing each P_k.
_MISSION = """
import json, resource, sys, time
from crh_opt.crh.controller import CRHController
from crh_opt.crh.formulations import get_formulation
from crh_opt.model.parse import load_scenario
from crh_opt.sim.simulator import RunControl, run_mission
from crh_opt.crh.solving import make_solver
path, steps = sys.argv[1], int(sys.argv[2])
sc = load_scenario(path)
form = get_formulation("recommended")
ctl = CRHController(sc, make_solver(form.default_solver), form)
inner, wall, cpu, reached = ctl.decide, [], [], []
def decide(state):
    w, c = time.perf_counter(), time.process_time()
    out = inner(state)
    if out.status != "idle":
        wall.append(time.perf_counter() - w)
        cpu.append(time.process_time() - c)
        reached.append(float(state.time))
    return out
ctl.decide = decide
control = RunControl(max_steps=steps) if steps > 0 else None
w, c = time.perf_counter(), time.process_time()
res = run_mission(sc, ctl, control=control)
print(json.dumps({"wall": wall, "cpu": cpu, "times": reached, "mission_wall_s":
                  time.perf_counter() - w, "mission_cpu_s": time.process_time() - c,
                  "reward": res.total_reward, "end_time": float(res.steps[-1].time)
                  if res.steps else 0.0, "mission_time": sc.mission_time, "M": len(sc.vehicles),
                  "N": len(sc.targets), "captures": [[c.time, c.reward] for c in res.captures],
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""

_ROUTING = """
import json, resource, sys, time
import crh_opt
from crh_opt.sim.simulator import RunControl
steps = int(sys.argv[3])
w, c = time.perf_counter(), time.process_time()
res = crh_opt.simulate(sys.argv[1], policy=sys.argv[2],
                       control=RunControl(max_steps=steps) if steps > 0 else None)
print(json.dumps({"reward": res.total_reward, "wall_s": time.perf_counter() - w,
                  "cpu_s": time.process_time() - c, "end_time": res.end_time,
                  "end_reason": res.end_reason, "steps": len(res.steps),
                  "captures": [[c.time, c.reward] for c in res.captures],
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _child(argv: list[str], timeout: float) -> tuple[str, float, float, float, int]:
    """Run a child process: (stdout, wall s, CPU s, peak RSS MB, exit status)."""
    started = time.perf_counter()
    with tempfile.TemporaryFile(mode="w+") as out:
        proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.DEVNULL,
                                cwd=common.ROOT)
        deadline = started + timeout
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                proc.kill()
                pid, status, usage = os.wait4(proc.pid, 0)
                break
            time.sleep(0.05)
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - started
        out.seek(0)
        text = out.read()
    return (text, wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0,
            proc.returncode)


def first_plan(path: Path, timeout: float) -> dict[str, Any]:
    """``crh-opt plan --formulation recommended`` in a fresh process, timed from outside."""
    text, wall, cpu, peak, code = _child(
        [sys.executable, "-m", "crh_opt", "plan", str(path), "--formulation", "recommended",
         "--json"], timeout)
    doc = json.loads(text) if code == 0 else {}
    info = doc.get("info", {})
    return {"wall_s": wall, "cpu_s": cpu, "peak_mb": peak, "exit": code,
            "elapsed_s": doc.get("elapsed_s"), "team_context_s": info.get("team_context_s")}


def mission(path: Path, steps: int, timeout: float) -> dict[str, Any]:
    """P_k times along a mission of ``steps`` steps (0: whole) in a fresh process."""
    text, wall, cpu, peak, code = _child(
        [sys.executable, "-c", _MISSION, str(path), str(steps)], timeout)
    if code != 0:
        return {"exit": code, "wall_s": wall}
    doc = json.loads(text.strip().splitlines()[-1])
    later_w, later_c = doc["wall"][1:] or doc["wall"], doc["cpu"][1:] or doc["cpu"]
    whole = steps == 0 or doc["end_time"] >= doc["mission_time"] or len(doc["wall"]) < steps
    t1, tn = doc["times"][0], doc["times"][-1]
    if whole or tn <= t1:
        est_wall, est_cpu = doc["mission_wall_s"], doc["mission_cpu_s"]
    else:
        # The first step (cold start) once, the rest scaled by the mission time still to fly.
        scale = (doc["mission_time"] - t1) / (tn - t1)
        est_wall = doc["wall"][0] + sum(later_w) * scale
        est_cpu = doc["cpu"][0] + sum(later_c) * scale
    return {"exit": 0, "M": doc["M"], "N": doc["N"], "MxN": doc["M"] * doc["N"],
            "steps": len(doc["wall"]), "whole": whole, "reached": tn,
            "median_ms": 1000 * statistics.median(later_w),
            "median_cpu_ms": 1000 * statistics.median(later_c),
            "p90_ms": 1000 * float(np.percentile(later_w, 90)),
            "first_step_s": doc["wall"][0], "first_step_cpu_s": doc["cpu"][0],
            "mission_wall_s": est_wall, "mission_cpu_s": est_cpu,
            "reward": doc["reward"], "peak_mb": doc["peak_mb"], "process_peak_mb": peak,
            "process_cpu_s": cpu, "captures": doc["captures"]}


def routing(path: Path, steps: int, timeout: float) -> dict[str, Any]:
    """The routing baseline's first-solution setting on the mission, in a fresh process."""
    text, wall, cpu, peak, code = _child(
        [sys.executable, "-c", _ROUTING, str(path), ROUTING, str(steps)], timeout)
    if code != 0:
        return {"exit": code, "wall_s": wall, "cpu_s": cpu, "timeout_s": timeout}
    return {"exit": 0, **json.loads(text.strip().splitlines()[-1]), "process_peak_mb": peak}


def _scenario(family: str, seed: int, tmp: Path) -> Path:
    """Write a family's mission as a scenario file (as ``crh-opt family`` does)."""
    from crh_opt.fileio import dumps
    from crh_opt.workflow.families import get_family

    path = tmp / f"{family}-s{seed}.json"
    path.write_text(dumps(get_family(family).generate(seed).to_dict()))
    return path


def fit_exponent(rows: list[dict[str, Any]], key: str = "median_ms") -> float | None:
    """Least-squares slope of log P_k time against log M x N."""
    rows = [r for r in rows if r.get(key)]
    if len(rows) < 2:
        return None
    return float(np.polyfit(np.log([r["MxN"] for r in rows]),
                            np.log([r[key] for r in rows]), 1)[0])


def configure(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    parser.add_argument("--scenario", help="the m200n1000 mission (default: family seed 0)")
    parser.add_argument("--steps", type=int, default=40,
                        help="steps of the m200n1000 and m50n200 missions (0: whole missions)")
    parser.add_argument("--timeout", type=float, default=3600.0, help="per child process, s")
    parser.add_argument("--skip-routing", action="store_true", help="no routing baseline")
    parser.add_argument("--routing-steps", type=int, default=20,
                        help="steps (re-plans) of the routing mission (0: whole mission)")


def _targets(first: dict[str, Any], big: dict[str, Any], exp: float | None,
             exp_cpu: float | None) -> list[tuple[str, str, bool]]:
    """(target, measured, met) rows."""
    est = "" if big.get("whole") else f" (extrapolated from {big.get('steps')} steps)"
    return [
        (f"median P_k at {FAMILY} <= 300 ms",
         f"{big['median_ms']:.1f} ms wall, {big['median_cpu_ms']:.1f} ms CPU",
         big["median_ms"] <= LIMITS["pk_ms"]),
        ("first plan (crh-opt plan, fresh process, wall) <= 10 s",
         f"{first['wall_s']:.1f} s wall, {first['cpu_s']:.1f} s CPU",
         first["exit"] == 0 and first["wall_s"] <= LIMITS["first_plan_s"]),
        ("one whole mission <= 15 min",
         f"{big['mission_wall_s'] / 60:.1f} min wall, {big['mission_cpu_s'] / 60:.1f} min CPU"
         f"{est}", big["mission_wall_s"] <= LIMITS["mission_s"]),
        ("peak memory <= 2 GB", f"first plan {first['peak_mb']:.0f} MB, mission "
         f"{big['process_peak_mb']:.0f} MB",
         max(first["peak_mb"], big["process_peak_mb"]) <= LIMITS["peak_mb"]),
        ("P_k time exponent in M x N, m4n16 to m200n1000 <= 0.8",
         f"{exp:.2f} wall, {exp_cpu:.2f} CPU" if exp is not None and exp_cpu is not None
         else "-", exp is not None and exp <= LIMITS["exponent"]),
    ]


def run_benchmark(args: argparse.Namespace, command: str) -> common.Report:
    """First plan, P_k along missions, the exponent, and the routing baseline."""
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        path = Path(args.scenario) if args.scenario else _scenario(FAMILY, 0, tmp)
        print(f"first plan on {path.name} ...", flush=True)
        first = first_plan(path, args.timeout)
        print(f"  {first}", flush=True)
        ladder = []
        for fam in LADDER:
            fpath = path if fam == FAMILY else _scenario(fam, 0, tmp)
            steps = args.steps if fam in (FAMILY, "m50n200") else 0
            print(f"mission {fam} ({'whole' if steps == 0 else f'{steps} steps'}) ...",
                  flush=True)
            row = {"family": fam, **mission(fpath, steps, args.timeout)}
            print(f"  {row}", flush=True)
            ladder.append(row)
        route = {} if args.skip_routing else routing(path, args.routing_steps, args.timeout)
        if route:
            print(f"routing: {route}", flush=True)
    ok = [r for r in ladder if r.get("exit") == 0]
    big = ok[-1] if ok and ok[-1]["family"] == FAMILY else None
    exp, exp_cpu = fit_exponent(ok), fit_exponent(ok, "median_cpu_ms")
    if big and route.get("exit") == 0:
        # Both partial missions compared on the reward captured by the same mission time.
        upto = min(big["reached"] if not big["whole"] else math.inf, route["end_time"])
        route["compare_time"] = upto
        route["reward_by_then"] = sum(r for t, r in route["captures"] if t <= upto)
        route["team_reward_by_then"] = sum(r for t, r in big["captures"] if t <= upto)
    for r in [*ladder, route]:
        r.pop("captures", None)  # used above; the report keeps the figures only
    rows = _targets(first, big, exp, exp_cpu) if big else []
    doc = {"first_plan": first, "missions": ladder, "exponent": exp, "exponent_cpu": exp_cpu,
           "routing": {"setting": ROUTING, **route}, "targets": [
               {"target": t, "measured": m, "met": bool(k)} for t, m, k in rows],
           "load_average": os.getloadavg()}
    return common.Report(doc=doc, markdown=markdown(doc, command))


def markdown(doc: dict[str, Any], command: str) -> str:
    """The report."""
    load = ", ".join(f"{x:.1f}" for x in doc["load_average"])
    lines = ["# Swarm scale: the team formulation at 200 vehicles and 1000 targets", "",
             f"Command: `{command}`  ", f"Load average at the end: {load} (2 cores). Wall "
             "times on a shared machine overstate the work; CPU seconds are the process's own.",
             "", "## Targets", "", "| target | measured | met |", "|---|---|---|"]
    lines += [f"| {r['target']} | {r['measured']} | {'yes' if r['met'] else '**no**'} |"
              for r in doc["targets"]]
    f = doc["first_plan"]
    lines += ["", "## First plan", "",
              f"`crh-opt plan m200n1000-s0.json --formulation recommended --json` in a fresh "
              f"process: {f['wall_s']:.1f} s wall, {f['cpu_s']:.1f} s CPU, peak "
              f"{f['peak_mb']:.0f} MB; it reports `elapsed_s` {f['elapsed_s']} (the solve) "
              f"and `info.team_context_s` {f['team_context_s']} (the team's cold start).", "",
              "## P_k along missions (pose + solve)", "",
              "| family | M x N | steps | whole | median ms (wall) | median ms (CPU) | p90 ms | "
              "first step s (wall / CPU) | mission s (wall / CPU) | reward | peak MB |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["missions"]:
        if r.get("exit") != 0:
            lines.append(f"| {r['family']} | - | failed (exit {r.get('exit')}) |||||||||")
            continue
        lines.append(
            f"| {r['family']} | {r['MxN']} | {r['steps']} | {'yes' if r['whole'] else 'no'} | "
            f"{r['median_ms']:.1f} | {r['median_cpu_ms']:.1f} | {r['p90_ms']:.1f} | "
            f"{r['first_step_s']:.2f} / {r['first_step_cpu_s']:.2f} | "
            f"{r['mission_wall_s']:.1f} / {r['mission_cpu_s']:.1f} | {r['reward']:.1f} | "
            f"{r['process_peak_mb']:.0f} |")
    rt = doc["routing"]
    lines += ["", "## Routing baseline", "", f"Setting: `{rt['setting']}`.", ""]
    if rt.get("exit") == 0:
        lines.append(f"{rt['steps']} steps ({rt['end_reason']}, mission time {rt['end_time']:.1f}"
                     f"): reward {rt['reward']:.1f}, {rt['wall_s']:.1f} s wall, "
                     f"{rt['cpu_s']:.1f} s CPU, peak {rt['process_peak_mb']:.0f} MB.")
        if "compare_time" in rt:
            lines.append(f"By mission time {rt['compare_time']:.1f}: routing "
                         f"{rt['reward_by_then']:.1f}, team {rt['team_reward_by_then']:.1f}.")
    elif "exit" in rt:
        lines.append(f"Did not finish (exit {rt['exit']}, {rt['wall_s']:.0f} s wall, "
                     f"{rt.get('cpu_s', 0):.0f} s CPU).")
    else:
        lines.append("Not run (`--skip-routing`).")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (``python -m benchmarks.bench_swarm``)."""
    return common.main("bench_swarm", __doc__ or "", configure, run_benchmark, argv, out="swarm")


if __name__ == "__main__":
    raise SystemExit(main())

"""Team scale: CRH formulations against the estimate-and-plan baselines, and P_k time against M x N.

Writes ``reports/scale.md``, ``reports/scale.json`` and ``reports/scale.png`` (log-log P_k time
against M x N, and reward relative to the best baseline per family). Every target of the
team-scale issue is printed with the figure measured, met or not.

Procedure (docs/benchmarks.md): quality runs as a resumable sweep (``reports/sweeps/scale.jsonl``,
keyed by code version, on a local Dask cluster); timings run afterwards in this process, one
mission at a time, so that the two workers of the sweep do not load them. Run it as::

    python benchmarks/bench_scale.py            # full: 30 missions per family (5 at m50n200)
    python benchmarks/bench_scale.py --quick    # a smoke run: 3 missions per family
"""

from __future__ import annotations

import argparse
import math
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

import crh_opt
from benchmarks import bench_grid, common
from bounds.emerging import emerging_ceiling
from crh_opt.crh.controller import CRHController
from crh_opt.crh.formulations import get_formulation
from crh_opt.crh.solving import make_solver
from crh_opt.workflow.families import get_family
from crh_opt.workflow.sweep import code_version, read_rows, run_sweep
from crh_opt.workflow.tasks import expand

ROOT = common.ROOT
# The routing policy's cheapest setting (first solution, no local search): what fits at m50n200.
FAST_ROUTING = "routing:solution_limit=1,gls_solutions=0,neighbors=10"
# The routing policy flying the team formulation's searched grouping (`crh_opt.team.regroup`)
# instead of pairs by distance: the same teams, so a team win is not a better grouping alone.
SEARCHED = "routing:grouping=search"
FAST_SEARCHED = FAST_ROUTING + ",grouping=search"
LABELS = {FAST_ROUTING: "routing (first solution)", SEARCHED: "routing (searched grouping)",
          FAST_SEARCHED: "routing (first solution, searched grouping)"}
# family -> (method -> missions, bound for the 2-vehicle families). A method is a formulation
# (the CRH controller with its default solver) or a baseline policy. The assignment policy
# takes ~25 s per m10n50 mission and the routing policy's default search ~185 s per m50n200
# plan, so those get fewer missions or the routing policy's first-solution setting.
QUALITY: dict[str, tuple[dict[str, int], str | None]] = {
    "m2n1": ({"team": 30, "lookahead-visits": 30, "routing": 30, "assignment": 30},
             "exhaustive"),
    "m2n8": ({"team": 30, "lookahead-visits": 30, "routing": 30, "assignment": 30},
             "exhaustive"),
    "m2n12": ({"team": 30, "routing": 30, "assignment": 30}, "exhaustive"),
    "m4n16": ({"team": 30, "routing": 30, SEARCHED: 30, "assignment": 30}, None),
    "m4n16-emerging-failures": ({"team": 30, "routing": 30, SEARCHED: 30, "assignment": 30},
                                None),
    "m10n50": ({"team": 30, "routing": 30, SEARCHED: 30, "assignment": 10}, None),
    "m10n50-emerging-failures": ({"team": 30, "routing": 30, SEARCHED: 30, "assignment": 10},
                                 None),
    "m50n200": ({"team": 5, FAST_ROUTING: 5, FAST_SEARCHED: 5}, None),
    "m50n200-emerging-failures": ({"team": 5, FAST_ROUTING: 5, FAST_SEARCHED: 5}, None),
}
# Sizes for the P_k timing: (family, missions timed).
TIMING = (("m2n4", 5), ("m4n16", 3), ("m10n50", 3), ("m50n200", 1))


def quality(quick: bool, workers: int, out: Path) -> list[dict[str, Any]]:
    """Run (or resume) the quality sweep and return its rows for this code version."""
    tasks = []
    for fam, (methods, bound) in QUALITY.items():
        for method, n in methods.items():
            seeds = range(min(n, 3) if quick else n)
            if method.split(":")[0] in ("routing", "assignment"):
                tasks += expand([fam], seeds, formulations=["paper"], policies=[method])
            else:
                tasks += expand([fam], seeds, formulations=[method], policies=["crh"],
                                bound=bound)
    run_sweep(tasks, out, workers=workers, progress=sys.stderr.isatty())
    version = code_version()
    keys = {t.key(version) for t in tasks}
    return [r for r in read_rows(out) if r.get("key") in keys]


def _label(row: dict[str, Any]) -> str:
    if row["policy"] == "crh":
        return str(row["formulation"])
    return LABELS.get(row["policy"], str(row["policy"]))


def _paired_mean(methods: dict[str, dict[int, dict[str, Any]]], base: str) -> float:
    shared = [s for s in methods[base] if s in methods.get("team", methods[base])]
    return statistics.fmean(methods[base][s]["reward"] for s in shared)


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per family: each method's mean reward, its ratio to the best baseline, worst mission."""
    by: dict[str, dict[str, dict[int, dict[str, Any]]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        by[r["family"]][_label(r)][r["seed"]] = r
    out = []
    for fam in QUALITY:
        methods = by.get(fam)
        if not methods:
            continue
        bases = [b for b in methods if b.startswith(("routing", "assignment"))]
        # The best baseline: highest mean reward on the missions it shares with the team run.
        best = max(bases, key=lambda b, ms=methods: _paired_mean(ms, b))
        worst_seed = min(methods[best], key=lambda s: methods[best][s]["reward"])
        for name, runs in methods.items():
            seeds = sorted(runs)
            rewards = [runs[s]["reward"] for s in seeds]
            bounds = [runs[s].get("reward_ratio") for s in seeds]
            paired = [runs[s]["reward"] / methods[best][s]["reward"] for s in seeds
                      if s in methods[best] and methods[best][s]["reward"] > 0]
            shared = [s for s in seeds if s in methods[best]]
            mean_shared = statistics.fmean(runs[s]["reward"] for s in shared) if shared else None
            base_shared = (statistics.fmean(methods[best][s]["reward"] for s in shared)
                           if shared else None)
            out.append({
                "family": fam, "method": name, "missions": len(seeds),
                "mean_reward": statistics.fmean(rewards),
                "paired_missions": len(shared),
                "ratio_to_best_baseline_mean": (mean_shared / base_shared
                                                if mean_shared and base_shared else None),
                "best_baseline": best,
                "on_baseline_worst_mission": (runs[worst_seed]["reward"]
                                              / methods[best][worst_seed]["reward"]
                                              if worst_seed in runs else None),
                "paired_ratio_min": min(paired) if paired else None,
                "wins_vs_best_baseline": sum(x > 1 + 1e-9 for x in paired),
                "bound_ratio_min": min((b for b in bounds if b is not None), default=None),
                "bound_ratio_mean": (statistics.fmean(b for b in bounds if b is not None)
                                     if any(b is not None for b in bounds) else None),
                "mission_wall_s_median": statistics.median(runs[s]["wall_time_s"]
                                                           for s in seeds),
                "fallbacks": sum(runs[s].get("fallbacks", 0) for s in seeds),
                "ratios": {b: _ratio_on_shared(runs, methods[b]) for b in bases},
            })
    return out


def emerging_headroom(rows: list[dict[str, Any]],
                      summary: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per family with emerging targets: the causal ceiling against what the methods collect.

    ``bounds.emerging`` bounds, in expectation over where the targets appear, what any causal
    controller can collect from them. With the team's reward from the other targets kept, the
    best mean ratio to the best baseline a controller could then reach is ``reach``; every
    figure is a ratio to the best baseline's mean over the team's missions.
    """
    by: dict[str, dict[str, dict[int, dict[str, Any]]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        by[r["family"]][_label(r)][r["seed"]] = r
    out = []
    for s in summary:
        fam = s["family"]
        if s["method"] != "team" or "emerging" not in fam:
            continue
        team, base = by[fam]["team"], by[fam][s["best_baseline"]]
        seeds = sorted(x for x in team if x in base)
        family = get_family(fam)
        ceilings = [emerging_ceiling(family.generate(x), family.area) for x in seeds]
        mean = statistics.fmean
        b = mean(base[x]["reward"] for x in seeds)
        team_em = mean(team[x]["reward_emerging"] for x in seeds) / b
        team_all = mean(team[x]["reward"] for x in seeds) / b
        ceiling = mean(c.value for c in ceilings) / b
        out.append({
            "family": fam, "baseline": s["best_baseline"], "missions": len(seeds),
            "team": team_all,
            "team_emerging": team_em,
            "baseline_emerging": mean(base[x]["reward_emerging"] for x in seeds) / b,
            "ceiling": ceiling,
            "hindsight": mean(c.hindsight for c in ceilings) / b,
            "reach": team_all - team_em + ceiling,
            # Share of the ceiling a controller keeping the team's other reward must collect
            # from the emerging targets for a mean of 1.10x the baseline (> 1: impossible).
            "share_for_1_10": ((1.10 - team_all + team_em) / ceiling if ceiling > 0 else None),
            "ceiling_wall_s": sum(c.wall_time_s for c in ceilings),
        })
    return out


def _ratio_on_shared(runs: dict[int, dict[str, Any]], base: dict[int, dict[str, Any]]
                     ) -> float | None:
    """Mean reward over mean reward of ``base`` on the missions both ran."""
    shared = [s for s in runs if s in base]
    den = sum(base[s]["reward"] for s in shared)
    return sum(runs[s]["reward"] for s in shared) / den if shared and den > 0 else None


class _Timed:
    """Wraps a controller and records the wall time of each P_k (posing plus solving)."""

    def __init__(self, inner: CRHController) -> None:
        self.inner, self.name, self.times = inner, inner.name, []

    def decide(self, state: Any) -> Any:
        started = time.perf_counter()
        decision = self.inner.decide(state)
        if decision.problem is not None:
            self.times.append(time.perf_counter() - started)
        return decision


def pk_times(form: str, solver: str | None, fam: str, missions: int,
             solver_options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Median P_k wall time (pose + solve) of one formulation and solver along real missions."""
    from crh_opt.sim.simulator import run_mission

    times, walls = [], []
    formulation = get_formulation(form)
    for seed in range(missions):
        sc = get_family(fam).generate(seed)
        ctl = _Timed(CRHController(sc, make_solver(solver or formulation.default_solver,
                                                   solver_options), formulation))
        started = time.perf_counter()
        run_mission(sc, ctl)
        walls.append(time.perf_counter() - started)
        times += ctl.times
    m, n = len(sc.vehicles), len(sc.targets)
    return {"formulation": form, "solver": solver or formulation.default_solver,
            "solver_options": solver_options or {}, "family": fam, "M": m, "N": n, "MxN": m * n,
            "problems": len(times), "median_ms": 1000 * statistics.median(times),
            "p90_ms": 1000 * float(np.percentile(times, 90)),
            "mission_wall_s_median": statistics.median(walls)}


def peak_memory_mb(fam: str, seed: int = 0) -> float:
    """Peak resident memory of one team mission in a fresh process (MB)."""
    code = ("import resource, crh_opt\nfrom crh_opt.workflow.families import get_family\n"
            f"crh_opt.simulate(get_family({fam!r}).generate({seed}), formulation='team')\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=3600)
    return int(proc.stdout.split()[-1]) / 1024.0


def solver_check(quick: bool) -> list[dict[str, Any]]:
    """The default solver of each formulation against stronger settings, on mission reward."""
    strong = ("rollout", {"candidates": 12, "passes": 6})
    variants: dict[tuple[str, str], list[tuple[str, dict[str, Any]]]] = {
        ("team", "m2n8"): [("rollout", {}), strong, ("grid", {})],
        ("team", "m4n16"): [("rollout", {}), strong],
        ("team", "m4n16-emerging-failures"): [("rollout", {}), strong],
        ("team", "m10n50"): [("rollout", {}), strong],
        ("team", "m10n50-emerging-failures"): [("rollout", {}), strong],
        ("team", "m50n200"): [("rollout", {}), strong],
        ("lookahead-visits", "m2n8"): [("grid", {}), ("grid", {"resolution": 180}),
                                       ("multistart", {})],
    }
    out = []
    for (form, fam), solvers in variants.items():
        seeds = range(1 if quick else 2 if fam.startswith("m50") else 10)
        means = []
        for solver, opts in solvers:
            rewards = [crh_opt.simulate(get_family(fam).generate(s), solver=solver,
                                        solver_options=opts, formulation=form,
                                        seed=s).total_reward for s in seeds]
            means.append((solver, opts, statistics.fmean(rewards)))
        best = max(v for _, _, v in means)
        for solver, opts, v in means:
            out.append({"formulation": form, "family": fam, "solver": solver,
                        "options": opts, "missions": len(seeds), "mean_reward": v,
                        "loss_vs_best": 1.0 - v / best if best > 0 else 0.0})
    return out


def fit_exponent(rows: list[dict[str, Any]]) -> float | None:
    """Least-squares slope of log P_k time against log M x N."""
    if len(rows) < 2:
        return None
    x = np.log([r["MxN"] for r in rows])
    y = np.log([r["median_ms"] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def plot(timing: list[dict[str, Any]], summary: list[dict[str, Any]], path: Path) -> None:
    """Log-log P_k time against M x N, and reward relative to the best baseline per family."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in timing:
        groups[f"{r['formulation']} / {r['solver']}"].append(r)
    for label, rs in groups.items():
        rs = sorted(rs, key=lambda r: r["MxN"])
        ax1.loglog([r["MxN"] for r in rs], [r["median_ms"] for r in rs], "o-", label=label)
    ax1.set_xlabel("M x N")
    ax1.set_ylabel("median P_k time (ms)")
    ax1.set_title("P_k time (pose + solve), one core")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=8)
    fams = [f for f in QUALITY if any(s["family"] == f for s in summary)]
    methods = sorted({s["method"] for s in summary})
    width = 0.8 / max(len(methods), 1)
    for k, meth in enumerate(methods):
        vals = [next((s["ratio_to_best_baseline_mean"] or math.nan for s in summary
                      if s["family"] == f and s["method"] == meth), math.nan) for f in fams]
        ax2.bar(np.arange(len(fams)) + k * width, vals, width, label=meth)
    ax2.axhline(1.0, color="k", lw=0.8)
    ax2.set_xticks(np.arange(len(fams)) + 0.4 - width / 2)
    ax2.set_xticklabels(fams, rotation=30, ha="right", fontsize=8)
    ax2.set_ylabel("mean reward / best baseline's mean")
    ax2.set_title("Reward against the best baseline")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def targets(summary: list[dict[str, Any]], timing: list[dict[str, Any]],
            solvers: list[dict[str, Any]], memory: float | None) -> list[tuple[str, str, bool]]:
    """Each target of the issue: (what, measured, met)."""
    out = []

    def get(fam: str, meth: str) -> dict[str, Any] | None:
        return next((s for s in summary if s["family"] == fam and s["method"] == meth), None)

    for fam in ("m4n16", "m10n50", "m50n200"):
        s = get(fam, "team")
        if s and s["ratio_to_best_baseline_mean"] is not None:
            worst = s["on_baseline_worst_mission"]
            out.append((f"{fam}: team mean >= 1.00x best baseline ({s['best_baseline']})",
                        f"{s['ratio_to_best_baseline_mean']:.3f} over {s['paired_missions']}",
                        s["ratio_to_best_baseline_mean"] >= 1.0))
            out.append((f"{fam}: team >= 0.97x on the baseline's worst mission",
                        "-" if worst is None else f"{worst:.3f}",
                        worst is not None and worst >= 0.97))
    for fam in ("m4n16-emerging-failures", "m10n50-emerging-failures",
                "m50n200-emerging-failures"):
        s = get(fam, "team")
        if s and s["ratio_to_best_baseline_mean"] is not None:
            out.append((f"{fam}: team mean >= 1.10x best baseline ({s['best_baseline']})",
                        f"{s['ratio_to_best_baseline_mean']:.3f}",
                        s["ratio_to_best_baseline_mean"] >= 1.10))
    for fam in ("m2n1", "m2n8", "m2n12"):
        s = get(fam, "team")
        if s and s["bound_ratio_min"] is not None:
            out.append((f"{fam}: team >= 0.98 of the exhaustive bound on every mission",
                        f"worst {s['bound_ratio_min']:.3f}, mean {s['bound_ratio_mean']:.3f}",
                        s["bound_ratio_min"] >= 0.98))
    worst_loss: dict[tuple[str, str], float] = {}
    for r in solvers:
        key = (r["formulation"], r["family"])
        default = get_formulation(r["formulation"]).default_solver
        if r["solver"] == default and not r["options"]:
            worst_loss[key] = r["loss_vs_best"]
    for (form, fam), loss in worst_loss.items():
        out.append((f"{form} on {fam}: default solver loses <= 0.5 % to the best solver",
                    f"{100 * loss:.2f} %", loss <= 0.005))

    def tm(form: str, fam: str) -> dict[str, Any] | None:
        return next((t for t in timing if t["formulation"] == form and t["family"] == fam
                     and not t["solver_options"]), None)

    for form, fam, limit in (("recommended", "m2n4", 2.0), ("team", "m2n4", 2.0),
                             ("team", "m10n50", 20.0), ("team", "m50n200", 200.0)):
        t = tm(form, fam)
        if t:
            out.append((f"{form} median P_k at {fam} <= {limit:g} ms", f"{t['median_ms']:.2f} ms",
                        t["median_ms"] <= limit))
    for fam, limit in (("m10n50", 30.0), ("m50n200", 600.0)):
        t = tm("team", fam)
        if t:
            out.append((f"team: whole {fam} mission <= {limit:g} s",
                        f"{t['mission_wall_s_median']:.1f} s", t["mission_wall_s_median"] <= limit))
    exp = fit_exponent([t for t in timing if t["formulation"] == "team"])
    if exp is not None:
        out.append(("team: fitted exponent of P_k time against M x N <= 1.3", f"{exp:.2f}",
                    exp <= 1.3))
    if memory is not None:
        out.append(("peak memory of an m50n200 team mission <= 1 GB", f"{memory:.0f} MB",
                    memory <= 1024))
    return out


def _share(v: float | None) -> str:
    """A share of the ceiling, or ``met`` when the team is already at 1.10x without more."""
    return "-" if v is None else ("met" if v <= 0 else f"{v:.2f}")


def reading(summary: list[dict[str, Any]], headroom: list[dict[str, Any]]) -> str:
    """The report's reading notes, with this run's figures where they quote one."""

    def ratio(fam: str, base: str | None = None) -> str:
        s = next((x for x in summary if x["family"] == fam and x["method"] == "team"), None)
        if s is None:
            return "-"
        if base is None:
            v = s["ratio_to_best_baseline_mean"]
            return "-" if v is None else f"{v:.3f}"
        v = s.get("ratios", {}).get(base)
        return "-" if v is None else f"{v:.2f}"

    ef = ("m4n16-emerging-failures", "m10n50-emerging-failures")
    room = {h["family"]: h for h in headroom}

    def reach(fam: str) -> str:
        h = room.get(fam)
        return "-" if h is None else (f"{h['reach']:.3f} (team {h['team']:.3f}; from emerging "
                                      f"targets {h['team_emerging']:.3f} of a ceiling "
                                      f"{h['ceiling']:.3f})")

    def share(fam: str) -> str:
        h = room.get(fam)
        return "-" if h is None or h["share_for_1_10"] is None else f"{h['share_for_1_10']:.0%}"

    def got(fam: str) -> str:
        h = room.get(fam)
        return "-" if h is None or not h["ceiling"] else f"{h['team_emerging'] / h['ceiling']:.0%}"
    sg = LABELS[SEARCHED]
    return f"""## Reading these numbers

- The team formulation searches which vehicles pair up when its plan starts
  (`crh_opt.team.regroup`). So that a win is not that grouping alone, the routing policy also runs
  with the same grouping (`{SEARCHED}`, *{sg}*), and the best baseline of a family is the best
  of all of them. The team formulation's paired mean against routing with pairs by distance /
  with the searched grouping: {ratio("m4n16", "routing")} / {ratio("m4n16", sg)} at m4n16,
  {ratio("m10n50", "routing")} / {ratio("m10n50", sg)} at m10n50.
- At m50n200 the routing policy's default search (1000 descent solutions, then guided local
  search) takes about 185 s for one plan, and it re-plans at every event (~200 a mission), so
  only its first-solution setting (`routing:solution_limit=1,gls_solutions=0,neighbors=10`)
  fits: the m50n200 rows compare against that weaker baseline, not the default one.
- The assignment policy takes ~20 s a mission at m10n50, so it ran on 10 of the 30 missions
  there; it is far below the routing policy wherever both ran.
- With emerging targets and failures the team formulation gets {ratio(ef[0])} and
  {ratio(ef[1])} of the routing policy's mean at m4n16 and m10n50, short of the 1.10 target:
  both re-plan from scratch at every event with the same knowledge (the present targets and
  vehicles, nothing of what is to come), so the events themselves give CRH no edge over this
  baseline; the gain is the team plan's, as on the families without events. Against the
  assignment policy (the old baseline) it is {ratio(ef[0], "assignment")} and
  {ratio(ef[1], "assignment")} (paired means).
- How much an anticipating controller could add is bounded (`bounds.emerging`, table
  *Emerging targets* above): a target that appears at a uniform random place cannot, in
  expectation, be worth more to a causal controller than its ceiling, which assumes idle pairs
  spread ideally over the area at every appearance. Keeping the team's reward from the other
  targets and collecting every emerging target's full ceiling would reach {reach(ef[0])} at
  m4n16 and {reach(ef[1])} at m10n50, as ratios to the best baseline's mean. So 1.10 asks a
  controller that keeps that reward to collect {share(ef[0])} and {share(ef[1])} of the
  ceiling from the emerging targets (the team collects {got(ef[0])} and {got(ef[1])}), while
  flying the other targets' routes.
- Ratios to the exhaustive-search bound above 1 are possible: that bound is the paper's step
  model (approximate), not a bound on the simulator's exact model.
"""


def markdown(summary: list[dict[str, Any]], timing: list[dict[str, Any]],
             solvers: list[dict[str, Any]], checks: list[tuple[str, str, bool]],
             command: str, headroom: list[dict[str, Any]]) -> str:
    """The report."""
    f = lambda v, d=3: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
    lines = [
        "# Team scale: CRH against estimate-and-plan",
        "",
        f"Command: `{command}`  ",
        f"Code version {code_version()}, {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}.",
        "",
        "Families: `Family(vehicles=M, targets=N, area=20*sqrt(N/4), mission_time=400)` and the "
        "2-vehicle families of the formulation study; `-emerging-failures`: N/4 targets appear "
        "in [5, 100], max(1, M/4) vehicles fail in [10, 100]. Baselines: `routing` (pairs, "
        "team orienteering with decaying rewards by OR-Tools routing, re-planned at events; "
        "pairs by distance, or with `grouping=search` the team formulation's searched grouping) "
        "and `assignment` (the step model's best sequence, re-planned at events). Rewards "
        "are expected rewards from the exact simulator.",
        "",
        "## Targets",
        "",
        "| target | measured | met |",
        "|---|---|---|",
        *[f"| {what} | {val} | {'yes' if ok else '**no**'} |" for what, val, ok in checks],
        "",
        "## Reward per family",
        "",
        "| family | method | missions | mean reward | / best baseline (paired means) | on its "
        "worst mission | worst paired | wins | / ES bound (worst, mean) | median mission s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        lines.append(
            f"| {s['family']} | {s['method']} | {s['missions']} | {s['mean_reward']:.1f} | "
            f"{f(s['ratio_to_best_baseline_mean'])} ({s['best_baseline']}, "
            f"{s['paired_missions']} paired) | "
            f"{f(s['on_baseline_worst_mission'])} | {f(s['paired_ratio_min'])} | "
            f"{s['wins_vs_best_baseline']}/{s['missions']} | "
            f"{f(s['bound_ratio_min'])}, {f(s['bound_ratio_mean'])} | "
            f"{s['mission_wall_s_median']:.2f} |")
    lines += ["", "## P_k time (pose + solve, one process, along real missions)", "",
              "| formulation | solver | family | M x N | P_k | median ms | p90 ms | "
              "median mission s |", "|---|---|---|---|---|---|---|---|"]
    for t in timing:
        lines.append(f"| {t['formulation']} | {t['solver']} | {t['family']} | {t['MxN']} | "
                     f"{t['problems']} | {t['median_ms']:.3f} | {t['p90_ms']:.3f} | "
                     f"{t['mission_wall_s_median']:.2f} |")
    lines += ["", "## Default solver against stronger settings", "",
              "| formulation | family | solver | options | missions | mean reward | loss vs best |",
              "|---|---|---|---|---|---|---|"]
    for r in solvers:
        opts = ", ".join(f"{k}={v}" for k, v in r["options"].items()) or "default"
        lines.append(f"| {r['formulation']} | {r['family']} | {r['solver']} | {opts} | "
                     f"{r['missions']} | {r['mean_reward']:.2f} | "
                     f"{100 * r['loss_vs_best']:.2f} % |")
    lines += ["", "## Emerging targets: the causal ceiling", "",
              "Ratios to the best baseline's mean reward over the same missions. *ceiling*: "
              "`bounds.emerging`, the most any causal controller can expect from the emerging "
              "targets; *hindsight*: their value at the instant they appear (what knowing "
              "where they appear could give); *reach*: the team's reward with its emerging "
              "part replaced by the ceiling; *for 1.10*: the share of the ceiling that a "
              "controller keeping the team's other reward must collect for 1.10x the baseline.",
              "",
              "| family | baseline | missions | team | team from emerging | baseline from "
              "emerging | ceiling | hindsight | reach | for 1.10 |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for h in headroom:
        lines.append(f"| {h['family']} | {h['baseline']} | {h['missions']} | {h['team']:.3f} | "
                     f"{h['team_emerging']:.3f} | {h['baseline_emerging']:.3f} | "
                     f"{h['ceiling']:.3f} | {h['hindsight']:.3f} | {h['reach']:.3f} | "
                     f"{_share(h['share_for_1_10'])} |")
    lines += ["", reading(summary, headroom), "![P_k time and reward](scale.png)", ""]
    return "\n".join(lines)


def configure(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    parser.add_argument("--quick", action="store_true", help="3 missions per family")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--sweep", default=str(ROOT / "reports" / "sweeps" / "scale.jsonl"))
    parser.add_argument("--no-memory", action="store_true")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the report (`benchmarks.common.main`).

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0.
    """
    return common.main("bench_scale", __doc__ or "", configure, run_benchmark, argv,
                       out="scale")


def run_benchmark(args: argparse.Namespace, command: str) -> common.Report:
    """Quality sweeps, P_k timing, solver checks, grid ratio and memory: every target."""
    Path(args.sweep).parent.mkdir(parents=True, exist_ok=True)
    rows = quality(args.quick, args.workers, Path(args.sweep))
    summary = summarise(rows)
    headroom = emerging_headroom(rows, summary)
    timing = [pk_times("recommended", None, "m2n4", 5)]
    for fam, n in TIMING:
        timing.append(pk_times("team", None, fam, n))
    for fam, n in TIMING[:2]:
        timing.append(pk_times("lookahead-visits", None, fam, 1 if fam != "m2n4" else n))
        timing.append(pk_times("paper", None, fam, n))
    solvers = solver_check(args.quick)
    grid = bench_grid.run(4 if args.quick else 12, 5 if args.quick else 15)
    memory = None if args.no_memory else peak_memory_mb("m50n200")
    checks = targets(summary, timing, solvers, memory)
    checks.append((f"grid at 360 headings (M=2, N=8) <= {bench_grid.TARGET_RATIO:g}x a "
                   "factorised single-core loop",
                   f"{grid['ratio']:.2f}x (grid {grid['grid_median_ms']:.2f} ms, loop "
                   f"{grid['loop_median_ms']:.2f} ms)", bool(grid["met"])))
    for what, val, ok in checks:
        print(f"{'MET    ' if ok else 'NOT MET'} {what}: {val}")
    out = Path(args.out)
    doc = {"code_version": code_version(), "summary": summary,
           "emerging_headroom": headroom,
           "timing": timing, "solvers": solvers, "peak_memory_mb": memory,
           "grid_vs_factorised_loop": {k: v for k, v in grid.items() if k != "rows"},
           "targets": [{"target": w, "measured": v, "met": ok} for w, v, ok in checks],
           "resource_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    plot(timing, summary, out.with_suffix(".png"))
    return common.Report(doc, markdown(summary, timing, solvers, checks, command, headroom),
                         files=[str(out.with_suffix(".png"))])


if __name__ == "__main__":
    raise SystemExit(main())

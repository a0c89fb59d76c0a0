"""Benchmark of the step-model bounds: values, gaps between methods and times, N = 4 .. 200.

Usage: python -m benchmarks.bench_bounds [--quick] [--seed S] [--out PREFIX] [--render]
       python -m benchmarks.bench_bounds --response

``--response`` only prints the response times (`response_times`): how long the exhaustive
search takes to refuse a model that is too large, how far past an opt-in time limit it stops,
and the completion-time lower bound at N = 200, M = 10. The unit tests check the work behind
these (no node generated, the search skipped), not the seconds; the full run reports them too.

Writes ``PREFIX.md`` and ``PREFIX.json`` (default ``reports/bounds``), the command at the top.
The targets that other benchmarks measure (the certified bound's property check, the sandwich
at team scale) are copied into the targets table from their JSON reports; ``--render`` redoes
only that and the Markdown, from the existing JSON.
Every figure comes from the results' own stats (``elapsed_s``, ``evaluations``); the script
never re-times a method. Kernels are compiled (or loaded from numba's cache) before anything is
timed; that one-off cost is reported separately.

Instance family (seeded): M vehicles and N targets uniform in a 20 x 20 area, speed 1,
R_max ~ U(40, 60), alpha 0.5, beta 0.1, d* = 2, p_max = 1, p_min = 0 (the paper's values), and
deadlines D ~ U(1, 2) * T_N with ``T_N = 0.7124 sqrt(N * 400)`` (the Beardwood-Halton-Hammersley
estimate of a tour through N uniform points), so that rewards stay in play at every N; at N = 4
this gives D in [28, 57], Table-I-like.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import common
from bounds import kernels as K
from bounds.exhaustive import sequence_count
from bounds.model import StepModel, step_model
from crh_opt.model import load_scenario, parse
from crh_opt.workflow.bounding import compute_bound

ROOT = Path(__file__).resolve().parent.parent

AREA = 20.0
TARGETS = {
    "exhaustive N=8, M=2": ("exhaustive", 8, 2, 2.0),
    "exhaustive N=10, M=2": ("exhaustive", 10, 2, 60.0),
    "exhaustive N=14, M=2 (median)": ("exhaustive", 14, 2, 60.0),
    "exhaustive N=10, M=3 (median)": ("exhaustive", 10, 3, 60.0),
    "assignment N=200, M=10": ("assignment", 200, 10, 10.0),
}
# Quality targets: (summary key, limit, "max" for an upper limit / "min" for a lower one, N
# range of the groups it is judged on).
QUALITY = {
    "route bound / exact optimum, median, each size where exhaustive runs <= 1.05":
        ("route_over_exhaustive_median", 1.05, "max"),
    "time lower bound / exact minimum completion, median, each size with N <= 10 >= 0.8":
        ("time_lb_over_min_completion_median", 0.8, "min"),
    "time lower bound never above the exact minimum completion (max <= 1)":
        ("time_lb_over_min_completion_max", 1.0 + 1e-9, "max"),
}
STEP = ["exhaustive", "assignment", "lp", "route"]


def mission(rng: np.random.Generator, n: int, m: int) -> dict[str, Any]:
    """One random scenario document of the family (module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        Randomness.
    n : int
        Targets.
    m : int
        Vehicles.

    Returns
    -------
    dict
        The document.
    """
    tour = 0.7124 * math.sqrt(n * AREA * AREA)
    return {
        "format": "crh-scenario/1", "name": f"bench-n{n}-m{m}", "mission_time": 4 * tour,
        "vehicles": [{"id": f"v{i}", "position": [float(x) for x in rng.uniform(0, AREA, 2)],
                      "speed": 1.0} for i in range(m)],
        "targets": [{"id": f"t{j}", "position": [float(x) for x in rng.uniform(0, AREA, 2)],
                     "reward": float(rng.uniform(40, 60)),
                     "deadline": float(rng.uniform(1, 2) * tour), "alpha": 0.5, "beta": 0.1,
                     "size": 0.1} for j in range(n)],
        "capture": {"d_star": 2.0, "p_max": 1.0, "p_min": 0.0, "decay": 2.0},
    }


def run_instance(model: StepModel, methods: list[str], repeats: int,
                 options: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Run the methods on one model; times are medians over ``repeats`` runs.

    Parameters
    ----------
    model : StepModel
        The model.
    methods : list of str
        Method names.
    repeats : int
        Runs per method (the machine is shared: medians).
    options : dict
        Per-method options.

    Returns
    -------
    dict
        One row: per-method bound, status, median time, evaluations; feasible value.
    """
    row: dict[str, Any] = {"n": model.num_targets, "m": model.num_vehicles}
    shared: dict[str, Any] = {}
    for name in methods:
        times = []
        res = None
        # The LP at N >= 100 takes seconds and varies little: one run.
        for _ in range(1 if name == "lp" and model.num_targets >= 100 else repeats):
            # The exhaustive search's time includes its incumbent heuristic: a fresh cache per
            # run (the relaxations report the heuristic's time separately, as feasible_s).
            cache = {} if name == "exhaustive" else shared
            res = compute_bound(model, name, options.get(name), cache)
            times.append(res.elapsed_s)
            if name == "exhaustive":
                shared.update(cache)
        assert res is not None
        row[name] = {
            "bound": res.bound, "status": res.status, "elapsed_s": statistics.median(times),
            "elapsed_all_s": times, "evaluations": res.evaluations,
            "min_completion_time": res.min_completion_time,
            "completion_time_of_best": res.completion_time_of_best,
        }
        if name == "exhaustive":
            row[name]["nodes"] = res.info.get("reward_nodes", 0) + res.info.get("time_nodes", 0)
            row[name]["unpruned_sequences"] = float(sequence_count(model.num_targets,
                                                                   model.num_vehicles))
        row["time_lower_bound"] = res.time_lower_bound
    # Every method shares one heuristic sequence per model (the exhaustive incumbent too); a
    # model every method refuses (moving targets) has none.
    feas = shared.get("feasible")
    row["feasible_value"] = None if feas is None else feas.value
    row["feasible_completion_time"] = None if feas is None else feas.completion_time
    row["feasible_s"] = None if feas is None else feas.elapsed_s
    return row


def ratio(a: float | None, b: float | None) -> float | None:
    """a / b, or None.

    Parameters
    ----------
    a : float or None
        Numerator.
    b : float or None
        Denominator.

    Returns
    -------
    float or None
        The ratio.
    """
    return None if a is None or b is None or b == 0 else a / b


def summarise(rows: list[dict[str, Any]], methods: list[str]) -> dict[str, Any]:
    """Medians and extremes over one (N, M) group of rows.

    Parameters
    ----------
    rows : list of dict
        Rows of `run_instance`.
    methods : list of str
        Methods run.

    Returns
    -------
    dict
        Summary figures.
    """
    out: dict[str, Any] = {"n": rows[0]["n"], "m": rows[0]["m"], "instances": len(rows)}
    for name in methods:
        t = [r[name]["elapsed_s"] for r in rows]
        ok = [r for r in rows if r[name]["bound"] is not None]
        out[f"{name}_median_s"] = statistics.median(t)
        out[f"{name}_max_s"] = max(t)
        out[f"{name}_ok"] = len(ok)
        out[f"{name}_bound_median"] = statistics.median([r[name]["bound"] for r in ok]) if ok \
            else None
        gaps = [ratio(r[name]["bound"], r["feasible_value"]) for r in ok]
        gaps = [g for g in gaps if g is not None]
        out[f"{name}_over_feasible_median"] = statistics.median(gaps) if gaps else None
        out[f"{name}_over_feasible_max"] = max(gaps) if gaps else None
    if "exhaustive" in methods:
        ex = [r for r in rows if r["exhaustive"]["bound"] is not None]
        for name in methods:
            if name == "exhaustive":
                continue
            g = [ratio(r[name]["bound"], r["exhaustive"]["bound"]) for r in ex
                 if r[name]["bound"] is not None]
            g = [x for x in g if x is not None]
            out[f"{name}_over_exhaustive_median"] = statistics.median(g) if g else None
            out[f"{name}_over_exhaustive_max"] = max(g) if g else None
        heur = [ratio(r["feasible_value"], r["exhaustive"]["bound"]) for r in ex]
        heur = [x for x in heur if x is not None]
        out["feasible_over_exhaustive_min"] = min(heur) if heur else None
        out["feasible_over_exhaustive_median"] = statistics.median(heur) if heur else None
        tl = [ratio(r["time_lower_bound"], r["exhaustive"]["min_completion_time"]) for r in ex
              if r["exhaustive"]["min_completion_time"] is not None]
        tl = [x for x in tl if x is not None]
        out["time_lb_over_min_completion_median"] = statistics.median(tl) if tl else None
        out["time_lb_over_min_completion_max"] = max(tl) if tl else None
        out["exhaustive_nodes_median"] = statistics.median(
            [r["exhaustive"]["nodes"] for r in ex]) if ex else None
        out["unpruned_sequences"] = rows[0]["exhaustive"]["unpruned_sequences"]
    tlf = [ratio(r["time_lower_bound"], r.get("feasible_completion_time")) for r in rows]
    tlf = [x for x in tlf if x is not None]
    out["time_lb_over_feasible_completion_median"] = statistics.median(tlf) if tlf else None
    return out


def fmt(x: Any, digits: int = 3) -> str:
    """Table cell.

    Parameters
    ----------
    x : Any
        Value.
    digits : int
        Significant digits for floats.

    Returns
    -------
    str
        The cell.
    """
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the report.

    Parameters
    ----------
    argv : list of str, optional
        Arguments.

    Returns
    -------
    int
        0.
    """
    return common.main("bench_bounds", __doc__ or "", configure, _report, argv, out="bounds")


def configure(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    parser.add_argument("--quick", action="store_true", help="fewer instances and sizes")
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--render", action="store_true",
                        help="rewrite the Markdown from the existing JSON and the other "
                             "reports' targets, run nothing")
    parser.add_argument("--response", action="store_true",
                        help="only print the response times (refusal, time limit, N = 200 "
                             "time bound)")


def _report(args: argparse.Namespace, command: str) -> common.Report:
    """Run the benchmark (or only the response times, or only re-render the report)."""
    if args.response:
        K.warm_up()
        warm_imports()
        print_response_times(response_times(args.seed))
        return common.Report(None, None)
    if args.render:
        doc = json.loads(Path(args.out).with_suffix(".json").read_text())
        doc["elsewhere"] = elsewhere_targets()
        return common.Report(doc, markdown(doc))
    jit_s = K.warm_up()
    warm_s = warm_imports()
    rng = np.random.default_rng(args.seed)
    quick = args.quick
    # (N, M, instances, repeats, methods)
    plan: list[tuple[int, int, int, int, list[str]]] = [
        (4, 2, 10, 3, STEP),
        (6, 2, 10, 3, STEP),
        (8, 2, 10, 3, STEP),
        (10, 2, 10, 1, STEP),
        (12, 2, 6, 1, STEP),
        (14, 2, 5, 1, ["exhaustive", "assignment", "lp"]),
        (6, 3, 6, 1, STEP),
        (8, 3, 4, 1, STEP),
        (10, 3, 5, 1, ["exhaustive", "assignment", "lp"]),
        (20, 2, 5, 1, ["assignment", "lp", "route"]),
        (50, 2, 4, 1, ["assignment", "lp"]),
        (50, 10, 3, 1, ["assignment", "lp"]),
        (100, 4, 3, 1, ["assignment", "lp"]),
        (200, 2, 3, 3, ["assignment", "lp"]),
        (200, 10, 3, 3, ["assignment", "lp"]),
        # Last, so that the groups above keep their instances: exhaustive search runs here too,
        # and the route DP only with max_vehicles raised (its default stops at M = 3).
        (6, 4, 6, 1, STEP),
        (8, 4, 4, 1, STEP),
        (6, 5, 4, 1, STEP),
    ]
    if quick:
        plan = [(n, m, max(2, k // 3), 1, meth) for n, m, k, _r, meth in plan
                if n <= 10 or (n == 200 and m == 10)]
        plan = [(n, m, k, r, [x for x in meth if n < 200 or x == "assignment"])
                for n, m, k, r, meth in plan]
    options = {"exhaustive": {"time_limit": 120.0}, "assignment": {"feasible_time": 2.0},
               "lp": {"time_limit": 120.0, "feasible_time": 2.0}, "route": {"max_vehicles": 5}}
    groups = []
    started = time.perf_counter()
    for n, m, count, repeats, methods in plan:
        rows = []
        for _ in range(count):
            model = step_model(parse(mission(rng, n, m)))
            rows.append(run_instance(model, methods, repeats, options))
        summary = summarise(rows, methods)
        groups.append({"n": n, "m": m, "methods": methods, "repeats": repeats,
                       "summary": summary, "rows": rows})
        print(f"N={n} M={m} ({count} instances): " + ", ".join(group_line(summary, name)
                                                            for name in methods), flush=True)
    shipped = []
    for path in sorted((ROOT / "scenarios").glob("*.json")):
        sc = load_scenario(path)
        model = step_model(sc)
        row = run_instance(model, ["exhaustive", "assignment", "lp"], 1, options)
        row["scenario"] = sc.name
        row["excluded"] = list(model.excluded_targets)
        cert = compute_bound(sc, "certified")
        row["certified"] = {"bound": cert.bound, "status": cert.status,
                            "elapsed_s": cert.elapsed_s}
        shipped.append(row)
        print(f"{sc.name}: " + ", ".join(
            f"{k} {fmt(row[k]['bound'], 7)} ({fmt(row[k]['elapsed_s'])} s)"
            for k in ("exhaustive", "assignment", "lp")), flush=True)
    total_s = time.perf_counter() - started
    response = response_times(args.seed)
    print_response_times(response)
    targets = evaluate_targets(groups)
    quality = evaluate_quality(groups)
    for t in quality:
        print(f"target {t['name']}: worst {fmt(t['worst'])} at N={t['worst_n']}, "
              f"M={t['worst_m']}: {'met' if t['met'] else 'NOT met'}")
    for t in targets:
        print(f"target {t['name']}: median {fmt(t['median_s'])} s, max {fmt(t['max_s'])} s "
              f"(limit {t['limit_s']:g} s): {'met' if t['met'] else 'NOT met'}")
    doc = {
        "command": command, "seed": args.seed, "quick": quick, "jit_s": jit_s, "warm_s": warm_s,
        "total_s": total_s, "machine": {"python": platform.python_version(),
                                        "platform": platform.platform(),
                                        "processor": platform.processor()},
        "targets": targets, "quality": quality, "groups": groups, "shipped": shipped,
        "elsewhere": elsewhere_targets(), "response": response,
    }
    return common.Report(doc, markdown(doc))


def elsewhere_targets() -> list[dict[str, Any]]:
    """The issue's targets that other benchmarks measure, read from their JSON reports.

    The certified bound's property check (`benchmarks.bench_certified`, thousands of simulated
    missions) and the team-scale sandwich (`benchmarks.bench_sandwich`) take an hour or more,
    so they write their own reports; this table repeats their figures so that every target
    of the bounds issue is in one place. A report that is missing is listed as such.

    Returns
    -------
    list of dict
        ``name``, ``measured`` (text), ``met`` (bool or None when not run) and ``source``.
    """
    out: list[dict[str, Any]] = []
    cert = ROOT / "reports" / "certified.json"
    if cert.exists():
        c = json.loads(cert.read_text())
        out.append({"name": "certified bound: no simulated mission above it, at least 5000 "
                            "missions", "source": "reports/certified.md",
                    "measured": f"{c['simulated_missions']} missions on {c['scenarios']} "
                                f"scenarios, {c['violations']} above; median bound / best "
                                f"simulated {c['bound_over_best_median']:.3f}",
                    "met": c["violations"] == 0 and c["simulated_missions"] >= 5000})
    else:
        out.append({"name": "certified bound property check", "source": "reports/certified.md",
                    "measured": "not run", "met": None})
    again = ROOT / "reports" / "certified_recheck.json"
    if again.exists():
        c = json.loads(again.read_text())
        out.append({"name": f"certified bound with {c['options']} (the sandwich's setting at "
                            f"m4n16 and m10n50): no stored simulation above it",
                    "source": "reports/certified_recheck.md",
                    "measured": f"{c['simulated_missions']} missions, {c['violations']} above; "
                                f"bound / default bound median "
                                f"{c['bound_over_default_median']:.3f}",
                    "met": c["violations"] == 0 and c["simulated_missions"] >= 5000})
    sand = ROOT / "reports" / "sandwich.json"
    if sand.exists():
        for f in json.loads(sand.read_text())["families"]:
            if f.get("target") is None:
                continue
            out.append({"name": f"sandwich {f['family']}: certified / best feasible, median, "
                                f"<= {f['target']}", "source": "reports/sandwich.md",
                        "measured": f"{f['ratio_median']:.3f} (max {f['ratio_max']:.3f}, "
                                    f"{f['missions']} missions)", "met": f["met"]})
    else:
        out.append({"name": "sandwich at team scale", "source": "reports/sandwich.md",
                    "measured": "not run", "met": None})
    return out


def group_line(s: dict[str, Any], name: str) -> str:
    """One method's figures in a group, for the console.

    Parameters
    ----------
    s : dict
        The group summary.
    name : str
        Method.

    Returns
    -------
    str
        ``name bound in T s (max T'), /feasible R``.
    """
    return (f"{name} {fmt(s[f'{name}_bound_median'], 6)} in {fmt(s[f'{name}_median_s'])} s "
            f"(max {fmt(s[f'{name}_max_s'])}), /feasible {fmt(s[f'{name}_over_feasible_median'])}")


def response_times(seed: int) -> dict[str, Any]:
    """Wall-clock figures of three quick answers (the unit tests assert their work instead).

    - *refusal*: exhaustive search on N = 30, M = 2 with ``max_targets = 12`` (status
      ``too_large``, no node generated);
    - *time limit*: exhaustive search on N = 14, M = 2 with ``time_limit = 0.05`` (status
      ``time_limit``): its elapsed time, and how far past the limit it stopped;
    - *time bound*: `bounds.timebound.completion_time_lower_bound` at N = 200, M = 10, where
      the search is skipped (expanding the root alone exceeds its work budget).

    Parameters
    ----------
    seed : int
        Seed of the instances (the benchmark family).

    Returns
    -------
    dict
        ``refusal_s``, ``time_limit_s``, ``time_limit_over_s``, ``time_limit_status``,
        ``time_bound_s``.
    """
    from bounds.timebound import completion_time_lower_bound

    rng = np.random.default_rng(seed)
    big = step_model(parse(mission(rng, 30, 2)))
    refused = compute_bound(big, "exhaustive", {"max_targets": 12})
    hard = step_model(parse(mission(rng, 14, 2)))
    limit = 0.05
    stopped = compute_bound(hard, "exhaustive", {"time_limit": limit, "feasible_time": 0.02})
    wide = step_model(parse(mission(rng, 200, 10)))
    started = time.perf_counter()
    completion_time_lower_bound(wide)
    return {"refusal_s": refused.elapsed_s, "refusal_status": refused.status,
            "time_limit_s": stopped.elapsed_s, "time_limit_over_s": stopped.elapsed_s - limit,
            "time_limit_status": stopped.status, "time_bound_s": time.perf_counter() - started}


def print_response_times(r: dict[str, Any]) -> None:
    """Print `response_times`' figures, one line each."""
    print(f"response: exhaustive refuses N = 30 > max_targets in {fmt(r['refusal_s'])} s "
          f"({r['refusal_status'].split(':')[0]})")
    print(f"response: exhaustive with time_limit = 0.05 s stops after {fmt(r['time_limit_s'])} "
          f"s ({fmt(r['time_limit_over_s'])} s past it; {r['time_limit_status'].split(':')[0]})")
    print(f"response: completion-time lower bound at N = 200, M = 10 in "
          f"{fmt(r['time_bound_s'])} s")


def warm_imports() -> float:
    """Run every method once on a tiny model so that library imports (ortools, cvxpy,
    networkx) and first-call costs are not in the first timed row.

    Returns
    -------
    float
        Seconds spent.
    """
    started = time.perf_counter()
    model = step_model(parse(mission(np.random.default_rng(0), 3, 2)))
    shared: dict[str, Any] = {}
    for name in ("exhaustive", "assignment", "lp"):
        compute_bound(model, name, {"feasible_time": 0.01}, shared)
    return time.perf_counter() - started


def evaluate_targets(groups: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The issue's speed targets against the measured times.

    Parameters
    ----------
    groups : list of dict
        The benchmark groups.

    Returns
    -------
    list of dict
        One entry per target that was measured.
    """
    out = []
    for name, (method, n, m, limit) in TARGETS.items():
        for g in groups:
            if g["n"] == n and g["m"] == m and method in g["methods"]:
                t = [r[method]["elapsed_s"] for r in g["rows"]]
                ok = all(r[method]["bound"] is not None for r in g["rows"])
                out.append({"name": name, "limit_s": limit, "median_s": statistics.median(t),
                            "max_s": max(t), "instances": len(t), "all_finished": ok,
                            "met": ok and max(t) <= limit})
    return out


def evaluate_quality(groups: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The issue's quality targets on every group that measured them.

    Parameters
    ----------
    groups : list of dict
        The benchmark groups.

    Returns
    -------
    list of dict
        One entry per target: the worst group's figure, where it was, and whether it holds.
    """
    out = []
    for name, (key, limit, kind) in QUALITY.items():
        vals = [(g["summary"].get(key), g["n"], g["m"]) for g in groups
                if g["summary"].get(key) is not None and (g["n"] <= 10 or "time" not in key)]
        if not vals:
            continue
        worst = max(vals) if kind == "max" else min(vals)
        met = worst[0] <= limit if kind == "max" else worst[0] >= limit
        out.append({"name": name, "worst": worst[0], "worst_n": worst[1], "worst_m": worst[2],
                    "met": met, "per_group": [{"n": n, "m": m, "value": v}
                                              for v, n, m in vals]})
    return out


def markdown(doc: dict[str, Any]) -> str:
    """The Markdown report.

    Parameters
    ----------
    doc : dict
        The JSON document.

    Returns
    -------
    str
        Markdown text.
    """
    lines = [
        "# Step-model bounds: values, gaps and times",
        "",
        f"Command: `{doc['command']}` (seed {doc['seed']}; {doc['machine']['platform']}, "
        f"Python {doc['machine']['python']}; 2 cores shared with other work, so times are "
        f"medians over repeats and instances).",
        "",
        f"Kernel compile/cache load, excluded from every time below: {doc['jit_s']:.2f} s "
        f"(a cold compile, once per checkout, takes about 17 s); first-call imports: "
        f"{doc['warm_s']:.2f} s. "
        f"Whole run: {doc['total_s']:.0f} s.",
        "",
        "Family: " + " ".join(__doc__.split("Instance family (seeded): ")[1].split()),
        "",
        "## Targets of the issue",
        "",
        "| target | limit (s) | median (s) | max (s) | instances | met |",
        "|---|---|---|---|---|---|",
    ]
    for t in doc["targets"]:
        lines.append(f"| {t['name']} | {t['limit_s']:g} | {t['median_s']:.3g} | "
                     f"{t['max_s']:.3g} | {t['instances']} | "
                     f"{'yes' if t['met'] else 'NO'} |")
    lines += ["", "| quality target | worst group | where | met | per group (N, M: value) |",
              "|---|---|---|---|---|"]
    for t in doc.get("quality", []):
        per = "; ".join(f"{g['n']},{g['m']}: {g['value']:.3f}" for g in t["per_group"])
        lines.append(f"| {t['name']} | {t['worst']:.3f} | N={t['worst_n']}, M={t['worst_m']} "
                     f"| {'yes' if t['met'] else 'NO'} | {per} |")
    lines += ["", "| target measured by another benchmark | measured | met | report |",
              "|---|---|---|---|"]
    for t in doc.get("elsewhere", []):
        met = "-" if t["met"] is None else ("yes" if t["met"] else "NO")
        lines.append(f"| {t['name']} | {t['measured']} | {met} | `{t['source']}` |")
    if doc.get("response"):
        r = doc["response"]
        lines += ["", "Response times (wall clock; the unit tests check the work instead): "
                  f"exhaustive refuses N = 30 > max_targets in {r['refusal_s']:.3g} s; with "
                  f"time_limit = 0.05 s it stops after {r['time_limit_s']:.3g} s; the "
                  f"completion-time lower bound at N = 200, M = 10 takes {r['time_bound_s']:.3g} "
                  "s (its search skipped)."]
    lines += [
        "",
        "## Exhaustive search and the relaxations where it runs",
        "",
        "Ratios are per instance, then median (max) over the instances. `asg/ex`, `lp/ex`,",
        "`route/ex`: how far each relaxation is above the exact optimum; `feas/ex`: the",
        "heuristic's value over the optimum (min); `tlb/mct`: the time lower bound",
        "(`bounds.timebound`) over the exact minimum completion time (median; must be <= 1);",
        "nodes: partial sequences generated by branch",
        "and bound (both searches) against the unpruned count N! (M(M-1))^N.",
        "The route bound runs with `max_vehicles=5` (its default, 3, gives the assignment",
        "bound at M >= 4); the family's vehicles share one speed and capture parameters, so",
        "at M >= 4 it pools the moved vehicles (`bounds.route`, *Interchangeable vehicles*).",
        "",
        "| N | M | inst. | exhaustive s, median (max) | nodes (median) | unpruned | "
        "asg/ex | lp/ex | route/ex | feas/ex min | tlb/mct | assignment s | lp s | route s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for g in doc["groups"]:
        s = g["summary"]
        if "exhaustive" not in g["methods"]:
            continue
        lines.append(
            f"| {s['n']} | {s['m']} | {s['instances']} | {s['exhaustive_median_s']:.3g} "
            f"({s['exhaustive_max_s']:.3g}) | {fmt(s['exhaustive_nodes_median'])} | "
            f"{s['unpruned_sequences']:.3g} | {fmt(s['assignment_over_exhaustive_median'])} "
            f"({fmt(s['assignment_over_exhaustive_max'])}) | "
            f"{fmt(s['lp_over_exhaustive_median'])} ({fmt(s['lp_over_exhaustive_max'])}) | "
            f"{fmt(s.get('route_over_exhaustive_median'))} "
            f"({fmt(s.get('route_over_exhaustive_max'))}) | "
            f"{fmt(s['feasible_over_exhaustive_min'])} | "
            f"{fmt(s['time_lb_over_min_completion_median'])} | "
            f"{s['assignment_median_s']:.3g} | {s['lp_median_s']:.3g} | "
            f"{fmt(s.get('route_median_s'))} |")
    lines += [
        "",
        "## Every size: bounds over a feasible sequence's value",
        "",
        "`bound/feas`: upper bound over the value of the heuristic sequence (`bounds.feasible`),",
        "median (max): the optimum lies between the two, so this is the most the bound can be",
        "above it. `tlb/feas time`: time lower bound over the heuristic sequence's completion.",
        "",
        "| N | M | inst. | assignment s, median (max) | lp s, median (max) | "
        "assignment/feas | lp/feas | route/feas | exhaustive/feas | tlb/feas time |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for g in doc["groups"]:
        s = g["summary"]
        has_lp = "lp" in g["methods"]
        has_ex = "exhaustive" in g["methods"]
        lines.append(
            f"| {s['n']} | {s['m']} | {s['instances']} | {s['assignment_median_s']:.3g} "
            f"({s['assignment_max_s']:.3g}) | "
            + (f"{s['lp_median_s']:.3g} ({s['lp_max_s']:.3g})" if has_lp else "-") + " | "
            f"{fmt(s['assignment_over_feasible_median'])} "
            f"({fmt(s['assignment_over_feasible_max'])}) | "
            + (f"{fmt(s['lp_over_feasible_median'])} ({fmt(s['lp_over_feasible_max'])})"
               if has_lp else "-") + " | "
            + (f"{fmt(s['route_over_feasible_median'])} ({fmt(s['route_over_feasible_max'])})"
               if "route" in g["methods"] else "-") + " | "
            + (f"{fmt(s['exhaustive_over_feasible_median'])}" if has_ex else "-") + " | "
            f"{fmt(s['time_lb_over_feasible_completion_median'])} |")
    lines += [
        "",
        "## Shipped scenarios",
        "",
        "Targets appearing after t = 0 are not in any step-model bound (column `excluded`);",
        "the certified bound (`bounds.certified`, the simulator's model, every target known in",
        "hindsight) is beside them: it bounds a different quantity, so it may be below them.",
        "",
        "| scenario | exhaustive | assignment | lp | completion of best | min completion | "
        "time lower bound | exhaustive s | excluded | certified | certified s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["shipped"]:
        ex = r["exhaustive"]
        lines.append(
            f"| {r['scenario']} | {fmt(ex['bound'], 7)} | {fmt(r['assignment']['bound'], 7)} | "
            f"{fmt(r['lp']['bound'], 7)} | {fmt(ex['completion_time_of_best'], 6)} | "
            f"{fmt(ex['min_completion_time'], 6)} | {fmt(r['time_lower_bound'], 6)} | "
            f"{ex['elapsed_s']:.3g} | {', '.join(r['excluded']) or '-'} | "
            f"{fmt(r['certified']['bound'], 7)} | {r['certified']['elapsed_s']:.3g} |")
    lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())

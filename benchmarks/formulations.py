"""Formulation study: CRH formulations against the exhaustive-search bound, and CRH
against the explicit-assignment baseline on missions with emerging targets and failures.

Usage::

    python -m benchmarks.formulations [--seeds 200] [--policy-seeds 60] [--workers 2]

Runs two resumable sweeps (JSONL under ``reports/sweeps/``) and writes
``reports/formulations.md`` / ``.json`` / ``.png``. Every figure in the report is computed from the
sweep rows; the verdicts against the issue's targets are computed, not typed.
"""

from __future__ import annotations

import argparse
import statistics

from benchmarks import common
from crh_opt.render.sweep_report import markdown, write_report
from crh_opt.workflow.sweep import code_version, read_rows, run_sweep
from crh_opt.workflow.sweep_report import summarize
from crh_opt.workflow.tasks import expand

ROOT = common.ROOT

FORMULATIONS = ["paper", "consistent", "turn-cost", "turn-cost:turn_weight=3", "wait",
                "lookahead", "lookahead:discount=0.8", "lookahead-visits",
                "lookahead-visits:lookahead_exact=3", "recommended"]
POLICY_FAMILIES = ["m2n6-emerging", "m3n6-failures", "m3n6-emerging-failures"]
POLICIES = [("crh", "paper"), ("crh", "recommended"), ("assignment", "-")]


def _verdicts(rows: list[dict]) -> list[str]:
    """The issue's targets for `recommended`, with `paper` beside it, from the rows."""
    lines = ["## Targets (2 vehicles, 4 targets, 20 x 20, T = 120: family m2n4)", "",
             "| formulation | missions | mean reward/bound | worst | time ratio mean | max | "
             "share with time ratio <= 1.10 | verdict |", "|---|---|---|---|---|---|---|---|"]
    for form in ("recommended", "paper"):
        rs = [r for r in rows if r["formulation"] == form and r.get("reward_ratio") is not None]
        if not rs:
            continue
        ratio = [r["reward_ratio"] for r in rs]
        ratios = (r.get("time_ratio_to_best", r.get("time_ratio")) for r in rs)
        times = [t for t in ratios if t is not None]
        share = sum(t <= 1.10 for t in times) / len(times) if times else 0.0
        mean_ok, worst_ok = statistics.fmean(ratio) >= 0.95, min(ratio) >= 0.85
        time_mean_ok = bool(times) and statistics.fmean(times) <= 1.10
        verdict = ("reward targets met" if mean_ok and worst_ok else "reward targets NOT met")
        verdict += ("; time ratio <= 1.10 on average" if time_mean_ok
                    else "; time ratio above 1.10 on average")
        verdict += ("" if share == 1.0 else f", on {100 * share:.1f} % of missions")
        lines.append(f"| {form} | {len(rs)} | {statistics.fmean(ratio):.4f} | {min(ratio):.4f} | "
                     f"{statistics.fmean(times):.4f} | {max(times):.4f} | {100 * share:.1f} % | "
                     f"{verdict} |")
    return [*lines, ""]


def _choice(rows: list[dict]) -> list[str]:
    """Which formulation the measurement picks, and what `recommended` currently is."""
    from crh_opt.crh import FORMULATIONS as REGISTRY

    groups = [g for g in summarize(rows) if g["reward_ratio"]["n"]]
    ranked = sorted(groups, key=lambda g: (g["reward_ratio"]["min"] >= 0.85,
                                           g["reward_ratio"]["mean"]), reverse=True)
    best = next((g for g in ranked if g["formulation"] != "recommended"), None)
    rec = REGISTRY["recommended"]
    lines = ["## Choice of `recommended`", "",
             f"`recommended` is currently: {rec.description} Ranking the other formulations "
             "by (worst mission >= 0.85, then mean reward/bound), the best is "
             f"`{best['formulation'] if best else '-'}` (mean "
             f"{best['reward_ratio']['mean']:.4f}, worst {best['reward_ratio']['min']:.4f})."
             if best else "", ""]
    return lines


def _policy_table(rows: list[dict]) -> list[str]:
    """CRH against the assignment baseline, mission by mission, per family."""
    lines = ["## Hedge-and-react (CRH) against estimate-and-plan (assignment)", "",
             "Same missions (family, seed) under each policy; reward is the expected reward "
             "collected. 'CRH wins' counts missions where CRH collected more.", "",
             "| family | missions | assignment mean | CRH paper mean | CRH recommended mean | "
             "recommended - assignment | recommended wins | paper wins |",
             "|---|---|---|---|---|---|---|---|"]
    for fam in POLICY_FAMILIES:
        by = {}
        for r in rows:
            if r["family"] == fam:
                by.setdefault((r["policy"], r["formulation"]), {})[r["seed"]] = r["reward"]
        base = by.get(("assignment", "-"), {})
        rec = by.get(("crh", "recommended"), {})
        pap = by.get(("crh", "paper"), {})
        seeds = sorted(set(base) & set(rec) & set(pap))
        if not seeds:
            continue
        a = [base[s] for s in seeds]
        c = [rec[s] for s in seeds]
        p = [pap[s] for s in seeds]
        diff = statistics.fmean(c) - statistics.fmean(a)
        lines.append(
            f"| {fam} | {len(seeds)} | {statistics.fmean(a):.3f} | {statistics.fmean(p):.3f} | "
            f"{statistics.fmean(c):.3f} | {diff:+.3f} ({100 * diff / statistics.fmean(a):+.1f} %)"
            f" | {sum(x > y for x, y in zip(c, a, strict=True))}/{len(seeds)} | "
            f"{sum(x > y for x, y in zip(p, a, strict=True))}/{len(seeds)} |")
    return [*lines, ""]


def main(argv: list[str] | None = None) -> int:
    """Run both sweeps and write the report.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0.
    """
    return common.main("formulations", __doc__ or "", configure, run_benchmark, argv)


def configure(ap: argparse.ArgumentParser) -> None:
    """The study's options."""
    ap.add_argument("--seeds", type=int, default=200, help="m2n4 missions per formulation")
    ap.add_argument("--policy-seeds", type=int, default=60, help="missions per policy family")
    ap.add_argument("--workers", type=int, default=2)


def run_benchmark(args: argparse.Namespace, command: str) -> common.Report:
    """Run both sweeps and make the report (the sweep summary, the verdicts, the policies)."""
    sweeps = ROOT / "reports" / "sweeps"
    sweeps.mkdir(parents=True, exist_ok=True)
    a_path, b_path = sweeps / "formulations_m2n4.jsonl", sweeps / "policies.jsonl"
    a = expand(["m2n4"], range(args.seeds), formulations=FORMULATIONS, bound="exhaustive")
    stats_a = run_sweep(a, a_path, workers=args.workers)
    b = [t for pol, form in POLICIES
         for t in expand(POLICY_FAMILIES, range(args.policy_seeds), formulations=[form],
                         policies=[pol])]
    stats_b = run_sweep(b, b_path, workers=args.workers)
    rows_a, rows_b = read_rows(a_path), read_rows(b_path)
    version = code_version()  # report only this code's rows, even if the files hold older ones
    keys_a, keys_b = {t.key(version) for t in a}, {t.key(version) for t in b}
    rows_a = [r for r in rows_a if r["key"] in keys_a]
    rows_b = [r for r in rows_b if r["key"] in keys_b]
    extra = [
        *_verdicts(rows_a),
        *_choice(rows_a),
        *_policy_table(rows_b),
        "## Per formulation and policy, all families", "",
        markdown(summarize(rows_b), "Policy sweep (no bound: emerging targets are outside the "
                 "step model)", command).split("\n", 3)[3],
        f"Code version: `{version}`. Throughput: formulation sweep {stats_a.ran} missions in "
        f"{stats_a.elapsed_s:.1f} s, "
        f"policy sweep {stats_b.ran} in {stats_b.elapsed_s:.1f} s (2 worker processes; 0 means "
        "every row was already in the sweep file). Sweep files: `reports/sweeps/`.",
    ]
    # The sweep report's figure (it also writes the summary's .md and .json, which the
    # report written next replaces with the same text and a fuller document).
    summary = write_report(rows_a, args.out, "CRH formulations compared", command, extra=extra)
    doc = {"format": "crh-sweep-summary/1", "groups": summary,
           "policy_groups": summarize(rows_b)}
    for g in summary:
        print(f"{g['formulation']:28} mean {g['reward_ratio']['mean']:.4f} worst "
              f"{g['reward_ratio']['min']:.4f} time {g['time_ratio_to_best']['mean']:.3f}/"
              f"{g['time_ratio_to_best']['max']:.3f} visited {g['stationary_share']:.3f}")
    print("\n".join(_policy_table(rows_b)))
    return common.Report(doc, markdown(summary, "CRH formulations compared", command, extra),
                         files=[args.out + ".png"])


if __name__ == "__main__":
    raise SystemExit(main())

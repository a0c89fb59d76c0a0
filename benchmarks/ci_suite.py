"""CI benchmark suite: a small fixed set of missions, tracked across commits.

Usage::

    python benchmarks/ci_suite.py                    # run, write reports/bench*.json, gate
    python benchmarks/ci_suite.py --update-baseline  # accept the current quality figures

Writes two files in the format github-action-benchmark reads (``tool: customBiggerIsBetter`` and
``tool: customSmallerIsBetter``): ``reports/bench.json`` with the quality figures (CRH reward over
the exhaustive-search bound, per case and on average; bigger is better) and
``reports/bench_times.json`` with wall times (smaller is better).

Quality figures are deterministic (fixed scenarios and seeds), so they are compared with the
committed ``benchmarks/baseline.json``: the run fails (exit 1) when a figure falls more than
``TOLERANCE`` below its baseline. The tolerance absorbs floating-point differences between
machines, which can flip a near-tie in P_k's argmax; a real regression moves figures by more.
Times are recorded, never gated. To change the baseline on purpose (a better formulation, a
deliberate model change), run with ``--update-baseline`` and commit ``benchmarks/baseline.json``
together with the change, saying why in the commit message.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from crh_opt import load_scenario, simulate  # noqa: E402
from crh_opt.families import FAMILIES  # noqa: E402
from crh_opt.fileio import atomic_write_text  # noqa: E402

BASELINE = ROOT / "benchmarks" / "baseline.json"
TOLERANCE = 0.02
FORMULATIONS = ("paper", "recommended")
FAMILY_SEEDS = range(8)


def cases() -> list:  # type: ignore[type-arg]
    """The fixed missions: the shipped Table-I cases, Fig. 3, and 8 members of family m2n4.

    Returns
    -------
    list of Scenario
        The suite's scenarios.
    """
    shipped = [load_scenario(ROOT / "scenarios" / f"table1_case{k}.json") for k in range(1, 6)]
    shipped.append(load_scenario(ROOT / "scenarios" / "paper_fig3.json"))
    return shipped + [FAMILIES["m2n4"].generate(s) for s in FAMILY_SEEDS]


def run() -> tuple[dict[str, float], dict[str, float]]:
    """Run every case under every formulation.

    Returns
    -------
    tuple of dict
        Quality figures (name -> reward/bound) and times (name -> seconds).
    """
    from bounds import compute_bound

    quality: dict[str, float] = {}
    times: dict[str, float] = {}
    for sc in cases():
        started = time.perf_counter()
        bound = compute_bound(sc, "exhaustive")
        times[f"bound exhaustive {sc.name}"] = time.perf_counter() - started
        for form in FORMULATIONS:
            started = time.perf_counter()
            res = simulate(sc, formulation=form)
            times[f"mission {form} {sc.name}"] = time.perf_counter() - started
            quality[f"reward/bound {form} {sc.name}"] = res.total_reward / bound.bound
    for form in FORMULATIONS:
        vals = [v for k, v in quality.items() if k.startswith(f"reward/bound {form} ")]
        quality[f"reward/bound {form} mean"] = statistics.fmean(vals)
        quality[f"reward/bound {form} worst"] = min(vals)
    return quality, times


def main(argv: list[str] | None = None) -> int:
    """Run the suite, write the benchmark files and gate on the baseline.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0 when no quality figure regressed beyond the tolerance, else 1.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--update-baseline", action="store_true",
                    help="write the current quality figures to benchmarks/baseline.json")
    args = ap.parse_args(argv)
    started = time.perf_counter()
    quality, times = run()
    times["suite total"] = time.perf_counter() - started
    bigger = [{"name": k, "unit": "ratio", "value": round(v, 6)} for k, v in quality.items()]
    smaller = [{"name": k, "unit": "s", "value": round(v, 4)} for k, v in times.items()]
    atomic_write_text(ROOT / "reports" / "bench.json", json.dumps(bigger, indent=1) + "\n")
    atomic_write_text(ROOT / "reports" / "bench_times.json", json.dumps(smaller, indent=1) + "\n")
    print(f"suite ran in {times['suite total']:.1f} s; "
          + ", ".join(f"{k}: {v:.4f}" for k, v in quality.items() if k.endswith(("mean", "worst"))))
    if args.update_baseline:
        atomic_write_text(BASELINE, json.dumps(
            {"tolerance": TOLERANCE, "figures": {k: round(v, 6) for k, v in quality.items()}},
            indent=1, sort_keys=True) + "\n")
        print(f"baseline updated: {BASELINE}")
        return 0
    if not BASELINE.exists():
        print(f"no baseline at {BASELINE}: run with --update-baseline", file=sys.stderr)
        return 1
    base = json.loads(BASELINE.read_text())["figures"]
    failed = []
    for name, ref in sorted(base.items()):
        value = quality.get(name)
        if value is None:
            failed.append(f"{name}: missing (baseline {ref:.4f})")
        elif value < ref - TOLERANCE:
            failed.append(f"{name}: {value:.4f} < baseline {ref:.4f} - {TOLERANCE}")
        elif value > ref + TOLERANCE:
            print(f"improved: {name}: {value:.4f} > baseline {ref:.4f} (update the baseline)")
    for line in failed:
        print(f"REGRESSION {line}", file=sys.stderr)
    print(f"baseline check: {len(base) - len(failed)} figures within tolerance, "
          f"{len(failed)} regressed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())

"""CI benchmark suite: a small fixed set of missions, tracked across commits.

Usage (from the repository root)::

    python -m benchmarks.ci_suite                    # run, write reports/bench*.json, gate
    python -m benchmarks.ci_suite --update-baseline  # accept the current figures and ratios

Writes two files in the format github-action-benchmark reads (``tool: customBiggerIsBetter`` and
``tool: customSmallerIsBetter``): ``reports/bench.json`` with the quality figures (CRH reward over
the exhaustive-search bound, per case and on average; bigger is better) and
``reports/bench_times.json`` with the time ratios (smaller is better) and the raw seconds.

Quality figures are deterministic (fixed scenarios and seeds), so they are compared with the
committed ``benchmarks/baseline.json``: the run fails (exit 1) when a figure falls more than
``TOLERANCE`` below its baseline. The tolerance absorbs floating-point differences between
machines, which can flip a near-tie in P_k's argmax; a real regression moves figures by more.

Times are gated too, but machines differ and CI machines are noisy, so no time is compared in
seconds. Every timing is the process CPU time (`time.process_time`: other processes on the
machine do not count) of the fastest of ``REPEATS`` runs, divided by the fastest CPU time of a
fixed reference computation (`reference_workload`: numpy element-wise work and a plain Python
loop, single-threaded) measured right before it: a shared machine's speed drifts during a run
(one fresh-clone run measured the reference 1.6x faster at its start than at its end), and an
adjacent reference cancels that drift where one measured at the start cannot. The run fails when
a ratio exceeds ``TIME_LIMIT`` (1.5) times its baseline ratio. Timings shorter than
``MIN_GATED`` times the reference (four references, ~200 ms) are recorded but not gated: on this
class of shared machine a single mission's ratio of 1-4 references varied by up to 1.9x between
back-to-back runs of unchanged code (0-2 of the 50 gated figures over the limit in
each of four runs of one commit), while the per-formulation and per-method totals (10-35
references) stay within about 10 %, so the gate holds the totals and the longer computations.

To change the baseline on purpose (a better formulation, a deliberate model change, a faster or
knowingly slower solver), run with ``--update-baseline`` and commit ``benchmarks/baseline.json``
together with the change, saying why in the commit message.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from crh_opt import load_scenario, simulate
from crh_opt.fileio import atomic_write_text
from crh_opt.workflow.families import FAMILIES

ROOT = Path(__file__).resolve().parent.parent

BASELINE = ROOT / "benchmarks" / "baseline.json"
# The two files `main` writes in github-action-benchmark's format, published by
# .github/workflows/benchmarks.yml: quality figures (customBiggerIsBetter) and times
# (customSmallerIsBetter).
QUALITY_FILE = ROOT / "reports" / "bench.json"
TIMES_FILE = ROOT / "reports" / "bench_times.json"
TOLERANCE = 0.02
TIME_LIMIT = 1.5
MIN_GATED = 4.0
REPEATS = 5
FORMULATIONS = ("paper", "recommended")
FAMILY_SEEDS = range(8)

T = TypeVar("T")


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


def reference_workload() -> float:
    """The fixed reference computation every timing is divided by (about 0.1 s).

    Element-wise numpy (no BLAS, so no thread pool) and a plain Python loop: the two kinds of
    work a mission does outside numba's kernels. It must never change: changing it moves every
    ratio, so it would need a new baseline.

    Returns
    -------
    float
        A checksum (so that nothing is optimised away).
    """
    x = np.linspace(0.0, 1.0, 100_000)
    acc = 0.0
    for _ in range(20):
        acc += float(np.sum(np.sin(x) * np.exp(-x)))
    s = 0
    for i in range(150_000):
        s += i * i % 7
    return acc + s


def warm_up() -> None:
    """Run every case once, untimed (compiles or loads the kernels, warms lazy imports)."""
    from crh_opt.workflow.bounding import compute_bound

    for sc in cases():
        compute_bound(sc, "exhaustive")
        for form in FORMULATIONS:
            simulate(sc, formulation=form)


def min_time(fn: Callable[[], T], repeats: int) -> tuple[T, float]:
    """Run ``fn`` ``repeats`` times; its last value and the least CPU time of one run.

    Parameters
    ----------
    fn : callable
        The computation.
    repeats : int
        Runs (the minimum discards the runs slowed by other processes and the first call's
        cache loading).

    Returns
    -------
    tuple
        ``(value, seconds)``: process CPU seconds.
    """
    best = float("inf")
    value: Any = None
    for _ in range(repeats):
        started = time.process_time()
        value = fn()
        best = min(best, time.process_time() - started)
    return value, best


def run(repeats: int = REPEATS) -> tuple[dict[str, float], dict[str, float]]:
    """Run every case under every formulation.

    Parameters
    ----------
    repeats : int
        Runs per timed computation (missions are deterministic: only the time differs).

    Returns
    -------
    tuple of dict
        Quality figures (name -> reward/bound) and times (name -> CPU seconds; ``reference``
        is the reference computation's).
    """
    from crh_opt.workflow.bounding import compute_bound

    # The machine's speed drifts during a run (a shared VM: turbo at the start, neighbours
    # later), so each timing is divided by a reference measured right before it, and stored
    # scaled to the median reference: times[k] / times["reference"] is that per-item ratio.
    raw: dict[str, tuple[float, float]] = {}

    def timed(name: str, fn: Callable[[], T]) -> T:
        _, ref = min_time(reference_workload, 2)
        value, t = min_time(fn, repeats)
        raw[name] = (t, ref)
        return value

    # One untimed pass first, in a child process: a fresh clone compiles its numba kernels there
    # (over a minute) and writes them to the on-disk cache, so that this process loads them
    # like every later run does. Measured: in a process that compiled the kernels itself the
    # reference runs ~1.8x faster and the missions slower, so the ratios there are off by more
    # than the 1.5x gate; a process that loaded them from the cache agrees with the baseline.
    subprocess.run([sys.executable, "-c", "from benchmarks.ci_suite import warm_up; warm_up()"],
                   check=True, cwd=ROOT)
    # And the same pass here, so that lazy imports and first-call costs are not timed.
    warm_up()
    quality: dict[str, float] = {}
    for sc in cases():
        bound = timed(f"bound exhaustive {sc.name}", lambda sc=sc: compute_bound(sc, "exhaustive"))
        for form in FORMULATIONS:
            res = timed(f"mission {form} {sc.name}",
                        lambda sc=sc, form=form: simulate(sc, formulation=form))
            quality[f"reward/bound {form} {sc.name}"] = res.total_reward / bound.bound
    for form in FORMULATIONS:
        vals = [v for k, v in quality.items() if k.startswith(f"reward/bound {form} ")]
        quality[f"reward/bound {form} mean"] = statistics.fmean(vals)
        quality[f"reward/bound {form} worst"] = min(vals)
    reference = statistics.median(ref for _, ref in raw.values())
    times = {k: t * reference / ref for k, (t, ref) in raw.items()}
    for group in ["bound exhaustive", *(f"mission {f}" for f in FORMULATIONS)]:
        times[f"{group} total"] = sum(v for k, v in times.items() if k.startswith(f"{group} "))
    times["reference"] = reference
    return quality, times


def check(name: str, values: dict[str, float], base: dict[str, float],
          worse: Callable[[float, float], bool], describe: str) -> list[str]:
    """Compare figures with their baselines.

    Parameters
    ----------
    name : str
        What the figures are (for the messages).
    values : dict
        This run's figures.
    base : dict
        The baseline's figures.
    worse : callable
        ``(value, baseline) -> bool``: True when the value regressed.
    describe : str
        The limit, for the messages.

    Returns
    -------
    list of str
        One line per regressed or missing figure.
    """
    failed = []
    for key, ref in sorted(base.items()):
        value = values.get(key)
        if value is None:
            failed.append(f"{name} {key}: missing (baseline {ref:.4f})")
        elif worse(value, ref):
            failed.append(f"{name} {key}: {value:.4f} vs baseline {ref:.4f} ({describe})")
    for key in sorted(set(values) - set(base)):
        print(f"new {name} (not in the baseline, not gated): {key}: {values[key]:.4f}")
    return failed


def main(argv: list[str] | None = None) -> int:
    """Run the suite, write the benchmark files and gate on the baseline.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0 when no quality figure and no time ratio regressed beyond its limit, else 1.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--update-baseline", action="store_true",
                    help="write the current quality figures and time ratios to "
                         "benchmarks/baseline.json")
    ap.add_argument("--repeats", type=int, default=REPEATS,
                    help=f"runs per timing, the minimum is kept (default {REPEATS})")
    ap.add_argument("--baseline-runs", type=int, default=1,
                    help="with --update-baseline: run the suite this many times and keep each "
                         "time ratio's largest (the baseline then holds the machine's noise)")
    args = ap.parse_args(argv)
    started = time.perf_counter()
    quality, times = run(args.repeats)
    reference = times.pop("reference")
    ratios = {k: v / reference for k, v in times.items()}
    for _ in range(1, args.baseline_runs if args.update_baseline else 1):
        again, more = run(args.repeats)
        if again != quality:
            print("quality figures differ between runs (they are deterministic)", file=sys.stderr)
            return 1
        ref = more.pop("reference")
        ratios = {k: max(v, more[k] / ref) for k, v in ratios.items()}
    total = time.perf_counter() - started
    bigger = [{"name": k, "unit": "ratio", "value": round(v, 6)} for k, v in quality.items()]
    smaller = [{"name": f"time/reference {k}", "unit": "ratio", "value": round(v, 4)}
               for k, v in ratios.items()]
    smaller += [{"name": f"cpu seconds {k}", "unit": "s", "value": round(v, 4)}
                for k, v in times.items()]
    smaller += [{"name": "cpu seconds reference", "unit": "s", "value": round(reference, 4)},
                {"name": "seconds suite total", "unit": "s", "value": round(total, 2)}]
    atomic_write_text(QUALITY_FILE, json.dumps(bigger, indent=1) + "\n")
    atomic_write_text(TIMES_FILE, json.dumps(smaller, indent=1) + "\n")
    print(f"suite ran in {total:.1f} s (reference computation {reference * 1e3:.1f} ms CPU); "
          + ", ".join(f"{k}: {v:.4f}" for k, v in quality.items() if k.endswith(("mean", "worst")))
          + "; " + ", ".join(f"{k}: {v:.2f}x ref" for k, v in ratios.items()
                             if k.endswith("total")))
    if args.update_baseline:
        atomic_write_text(BASELINE, json.dumps(
            {"tolerance": TOLERANCE, "figures": {k: round(v, 6) for k, v in quality.items()},
             "time_limit": TIME_LIMIT, "time_ratios": {k: round(v, 4) for k, v in ratios.items()},
             "reference_s": round(reference, 5)},
            indent=1, sort_keys=True) + "\n")
        print(f"baseline updated: {BASELINE}")
        return 0
    if not BASELINE.exists():
        print(f"no baseline at {BASELINE}: run with --update-baseline", file=sys.stderr)
        return 1
    baseline = json.loads(BASELINE.read_text())
    base = baseline["figures"]
    # The limits are the baseline's own: a baseline is accepted together with its gates.
    tolerance = float(baseline.get("tolerance", TOLERANCE))
    time_limit = float(baseline.get("time_limit", TIME_LIMIT))
    failed = check("quality", quality, base, lambda v, ref: v < ref - tolerance,
                   f"more than {tolerance} below")
    for name, ref in sorted(base.items()):
        if name in quality and quality[name] > ref + tolerance:
            print(f"improved: {name}: {quality[name]:.4f} > baseline {ref:.4f} "
                  "(update the baseline)")
    all_ratios = baseline.get("time_ratios", {})
    base_ratios = {k: v for k, v in all_ratios.items() if v >= MIN_GATED}  # the gated ones
    ungated = set(all_ratios) - set(base_ratios)
    failed += check("time/reference", {k: v for k, v in ratios.items() if k not in ungated},
                    base_ratios,
                    lambda v, ref: v > time_limit * ref, f"limit {time_limit}x the baseline")
    for line in failed:
        print(f"REGRESSION {line}", file=sys.stderr)
    checked = len(base) + len(base_ratios)
    print(f"baseline check: {checked - len(failed)} of {checked} figures and time ratios within "
          f"their limits, {len(failed)} regressed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())

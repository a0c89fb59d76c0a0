"""Time full missions on the shipped scenarios with the default solver (target: 5 s a mission).

Usage: python -m benchmarks.bench_simulate [--repeat N] [--out reports/simulate]

Writes ``OUT.md`` and ``OUT.json`` and prints the figures. Wall time is the whole
``crh_opt.simulate`` call in process; solver time is the result's own ``stats.solve_time_s``.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import crh_opt
from benchmarks import common
from benchmarks.common import ROOT, Report

TARGET_S = 5.0


def configure(ap: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    ap.add_argument("--repeat", type=int, default=5)


def run(args: argparse.Namespace, command: str) -> Report:
    """Time every shipped scenario; status 1 when the Fig. 4 target is missed."""
    rows = []
    for path in sorted((ROOT / "scenarios").glob("*.json")):
        sc = crh_opt.load_scenario(path)
        crh_opt.simulate(sc)  # warm-up: imports, caches
        walls, solves = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = crh_opt.simulate(sc)
            walls.append(time.perf_counter() - t0)
            solves.append(res.solve_time_s)
        rows.append(
            {
                "scenario": sc.name,
                "targets": len(sc.targets),
                "problems": res.problems_solved,
                "reward": res.total_reward,
                "completion_time": res.completion_time,
                "wall_s_median": statistics.median(walls),
                "solver_s_median": statistics.median(solves),
            }
        )
        print(
            f"{sc.name:14} P_k {res.problems_solved:4d}  wall {rows[-1]['wall_s_median']:.3f} s"
            f"  solver {rows[-1]['solver_s_median']:.3f} s  reward {res.total_reward:.3f}"
        )
    fig4 = next(r for r in rows if r["scenario"] == "paper_fig4")
    met = fig4["wall_s_median"] < TARGET_S
    print(
        f"paper_fig4 wall time {fig4['wall_s_median']:.3f} s (target < {TARGET_S} s): "
        f"{'met' if met else 'NOT met'}"
    )
    doc = {
        "python": platform.python_version(),
        "repeat": args.repeat,
        "solver": "grid (default options)",
        "rows": rows,
        "fig4_target_s": TARGET_S,
        "fig4_met": met,
    }
    lines = [
        f"# Mission wall time, default solver\n\nCommand: `{command}`\n",
        f"Median of {args.repeat} runs, in process, one core.\n",
        "| scenario | targets | P_k solved | wall s | solver s | expected reward |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['targets']} | {r['problems']} | "
            f"{r['wall_s_median']:.3f} | {r['solver_s_median']:.3f} | {r['reward']:.3f} |"
        )
    lines.append(
        f"\n`paper_fig4`: {fig4['wall_s_median']:.3f} s against the < {TARGET_S} s "
        f"target: **{'met' if met else 'not met'}**.\n"
    )
    return Report(doc, "\n".join(lines), status=0 if met else 1)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (`benchmarks.common.main`).

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0 when the Fig. 4 target is met, 1 otherwise.
    """
    return common.main("bench_simulate", __doc__ or "", configure, run, argv, out="simulate")


if __name__ == "__main__":
    raise SystemExit(main())

"""Speed microbenchmark: the grid at 360 headings (M = 2, N = 8) against factorised loops in C
and numba.

Usage: python -m benchmarks.bench_grid [--instances K] [--repeats R] [--out PREFIX]

Both references run the same factorised algorithm, what a careful programmer would write by
hand for M = 2: per vehicle, heading and target tabulate the arrival time, the lead's reward
and the two exponential factors of the helper term (the split of `solvers.factored`); then for
each of the 360 x 360 cells and each target compare the two arrival times and multiply-add the
pair's term, vehicle 1's headings in a contiguous, branch-free inner loop (so that it
vectorises). Their times include the tabulation, as the grid solver's ``elapsed_s`` includes
building its tables (and scoring its answer with the true J).

- **C** (`benchmarks/grid_ref.c`), the target's reference: compiled here, at run time, with
  ``cc -O3 -march=native`` into a temporary directory and loaded with ctypes; timed around the
  call alone (its arguments are prepared before the clock starts). It is built twice: with
  exactly those flags, and with ``-fno-trapping-math`` added, which changes no result (it only
  lets the compiler assume that floating-point operations raise no trap, clang's default) but
  without which GCC leaves the inner loop scalar. The faster of the two is the reference. With
  no C compiler (or a failed build) one line says so and the C columns are skipped.
- **numba** (`factorised_loop`): the same loop compiled with numba, the project's own
  reference of reports/scale.md.

All run on the same P_k instances (`benchmarks.bench_solvers_instances`, states of real
missions, ``paper`` and ``consistent`` formulations), on one core (threads pinned below),
after a warm-up. Repeats are interleaved (grid, each C build, numba, then again) so that load
from other processes falls on all alike, and each timed call follows a 1 ms sleep (`PAUSE_S`:
the scheduler then gives the process a fresh slice, so a call is rarely preempted on a loaded
machine); each figure is the median of its repeats, per instance, and the summary is the
median over instances. Wall times are the target's figure; CPU times (`time.thread_time`) are
printed beside them as a check that is blind to preemption. Every reference must agree with
the grid solver's best value to rounding on every instance; the script checks it.

Target: grid time <= 1.5 x the C loop's time. Prints every figure and writes PREFIX.md and
PREFIX.json (default reports/grid).
"""

from __future__ import annotations

import os

# One core, as the speed targets are stated: pin threads before numpy/numba start their pools.
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import ctypes  # noqa: E402
import functools  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numba as nb  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks import common  # noqa: E402
from benchmarks.bench_solvers_instances import make_instances  # noqa: E402
from crh_opt.crh.problem import PkProblem  # noqa: E402
from crh_opt.crh.solving import make_solver  # noqa: E402
from crh_opt.workflow.sweep import code_version  # noqa: E402
from solvers.features import features  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
RESOLUTION = 360
TARGET_RATIO = 1.5
C_SOURCE = ROOT / "benchmarks" / "grid_ref.c"
# The C builds: exactly the target's flags, and with -fno-trapping-math (no result changes;
# without it GCC will not if-convert the inner loop's selects, so it stays scalar).
C_BUILDS = ("-O3 -march=native", "-O3 -march=native -fno-trapping-math")
AGREE = 1e-9  # largest relative difference of best values still "rounding"
# A short sleep before each timed call: the scheduler then credits the process a fresh slice,
# so that on a loaded machine a 1-2 ms call is rarely preempted (without it, wall-time medians
# measured 2-5x the CPU time under load; with it they match the CPU time).
PAUSE_S = 0.001


@nb.njit(cache=True)
def _loop(angles, pos, reach, speeds, t_end, y, r_max, deadline, alpha, beta, offset, d_star,
          p_max, p_min, decay):  # pragma: no cover - compiled
    k = angles.shape[0]
    n = y.shape[0]
    tt = np.empty((2, n, k))    # travel time
    lt = np.empty((2, n, k))    # lead's time to the capture radius
    dd = np.empty((2, n, k))    # distance at the horizon's end
    rr = np.empty((2, n, k))    # reward if this vehicle leads
    gl = np.empty((2, n, k))    # exp(kappa (V_b lt_a + d* - ref)): lead factor (a = row)
    gh = np.empty((2, n, k))    # exp(-kappa (d_b - ref)): helper factor (b = row)
    for i in range(2):
        for j in range(n):
            for u in range(k):
                x = pos[i, 0] + math.cos(angles[u]) * reach[i] - y[j, 0]
                z = pos[i, 1] + math.sin(angles[u]) * reach[i] - y[j, 1]
                d = math.sqrt(x * x + z * z)
                dd[i, j, u] = d
                tt[i, j, u] = d / speeds[i]
                lt[i, j, u] = max(d - offset[j], 0.0) / speeds[i]
                tau = t_end + lt[i, j, u]
                if tau <= deadline[j]:
                    rr[i, j, u] = r_max[j] * (1.0 - alpha[j] * tau / deadline[j])
                else:
                    rr[i, j, u] = r_max[j] * (1.0 - alpha[j]) * math.exp(
                        -beta[j] * (tau - deadline[j]))
    # Reference points keep both factors finite (the same choice as solvers.factored).
    ref = np.empty((2, n))
    for a in range(2):
        b = 1 - a
        for j in range(n):
            lo = math.inf
            hi = -math.inf
            for u in range(k):
                s = speeds[b] * lt[a, j, u] + d_star[j, a, b]
                lo = min(lo, s, dd[b, j, u])
                hi = max(hi, s, dd[b, j, u])
            ref[a, j] = 0.5 * (lo + hi)
            for u in range(k):
                s = speeds[b] * lt[a, j, u] + d_star[j, a, b]
                gl[a, j, u] = math.exp(decay[j, a, b] * (s - ref[a, j]))
                gh[b, j, u] = math.exp(-decay[j, a, b] * (dd[b, j, u] - ref[a, j]))
    # Cells: vehicle 0's heading outer, vehicle 1's inner and contiguous, both cases computed
    # and selected without a branch so that the inner loop vectorises.
    best = -math.inf
    bi = 0
    bk = 0
    acc = np.empty(k)
    for i0 in range(k):
        acc[:] = 0.0
        for j in range(n):
            t0 = tt[0, j, i0]
            lt0 = lt[0, j, i0]
            d0 = dd[0, j, i0]
            r0 = rr[0, j, i0]
            gl0 = gl[0, j, i0]   # 0 leads, 1 helps
            gh0 = gh[0, j, i0]   # 1 leads, 0 helps
            ds01, px01, pn01 = d_star[j, 0, 1], p_max[j, 0, 1], p_min[j, 0, 1]
            ds10, px10, pn10 = d_star[j, 1, 0], p_max[j, 1, 0], p_min[j, 1, 0]
            v0, v1 = speeds[0], speeds[1]
            for i1 in range(k):
                hd = max(dd[1, j, i1] - v1 * lt0, 0.0)        # 0 leads
                p = px01 if hd < ds01 else pn01 + (px01 - pn01) * (gl0 * gh[1, j, i1])
                lead0 = r0 * p
                hd = max(d0 - v0 * lt[1, j, i1], 0.0)         # 1 leads
                p = px10 if hd < ds10 else pn10 + (px10 - pn10) * (gl[1, j, i1] * gh0)
                lead1 = rr[1, j, i1] * p
                acc[i1] += lead1 if tt[1, j, i1] < t0 else lead0
        for i1 in range(k):
            if acc[i1] > best:
                best = acc[i1]
                bi = i0
                bk = i1
    return best, bi, bk


def factorised_loop(problem: PkProblem, resolution: int = RESOLUTION) -> tuple[float, float]:
    """Time the factorised loop on ``problem``; returns (seconds, best value).

    Parameters
    ----------
    problem : PkProblem
        An M = 2 problem of the ``paper`` or ``consistent`` formulation.
    resolution : int
        Headings per vehicle.

    Returns
    -------
    tuple of float
        Wall time (tabulation included) and the best value over the grid.
    """
    if problem.num_vehicles != 2 or features(problem) - {"capture_offset"}:
        raise ValueError("the factorised loop models M = 2 paper/consistent problems only")
    tg = problem.targets
    started = time.perf_counter()
    angles = -np.pi + 2.0 * np.pi * np.arange(resolution) / resolution
    best, _, _ = _loop(angles, problem.positions, problem.reach, problem.speeds,
                       problem.time + problem.horizon, tg.positions, tg.r_max, tg.deadline,
                       tg.alpha, tg.beta, tg.capture_offset, tg.d_star, tg.p_max, tg.p_min,
                       tg.decay)
    return time.perf_counter() - started, float(best)


class CReference:
    """`benchmarks/grid_ref.c` built with one set of flags and loaded with ctypes.

    Parameters
    ----------
    library : pathlib.Path
        The shared object.
    """

    def __init__(self, library: Path) -> None:
        self._lib = ctypes.CDLL(str(library))
        fn = self._lib.grid_ref
        ptr, i32, f64 = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
        fn.restype = f64
        fn.argtypes = [i32, i32, ptr, ptr, ptr, ptr, f64, *([ptr] * 10), ptr, ptr]
        self._fn = fn

    def prepare(self, problem: PkProblem, resolution: int = RESOLUTION) -> tuple[Any, ...]:
        """The call's arguments for ``problem`` (made before the clock starts).

        Parameters
        ----------
        problem : PkProblem
            An M = 2 problem of the ``paper`` or ``consistent`` formulation.
        resolution : int
            Headings per vehicle.

        Returns
        -------
        tuple
            The arrays (kept alive) and the ctypes arguments.
        """
        tg = problem.targets
        angles = -np.pi + 2.0 * np.pi * np.arange(resolution) / resolution
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (
            angles, problem.positions, problem.reach, problem.speeds, tg.positions, tg.r_max,
            tg.deadline, tg.alpha, tg.beta, tg.capture_offset, tg.d_star, tg.p_max, tg.p_min,
            tg.decay)]
        ptrs = [a.ctypes.data for a in arrays]
        cells = (ctypes.c_int(), ctypes.c_int())
        args = (resolution, int(arrays[4].shape[0]), *ptrs[:4],
                float(problem.time + problem.horizon), *ptrs[4:], ctypes.byref(cells[0]),
                ctypes.byref(cells[1]))
        return arrays, cells, args

    def call(self, prepared: tuple[Any, ...]) -> float:
        """The best value over the grid (the call that is timed)."""
        return float(self._fn(*prepared[2]))


def build_references(folder: Path) -> tuple[dict[str, CReference], str]:
    """Compile `C_SOURCE` with each of `C_BUILDS` into ``folder``.

    Parameters
    ----------
    folder : pathlib.Path
        A temporary directory.

    Returns
    -------
    tuple
        ``(builds by flags, "")``, or ``({}, reason)`` when there is no compiler or a build
        fails.
    """
    cc = shutil.which("cc")
    if cc is None:
        return {}, "no C compiler (cc) on PATH"
    built: dict[str, CReference] = {}
    for i, flags in enumerate(C_BUILDS):
        library = folder / f"grid_ref_{i}.so"
        cmd = [cc, *flags.split(), "-shared", "-fPIC", str(C_SOURCE), "-o", str(library), "-lm"]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
        except (OSError, subprocess.SubprocessError) as exc:
            return {}, f"cc failed to run: {exc}"
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
            return {}, f"cc {flags} failed: {last}"
        built[flags] = CReference(library)
    return built, ""


def _timed(fn: Callable[[], Any]) -> tuple[float, float, Any]:
    """(wall s, CPU s, result) of one call, after `PAUSE_S` of sleep."""
    time.sleep(PAUSE_S)
    wall, cpu = time.perf_counter(), time.thread_time()
    result = fn()
    return time.perf_counter() - wall, time.thread_time() - cpu, result


def _instance_row(inst: Any, solver: Any, refs: dict[str, CReference],
                  repeats: int) -> dict[str, Any]:
    """Time the grid, every C build and the numba loop on one instance, interleaved."""
    problem = inst.problem
    prepared = {flags: ref.prepare(problem) for flags, ref in refs.items()}
    times: dict[str, list[tuple[float, float]]] = {"grid": [], "loop": []}
    times.update({flags: [] for flags in refs})
    best: dict[str, float] = {}
    for _ in range(repeats):
        _, cpu, result = _timed(lambda: solver.solve(problem))
        times["grid"].append((result.elapsed_s, cpu))
        best["grid"] = float(result.info["grid_objective"])
        for flags, ref in refs.items():
            wall, cpu, best[flags] = _timed(functools.partial(ref.call, prepared[flags]))
            times[flags].append((wall, cpu))
        _, cpu, (wall, best["loop"]) = _timed(lambda: factorised_loop(problem))
        times["loop"].append((wall, cpu))
    row: dict[str, Any] = {"seed": inst.seed, "step": inst.step, "formulation": inst.formulation}
    for key, pairs in times.items():
        row[_label(key) + "_ms"] = 1e3 * statistics.median(w for w, _ in pairs)
        row[_label(key) + "_cpu_ms"] = 1e3 * statistics.median(c for _, c in pairs)
        row[_label(key) + "_best"] = best[key]
    return row


def _label(key: str) -> str:
    """Row-key stem of a timed thing: ``grid``, ``loop``, ``c0``, ``c1`` (`C_BUILDS` order)."""
    return key if key in ("grid", "loop") else f"c{C_BUILDS.index(key)}"


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(1.0, abs(b))


def run(instances: int, repeats: int) -> dict[str, Any]:
    """Time the grid, the C loop and the numba loop on the same instances.

    Parameters
    ----------
    instances : int
        P_k instances (M = 2, N = 8).
    repeats : int
        Runs per instance (median kept).

    Returns
    -------
    dict
        The report document: ``ratio``/``loop_median_ms``/``met`` against the numba loop (as
        before), ``c_ratio``/``c_median_ms``/``c_met`` against the faster C build (None when C
        was skipped), per-build figures under ``c_builds``.
    """
    solver = make_solver("grid", {"resolution": RESOLUTION})
    insts = make_instances(0, 2, 8, instances)
    with tempfile.TemporaryDirectory(prefix="crh-grid-ref-") as tmp:
        refs, skipped = build_references(Path(tmp))
        for ref in refs.values():  # warm-up: load the compiled code, fault the pages in
            ref.call(ref.prepare(insts[0].problem))
        factorised_loop(insts[0].problem)
        solver.solve(insts[0].problem)
        rows = [_instance_row(inst, solver, refs, repeats) for inst in insts]
    return _summary(rows, refs, skipped, repeats)


def _summary(rows: list[dict[str, Any]], refs: dict[str, CReference], skipped: str,
             repeats: int) -> dict[str, Any]:
    """The report document from the per-instance rows."""
    def med(key: str) -> float:
        return statistics.median(r[key] for r in rows)

    grid_ms, loop_ms = med("grid_ms"), med("loop_ms")
    builds: list[dict[str, Any]] = []
    for flags in refs:
        c = _label(flags)
        builds.append({
            "flags": flags, "median_ms": med(f"{c}_ms"), "cpu_median_ms": med(f"{c}_cpu_ms"),
            "ratio": grid_ms / med(f"{c}_ms"),
            "cpu_ratio": med("grid_cpu_ms") / med(f"{c}_cpu_ms"),
            "best_value_max_rel_diff": max(_rel(r[f"{c}_best"], r["grid_best"]) for r in rows),
        })
    ref = min(builds, key=lambda b: b["median_ms"]) if builds else None
    return {
        "command": "python -m benchmarks.bench_grid", "code_version": code_version(),
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
        "compiler": _compiler() if refs else None, "c_skipped": skipped or None,
        "instances": len(rows), "repeats": repeats, "resolution": RESOLUTION,
        "grid_median_ms": grid_ms, "grid_cpu_median_ms": med("grid_cpu_ms"),
        "loop_median_ms": loop_ms, "loop_cpu_median_ms": med("loop_cpu_ms"),
        "ratio": grid_ms / loop_ms, "cpu_ratio": med("grid_cpu_ms") / med("loop_cpu_ms"),
        "target_ratio": TARGET_RATIO, "met": grid_ms <= TARGET_RATIO * loop_ms,
        "c_builds": builds, "c_flags": ref["flags"] if ref else None,
        "c_median_ms": ref["median_ms"] if ref else None,
        "c_ratio": ref["ratio"] if ref else None,
        "c_cpu_ratio": ref["cpu_ratio"] if ref else None,
        "c_met": ref["ratio"] <= TARGET_RATIO if ref else None,
        "best_value_max_rel_diff": max(
            [_rel(r["loop_best"], r["grid_best"]) for r in rows]
            + [b["best_value_max_rel_diff"] for b in builds]),
        "rows": rows,
    }


def _compiler() -> str:
    """The first line of ``cc --version``."""
    try:
        done = subprocess.run(["cc", "--version"], capture_output=True, text=True, timeout=30,
                              check=False)
    except (OSError, subprocess.SubprocessError):
        return "cc"
    return (done.stdout.strip().splitlines() or ["cc"])[0]


def markdown(doc: dict[str, Any]) -> str:
    """The report as Markdown.

    Parameters
    ----------
    doc : dict
        From `run`.

    Returns
    -------
    str
        The page.
    """
    lines = [
        "# Grid at 360 headings against factorised loops (M = 2, N = 8)",
        "",
        f"Command: `{doc['command']}`  ",
        f"Code version {doc['code_version']}, {doc['machine']}, one core; "
        f"{doc['instances']} instances x {doc['repeats']} interleaved repeats, medians.",
        "",
        "| figure | wall ms | CPU ms | grid / it (wall) | grid / it (CPU) |",
        "|---|---|---|---|---|",
        f"| grid solver (its own `elapsed_s`) | {doc['grid_median_ms']:.3f} | "
        f"{doc['grid_cpu_median_ms']:.3f} | | |",
    ]
    for b in doc["c_builds"]:
        lines.append(f"| C loop, `cc {b['flags']}` | {b['median_ms']:.3f} | "
                     f"{b['cpu_median_ms']:.3f} | {b['ratio']:.2f} | {b['cpu_ratio']:.2f} |")
    lines.append(f"| numba loop (`factorised_loop`) | {doc['loop_median_ms']:.3f} | "
                 f"{doc['loop_cpu_median_ms']:.3f} | {doc['ratio']:.2f} | "
                 f"{doc['cpu_ratio']:.2f} |")
    lines += ["", "| target | figure | met |", "|---|---|---|"]
    if doc["c_ratio"] is None:
        lines.append(f"| grid / C loop <= {doc['target_ratio']:g} | skipped: {doc['c_skipped']} "
                     "| - |")
    else:
        lines.append(f"| grid / C loop (`{doc['c_flags']}`, the faster build) <= "
                     f"{doc['target_ratio']:g} | {doc['c_ratio']:.2f} | "
                     f"{'yes' if doc['c_met'] else '**no**'} |")
    lines += [
        f"| grid / numba loop <= {doc['target_ratio']:g} | {doc['ratio']:.2f} | "
        f"{'yes' if doc['met'] else '**no**'} |",
        f"| best values agree (largest relative difference <= {AGREE:g}) | "
        f"{doc['best_value_max_rel_diff']:.1e} | "
        f"{'yes' if doc['best_value_max_rel_diff'] <= AGREE else '**no**'} |",
        "",
        f"Compiler: {doc['compiler'] or 'none'}. The C loop is `benchmarks/grid_ref.c`, the numba "
        "loop `benchmarks/bench_grid.py:_loop` (the module docstring says what they tabulate, "
        "and why the C is built twice).",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the report."""
    return common.main("bench_grid", __doc__ or "", configure, _report, argv, out="grid")


def configure(parser: argparse.ArgumentParser) -> None:
    """The benchmark's options."""
    parser.add_argument("--instances", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=21)


def _report(args: argparse.Namespace, command: str) -> common.Report:
    """Time all on the same instances; status 1 when they disagree on the best value."""
    doc = run(args.instances, args.repeats)
    if doc["c_ratio"] is None:
        print(f"C reference skipped: {doc['c_skipped']}")
    for b in doc["c_builds"]:
        print(f"C loop (cc {b['flags']}): {b['median_ms']:.3f} ms, grid / C {b['ratio']:.2f} "
              f"(CPU time {b['cpu_ratio']:.2f})")
    print(f"grid {doc['grid_median_ms']:.3f} ms, numba loop {doc['loop_median_ms']:.3f} ms, "
          f"grid / numba {doc['ratio']:.2f} (CPU time {doc['cpu_ratio']:.2f})")
    if doc["c_ratio"] is not None:
        print(f"grid / C loop {doc['c_ratio']:.2f} (target <= {TARGET_RATIO:g}): "
              f"{'MET' if doc['c_met'] else 'NOT MET'}")
    print(f"best values agree to {doc['best_value_max_rel_diff']:.1e}")
    agree = doc["best_value_max_rel_diff"] <= AGREE
    if not agree:
        print("ERROR: the grid and a reference loop disagree on the best value")
    return common.Report(doc, markdown(doc), status=0 if agree else 1)


if __name__ == "__main__":
    raise SystemExit(main())

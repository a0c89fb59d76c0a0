"""Sweeps: scenario families x solvers x formulations x policies x seeds, resumable, on Dask.

A sweep is a list of `Task`; each task simulates one mission (and, if asked, computes its
reward bound) and becomes one JSON row. Rows are appended to a JSONL file, one ``write`` per row
followed by ``fsync``, keyed by (scenario, solver, options, formulation, policy, seed, code
version). Rerunning the same sweep reads the file, skips every key already there and runs the
rest, so an interrupted sweep resumes where it stopped: nothing written is recomputed or lost. A
trailing partial line (a kill in the middle of a write) is dropped on resume and its task rerun.

Execution uses dask.distributed: a `LocalCluster` of worker processes by default, or an existing
cluster with ``scheduler=ADDRESS``. Tasks are submitted with ``retries``, so a task whose worker
dies is run again on another. ``workers=0`` runs in the calling process (debugging, tests).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from crh_opt.bounding import compute_bound
from crh_opt.errors import OptionError
from crh_opt.metrics import bound_ratios

ROW_FORMAT = "crh-sweep-row/1"
_PACKAGES = ("crh_opt", "solvers", "bounds", "policies")


@dataclass(frozen=True)
class Task:
    """One mission of a sweep.

    Attributes
    ----------
    family : str or None
        Family name (`crh_opt.families.FAMILIES`); None when ``path`` names a scenario file.
    seed : int
        The mission's seed: draws the family member and seeds the run.
    solver : str
        Registered solver.
    formulation : str
        Registered formulation.
    policy : str
        ``crh`` or another registered policy.
    solver_options : tuple
        Sorted ``(key, value)`` pairs.
    bound : str or None
        Bound method to compute beside the mission (e.g. ``exhaustive``), or None.
    path : str or None
        Scenario file, when not drawn from a family.
    """

    family: str | None
    seed: int
    solver: str = "grid"
    formulation: str = "paper"
    policy: str = "crh"
    solver_options: tuple[tuple[str, str], ...] = ()
    bound: str | None = None
    path: str | None = None

    @property
    def scenario_name(self) -> str:
        """Name of the mission's scenario."""
        if self.family is not None:
            return f"{self.family}-s{self.seed}"
        return Path(self.path or "scenario").stem

    def key(self, version: str) -> str:
        """The row key for this task under code version ``version``.

        Parameters
        ----------
        version : str
            `code_version()` of the code that runs it.

        Returns
        -------
        str
            ``scenario|solver[opts]|formulation|policy|seed|version``.
        """
        opts = ",".join(f"{k}={v}" for k, v in self.solver_options)
        bound = self.bound or "-"
        return (f"{self.scenario_name}|{self.solver}[{opts}]|{self.formulation}|{self.policy}|"
                f"{self.seed}|{bound}|{version}")


def code_version() -> str:
    """A short hash of the toolkit's source (crh_opt, solvers, bounds, policies).

    It changes whenever the code does.

    Returns
    -------
    str
        ``{package version}+{12 hex digits}``.
    """
    import crh_opt

    root = Path(crh_opt.__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for pkg in _PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return f"{crh_opt.__version__}+{digest.hexdigest()[:12]}"


def expand(
    families: Sequence[str],
    seeds: Iterable[int],
    solvers: Sequence[str] = ("",),
    formulations: Sequence[str] = ("paper",),
    policies: Sequence[str] = ("crh",),
    solver_options: dict[str, str] | None = None,
    bound: str | None = None,
) -> list[Task]:
    """The product families x seeds x solvers x formulations x policies as tasks.

    Parameters
    ----------
    families : sequence of str
        Family names.
    seeds : iterable of int
        Seeds (each a different mission of each family).
    solvers : sequence of str
        Solver names; "" (the default) stands for each formulation's own default solver.
    formulations : sequence of str
        Formulation names.
    policies : sequence of str
        Policy names.
    solver_options : dict, optional
        Options applied to every solver.
    bound : str, optional
        Bound method computed for each mission.

    Returns
    -------
    list of Task
        In a fixed order.
    """
    from crh_opt.formulations import get_formulation
    from crh_opt.solving import check_supported

    opts = tuple(sorted((solver_options or {}).items()))
    seeds = list(seeds)
    tasks = []
    for f in families:
        for sv in solvers:
            for fo in formulations:
                # "" stands for the formulation's own default solver, resolved here so that
                # keys and rows name the solver that ran.
                solver = sv or get_formulation(fo).default_solver
                for po in policies:
                    if po == "crh":
                        check_supported(solver, get_formulation(fo))
                    tasks += [Task(family=f, seed=s, solver=solver, formulation=fo, policy=po,
                                   solver_options=opts, bound=bound) for s in seeds]
    return tasks


def run_task(task: Task) -> dict[str, Any]:
    """Run one task and return its row (executed on a worker).

    Parameters
    ----------
    task : Task
        What to run.

    Returns
    -------
    dict
        The row: task fields, mission figures, metrics, bound figures and ratios.
    """
    from crh_opt.api import simulate
    from crh_opt.families import get_family
    from crh_opt.metrics import mission_metrics
    from crh_opt.scenario import load_scenario

    sc = get_family(task.family).generate(task.seed) if task.family else load_scenario(
        task.path or "")
    started = time.perf_counter()
    result = simulate(sc, policy=task.policy, solver=task.solver,
                      solver_options=dict(task.solver_options),
                      formulation=task.formulation, seed=task.seed)
    wall = time.perf_counter() - started
    row: dict[str, Any] = {
        "family": task.family, "scenario": sc.name, "seed": task.seed, "solver": task.solver,
        "solver_options": dict(task.solver_options), "formulation": task.formulation,
        "policy": task.policy, "vehicles": len(sc.vehicles), "targets": len(sc.targets),
        "reward": result.total_reward, "completion_time": result.completion_time,
        "end_time": result.end_time, "end_reason": result.end_reason,
        "problems_solved": result.problems_solved, "fallbacks": result.fallbacks,
        "solve_time_s": result.solve_time_s,
        "wall_time_s": wall, **mission_metrics(result),
    }
    if task.bound:
        row.update(_bound_row(sc, task.bound, result.total_reward, result.completion_time))
    return row


def _bound_row(sc: Any, method: str, reward: float, completion: float | None) -> dict[str, Any]:
    b = compute_bound(sc, method)
    out: dict[str, Any] = {
        "bound_method": method, "bound": b.bound, "bound_status": b.status,
        "bound_completion_time": b.completion_time_of_best,
        "bound_min_completion_time": b.min_completion_time, "bound_elapsed_s": b.elapsed_s,
    }
    out.update(bound_ratios(reward, completion, b))
    return out


# -- the JSONL store ------------------------------------------------------------------------


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """Every complete row of a sweep file (a torn last line is ignored; first key wins).

    Parameters
    ----------
    path : str or Path
        The JSONL file.

    Returns
    -------
    list of dict
        Rows in file order, one per key.
    """
    p = Path(path)
    if not p.exists():
        return []
    rows, seen = [], set()
    with p.open("rb") as fh:
        for line in fh:
            if not line.endswith(b"\n"):
                break  # torn write: its task reruns
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if row.get("key") in seen:
                continue
            seen.add(row.get("key"))
            rows.append(row)
    return rows


def _repair(path: Path) -> None:
    """Cut a torn trailing line so that appended rows start on a line of their own."""
    if not path.exists() or path.stat().st_size == 0:
        return
    with path.open("rb+") as fh:
        data = fh.read()
        if data.endswith(b"\n"):
            return
        fh.truncate(data.rfind(b"\n") + 1)


@dataclass
class SweepStats:
    """What a call to `run_sweep` did.

    Attributes
    ----------
    total : int
        Tasks in the sweep.
    skipped : int
        Tasks whose rows were already in the file.
    ran : int
        Tasks run now.
    elapsed_s : float
        Wall time of this call.
    """

    total: int
    skipped: int
    ran: int = 0
    elapsed_s: float = 0.0
    failures: list[str] = field(default_factory=list)

    @property
    def throughput(self) -> float:
        """Missions run per second in this call."""
        return self.ran / self.elapsed_s if self.elapsed_s > 0 else 0.0


def run_sweep(
    tasks: Sequence[Task],
    out: str | Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
    retries: int = 2,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    client: Any = None,
) -> SweepStats:
    """Run the tasks not yet in ``out``, appending one row per finished task.

    Parameters
    ----------
    tasks : sequence of Task
        The sweep.
    out : str or Path
        JSONL file (created if missing; existing rows are kept and their tasks skipped).
    workers : int
        Local worker processes; 0 runs in this process. Ignored with ``scheduler``.
    scheduler : str, optional
        Address of an existing dask.distributed scheduler.
    progress : bool
        Show a tqdm progress bar.
    retries : int
        How often Dask reruns a task whose worker died.
    on_row : callable, optional
        Called with each row after it is written (tests use it to interrupt a sweep).
    client : dask.distributed.Client, optional
        An existing client to submit to (takes precedence over ``scheduler``); one process
        should hold one client, so pass yours rather than a scheduler address.

    Returns
    -------
    SweepStats
        Counts, elapsed time and throughput.
    """
    from tqdm import tqdm

    path = Path(out)
    if not path.parent.is_dir():
        raise OptionError(f"sweep output {path}: directory {path.parent} does not exist")
    version = code_version()
    done = {row["key"] for row in read_rows(path)}
    todo = [t for t in tasks if t.key(version) not in done]
    stats = SweepStats(total=len(tasks), skipped=len(tasks) - len(todo))
    _repair(path)
    started = time.perf_counter()
    bar = tqdm(total=len(todo), disable=not progress, unit="mission", smoothing=0.05)
    with path.open("ab") as fh:
        for task, row in _execute(todo, workers, scheduler, retries, client):
            row = {"format": ROW_FORMAT, "key": task.key(version), "code_version": version,
                   **row}
            fh.write((json.dumps(row, allow_nan=False, sort_keys=True) + "\n").encode())
            fh.flush()
            os.fsync(fh.fileno())
            stats.ran += 1
            bar.update()
            if on_row is not None:
                on_row(row)
    bar.close()
    stats.elapsed_s = time.perf_counter() - started
    return stats


def _execute(tasks: Sequence[Task], workers: int, scheduler: str | None,
             retries: int, given: Any = None) -> Iterator[tuple[Task, dict[str, Any]]]:
    if not tasks:
        return
    if given is not None:
        yield from _submit(given, tasks, retries)
        return
    if workers == 0 and scheduler is None:
        for task in tasks:
            yield task, run_task(task)
        return
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
    client = Client(scheduler if scheduler is not None else cluster)
    try:
        yield from _submit(client, tasks, retries)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _submit(client: Any, tasks: Sequence[Task],
            retries: int) -> Iterator[tuple[Task, dict[str, Any]]]:
    from dask.distributed import as_completed

    futures = {client.submit(run_task, t, key=f"task-{i}-{_short(t)}", pure=False,
                             retries=retries): t for i, t in enumerate(tasks)}
    for future in as_completed(futures):
        yield futures[future], future.result()


def _short(task: Task) -> str:
    return hashlib.sha1(json.dumps(asdict(task), sort_keys=True).encode()).hexdigest()[:10]

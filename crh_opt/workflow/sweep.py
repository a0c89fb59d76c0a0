"""Sweeps: (families | scenario files) x solvers x formulations x policies x seeds, on Dask.

A sweep is a list of `Task`; each task simulates one mission (and, if asked, computes its
reward bound) and becomes one JSON row. Rows are appended to a JSONL file, one ``write`` per row
followed by ``fsync``, keyed by (scenario, solver, options, formulation, policy, seed, code
version). Rerunning the same sweep reads the file, skips every key already there and runs the
rest, so an interrupted sweep resumes where it stopped: nothing written is recomputed or lost. A
trailing partial line (a kill in the middle of a write) is dropped on resume and its task rerun.

A mission comes from a family (registered, derived by overrides or read from a TOML file:
`crh_opt.workflow.families.resolve_family`) and a seed, or from a scenario file
(`crh_opt.workflow.tasks.ScenarioFile`). Every task carries what its worker needs as plain text: the
family's resolved parameters (`crh_opt.workflow.families.family_spec`) or the scenario's validated
document, so that a worker never reads the user's files or relies on anything registered only in the
submitting process. A family that is not registered, and every scenario file, also has a hash of its
parameters or document in the row key: a changed family file or scenario file is run again on resume
(its old rows stay in the file, under their own key), never answered with stale rows.

Seeds: a family member is drawn from its seed; a scenario file is fixed, so for it the seed
only seeds the solver's or policy's random generator (sweeps do not draw capture outcomes).
With a deterministic solver or policy (``grid``, ``rollout``, ``routing``, ...) every seed of a
scenario file gives the same mission.

Execution uses dask.distributed: a `LocalCluster` of worker processes by default, or an existing
cluster with ``scheduler=ADDRESS``. Tasks are submitted with ``retries``, so a task whose worker
dies is run again on another. ``workers=0`` runs in the calling process (debugging, tests).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from crh_opt.errors import OptionError
from crh_opt.workflow.bounding import compute_bound
from crh_opt.workflow.metrics import bound_ratios
from crh_opt.workflow.tasks import Task

ROW_FORMAT = "crh-sweep-row/1"
_PACKAGES = ("crh_opt", "solvers", "bounds", "policies")
# The entry-point groups whose plugins' code is part of the version.
_PLUGIN_GROUPS = ("crh_opt.solvers", "crh_opt.formulations", "crh_opt.bounds", "crh_opt.policies")


def code_sources() -> list[tuple[str, Path]]:
    """Every source file a sweep's results can depend on, in a fixed order.

    The toolkit's packages, and the top-level package (or module) of every registered plugin
    (entry-point groups ``crh_opt.solvers``, ``crh_opt.formulations``, ``crh_opt.bounds`` and
    ``crh_opt.policies``), found without importing it.

    Returns
    -------
    list of (str, Path)
        Each ``.py`` file once, named by its path from its top-level package's parent
        (``crh_opt/api.py``, ``my_plugin/solver.py``), sorted by that name.
    """
    import importlib.metadata
    import importlib.util

    tops = set(_PACKAGES)
    for group in _PLUGIN_GROUPS:
        for ep in importlib.metadata.entry_points(group=group):
            tops.add(ep.value.partition(":")[0].split(".")[0].strip())
    files: dict[str, Path] = {}
    for top in sorted(tops):
        try:
            spec = importlib.util.find_spec(top)
        except (ImportError, ValueError):
            continue
        if spec is None:
            continue
        if spec.submodule_search_locations:
            for location in spec.submodule_search_locations:
                base = Path(location).resolve().parent
                for path in Path(location).resolve().rglob("*.py"):
                    files.setdefault(str(path.relative_to(base)), path)
        elif spec.origin and spec.origin.endswith(".py"):
            files.setdefault(Path(spec.origin).name, Path(spec.origin))
    return sorted(files.items())


def code_version() -> str:
    """A short hash of the source of the toolkit and of every registered plugin.

    It changes whenever that code does: an edited plugin invalidates the rows it made, as an
    edited solver of the toolkit does (`code_sources`).

    Returns
    -------
    str
        ``{package version}+{12 hex digits}``.
    """
    import crh_opt

    digest = hashlib.sha256()
    for name, path in code_sources():
        digest.update(name.encode())
        digest.update(path.read_bytes())
    return f"{crh_opt.__version__}+{digest.hexdigest()[:12]}"


def run_task(task: Task) -> dict[str, Any]:
    """Run one task and return its row (executed on a worker).

    Parameters
    ----------
    task : Task
        What to run.

    Returns
    -------
    dict
        The row: task fields, the family's resolved parameters (``family_params``) or the
        scenario file (``scenario_path``, ``scenario_hash``), mission figures, metrics, bound
        figures and ratios.
    """
    from crh_opt.api import simulate
    from crh_opt.model import load_scenario, parse
    from crh_opt.workflow.families import family_from_spec, family_params, get_family
    from crh_opt.workflow.metrics import mission_metrics

    source: dict[str, Any]
    if task.family is not None:
        family = (family_from_spec(task.family_spec) if task.family_spec is not None
                  else get_family(task.family))
        sc = family.generate(task.seed)
        source = {"family_params": family_params(family)}
        if task.family_hash is not None:
            source["family_hash"] = task.family_hash
    else:
        path = task.path or ""
        sc = (parse(json.loads(task.scenario_doc), source=path, default_name=Path(path).stem)
              if task.scenario_doc is not None else load_scenario(path))
        source = {"scenario_path": path}
        if task.scenario_hash is not None:
            source["scenario_hash"] = task.scenario_hash
    started = time.perf_counter()
    result = simulate(sc, policy=task.policy, solver=task.solver,
                      solver_options=dict(task.solver_options),
                      formulation=task.formulation, seed=task.seed)
    if result.end_reason == "interrupted":
        # A partial mission is not a row: a resumed sweep must run it again.
        raise KeyboardInterrupt
    wall = time.perf_counter() - started
    late = {t.id for t in sc.targets if t.appears_at > 0.0}
    row: dict[str, Any] = {
        "family": task.family, "scenario": sc.name, "seed": task.seed, "solver": task.solver,
        "solver_options": dict(task.solver_options), "formulation": task.formulation,
        "policy": task.policy, "vehicles": len(sc.vehicles), "targets": len(sc.targets),
        "reward": result.total_reward,
        # Of which from targets that appeared after the start (bounds.emerging bounds it).
        "reward_emerging": sum(c.reward for c in result.captures if c.target in late),
        "completion_time": result.completion_time,
        "end_time": result.end_time, "end_reason": result.end_reason,
        "problems_solved": result.problems_solved, "fallbacks": result.fallbacks,
        "solve_time_s": result.solve_time_s,
        "wall_time_s": wall, **mission_metrics(result), **source,
    }
    if task.bound:
        row.update(_bound_row(sc, task.bound, result.total_reward, result.completion_time))
    return row


def changed_sources(tasks: Sequence[Task], rows: Sequence[dict[str, Any]]) -> list[str]:
    """Scenario files and unregistered families whose rows in a sweep file are stale.

    Parameters
    ----------
    tasks : sequence of Task
        The sweep about to run.
    rows : sequence of dict
        The rows already in its file (`read_rows`).

    Returns
    -------
    list of str
        One note per scenario file (or family) that has rows under another hash than its
        current one: its missions run again, since the file changed.
    """
    old: dict[tuple[str, str], set[str]] = {}
    for r in rows:
        if r.get("scenario_hash") is not None:
            old.setdefault(("scenario", str(r.get("scenario_path"))), set()).add(
                str(r["scenario_hash"]))
        if r.get("family_hash") is not None:
            old.setdefault(("family", str(r.get("family"))), set()).add(str(r["family_hash"]))
    current: dict[tuple[str, str], str] = {}
    for t in tasks:
        if t.family is None and t.scenario_hash is not None:
            current[("scenario", str(t.path))] = t.scenario_hash
        elif t.family is not None and t.family_hash is not None:
            current[("family", t.family)] = t.family_hash
    notes = []
    for (kind, name), digest in current.items():
        before = old.get((kind, name), set())
        if before and digest not in before:
            notes.append(f"{kind} {name} changed since its rows were written "
                         f"({', '.join(sorted(before))} -> {digest}): its missions run again")
    return notes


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
    started = time.perf_counter()
    with _executor(todo, workers, scheduler, retries, client) as results:
        # Opened once the executor stands (an unreachable scheduler fails first, writing
        # nothing), and only when a row comes: a sweep with nothing to run touches no file.
        fh = None
        bar = tqdm(total=len(todo), disable=not progress, unit="mission", smoothing=0.05)
        try:
            for task, row in results:
                if fh is None:
                    _repair(path)
                    fh = path.open("ab")
                row = {"format": ROW_FORMAT, "key": task.key(version), "code_version": version,
                       **row}
                fh.write((json.dumps(row, allow_nan=False, sort_keys=True) + "\n").encode())
                fh.flush()
                os.fsync(fh.fileno())
                stats.ran += 1
                bar.update()
                if on_row is not None:
                    on_row(row)
        finally:
            bar.close()
            if fh is not None:
                fh.close()
    stats.elapsed_s = time.perf_counter() - started
    return stats


# How long connecting to a scheduler may take before the sweep gives up on it (seconds).
CONNECT_TIMEOUT = 5.0


@contextlib.contextmanager
def _executor(tasks: Sequence[Task], workers: int, scheduler: str | None, retries: int,
              given: Any = None) -> Iterator[Iterator[tuple[Task, dict[str, Any]]]]:
    """The tasks' results as they finish: in process, on a local cluster or on a scheduler.

    A scheduler that cannot be reached within `CONNECT_TIMEOUT` is one `OptionError`.
    """
    if not tasks:
        yield iter(())
        return
    if given is not None:
        yield _submit(given, tasks, retries)
        return
    if workers == 0 and scheduler is None:
        yield ((task, run_task(task)) for task in tasks)
        return
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        print(f"sweep: connecting to the dask scheduler at {scheduler} ...", file=sys.stderr,
              flush=True)
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise OptionError(f"--scheduler {scheduler}: cannot connect within "
                              f"{CONNECT_TIMEOUT:g} s ({type(exc).__name__}: {exc})"[:300]
                              ) from None
        with client:
            yield _submit(client, tasks, retries)
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        yield _submit(client, tasks, retries)


def _submit(client: Any, tasks: Sequence[Task],
            retries: int) -> Iterator[tuple[Task, dict[str, Any]]]:
    from dask.distributed import as_completed

    futures = {client.submit(run_task, t, key=f"task-{i}-{_short(t)}", pure=False,
                             retries=retries): t for i, t in enumerate(tasks)}
    for future in as_completed(futures):
        yield futures[future], future.result()


def _short(task: Task) -> str:
    return hashlib.sha1(json.dumps(asdict(task), sort_keys=True).encode()).hexdigest()[:10]

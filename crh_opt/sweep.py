"""Sweeps: (families | scenario files) x solvers x formulations x policies x seeds, on Dask.

A sweep is a list of `Task`; each task simulates one mission (and, if asked, computes its
reward bound) and becomes one JSON row. Rows are appended to a JSONL file, one ``write`` per row
followed by ``fsync``, keyed by (scenario, solver, options, formulation, policy, seed, code
version). Rerunning the same sweep reads the file, skips every key already there and runs the
rest, so an interrupted sweep resumes where it stopped: nothing written is recomputed or lost. A
trailing partial line (a kill in the middle of a write) is dropped on resume and its task rerun.

A mission comes from a family (registered, derived by overrides or read from a TOML file:
`crh_opt.families.resolve_family`) and a seed, or from a scenario file (`ScenarioFile`). Every
task carries what its worker needs as plain text: the family's resolved parameters
(`crh_opt.families.family_spec`) or the scenario's validated document, so that a worker never
reads the user's files or relies on anything registered only in the submitting process. A
family that is not registered, and every scenario file, also has a hash of its parameters or
document in the row key: a changed family file or scenario file is run again on resume (its old
rows stay in the file, under their own key), never answered with stale rows.

Seeds: a family member is drawn from its seed; a scenario file is fixed, so for it the seed
only seeds the solver's or policy's random generator (sweeps do not draw capture outcomes).
With a deterministic solver or policy (``grid``, ``rollout``, ``routing``, ...) every seed of a
scenario file gives the same mission.

Execution uses dask.distributed: a `LocalCluster` of worker processes by default, or an existing
cluster with ``scheduler=ADDRESS``. Tasks are submitted with ``retries``, so a task whose worker
dies is run again on another. ``workers=0`` runs in the calling process (debugging, tests).
"""

from __future__ import annotations

import glob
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
from crh_opt.families import Family
from crh_opt.metrics import bound_ratios

ROW_FORMAT = "crh-sweep-row/1"
_PACKAGES = ("crh_opt", "solvers", "bounds", "policies")


@dataclass(frozen=True)
class Task:
    """One mission of a sweep.

    Attributes
    ----------
    family : str or None
        Family name; None when the mission is a scenario file.
    seed : int
        The mission's seed: draws the family member and seeds the run (for a scenario file,
        only the solver's or policy's generator).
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
        Scenario file as given on the command line, when not drawn from a family.
    family_spec : str or None
        The family's resolved parameters (`crh_opt.families.family_spec`), so that a worker
        needs no registration; None: look ``family`` up in `crh_opt.families.FAMILIES`.
    family_hash : str or None
        `crh_opt.families.family_digest`, for a family that is not registered (part of the key);
        None for a registered family, whose parameters are part of the code version.
    scenario_doc : str or None
        The scenario file's validated document as JSON text (what the worker parses); None:
        the worker reads ``path`` itself.
    scenario_hash : str or None
        `ScenarioFile.digest` of ``scenario_doc`` (part of the key).
    """

    family: str | None
    seed: int
    solver: str = "grid"
    formulation: str = "paper"
    policy: str = "crh"
    solver_options: tuple[tuple[str, str], ...] = ()
    bound: str | None = None
    path: str | None = None
    family_spec: str | None = None
    family_hash: str | None = None
    scenario_doc: str | None = None
    scenario_hash: str | None = None

    @property
    def scenario_name(self) -> str:
        """Name of the mission's scenario."""
        if self.family is not None:
            return f"{self.family}-s{self.seed}"
        return Path(self.path or "scenario").stem

    @property
    def scenario_id(self) -> str:
        """The mission's part of the row key.

        ``{family}-s{seed}`` for a registered family (as before user families existed),
        ``{family}-s{seed}#{family_hash}`` for another family and ``{path}#{scenario_hash}``
        for a scenario file.
        """
        if self.family is not None:
            return self.scenario_name + (f"#{self.family_hash}" if self.family_hash else "")
        if self.scenario_hash is not None:
            return f"{self.path}#{self.scenario_hash}"
        return self.scenario_name

    def key(self, version: str) -> str:
        """The row key for this task under code version ``version``.

        Parameters
        ----------
        version : str
            `code_version()` of the code that runs it.

        Returns
        -------
        str
            ``scenario|solver[opts]|formulation|policy|seed|bound|version``, the scenario
            part being `scenario_id`.
        """
        opts = ",".join(f"{k}={v}" for k, v in self.solver_options)
        bound = self.bound or "-"
        return (f"{self.scenario_id}|{self.solver}[{opts}]|{self.formulation}|{self.policy}|"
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


@dataclass(frozen=True)
class ScenarioFile:
    """A scenario file of a sweep, validated and captured as text for the workers.

    Attributes
    ----------
    path : str
        The file as given (recorded in rows as ``scenario_path``).
    document : str
        The validated scenario (`crh_opt.scenario.Scenario.to_dict`) as canonical JSON text.
    digest : str
        16 hex digits of the SHA-256 of ``document``: it changes with any field of the mission
        (so a resumed sweep reruns a changed file), not with reformatting or TOML comments.
    formulation : str
        The file's ``controller.formulation`` (the sweep's default formulation for it).
    """

    path: str
    document: str
    digest: str
    formulation: str

    @classmethod
    def load(cls, path: str | Path) -> ScenarioFile:
        """Read and validate a scenario file.

        Parameters
        ----------
        path : str or Path
            A ``.json`` or ``.toml`` scenario file.

        Returns
        -------
        ScenarioFile
            The file's validated content.

        Raises
        ------
        ScenarioError
            One line naming the file, the field and the problem.
        """
        from crh_opt.scenario import load_scenario

        sc = load_scenario(path)
        document = json.dumps(sc.to_dict(), sort_keys=True, allow_nan=False)
        return cls(path=str(path), document=document,
                   digest=hashlib.sha256(document.encode()).hexdigest()[:16],
                   formulation=sc.controller.formulation)


def scenario_paths(patterns: Iterable[str], flag: str = "--scenarios") -> list[str]:
    """Expand scenario file arguments: each a file, or a glob the program expands itself.

    A glob (``*``, ``?``, ``[``, ``**`` for any depth) that the shell did not expand, because
    it was quoted or matched nothing there, is expanded here, in sorted order. A file named
    twice (directly or through a glob) is kept once, where it first appears.

    Parameters
    ----------
    patterns : iterable of str
        The arguments.
    flag : str
        The option they came from, for messages.

    Returns
    -------
    list of str
        The files, as given or as matched.

    Raises
    ------
    OptionError
        If a plain argument is not an existing file or a glob matches no file.
    """
    out: dict[Path, str] = {}
    for pattern in patterns:
        if any(c in pattern for c in "*?["):
            matches = sorted(m for m in glob.glob(pattern, recursive=True) if Path(m).is_file())
            if not matches:
                raise OptionError(f"{flag} {pattern!r}: no file matches")
        elif Path(pattern).is_dir():
            raise OptionError(f"{flag} {pattern}: is a directory (give files or a glob such as "
                              f"'{pattern.rstrip('/')}/*.json')")
        elif not Path(pattern).is_file():
            raise OptionError(f"{flag} {pattern}: no such file")
        else:
            matches = [pattern]
        for m in matches:
            out.setdefault(Path(m).resolve(), m)
    return list(out.values())


def _family_fields(family: Family) -> dict[str, Any]:
    from crh_opt.families import family_digest, family_spec, is_registered

    return {"family": family.name, "family_spec": family_spec(family),
            "family_hash": None if is_registered(family) else family_digest(family)}


def expand(
    families: Sequence[str | Family],
    seeds: Iterable[int],
    solvers: Sequence[str] = ("",),
    formulations: Sequence[str] = ("paper",),
    policies: Sequence[str] = ("crh",),
    solver_options: dict[str, str] | None = None,
    bound: str | None = None,
    scenarios: Sequence[str | Path | ScenarioFile] = (),
    scenario_seeds: Iterable[int] | None = None,
) -> list[Task]:
    """The product (families | scenario files) x solvers x formulations x policies x seeds.

    Parameters
    ----------
    families : sequence of str or Family
        Families: `Family` objects, or text for `crh_opt.families.resolve_family` (a registered
        name, ``NAME:key=value,...`` or a ``.toml`` file).
    seeds : iterable of int
        Seeds (each a different mission of each family).
    solvers : sequence of str
        Solver names; "" (the default) stands for each formulation's own default solver.
    formulations : sequence of str
        Formulation names; "" stands for the mission's own (a scenario file's
        ``controller.formulation``; ``paper`` for a family).
    policies : sequence of str
        Policy names.
    solver_options : dict, optional
        Options applied to every solver.
    bound : str, optional
        Bound method computed for each mission.
    scenarios : sequence of str, Path or ScenarioFile
        Scenario files (paths are read and validated here, in the calling process).
    scenario_seeds : iterable of int, optional
        Seeds of the scenario files' missions (default: ``seeds``). They only seed the
        solver's or policy's generator.

    Returns
    -------
    list of Task
        In a fixed order: families first, then scenario files, each in the order given.

    Raises
    ------
    OptionError
        If two different families share a name, or a solver does not support a formulation.
    """
    from crh_opt.families import resolve_family

    opts = tuple(sorted((solver_options or {}).items()))
    seeds = list(seeds)
    sources: list[tuple[dict[str, Any], str, list[int]]] = []
    named: dict[str, str] = {}
    for f in families:
        family = f if isinstance(f, Family) else resolve_family(f)
        fields = _family_fields(family)
        if named.setdefault(family.name, fields["family_spec"]) != fields["family_spec"]:
            raise OptionError(f"two families of the sweep are named {family.name!r} with "
                              "different parameters; give each its own name")
        if (fields, "paper", seeds) not in sources:
            sources.append((fields, "paper", seeds))
    sc_seeds = seeds if scenario_seeds is None else list(scenario_seeds)
    paths = [s for s in scenarios if not isinstance(s, ScenarioFile)]
    files = {Path(s.path).resolve(): s for s in scenarios if isinstance(s, ScenarioFile)}
    for p in paths:
        files.setdefault(Path(p).resolve(), ScenarioFile.load(p))
    for sf in files.values():
        sources.append(({"family": None, "path": sf.path, "scenario_doc": sf.document,
                         "scenario_hash": sf.digest}, sf.formulation, sc_seeds))
    return [task for fields, own, ss in sources
            for task in _product(fields, own, ss, solvers, formulations, policies, opts, bound)]


def _product(fields: dict[str, Any], own_formulation: str, seeds: list[int],
             solvers: Sequence[str], formulations: Sequence[str], policies: Sequence[str],
             opts: tuple[tuple[str, str], ...], bound: str | None) -> list[Task]:
    from crh_opt.formulations import get_formulation
    from crh_opt.solving import check_supported

    tasks = []
    for sv in solvers:
        for name in formulations:
            fo = name or own_formulation
            # "" stands for the formulation's own default solver, resolved here so that
            # keys and rows name the solver that ran.
            solver = sv or get_formulation(fo).default_solver
            for po in policies:
                if po == "crh":
                    check_supported(solver, get_formulation(fo))
                tasks += [Task(seed=s, solver=solver, formulation=fo, policy=po,
                               solver_options=opts, bound=bound, **fields) for s in seeds]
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
        The row: task fields, the family's resolved parameters (``family_params``) or the
        scenario file (``scenario_path``, ``scenario_hash``), mission figures, metrics, bound
        figures and ratios.
    """
    from crh_opt.api import simulate
    from crh_opt.families import family_from_spec, family_params, get_family
    from crh_opt.metrics import mission_metrics
    from crh_opt.scenario import load_scenario, parse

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

"""What a sweep runs: `Task` (one mission of one method) and `expand`, the product that makes them.

A sweep is families and scenario files x solvers x formulations x policies x seeds; `expand`
validates every family and file in the calling process and lists the tasks in a fixed order.
A task's `Task.key` names its row in the sweep file (with the code version), so a resumed
sweep skips what is done.
"""

from __future__ import annotations

import glob
import hashlib
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from crh_opt.errors import OptionError
from crh_opt.model.scenario import DEFAULT_FORMULATION
from crh_opt.sim.policy import CRH_POLICY
from crh_opt.workflow.family import Family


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
    solver : str or None
        Registered solver; None for a baseline policy (it uses none).
    formulation : str or None
        Registered formulation; None for a baseline policy.
    policy : str
        ``crh`` or another registered policy.
    solver_options : tuple
        Sorted ``(key, value)`` pairs.
    bound : str or None
        Bound method to compute beside the mission (e.g. ``exhaustive``), or None.
    path : str or None
        Scenario file as given on the command line, when not drawn from a family.
    family_spec : str or None
        The family's resolved parameters (`crh_opt.workflow.families.family_spec`), so that a worker
        needs no registration; None: look ``family`` up in `crh_opt.workflow.families.FAMILIES`.
    family_hash : str or None
        `crh_opt.workflow.families.family_digest`, for a family that is not registered (part
        of the key); None for a registered family, whose parameters are part of the code version.
    scenario_doc : str or None
        The scenario file's validated document as JSON text (what the worker parses); None:
        the worker reads ``path`` itself.
    scenario_hash : str or None
        `ScenarioFile.digest` of ``scenario_doc`` (part of the key).
    """

    family: str | None
    seed: int
    solver: str | None = "grid"
    formulation: str | None = "paper"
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
        return (f"{self.scenario_id}|{self.solver or '-'}[{opts}]|{self.formulation or '-'}|"
                f"{self.policy}|"
                f"{self.seed}|{bound}|{version}")


@dataclass(frozen=True)
class ScenarioFile:
    """A scenario file of a sweep, validated and captured as text for the workers.

    Attributes
    ----------
    path : str
        The file as given (recorded in rows as ``scenario_path``).
    document : str
        The validated scenario (`crh_opt.model.scenario.Scenario.to_dict`) as canonical JSON text.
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
        from crh_opt.model import load_scenario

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
    from crh_opt.workflow.families import family_digest, family_spec, is_registered

    return {"family": family.name, "family_spec": family_spec(family),
            "family_hash": None if is_registered(family) else family_digest(family)}


def expand(
    families: Sequence[str | Family],
    seeds: Iterable[int],
    solvers: Sequence[str] = ("",),
    formulations: Sequence[str] = ("",),
    policies: Sequence[str] = ("crh",),
    solver_options: dict[str, str] | None = None,
    bound: str | None = None,
    scenarios: Sequence[str | Path | ScenarioFile] = (),
) -> list[Task]:
    """The product (families | scenario files) x solvers x formulations x policies x seeds.

    Parameters
    ----------
    families : sequence of str or Family
        Families: `Family` objects, or text for `crh_opt.workflow.families.resolve_family` (a
        registered name, ``NAME:key=value,...`` or a ``.toml`` file).
    seeds : iterable of int
        Seeds (each a different mission of each family).
    solvers : sequence of str
        Solvers, ``NAME`` or ``NAME:key=value,...`` (that solver's own options, over
        ``solver_options``); "" (the default) stands for each formulation's own default
        solver.
    formulations : sequence of str
        Formulation names; "" stands for the mission's own (a scenario file's
        ``controller.formulation``; `DEFAULT_FORMULATION` for a family).
    policies : sequence of str
        Policy names: ``crh`` runs once per solver and formulation, a baseline policy once
        per mission (its tasks name no solver or formulation).
    solver_options : dict, optional
        Options applied to every solver (each must be an option of every solver named).
    bound : str, optional
        Bound method computed for each mission.
    scenarios : sequence of str, Path or ScenarioFile
        Scenario files (paths are read and validated here, in the calling process); for
        them a seed only seeds the solver's or policy's generator. To give them other seeds
        than the families, expand them separately and join the lists.

    Returns
    -------
    list of Task
        In a fixed order: families first, then scenario files, each in the order given.

    Raises
    ------
    OptionError
        If two different families share a name, or a solver does not support a formulation.
    """
    from crh_opt.workflow.families import resolve_family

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
        if (fields, DEFAULT_FORMULATION, seeds) not in sources:
            sources.append((fields, DEFAULT_FORMULATION, seeds))
    paths = [s for s in scenarios if not isinstance(s, ScenarioFile)]
    files = {Path(s.path).resolve(): s for s in scenarios if isinstance(s, ScenarioFile)}
    for p in paths:
        files.setdefault(Path(p).resolve(), ScenarioFile.load(p))
    for sf in files.values():
        sources.append(({"family": None, "path": sf.path, "scenario_doc": sf.document,
                         "scenario_hash": sf.digest}, sf.formulation, seeds))
    return [task for fields, own, ss in sources
            for task in _product(fields, own, ss, solvers, formulations, policies, opts, bound)]


def _product(fields: dict[str, Any], own_formulation: str, seeds: list[int],
             solvers: Sequence[str], formulations: Sequence[str], policies: Sequence[str],
             opts: tuple[tuple[str, str], ...], bound: str | None) -> list[Task]:
    from crh_opt.crh.formulations import get_formulation
    from crh_opt.crh.solving import check_supported
    from crh_opt.options import split_spec

    tasks = []
    for po in dict.fromkeys(policies):
        if po != CRH_POLICY:
            # A baseline is one method: once per mission, with no CRH solver or formulation.
            tasks += [Task(seed=s, solver=None, formulation=None, policy=po, bound=bound,
                           **fields) for s in seeds]
            continue
        for sv in solvers:
            # ``NAME:key=value,...``: that solver's own options, over the sweep's common ones.
            sv_name, own = split_spec(sv, "solver") if sv else ("", {})
            sv_opts = tuple(sorted({**dict(opts), **own}.items()))
            for name in formulations:
                fo = name or own_formulation
                # "" stands for the formulation's own default solver, resolved here so that
                # keys and rows name the solver that ran.
                solver = sv_name or get_formulation(fo).default_solver
                check_supported(solver, get_formulation(fo))
                tasks += [Task(seed=s, solver=solver, formulation=fo, policy=po,
                               solver_options=sv_opts, bound=bound, **fields) for s in seeds]
    return tasks

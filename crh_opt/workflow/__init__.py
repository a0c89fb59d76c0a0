"""The study workflow: mission families, sweeps, paired comparisons, tables as data, bounds.

A researcher's studies are built here from the layers below: `Family` draws missions,
`run_sweep` runs families x methods x seeds into JSONL rows (`Task`), `compare` pairs methods
on the same missions, `crh_opt.workflow.table` makes Table I's rows and `compute_bound` runs a
registered bound method (`BoundSpec` in `BOUNDS`). Rendering them is `crh_opt.render`'s job.
"""

from crh_opt.workflow.bounding import (
    BOUNDS,
    BoundSpec,
    bound_names,
    compute_all,
    compute_bound,
    iter_bounds,
)
from crh_opt.workflow.compare import Comparison, Run, compare
from crh_opt.workflow.families import FAMILIES, get_family, resolve_family
from crh_opt.workflow.family import Family
from crh_opt.workflow.stats import CompareError, PairStats
from crh_opt.workflow.sweep import code_version, read_rows, run_sweep, run_task
from crh_opt.workflow.tasks import Task, expand

__all__ = [
    "BOUNDS",
    "FAMILIES",
    "BoundSpec",
    "CompareError",
    "Comparison",
    "Family",
    "PairStats",
    "Run",
    "Task",
    "bound_names",
    "code_version",
    "compare",
    "compute_all",
    "compute_bound",
    "expand",
    "get_family",
    "iter_bounds",
    "read_rows",
    "resolve_family",
    "run_sweep",
    "run_task",
]

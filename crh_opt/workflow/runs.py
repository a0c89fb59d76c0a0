"""Runs to compare, read from sweep JSONL files and ``crh-result/1`` files.

`load_runs` reads any mix of the two into `crh_opt.workflow.compare.Run` records of one metric,
keeping the runs that pass ``--where`` filters.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from crh_opt.workflow.compare import Run
from crh_opt.workflow.stats import CompareError


def parse_where(items: Sequence[str]) -> dict[str, set[str]]:
    """``--where KEY=VALUE`` items as field -> accepted values (one key given twice: either).

    Parameters
    ----------
    items : sequence of str
        The ``KEY=VALUE`` items.

    Returns
    -------
    dict
        Field -> set of accepted values, as text.
    """
    from crh_opt.options import parse_pairs

    out: dict[str, set[str]] = {}
    for item in items:
        for key, value in parse_pairs([item], "--where").items():
            out.setdefault(key, set()).add(value)
    return out


def _text(value: Any) -> str:
    if isinstance(value, dict | list):
        return json.dumps(value, sort_keys=True)
    return str(value)


def _keep(fields: dict[str, Any], where: dict[str, set[str]]) -> bool:
    return all(_text(fields.get(k)) in values for k, values in where.items())


def _result_fields(result: Any) -> dict[str, Any]:
    return {"scenario": result.scenario, "policy": result.policy,
            "formulation": result.formulation, "solver": result.solver.get("name"),
            "solver_options": result.solver.get("options"), "seed": result.seed,
            "end_reason": result.end_reason}


def _read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a JSONL file, read as `crh_opt.workflow.sweep.read_rows` reads them.

    A torn last line is dropped and the first row of a key wins, but rows without a key (a
    hand-assembled file) are all kept rather than merged into one.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    list of dict
        The rows, in file order.
    """
    rows, seen = [], set()
    with path.open("rb") as fh:
        for line in fh:
            if not line.endswith(b"\n"):
                break
            try:
                row = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                continue
            if not isinstance(row, dict):
                continue
            key = row.get("key")
            if key is not None:
                if key in seen:
                    continue
                seen.add(key)
            rows.append(row)
    return rows


def load_runs(paths: Sequence[str], metric: str,
              where: dict[str, set[str]] | None = None) -> list[Run]:
    """Read every input file into runs of ``metric``.

    Parameters
    ----------
    paths : sequence of str
        Sweep JSONL files and ``crh-result/1`` files, in any mix.
    metric : str
        The compared figure.
    where : dict, optional
        Field -> accepted values (as text); runs with another value are left out.

    Returns
    -------
    list of Run
        In file order.

    Raises
    ------
    CompareError
        If a file is missing or neither kind, a ``--where`` field is unknown or matches
        nothing, or no run has the metric.
    """
    from crh_opt.sim.result import RESULT_FORMAT, load_result
    from crh_opt.workflow.compare import runs_from_results, runs_from_rows
    from crh_opt.workflow.sweep import ROW_FORMAT

    where = where or {}
    runs: list[Run] = []
    results: list[tuple[str, Any]] = []
    fields_seen: set[str] = set()
    row_metric_seen = False
    for name in paths:
        p = Path(name)
        if not p.is_file():
            raise CompareError(f"{name}: no such file")
        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError):
            doc = None
        if isinstance(doc, dict) and doc.get("format") == RESULT_FORMAT:
            result = load_result(p)
            fields_seen |= set(_result_fields(result))
            if _keep(_result_fields(result), where):
                results.append((name, result))
            continue
        rows = [r for r in _read_rows(p) if r.get("format") == ROW_FORMAT]
        if not rows:
            raise CompareError(f"{name}: neither a sweep JSONL file ({ROW_FORMAT} rows) nor a "
                               f"{RESULT_FORMAT} file")
        for r in rows:
            fields_seen |= set(r)
        row_metric_seen |= any(("reward" if metric == "total_reward" else metric) in r
                               for r in rows)
        runs += runs_from_rows([r for r in rows if _keep(r, where)], metric, name)
    for key in where:
        if key not in fields_seen:
            raise CompareError(f"--where {key}: no input run has that field")
    if results:
        runs += runs_from_results([r for _, r in results], metric, [n for n, _ in results])
    elif not row_metric_seen:
        raise CompareError(f"--metric {metric}: no input run has that field")
    if not runs:
        raise CompareError("--where: no input run matches")
    return runs

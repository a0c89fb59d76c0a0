"""Table I written out: Markdown, LaTeX (booktabs), CSV, JSON and a figure.

The rows come from `crh_opt.workflow.table` (one per scenario, or one per scenario with a
column group per formulation); this module only renders them. A table stopped by Ctrl-C holds
the rows finished before it: the Markdown and LaTeX say so in a note, the CSV in a ``#``
comment line, the JSON in ``"interrupted": true``.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from crh_opt.fileio import atomic_write, atomic_write_text
from crh_opt.render.latex import BOOKTABS_NOTE, tex_escape
from crh_opt.workflow.table import SHARED_KEYS, interrupted_note

COLUMNS = [
    ("scenario", "Case"),
    ("bound", "ES reward upper bound"),
    ("reward", "CRH reward"),
    ("reward_ratio", "CRH / bound"),
    ("time_lower_bound", "ES time lower bound"),
    ("completion_time", "CRH time"),
    ("time_ratio_to_min", "CRH time / min time"),
    ("certified_bound", "certified bound"),
    ("best_feasible", "best feasible"),
    ("sandwich", "certified / best feasible"),
]


GROUP_COLUMNS = [
    ("reward", "CRH reward"),
    ("reward_ratio", "CRH / bound"),
    ("completion_time", "CRH time"),
    ("time_ratio_to_min", "CRH time / min time"),
]


SHARED_COLUMNS = [("scenario", "Case"), ("bound", "ES reward upper bound"),
                  ("time_lower_bound", "ES time lower bound"),
                  ("certified_bound", "certified bound"), ("best_feasible", "best feasible"),
                  ("sandwich", "certified / best feasible")]
"""The scenario's columns of a side-by-side table."""


def _groups(rows: Sequence[dict[str, Any]]) -> list[str] | None:
    """The formulations of a side-by-side table (None for a single-formulation one)."""
    if rows and "formulations" in rows[0]:
        return list(rows[0]["formulations"])
    return None


def _cell(value: Any, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def bound_heading(rows: Sequence[dict[str, Any]], short: bool = False) -> str:
    """The bound column's heading: named for the method when every row used one.

    Parameters
    ----------
    rows : sequence of dict
        The table's rows.
    short : bool
        ``"... bound"`` (LaTeX) instead of ``"... reward upper bound"``.

    Returns
    -------
    str
        For example ``"exhaustive reward upper bound"``, or ``"reward upper bound"`` when the
        method differs between rows (each row's method is in the bound-method column).
    """
    methods = list(dict.fromkeys(str(r["bound_method"]) for r in rows))
    what = "bound" if short else "reward upper bound"
    return f"{methods[0]} {what}" if len(methods) == 1 else what


def status_notes(rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[str]]:
    """Each row's bound-method cell, and the footnotes holding the statuses other than ok.

    A status explains a dash (a method that cannot bound the mission) or a limit reached; in a
    cell it would be a paragraph, so the cell shows ``method [k]`` and note k holds it. Rows
    with the same status share a note.

    Parameters
    ----------
    rows : sequence of dict
        The table's rows.

    Returns
    -------
    tuple of (list of str, list of str)
        The cells (one per row) and the notes (``"[k] method: status"``).
    """
    notes: dict[tuple[str, str], int] = {}
    cells = []
    for r in rows:
        method, status = str(r["bound_method"]), str(r["bound_status"])
        if status == "ok":
            cells.append(method)
            continue
        k = notes.setdefault((method, status), len(notes) + 1)
        cells.append(f"{method} [{k}]")
    return cells, [f"[{k}] {m}: {s}" for (m, s), k in notes.items()]


def markdown(rows: Sequence[dict[str, Any]], command: str, note: str | None = None) -> str:
    """Table I as Markdown, the producing command at the top.

    Parameters
    ----------
    rows : sequence of dict
        Rows from `table_row`.
    command : str
        The command that made the table.
    note : str, optional
        A note shown in bold under the command (`interrupted_note`).

    Returns
    -------
    str
        Markdown text.
    """
    groups = _groups(rows)
    methods, notes = status_notes(rows)
    named = {"bound": bound_heading(rows)}
    if groups is None:
        head = ("| " + " | ".join(named.get(k, h) for k, h in COLUMNS)
                + " | bound method | solver s |")
        lines = ["# Bound versus CRH (Table I)", "", f"Command: `{command}`", "",
                 *_note_lines(note), head, "|" + "---|" * (len(COLUMNS) + 2)]
        for r, method in zip(rows, methods, strict=True):
            cells = [_cell(r[k]) for k, _ in COLUMNS]
            lines.append("| " + " | ".join(cells) + f" | {method} | {r['solve_time_s']:.3f} |")
    else:
        heads = [named.get(k, h) for k, h in SHARED_COLUMNS]
        heads += [f"{f}: {h}" for f in groups for _, h in [*GROUP_COLUMNS, ("", "solver s")]]
        heads.append("bound method")
        lines = ["# Bound versus CRH (Table I)", "", f"Command: `{command}`", "",
                 *_note_lines(note), "One column group per formulation: "
                 + ", ".join(f"`{f}`" for f in groups) + ".", "",
                 "| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
        for r, method in zip(rows, methods, strict=True):
            cells = [_cell(r[k]) for k, _ in SHARED_COLUMNS]
            for f in groups:
                g = r["formulations"][f]
                cells += [_cell(g[k]) for k, _ in GROUP_COLUMNS] + [f"{g['solve_time_s']:.3f}"]
            cells.append(method)
            lines.append("| " + " | ".join(cells) + " |")
    if notes:
        lines += ["", *(f"{n}  " for n in notes)]
    lines += ["", "ES time lower bound: least completion time over all visiting sequences of the "
              "step model (the paper's). CRH time: time of the last capture. A ratio above 1 is "
              "possible: like the paper's, the bound is approximate, an optimum over the "
              "step-probability model with the helper flying straight, while the simulated "
              "capture uses the continuous g of (5), which still pays beyond d*, and the "
              "vehicles are not held to the model's straight flights. Best feasible: the best "
              "simulated reward of the row (CRH, and the routing policy); the optimum lies "
              "between it and the certified bound.", "", *assumption_lines(rows), ""]
    return "\n".join(lines) + "\n"


def assumption_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """One line per bound of the table on what it assumes (`crh_opt.plugins.BoundSpec`).

    Parameters
    ----------
    rows : sequence of dict
        The table's rows.

    Returns
    -------
    list of str
        Markdown lines.
    """
    from crh_opt.workflow.bounding import BOUNDS

    names = dict.fromkeys([*(r["bound_method"] for r in rows), "certified"])
    return [f"- `{n}` bound assumes: {BOUNDS.lookup(n).assumes}" for n in names if n in BOUNDS]


def _note_lines(note: str | None) -> list[str]:
    return [] if note is None else [f"**{note}**", ""]


def latex(rows: Sequence[dict[str, Any]], note: str | None = None) -> str:
    """Table I as a booktabs LaTeX table, ready to paste.

    Parameters
    ----------
    rows : sequence of dict
        Rows from `table_row`.
    note : str, optional
        A note (`interrupted_note`), written as a comment under the first line and appended
        to the caption.

    Returns
    -------
    str
        LaTeX source; its first line is a comment saying that it needs booktabs. With several
        formulations, one multicolumn group per formulation.
    """
    groups = _groups(rows)
    lines = [BOOKTABS_NOTE, *([] if note is None else [f"% {note}"]), r"\begin{table}[t]",
             r"\centering"]
    if groups is None:
        lines += [r"\begin{tabular}{l" + "r" * (len(COLUMNS) - 1) + "}", r"\toprule",
                  rf"Case & {tex_escape(bound_heading(rows, short=True))} & CRH reward & ratio & "
                  r"ES time bound & CRH time & ratio & certified bound & best feasible & ratio "
                  r"\\", r"\midrule"]
        for r, mark in zip(rows, _marks(rows), strict=True):
            name = str(r["scenario"]).replace("_", r"\_")
            lines.append(f"{name} & {_cell(r['bound'])}{mark} & "
                         + " & ".join(_cell(r[k]) for k, _ in COLUMNS[2:]) + r" \\")
    else:
        width = len(GROUP_COLUMNS)
        spans = " & ".join(rf"\multicolumn{{{width}}}{{c}}{{{tex_escape(f)}}}" for f in groups)
        rules = " ".join(rf"\cmidrule(lr){{{7 + i * width}-{6 + (i + 1) * width}}}"
                         for i in range(len(groups)))
        lines += [r"\begin{tabular}{lrrrrr" + "r" * (width * len(groups)) + "}", r"\toprule",
                  rf" & & & & & & {spans} \\", rules,
                  f"Case & {tex_escape(bound_heading(rows, short=True))} & ES time bound & "
                  "certified bound & best feasible & ratio & "
                  + " & ".join(["CRH reward & ratio & CRH time & ratio"] * len(groups))
                  + r" \\", r"\midrule"]
        for r, mark in zip(rows, _marks(rows), strict=True):
            cells = [tex_escape(str(r["scenario"])), _cell(r["bound"]) + mark,
                     *(_cell(r[k]) for k, _ in SHARED_COLUMNS[2:])]
            for f in groups:
                cells += [_cell(r["formulations"][f][k]) for k, _ in GROUP_COLUMNS]
            lines.append(" & ".join(cells) + r" \\")
    _, notes = status_notes(rows)
    lines += [r"\bottomrule", r"\end{tabular}",
              *([r"\par\smallskip{\footnotesize " + r" \\ ".join(tex_escape(n) for n in notes)
                 + "}"] if notes else []),
              r"\caption{Comparison between the CRH controller, approximate bounds, the best "
              r"feasible reward and the certified bound."
              + ("" if note is None else f" {tex_escape(note)}") + "}",
              r"\end{table}"]
    return "\n".join(lines) + "\n"


def _marks(rows: Sequence[dict[str, Any]]) -> list[str]:
    """LaTeX superscripts tying a row's bound to its status note (`status_notes`)."""
    cells, _ = status_notes(rows)
    return [f"$^{{{c.rsplit('[', 1)[1][:-1]}}}$" if c.endswith("]") else "" for c in cells]


def flat_rows(rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[dict[str, Any]]]:
    """The rows as CSV fields and flat records (the solver dicts left out).

    Parameters
    ----------
    rows : sequence of dict
        Rows from `table_row` or `multi_row`.

    Returns
    -------
    fields : list of str
        Column names: a single-formulation table's row keys; for several formulations the
        `SHARED_KEYS`, then each formulation's fields as ``FIELD[FORMULATION]``, group by group.
    records : list of dict
        One per row.
    """
    groups = _groups(rows)
    if groups is None:
        fields = [k for k in rows[0] if k != "solver"] if rows else []
        return fields, [{k: r[k] for k in fields} for r in rows]
    per = [k for k in rows[0]["formulations"][groups[0]] if k != "solver"]
    fields = [*SHARED_KEYS, *(f"{k}[{f}]" for f in groups for k in per)]
    records = [{**{k: r[k] for k in SHARED_KEYS},
                **{f"{k}[{f}]": r["formulations"][f][k] for f in groups for k in per}}
               for r in rows]
    return fields, records


def write_table(rows: Sequence[dict[str, Any]], out: str | Path, command: str,
                stem: str = "table1", *, interrupted: bool = False,
                planned: int | None = None) -> None:
    """Write ``STEM.md``, ``.tex``, ``.csv``, ``.json`` and ``.png`` into directory ``out``.

    Parameters
    ----------
    rows : sequence of dict
        Rows from `table_row`, or from `multi_row` (several formulations side by side; the
        JSON is then ``crh-table-multi/1``, with each row's formulations nested).
    out : str or Path
        Output directory (must exist).
    command : str
        The command that made the table.
    stem : str
        File name stem.
    interrupted : bool
        The run was stopped (Ctrl-C) before every row was done: each file says so
        (`interrupted_note`; in the JSON ``"interrupted": true`` and ``"scenarios_planned"``).
    planned : int, optional
        Rows asked for (default: ``len(rows)``), for the note.
    """
    base = Path(out) / stem
    planned = len(rows) if planned is None else planned
    note = interrupted_note(len(rows), planned) if interrupted else None
    atomic_write_text(base.with_suffix(".md"), markdown(rows, command, note))
    atomic_write_text(base.with_suffix(".tex"), latex(rows, note))
    buf = io.StringIO()
    if note is not None:
        buf.write(f"# {note}\n")
    fields, records = flat_rows(rows)
    writer = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(records)
    atomic_write_text(base.with_suffix(".csv"), buf.getvalue())
    groups = _groups(rows)
    doc: dict[str, Any] = {"format": "crh-table/1", "command": command, "rows": list(rows)}
    if groups is not None:
        doc = {"format": "crh-table-multi/1", "command": command, "formulations": groups,
               "rows": list(rows)}
    if interrupted:
        doc.update(interrupted=True, scenarios_planned=planned)
    atomic_write_text(base.with_suffix(".json"), json.dumps(doc, indent=1, allow_nan=False)
                      + "\n")
    _figure(rows, base.with_suffix(".png"), note)


def _figure(rows: Sequence[dict[str, Any]], path: Path, note: str | None = None) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    x = range(len(rows))
    groups = _groups(rows)
    series = ([("CRH reward", list(rows))] if groups is None else
              [(f"CRH {f}", [r["formulations"][f] for r in rows]) for f in groups])
    width = 0.8 / (1 + len(series))
    ax.bar([i - 0.4 + width / 2 for i in x], [r["bound"] or 0 for r in rows], width=width,
           label="bound")
    for s, (label, members) in enumerate(series, start=1):
        pos = [i - 0.4 + width * (s + 0.5) for i in x]
        ax.bar(pos, [m["reward"] for m in members], width=width, label=label)
        for p, m in zip(pos, members, strict=True):
            if m["reward_ratio"] is not None:
                ax.annotate(f"{m['reward_ratio']:.2f}", (p, m["reward"]), ha="center",
                            va="bottom", fontsize=7)
    ax.set_xticks(list(x), [str(r["scenario"]) for r in rows], rotation=20, fontsize=7)
    ax.set_ylabel("reward")
    ax.legend(fontsize=8)
    if note is not None:
        ax.set_title(note, fontsize=8)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=130))

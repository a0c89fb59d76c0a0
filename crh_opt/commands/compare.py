"""Paired comparison of methods on the same missions (sweep JSONL or crh-result/1 files)."""

from __future__ import annotations

import argparse
import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from crh_opt.commands.common import dumps, emit, seed_value
from crh_opt.compare import AXES, CompareError, Comparison, Run
from crh_opt.table import tex_escape

FORMATS = ("markdown", "latex", "csv", "json")
BOOKTABS_NOTE = r"% needs \usepackage{booktabs} in the preamble"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``compare`` arguments.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("inputs", nargs="+", metavar="FILE",
                        help="sweep JSONL file(s) (crh-opt sweep --out) and/or crh-result/1 "
                        "files (crh-opt simulate --json --out)")
    parser.add_argument("--by", default="auto", metavar="AXIS[,AXIS...]",
                        help=f"axes that make a method ({', '.join(AXES)}); default auto: the "
                        "axes that vary in the input")
    parser.add_argument("--baseline", default=None, metavar="NAME",
                        help="method every other one is compared with (default: the first)")
    parser.add_argument("--metric", default="reward",
                        help="figure compared (default reward; any numeric sweep-row field, "
                        "e.g. completion_time, reward_ratio)")
    parser.add_argument("--better", choices=("higher", "lower"), default=None,
                        help="which way wins (default: lower for times, reversals and "
                        "distances, else higher)")
    parser.add_argument("--tolerance", type=float, default=1e-9, metavar="EPS",
                        help="absolute differences up to EPS are ties (default 1e-9)")
    parser.add_argument("--confidence", type=float, default=0.95,
                        help="confidence level of the bootstrap interval (default 0.95)")
    parser.add_argument("--resamples", type=int, default=9999, metavar="N",
                        help="bootstrap resamples (default 9999)")
    parser.add_argument("--ci-method", choices=("BCa", "percentile", "basic"), default="BCa",
                        help="bootstrap interval (default BCa)")
    parser.add_argument("--seed", type=seed_value, default=0, metavar="N",
                        help="seed of the bootstrap resamples, an integer >= 0 (default 0)")
    parser.add_argument("--where", action="append", default=[], metavar="KEY=VALUE",
                        help="keep only runs whose field KEY is VALUE (repeatable; one key "
                        "given twice keeps either value)")
    parser.add_argument("--format", choices=FORMATS, default="markdown",
                        help="output format (default markdown)")
    parser.add_argument("--out", default=None, metavar="FILE",
                        help="write the output here (default stdout)")
    parser.add_argument("--plot", default=None, metavar="FILE.png",
                        help="also draw the pairs (PNG)")
    parser.add_argument("--plot-kind", choices=("scatter", "difference"), default="scatter",
                        help="scatter: method against baseline per mission, with y = x; "
                        "difference: method minus baseline per mission (default scatter)")


def run(args: argparse.Namespace) -> int:
    """Run ``crh-opt compare``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status.
    """
    import numpy as np

    from crh_opt.compare import compare
    from crh_opt.fileio import check_writable

    if args.out is not None:
        check_writable(args.out, "--out")
    if args.plot is not None:
        if Path(args.plot).suffix.lower() != ".png":
            raise CompareError(f"--plot {args.plot}: expected a .png file name")
        check_writable(args.plot, "--plot")
    by = None if args.by.strip() == "auto" else [a.strip() for a in args.by.split(",")
                                                  if a.strip()]
    runs = load_runs(args.inputs, args.metric, _where(args.where))
    better = None if args.better is None else args.better == "higher"
    result = compare(runs, metric=args.metric, by=by, baseline=args.baseline,
                     higher_is_better=better, tolerance=args.tolerance,
                     confidence=args.confidence, n_resamples=args.resamples,
                     ci_method=args.ci_method, rng=np.random.default_rng(args.seed))
    text = render(result, args.format, args.inputs, args.seed)
    emit(text, args.out)
    if args.plot is not None:
        plot(result, args.plot, args.plot_kind)
    if args.out is not None:
        print(f"compare: {len(result.pairs)} method(s) against {result.baseline!r} written to "
              f"{args.out}")
    return 0


# -- input ----------------------------------------------------------------------------------


def _where(items: Sequence[str]) -> dict[str, set[str]]:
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
    """The rows of a JSONL file, read as `crh_opt.sweep.read_rows` reads them.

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
    from crh_opt.compare import runs_from_results, runs_from_rows
    from crh_opt.result import RESULT_FORMAT, load_result
    from crh_opt.sweep import ROW_FORMAT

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


# -- output ---------------------------------------------------------------------------------


def _f(x: float | None, digits: int = 4) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _p(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def _ci(lo: float | None, hi: float | None) -> str:
    return "-" if lo is None or hi is None else f"[{lo:.4f}, {hi:.4f}]"


def _settings(c: Comparison, inputs: Sequence[str], seed: int) -> list[str]:
    direction = "higher" if c.higher_is_better else "lower"
    lines = [
        f"Input: {len(inputs)} file(s), {c.runs} runs, {c.missions} missions; methods by "
        f"{', '.join(c.by)}; baseline `{c.baseline}`.",
        f"Difference: method minus baseline; {direction} {c.metric} wins; ties within "
        f"{c.tolerance:g}. {100 * c.confidence:g}% bootstrap CI of the mean difference "
        f"({c.ci_method}, {c.n_resamples} resamples, seed {seed}). Wilcoxon signed-rank test, "
        "two-sided, ties left out. Mean ratio: mean over missions of method / baseline.",
    ]
    return lines


def notes(c: Comparison) -> list[str]:
    """The remarks under a comparison table: unpaired missions, missing values, notes.

    Parameters
    ----------
    c : Comparison
        The comparison.

    Returns
    -------
    list of str
        One sentence per remark.
    """
    out = []
    if c.missing_values:
        out.append(f"{c.missing_values} run(s) had no finite {c.metric} and were left out.")
    for p in c.pairs:
        if p.dropped:
            out.append(f"{p.method}: {p.dropped} mission(s) dropped for lack of a partner "
                       f"({p.only_baseline} only with {p.baseline}, {p.only_method} only with "
                       f"{p.method}).")
        out += [f"{p.method}: {n}." for n in p.notes]
    if not any(p.dropped for p in c.pairs):
        out.append("Every mission is paired (none dropped).")
    return out


def markdown(c: Comparison, inputs: Sequence[str], seed: int) -> str:
    """The comparison as Markdown.

    Parameters
    ----------
    c : Comparison
        The comparison.
    inputs : sequence of str
        The input files.
    seed : int
        The bootstrap seed.

    Returns
    -------
    str
        Markdown text.
    """
    ci = f"{100 * c.confidence:g}% CI"
    lines = [f"# Paired comparison: {c.metric}", "", *_settings(c, inputs, seed), "",
             f"| method | pairs | dropped | {c.baseline} mean | method mean | mean difference | "
             f"{ci} | wins | ties | losses | Wilcoxon p | mean ratio |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in c.pairs:
        lines.append(
            f"| {p.method} | {p.n} | {p.dropped} | {_f(p.mean_baseline)} | {_f(p.mean_method)} "
            f"| {_f(p.mean_difference)} | {_ci(p.ci_low, p.ci_high)} | {p.wins} | {p.ties} | "
            f"{p.losses} | {_p(p.p_value)} | {_f(p.mean_ratio)} |")
    lines += ["", *(f"- {n}" for n in notes(c)), ""]
    return "\n".join(lines)


def latex(c: Comparison, inputs: Sequence[str], seed: int) -> str:
    """The comparison as a booktabs LaTeX table (a comment says it needs booktabs).

    Parameters
    ----------
    c : Comparison
        The comparison.
    inputs : sequence of str
        The input files.
    seed : int
        The bootstrap seed.

    Returns
    -------
    str
        LaTeX source.
    """
    ci = f"{100 * c.confidence:g}" + r"\% CI"
    lines = [BOOKTABS_NOTE, *(f"% {s}" for s in _settings(c, inputs, seed)),
             r"\begin{table}[t]", r"\centering", r"\begin{tabular}{lrrrrrlrrrrr}", r"\toprule",
             rf"Method & $n$ & Dropped & {tex_escape(c.baseline)} & Method & $\Delta$ mean & "
             rf"{ci} & "
             r"Wins & Ties & Losses & Wilcoxon $p$ & Ratio \\", r"\midrule"]
    for p in c.pairs:
        cells = [tex_escape(p.method), str(p.n), str(p.dropped), _f(p.mean_baseline),
                 _f(p.mean_method), _f(p.mean_difference), _ci(p.ci_low, p.ci_high),
                 str(p.wins), str(p.ties), str(p.losses), _p(p.p_value), _f(p.mean_ratio)]
        lines.append(" & ".join(cells) + r" \\")
    caption = (f"Paired comparison of {c.metric} against {c.baseline} over {c.missions} "
               "missions: mean difference (method minus baseline) with a bootstrap confidence "
               "interval, wins, ties and losses, Wilcoxon signed-rank p-value and mean ratio.")
    lines += [r"\bottomrule", r"\end{tabular}", rf"\caption{{{tex_escape(caption)}}}",
              r"\end{table}"]
    lines += [f"% {n}" for n in notes(c)]
    return "\n".join(lines) + "\n"


CSV_FIELDS = ("metric", "method", "baseline", "n", "only_baseline", "only_method", "dropped",
              "mean_baseline", "mean_method", "mean_difference", "ci_low", "ci_high",
              "ci_method", "confidence", "wins", "ties", "losses", "tolerance",
              "wilcoxon_statistic", "p_value", "mean_ratio", "ratio_n", "notes")


def to_csv(c: Comparison) -> str:
    """The comparison as CSV, one line per method against the baseline (full precision).

    Parameters
    ----------
    c : Comparison
        The comparison.

    Returns
    -------
    str
        CSV text with a header line; missing figures are empty.
    """
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for p in c.pairs:
        row = {k: getattr(p, k) for k in CSV_FIELDS if hasattr(p, k)}
        row.update(metric=c.metric, confidence=c.confidence, tolerance=c.tolerance,
                   notes="; ".join(p.notes))
        writer.writerow({k: "" if v is None else v for k, v in row.items()})
    return buf.getvalue()


def render(c: Comparison, fmt: str, inputs: Sequence[str], seed: int) -> str:
    """The comparison in one of `FORMATS`.

    Parameters
    ----------
    c : Comparison
        The comparison.
    fmt : str
        ``markdown``, ``latex``, ``csv`` or ``json``.
    inputs : sequence of str
        The input files.
    seed : int
        The bootstrap seed.

    Returns
    -------
    str
        The text.
    """
    if fmt == "latex":
        return latex(c, inputs, seed)
    if fmt == "csv":
        return to_csv(c)
    if fmt == "json":
        return dumps({**c.to_dict(), "inputs": list(inputs), "seed": seed})
    return markdown(c, inputs, seed)


def plot(c: Comparison, path: str, kind: str = "scatter") -> None:
    """Draw the pairs into a PNG (matplotlib, Agg canvas).

    Parameters
    ----------
    c : Comparison
        The comparison.
    path : str
        The PNG file.
    kind : str
        ``scatter`` (method against baseline, one point per mission, with the line y = x) or
        ``difference`` (method minus baseline per mission, with the zero line).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    from crh_opt.fileio import atomic_write

    fig = Figure(figsize=(6, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if kind == "scatter":
        values = [x for p in c.pairs for x in (*p.baseline_values, *p.method_values)]
        lo, hi = (min(values), max(values)) if values else (0.0, 1.0)
        pad = 0.05 * (hi - lo) if hi > lo else max(1.0, abs(hi)) * 0.05
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k:", lw=0.8, label="y = x")
        for p in c.pairs:
            ax.scatter(p.baseline_values, p.method_values, s=12, alpha=0.7, label=p.method)
        ax.set_xlabel(f"{c.baseline}: {c.metric}")
        ax.set_ylabel(f"method: {c.metric}")
    else:
        width = max((p.n for p in c.pairs), default=1)
        ax.axhline(0.0, color="k", lw=0.8, ls=":")
        for p in c.pairs:
            ax.plot(range(1, p.n + 1), p.differences, "o", ms=3.5, alpha=0.8, label=p.method)
        ax.set_xlim(0, width + 1)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("mission (input order)")
        ax.set_ylabel(f"{c.metric}: method minus {c.baseline}")
    ax.set_title(f"Paired {c.metric} against {c.baseline}", fontsize=9)
    ax.legend(fontsize=7)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=120))

r"""Paired comparisons (`crh_opt.workflow.compare.Comparison`, one per group) written out.

Markdown (every figure, one section per group), booktabs LaTeX (one table per group, with a
caption naming the group and a ``\label``; a short set of columns, or every one with
`TableStyle.full`), CSV (every figure at full precision, one line per group and method) and
JSON (``crh-compare/2``), plus a scatter or difference plot with one panel per group.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from crh_opt.fileio import dumps
from crh_opt.render.latex import BOOKTABS_NOTE, tex_escape, tex_label, tex_number
from crh_opt.workflow.compare import SCENARIO_SET, Comparison, to_document
from crh_opt.workflow.stats import CompareError, PairStats

FORMATS = ("markdown", "latex", "csv", "json")

DEFAULT_DECIMALS = {"markdown": 4, "latex": 2}
"""Digits after the point of the Markdown and LaTeX tables unless `TableStyle.decimals`."""

DEFAULT_LABEL = "tab:compare-{metric}-{group}"
"""The LaTeX label template: ``{metric}`` and ``{group}`` are replaced, then `tex_label`."""


@dataclass(frozen=True)
class TableStyle:
    """How the Markdown and LaTeX tables look (CSV and JSON always carry full precision).

    Attributes
    ----------
    decimals : int or None
        Digits after the point, 0 to 12 (None: `DEFAULT_DECIMALS` of the format). LaTeX
        p-values get at least 2, and one below the last digit shown reads ``< 0.01``.
    full : bool
        LaTeX: every column of the Markdown table instead of the short set (method, n, mean
        difference, CI, wins/ties/losses, Holm p, rank-biserial r).
    label : str or None
        LaTeX label template (default `DEFAULT_LABEL`); ``{metric}`` and ``{group}`` are
        replaced, and with several groups a template without ``{group}`` gets ``-{group}``
        appended, so that every table's label is unique.
    """

    decimals: int | None = None
    full: bool = False
    label: str | None = None

    def __post_init__(self) -> None:
        if self.decimals is not None and not 0 <= self.decimals <= 12:
            raise CompareError(f"--decimals {self.decimals}: must be between 0 and 12")
        if self.label is not None and not tex_label(self.label):
            raise CompareError(f"--label {self.label!r}: no letter or digit to make a label of")

    def digits(self, fmt: str) -> int:
        """The decimals of format ``fmt``.

        Parameters
        ----------
        fmt : str
            ``markdown`` or ``latex``.

        Returns
        -------
        int
            `decimals`, or the format's default.
        """
        return DEFAULT_DECIMALS[fmt] if self.decimals is None else self.decimals


def _f(x: float | None, digits: int) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _p(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def _ci(p: PairStats, digits: int) -> str:
    if p.ci_low is None or p.ci_high is None:
        return "-"
    return f"[{p.ci_low:.{digits}f}, {p.ci_high:.{digits}f}]"


def _interval_text(c: Comparison) -> str:
    return (f"{100 * c.confidence:g}% CI of the mean difference: {c.ci_method} bootstrap "
            f"({c.n_resamples} resamples; one stream per method and metric from seed {c.seed}) "
            f"from {c.bootstrap_min_n} pairs up, Student t interval below "
            f"{c.bootstrap_min_n} pairs (column `CI method`).")


def _settings(cs: Sequence[Comparison], inputs: Sequence[str]) -> list[str]:
    c = cs[0]
    direction = "higher" if c.higher_is_better else "lower"
    grouping = ("all missions pooled in one comparison" if c.grouping == "pooled"
                else "one comparison per family or scenario set")
    return [
        f"Input: {len(inputs)} file(s); {grouping}; methods by {', '.join(c.by)} (a baseline "
        f"policy by its spec); baseline `{c.baseline}`.",
        f"Difference: method minus baseline; {direction} {c.metric} wins; ties within "
        f"{c.tolerance:g}. SD: standard deviation of the differences; IQR: their interquartile "
        f"range. {_interval_text(c)} Wilcoxon signed-rank test, two-sided, ties left out; Holm "
        "p: the Wilcoxon p-values of the methods of one group, Holm-adjusted together. r: "
        "matched-pairs rank-biserial correlation of the differences (ties left out). Mean "
        "ratio: mean over missions of method / baseline.",
    ]


def notes(c: Comparison) -> list[str]:
    """The remarks under one group's table: Holm, unpaired missions, missing values, notes.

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
    k = c.holm_tests
    if k > 1:
        out.append(f"Holm p: the {k} Wilcoxon p-values against {c.baseline} in this table are "
                   "Holm-adjusted (family-wise error rate over them).")
    elif k == 1:
        out.append("Holm p: one test in this table, so it is the Wilcoxon p unadjusted.")
    if not c.pairs:
        out.append(f"Only the baseline {c.baseline} ran on {c.group}: nothing to compare.")
    if c.merged_runs:
        out.append(f"{c.merged_runs} repeated baseline run(s) with the same value (a baseline "
                   "recorded once per formulation) were merged.")
    if c.missing_values:
        out.append(f"{c.missing_values} run(s) had no finite {c.metric} and were left out.")
    for p in c.pairs:
        if p.dropped:
            out.append(f"{p.method}: {p.dropped} mission(s) dropped for lack of a partner "
                       f"({p.only_baseline} only with {p.baseline}, {p.only_method} only with "
                       f"{p.method}).")
        out += [f"{p.method}: {n}." for n in p.notes]
    if c.pairs and not any(p.dropped for p in c.pairs):
        out.append("Every mission is paired (none dropped).")
    return out


MARKDOWN_HEADERS = ("method", "pairs", "dropped", "{baseline} mean", "method mean",
                    "mean difference", "SD", "IQR", "{ci}", "CI method", "wins", "ties",
                    "losses", "Wilcoxon p", "Holm p", "rank-biserial r", "mean ratio")
"""The Markdown table's columns (every figure of a pair)."""


def _markdown_group(c: Comparison, digits: int) -> list[str]:
    ci = f"{100 * c.confidence:g}% CI"
    headers = [h.format(baseline=c.baseline, ci=ci) for h in MARKDOWN_HEADERS]
    lines = [f"## {c.group}", "", f"{c.runs} runs, {c.missions} missions.", "",
             "| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for p in c.pairs:
        cells = [p.method, str(p.n), str(p.dropped), _f(p.mean_baseline, digits),
                 _f(p.mean_method, digits), _f(p.mean_difference, digits),
                 _f(p.sd_difference, digits), _f(p.iqr_difference, digits), _ci(p, digits),
                 p.ci_method or "-", str(p.wins), str(p.ties), str(p.losses), _p(p.p_value),
                 _p(p.p_holm), _f(p.rank_biserial, digits), _f(p.mean_ratio, digits)]
        lines.append("| " + " | ".join(cells) + " |")
    return [*lines, "", *(f"- {n}" for n in notes(c)), ""]


def markdown(cs: Sequence[Comparison], inputs: Sequence[str],
             style: TableStyle | None = None) -> str:
    """The comparisons as Markdown: the settings, then one section per group.

    Parameters
    ----------
    cs : sequence of Comparison
        One per group (`crh_opt.workflow.compare.compare`).
    inputs : sequence of str
        The input files.
    style : TableStyle, optional
        Decimals (default 4).

    Returns
    -------
    str
        Markdown text.
    """
    digits = (style or TableStyle()).digits("markdown")
    lines = [f"# Paired comparison: {cs[0].metric}", "", *_settings(cs, inputs), ""]
    for c in cs:
        lines += _markdown_group(c, digits)
    return "\n".join(lines)


# -- LaTeX ----------------------------------------------------------------------------------


def _tex_p(p: float | None, digits: int) -> str:
    if p is None:
        return "--"
    d = max(digits, 2)
    smallest = 10.0 ** -d
    return f"$<${smallest:.{d}f}" if p < smallest / 2 else f"{p:.{d}f}"


def _tex_ci(p: PairStats, digits: int) -> str:
    if p.ci_low is None or p.ci_high is None:
        return "--"
    return f"[{tex_number(p.ci_low, digits)}, {tex_number(p.ci_high, digits)}]"


_Column = tuple[str, str, Callable[[PairStats], str]]


def _latex_columns(c: Comparison, style: TableStyle) -> list[_Column]:
    """(header, alignment, cell) of each column of the LaTeX table."""
    d = style.digits("latex")
    ci = f"{100 * c.confidence:g}" + r"\% CI"
    short: list[_Column] = [
        ("Method", "l", lambda p: tex_escape(p.method)),
        ("$n$", "r", lambda p: str(p.n)),
        (r"$\Delta$ mean", "r", lambda p: tex_number(p.mean_difference, d)),
        (ci, "c", lambda p: _tex_ci(p, d)),
        ("W/T/L", "c", lambda p: f"{p.wins}/{p.ties}/{p.losses}"),
        ("Holm $p$", "r", lambda p: _tex_p(p.p_holm, d)),
        (r"$r_{\mathrm{rb}}$", "r", lambda p: tex_number(p.rank_biserial, d)),
    ]
    ci_method: _Column = ("CI method", "l", lambda p: tex_escape(p.ci_method or "--"))
    if not style.full:
        if len({p.ci_method for p in c.pairs if p.ci_method}) > 1:
            # Mixed intervals (t for large n, bootstrap for small): say which row has which.
            return [*short[:4], ci_method, *short[4:]]
        return short
    return [
        short[0], short[1],
        ("Dropped", "r", lambda p: str(p.dropped)),
        ("Baseline mean", "r", lambda p: tex_number(p.mean_baseline, d)),
        ("Method mean", "r", lambda p: tex_number(p.mean_method, d)),
        short[2],
        ("SD", "r", lambda p: tex_number(p.sd_difference, d)),
        ("IQR", "r", lambda p: tex_number(p.iqr_difference, d)),
        short[3], ci_method, short[4],
        ("Wilcoxon $p$", "r", lambda p: _tex_p(p.p_value, d)),
        short[5], short[6],
        ("Mean ratio", "r", lambda p: tex_number(p.mean_ratio, d)),
    ]


def table_label(c: Comparison, style: TableStyle, several: bool) -> str:
    r"""The ``\label`` of one group's LaTeX table.

    Parameters
    ----------
    c : Comparison
        The group's comparison.
    style : TableStyle
        Holds the label template (default `DEFAULT_LABEL`).
    several : bool
        Whether there are several groups (a template without ``{group}`` then gets
        ``-{group}``).

    Returns
    -------
    str
        The label, safe for ``\label`` (`crh_opt.render.latex.tex_label`).
    """
    template = style.label or DEFAULT_LABEL
    if several and "{group}" not in template:
        template += "-{group}"
    return tex_label(template.replace("{metric}", c.metric).replace("{group}", c.group))


def _caption(c: Comparison) -> str:
    if c.grouping == "pooled":
        where = f"the pooled missions of {tex_escape(c.group)}"
    elif c.group == SCENARIO_SET:
        where = "the scenario files"
    else:
        where = f"family {tex_escape(c.group)}"
    direction = "higher" if c.higher_is_better else "lower"
    used = {p.ci_method for p in c.pairs}
    kinds = []
    if used & {"BCa", "percentile", "basic"}:
        kinds.append(f"{tex_escape(c.ci_method)} bootstrap ({c.n_resamples} resamples)")
    if "t" in used:
        kinds.append(f"Student $t$ (fewer than {c.bootstrap_min_n} pairs)")
    interval = " or ".join(kinds) or "none"
    k = c.holm_tests
    holm = (f"Holm-adjusted over the {k} methods" if k > 1 else "one test, unadjusted")
    return (
        f"Paired comparison of {tex_escape(c.metric)} on {where}: each method against "
        f"{tex_escape(c.baseline)} over {c.missions} missions. $\\Delta$ mean: mean difference, "
        f"method minus baseline ({direction} is better); {100 * c.confidence:g}\\% CI: "
        f"{interval}; W/T/L: wins, ties (within {c.tolerance:g}) and losses; Holm $p$: "
        f"two-sided Wilcoxon signed-rank $p$, {holm}; $r_{{\\mathrm{{rb}}}}$: matched-pairs "
        "rank-biserial correlation.")


def _latex_group(c: Comparison, style: TableStyle, several: bool) -> list[str]:
    if not c.pairs:
        return [f"% {c.group}: only the baseline {c.baseline} ran here; no table", ""]
    columns = _latex_columns(c, style)
    lines = [r"\begin{table}[t]", r"\centering",
             r"\begin{tabular}{" + "".join(a for _, a, _ in columns) + "}", r"\toprule",
             " & ".join(h for h, _, _ in columns) + r" \\", r"\midrule"]
    lines += [" & ".join(cell(p) for _, _, cell in columns) + r" \\" for p in c.pairs]
    lines += [r"\bottomrule", r"\end{tabular}", rf"\caption{{{_caption(c)}}}",
              rf"\label{{{table_label(c, style, several)}}}", r"\end{table}"]
    return [*lines, *(f"% {n}" for n in notes(c)), ""]


def latex(cs: Sequence[Comparison], inputs: Sequence[str],
          style: TableStyle | None = None) -> str:
    r"""The comparisons as booktabs LaTeX: one table per group (a comment says it needs booktabs).

    Parameters
    ----------
    cs : sequence of Comparison
        One per group.
    inputs : sequence of str
        The input files.
    style : TableStyle, optional
        Decimals (default 2), the full set of columns, the ``\label`` template.

    Returns
    -------
    str
        LaTeX source.
    """
    style = style or TableStyle()
    lines = [BOOKTABS_NOTE, *(f"% {s}" for s in _settings(cs, inputs)), ""]
    for c in cs:
        lines += _latex_group(c, style, len(cs) > 1)
    return "\n".join(lines)


# -- CSV, JSON ------------------------------------------------------------------------------


CSV_FIELDS = ("group", "metric", "method", "baseline", "n", "only_baseline", "only_method",
              "dropped", "mean_baseline", "mean_method", "mean_difference", "sd_difference",
              "iqr_difference", "ci_low", "ci_high", "ci_method", "confidence",
              "bootstrap_min_n", "n_resamples", "seed", "wins", "ties", "losses", "tolerance",
              "wilcoxon_statistic", "p_value", "p_holm", "holm_tests", "rank_biserial",
              "mean_ratio", "ratio_n", "notes")


def to_csv(cs: Sequence[Comparison]) -> str:
    """The comparisons as CSV, one line per group and method (full precision).

    Parameters
    ----------
    cs : sequence of Comparison
        One per group.

    Returns
    -------
    str
        CSV text with a header line; missing figures are empty.
    """
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for c in cs:
        for p in c.pairs:
            row = {k: getattr(p, k) for k in CSV_FIELDS if hasattr(p, k)}
            row.update(group=c.group, metric=c.metric, confidence=c.confidence,
                       bootstrap_min_n=c.bootstrap_min_n, n_resamples=c.n_resamples,
                       seed=c.seed, tolerance=c.tolerance, holm_tests=c.holm_tests,
                       notes="; ".join(p.notes))
            writer.writerow({k: "" if v is None else v for k, v in row.items()})
    return buf.getvalue()


def render(cs: Sequence[Comparison], fmt: str, inputs: Sequence[str],
           style: TableStyle | None = None) -> str:
    """The comparisons in one of `FORMATS`.

    Parameters
    ----------
    cs : sequence of Comparison
        One per group (`crh_opt.workflow.compare.compare`).
    fmt : str
        ``markdown``, ``latex``, ``csv`` or ``json``.
    inputs : sequence of str
        The input files.
    style : TableStyle, optional
        How the Markdown and LaTeX tables look.

    Returns
    -------
    str
        The text.
    """
    if fmt == "latex":
        return latex(cs, inputs, style)
    if fmt == "csv":
        return to_csv(cs)
    if fmt == "json":
        return dumps(to_document(cs, inputs))
    return markdown(cs, inputs, style)


def plot(cs: Sequence[Comparison], path: str, kind: str = "scatter") -> None:
    """Draw the pairs into a PNG (matplotlib, Agg canvas), one panel per group (3 a row).

    Parameters
    ----------
    cs : sequence of Comparison
        One per group.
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

    cols = min(3, len(cs))
    rows = -(-len(cs) // cols)
    fig = Figure(figsize=(6 * cols, 4.5 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    for i, c in enumerate(cs, start=1):
        ax = fig.add_subplot(rows, cols, i)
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
                ax.plot(range(1, p.n + 1), p.differences, "o", ms=3.5, alpha=0.8,
                        label=p.method)
            ax.set_xlim(0, width + 1)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_xlabel("mission (input order)")
            ax.set_ylabel(f"{c.metric}: method minus {c.baseline}")
        ax.set_title(f"{c.group}: paired {c.metric} against {c.baseline}", fontsize=9)
        ax.legend(fontsize=7)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=120))

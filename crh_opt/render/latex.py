"""LaTeX pieces every table shares: the booktabs note and escaping of text."""

from __future__ import annotations

BOOKTABS_NOTE = r"% needs \usepackage{booktabs} in the preamble"


def tex_escape(text: str) -> str:
    """Escape LaTeX's special characters in ``text`` (for table cells and captions).

    Parameters
    ----------
    text : str
        Plain text.

    Returns
    -------
    str
        The text, safe inside a LaTeX document.
    """
    table = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
             "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
             "^": r"\textasciicircum{}"}
    return "".join(table.get(ch, ch) for ch in text)


def tex_label(text: str) -> str:
    r"""``text`` made safe as a ``\label`` key.

    Letters, digits and ``:._-`` are kept; each run of anything else becomes one ``-``.

    Parameters
    ----------
    text : str
        E.g. ``tab:compare-reward-m4n16 @ab12``.

    Returns
    -------
    str
        E.g. ``tab:compare-reward-m4n16-ab12``.
    """
    out: list[str] = []
    for ch in text:
        keep = ch.isascii() and (ch.isalnum() or ch in ":._-")
        if keep:
            out.append(ch)
        elif not out or out[-1] != "-":
            out.append("-")
    return "".join(out).strip("-")


def tex_number(x: float | None, decimals: int) -> str:
    """A number for a LaTeX cell: fixed decimals, a math minus, ``--`` when missing.

    Parameters
    ----------
    x : float or None
        The number.
    decimals : int
        Digits after the point.

    Returns
    -------
    str
        E.g. ``$-$1.25``; ``0.00`` rather than ``-0.00``.
    """
    if x is None:
        return "--"
    text = f"{x:.{decimals}f}"
    if text.startswith("-"):
        return text[1:] if float(text) == 0.0 else "$-$" + text[1:]
    return text

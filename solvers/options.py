"""Solver options: typed dataclasses, validated in ``__post_init__``, parsed from KEY=VALUE."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar

from crh_opt.errors import OptionError
from crh_opt.options import build_options as _build
from crh_opt.options import parse_pairs

__all__ = ["build_options", "parse_pairs", "require"]

T = TypeVar("T")


def build_options(cls: type[T], values: Mapping[str, Any], solver: str) -> T:
    """Instantiate a solver's options dataclass from raw values (`crh_opt.options`).

    Parameters
    ----------
    cls : type
        A dataclass whose fields are the solver's options.
    values : Mapping
        Option name -> value (a string from the command line, or an already-typed value).
    solver : str
        Solver name, for error messages.

    Returns
    -------
    object
        The options instance (its ``__post_init__`` validates ranges).
    """
    return _build(cls, values, f"solver {solver}")


def require(condition: bool, solver: str, message: str) -> None:
    """Raise `OptionError` naming ``solver`` unless ``condition`` holds.

    Parameters
    ----------
    condition : bool
        What must hold.
    solver : str
        Solver name.
    message : str
        What is wrong otherwise (e.g. ``"resolution must be >= 4"``).
    """
    if not condition:
        raise OptionError(f"solver {solver}: {message}")

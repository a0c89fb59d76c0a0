"""Solver options: typed dataclasses, validated in ``__post_init__``, parsed from KEY=VALUE."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar, get_type_hints

from crh_opt.errors import OptionError

T = TypeVar("T")


def parse_pairs(pairs: Iterable[str]) -> dict[str, str]:
    """Split ``KEY=VALUE`` strings (the ``--solver-opt`` arguments) into a dict.

    Parameters
    ----------
    pairs : iterable of str
        Each ``KEY=VALUE``.

    Returns
    -------
    dict
        Keys to raw string values.
    """
    out: dict[str, str] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise OptionError(f"--solver-opt {item!r}: expected KEY=VALUE")
        out[key.strip()] = value.strip()
    return out


def build_options(cls: type[T], values: Mapping[str, Any], solver: str) -> T:
    """Instantiate the options dataclass ``cls`` from raw values, converting strings by type.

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
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for key, raw in values.items():
        if key not in fields:
            known = ", ".join(fields) or "none"
            raise OptionError(f"solver {solver}: unknown option {key!r} (options: {known})")
        kwargs[key] = _convert(raw, hints[key], f"solver {solver}: option {key}")
    try:
        return cls(**kwargs)
    except OptionError:
        raise
    except (TypeError, ValueError) as exc:
        raise OptionError(f"solver {solver}: {exc}") from None


def _convert(raw: Any, kind: Any, where: str) -> Any:
    if not isinstance(raw, str):
        return raw
    try:
        if kind is bool:
            low = raw.lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise ValueError
        if kind is int:
            return int(raw)
        if kind is float:
            value = float(raw)
            return value
        return raw
    except ValueError:
        name = getattr(kind, "__name__", str(kind))
        raise OptionError(f"{where}: {raw!r} is not a valid {name}") from None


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

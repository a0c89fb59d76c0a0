"""Typed option dataclasses built from ``KEY=VALUE`` strings or typed values.

Solvers, bounds and formulations all take their options as frozen dataclasses validated in
``__post_init__``; this module turns command-line strings into those dataclasses, converting
each value by its field's annotated type and naming the owner and the option in every error.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar, get_type_hints

from crh_opt.errors import OptionError

T = TypeVar("T")
_TRUE = ("1", "true", "yes", "on")
_FALSE = ("0", "false", "no", "off")


def parse_pairs(pairs: Iterable[str], flag: str = "--solver-opt") -> dict[str, str]:
    """Split ``KEY=VALUE`` strings into a dict.

    Parameters
    ----------
    pairs : iterable of str
        Each ``KEY=VALUE``.
    flag : str
        The option they came from, for the error message.

    Returns
    -------
    dict
        Keys to raw string values.
    """
    out: dict[str, str] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise OptionError(f"{flag} {item!r}: expected KEY=VALUE")
        out[key.strip()] = value.strip()
    return out


def split_spec(text: str, what: str) -> tuple[str, dict[str, str]]:
    """Split a ``NAME`` or ``NAME:key=value,key=value`` method spec.

    Parameters
    ----------
    text : str
        The spec (``grid:resolution=24``, ``routing:grouping=search``).
    what : str
        What it names, for messages (``"solver"``, ``"policy"``).

    Returns
    -------
    tuple of (str, dict)
        The name and its raw option values.
    """
    name, _, overrides = text.strip().partition(":")
    if not name:
        raise OptionError(f"{what} {text!r}: no name before ':'")
    items = [item for item in overrides.split(",") if item.strip()] if overrides else []
    return name, parse_pairs(items, f"{what} {name}")


def split_specs(text: str) -> list[str]:
    """Split a list of method specs: ``crh,routing:grouping=search,team_size=3,assignment``.

    Specs are separated by ',' (or ';'); a piece of the form ``key=value`` (with no ':' before
    the '=') continues the options of the spec before it, since names never hold '='.

    Parameters
    ----------
    text : str
        The list.

    Returns
    -------
    list of str
        The specs, in order (``["crh", "routing:grouping=search,team_size=3", "assignment"]``).
    """
    specs: list[str] = []
    for piece in (p.strip() for part in text.split(";") for p in part.split(",")):
        if not piece:
            continue
        eq = piece.find("=")
        continues = eq >= 0 and ":" not in piece[:eq]
        if continues and specs and ":" in specs[-1]:
            specs[-1] += "," + piece
        else:
            specs.append(piece)
    return specs


def convert(raw: Any, kind: Any, where: str) -> Any:
    """Convert a string to ``kind`` (bool, int or float); other values pass through.

    Parameters
    ----------
    raw : Any
        The value; only strings are converted.
    kind : Any
        The field's annotated type.
    where : str
        Owner and option, for the error message (``"solver grid: option resolution"``).

    Returns
    -------
    Any
        The converted value.
    """
    if not isinstance(raw, str):
        return raw
    try:
        if kind is bool:
            if raw.lower() in _TRUE:
                return True
            if raw.lower() in _FALSE:
                return False
            raise ValueError
        if kind is int:
            return int(raw)
        if kind is float:
            return float(raw)
        return raw
    except ValueError:
        name = getattr(kind, "__name__", str(kind))
        raise OptionError(f"{where}: {raw!r} is not a valid {name}") from None


def field_types(cls: type) -> dict[str, Any]:
    """Annotated type of each field of the dataclass ``cls``.

    Parameters
    ----------
    cls : type
        A dataclass.

    Returns
    -------
    dict
        Field name -> type.
    """
    hints = get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def build_options(cls: type[T], values: Mapping[str, Any] | None, owner: str) -> T:
    """Instantiate the options dataclass ``cls``, converting string values by field type.

    Parameters
    ----------
    cls : type
        The options dataclass (its ``__post_init__`` validates ranges).
    values : Mapping, optional
        Option name -> value (a command-line string or an already-typed value).
    owner : str
        Who the options belong to, for messages (``"solver grid"``, ``"bound lp"``).

    Returns
    -------
    object
        The validated options.
    """
    kinds = field_types(cls)
    kwargs: dict[str, Any] = {}
    for key, raw in (values or {}).items():
        if key not in kinds:
            known = ", ".join(kinds) or "none"
            raise OptionError(f"{owner}: unknown option {key!r} (options: {known})")
        kwargs[key] = convert(raw, kinds[key], f"{owner}: option {key}")
    try:
        return cls(**kwargs)
    except OptionError:
        raise
    except (TypeError, ValueError) as exc:
        raise OptionError(f"{owner}: {exc}") from None

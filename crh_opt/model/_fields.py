"""Primitive checks of a decoded scenario document: each raises `ScenarioError` naming the path."""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from typing import Any

from crh_opt.errors import ScenarioError


def type_name(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, Mapping):
        return "an object"
    if isinstance(value, (list, tuple)):
        return "a list"
    return type(value).__name__


def mapping(value: Any, path: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ScenarioError(path, f"must be an object, got {type_name(value)}")
    return value


def sequence(value: Any, path: str) -> Sequence[Any]:
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(path, f"must be a list, got {type_name(value)}")
    return value


def check_keys(
    d: Mapping[str, Any], path: str, required: Sequence[str], optional: Sequence[str]
) -> None:
    prefix = f"{path}." if path else ""
    allowed = (*required, *optional)
    unknown = [str(k) for k in d if k not in allowed]
    for key in required:
        if key not in d:
            # A misspelt required field is both missing and unknown; naming only the missing one
            # would send the user looking for a field they think they wrote.
            typo = [k for k in unknown if close(k, (key,))]
            if typo:
                hint = f"; unknown field {typo[0]!r} is there instead (did you mean {key!r}?)"
            elif unknown:
                hint = f"; unknown field {', '.join(repr(k) for k in unknown)} is there too"
            else:
                hint = ""
            raise ScenarioError(f"{prefix}{key}", f"is required but missing{hint}")
    if unknown:
        names = ", ".join(repr(k) for k in unknown)
        guesses = [f"{k!r} -> {g!r}" for k in unknown if (g := close(k, allowed))]
        hint = f"did you mean {', '.join(guesses)}? " if guesses else ""
        raise ScenarioError(path or "(top level)",
                            f"unknown field {names} ({hint}allowed: {', '.join(allowed)})")


def close(name: str, candidates: Sequence[str]) -> str | None:
    """The candidate ``name`` is most likely a misspelling of, if any (for did-you-mean)."""
    match = difflib.get_close_matches(name, candidates, n=1, cutoff=0.75)
    return match[0] if match else None


def string(value: Any, path: str, allow_empty: bool = False) -> str:
    if not isinstance(value, str):
        raise ScenarioError(path, f"must be a string, got {type_name(value)}")
    if not allow_empty and not value.strip():
        raise ScenarioError(path, "must not be empty")
    return value


def number(
    value: Any,
    path: str,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(path, f"must be a number, got {type_name(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ScenarioError(path, "is too large to be a finite number") from None
    if not math.isfinite(x):
        raise ScenarioError(path, f"must be finite, got {x}")
    if low is not None and (x <= low if low_open else x < low):
        op = ">" if low_open else ">="
        raise ScenarioError(path, f"must be {op} {low:g}, got {x:g}")
    if high is not None and x > high:
        raise ScenarioError(path, f"must be <= {high:g}, got {x:g}")
    return x


def point(value: Any, path: str) -> tuple[float, float]:
    seq = sequence(value, path)
    if len(seq) != 2:
        raise ScenarioError(path, f"must be [x, y], got {len(seq)} numbers")
    return (number(seq[0], f"{path}[0]"), number(seq[1], f"{path}[1]"))


def unique(ids: Sequence[str], path: str) -> None:
    seen: dict[str, int] = {}
    for i, vid in enumerate(ids):
        if vid in seen:
            raise ScenarioError(
                f"{path}[{i}].id", f"duplicate id {vid!r} (also {path}[{seen[vid]}])"
            )
        seen[vid] = i

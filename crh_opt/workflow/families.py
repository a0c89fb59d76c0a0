"""The registered mission families, and a researcher's own: by name, overrides or TOML file.

`FAMILIES` names the families used by the shipped sweeps and reports (`crh_opt.workflow.family`
holds the `Family` class and how it draws missions).

A researcher's own family needs no registration: `resolve_family` reads a TOML file of `Family`
parameters (``my_family.toml``) or derives a family from a registered one
(``m4n16:targets=20,mission_time=300``), and `family_spec` / `family_from_spec` carry a family's
resolved parameters as JSON text, which is what sweep tasks send to Dask workers and what sweep
rows record.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from crh_opt.errors import OptionError, ScenarioError
from crh_opt.workflow.family import MODEL_DEFAULTS, MODEL_PARAMETERS, Family

__all__ = ["FAMILIES", "FAMILY_ALIASES", "MODEL_PARAMETERS", "PARAMETERS", "Family",
           "family_digest", "family_from_spec", "family_params", "family_spec", "get_family",
           "is_registered", "load_family_file", "resolve_family"]


def _team(m: int, n: int, suffix: str = "") -> Family:
    """A team-scale family: M vehicles, N targets, area 20 sqrt(N/4), T = 400."""
    extra: dict[str, Any] = {}
    if "emerging" in suffix:
        extra.update(emerging=n // 4, appear_window=(5.0, 100.0))
    if "failures" in suffix:
        extra.update(failures=max(1, m // 4), fail_window=(10.0, 100.0))
    return Family(f"m{m}n{n}{suffix}", vehicles=m, targets=n, area=20.0 * float(np.sqrt(n / 4)),
                  mission_time=400.0, **extra)


FAMILIES: dict[str, Family] = {
    "m2n4": Family("m2n4"),
    "m2n1": Family("m2n1", targets=1),
    "m2n8": Family("m2n8", targets=8, mission_time=200.0),
    "m2n12": Family("m2n12", targets=12, mission_time=250.0),
    "m2n6-emerging": Family("m2n6-emerging", targets=6, emerging=2, mission_time=150.0),
    "m3n6-failures": Family("m3n6-failures", vehicles=3, targets=6, failures=1,
                            mission_time=150.0),
    "m3n6-emerging-failures": Family("m3n6-emerging-failures", vehicles=3, targets=6,
                                     emerging=2, failures=1, mission_time=150.0),
}
for _m, _n in ((4, 16), (10, 50), (50, 200)):
    for _suffix in ("", "-emerging", "-failures", "-emerging-failures"):
        _fam = _team(_m, _n, _suffix)
        FAMILIES[_fam.name] = _fam
# Swarm scale: 200 vehicles, 1000 targets (benchmarks/bench_swarm.py).
FAMILIES["m200n1000"] = _team(200, 1000)

# The rest of the mission model at m4n16 scale (area 20 sqrt(N/4), T = 400).
_MODEL_FAMILIES: dict[str, tuple[int, dict[str, Any]]] = {
    "m4n16-moving": (4, {"moving": 0.5, "move_speed": (0.2, 0.5)}),
    "m4n16-moving-known": (4, {"moving": 0.5, "move_speed": (0.2, 0.5),
                               "target_motion": "known"}),
    "m6n16-b3": (6, {"team_size": 3}),
    "m4n16-vanishing": (4, {"vanishing": 0.25}),
    "m4n16-joining": (4, {"joining": 2, "join_window": (10.0, 60.0)}),
}
for _name, (_m, _extra) in _MODEL_FAMILIES.items():
    FAMILIES[_name] = dataclasses.replace(_team(_m, 16), name=_name, **_extra)

# Families renamed since sweep files were written under the old name: the old name still loads
# (with the old name, so that scenario names and resumed sweeps stay the same).
FAMILY_ALIASES: dict[str, str] = {"m2n6-emerging-failures": "m3n6-emerging-failures"}


def get_family(name: str) -> Family:
    """Look up a registered family.

    Parameters
    ----------
    name : str
        A key of `FAMILIES`.

    Returns
    -------
    Family
        The family.
    """
    if name in FAMILY_ALIASES:
        return dataclasses.replace(FAMILIES[FAMILY_ALIASES[name]], name=name)
    try:
        return FAMILIES[name]
    except KeyError:
        raise OptionError(f"unknown family {name!r} (choose from {', '.join(FAMILIES)})") from None


# -- a researcher's own families: TOML files, overrides, specs --------------------------------

_INTS = ("vehicles", "targets", "emerging", "failures", "team_size", "joining")
_RANGES = ("reward", "deadline", "appear_window", "fail_window", "move_speed", "path_leg",
           "vanish_after", "join_window")
_STRINGS = ("target_motion",)
PARAMETERS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Family))
"""Every `Family` parameter, in declaration order (what a family file may set)."""


def family_params(family: Family) -> dict[str, Any]:
    """A family's parameters as a JSON-ready dict (ranges as two-element lists).

    Parameters
    ----------
    family : Family
        The family.

    Returns
    -------
    dict
        Parameter name -> value, every field of `Family` including ``name``.
    """
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(family).items()}


def family_spec(family: Family) -> str:
    """The family's resolved parameters as canonical JSON text (picklable, hashable).

    Parameters
    ----------
    family : Family
        The family.

    Returns
    -------
    str
        JSON with sorted keys; `family_from_spec` rebuilds an equal `Family` from it. The
        mission-model parameters (``moving`` ... ``target_motion``) are left out at their
        defaults, so a family that does not use them has the spec (and `family_digest`) it had
        before they existed.
    """
    params = {k: v for k, v in family_params(family).items()
              if k not in MODEL_DEFAULTS or v != _spec_value(MODEL_DEFAULTS[k])}
    return json.dumps(params, sort_keys=True, allow_nan=False)


def _spec_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def family_from_spec(spec: str | Mapping[str, Any]) -> Family:
    """Rebuild a family from `family_spec` text (or its decoded dict), e.g. on a Dask worker.

    Parameters
    ----------
    spec : str or Mapping
        Output of `family_spec`, or `family_params`.

    Returns
    -------
    Family
        The family, equal to the one the spec was made from.
    """
    params = json.loads(spec) if isinstance(spec, str) else dict(spec)
    kwargs: dict[str, Any] = {k: tuple(v) if k in _RANGES else v for k, v in params.items()}
    return Family(**kwargs)


def family_digest(family: Family) -> str:
    """A short hash of the family's resolved parameters.

    Parameters
    ----------
    family : Family
        The family.

    Returns
    -------
    str
        12 hex digits of the SHA-256 of `family_spec`.
    """
    return hashlib.sha256(family_spec(family).encode()).hexdigest()[:12]


def is_registered(family: Family) -> bool:
    """Whether ``family`` is a registered family (by name and every parameter).

    Parameters
    ----------
    family : Family
        The family.

    Returns
    -------
    bool
        True when `get_family` of its name returns an equal family.
    """
    if family.name not in FAMILIES and family.name not in FAMILY_ALIASES:
        return False
    return get_family(family.name) == family


def resolve_family(text: str) -> Family:
    """The family named on the command line: registered, derived by overrides, or a TOML file.

    Parameters
    ----------
    text : str
        ``NAME`` (a key of `FAMILIES`), ``NAME:key=value,key=value`` (that family with some
        parameters changed, named by the whole string) or ``FILE.toml`` (`load_family_file`).
        A range parameter (``reward``, ``deadline``, ``appear_window``, ``fail_window``,
        ``move_speed``, ``path_leg``, ``vanish_after``, ``join_window``) is overridden as
        ``low..high``, or as one number for both ends; ``target_motion`` as a bare word
        (``target_motion=known``).

    Returns
    -------
    Family
        The validated family.

    Raises
    ------
    OptionError
        One line naming the family and the parameter, with a did-you-mean for a misspelt one.
    """
    text = text.strip()
    if text.lower().endswith(".toml"):
        return load_family_file(text)
    base_name, sep, overrides = text.partition(":")
    base = get_family(base_name.strip())
    if not sep:
        return base
    where = f"family {text!r}"
    values: dict[str, Any] = family_params(base)
    items = []
    for item in overrides.split(","):
        key, eq, raw = (part.strip() for part in item.partition("="))
        if not eq or not key or not raw:
            raise OptionError(f"{where}: bad override {item.strip()!r} (expected key=value)")
        if key not in PARAMETERS or key == "name":
            raise OptionError(f"{where}: {_unknown_parameter(key)}")
        values[key] = _from_text(raw, key, where)
        items.append(f"{key}={raw}")
    values["name"] = f"{base_name.strip()}:{','.join(items)}"
    return _validated(values, where)


def load_family_file(path: str | Path) -> Family:
    """Read and validate a TOML file of `Family` parameters.

    Every top-level key is a `Family` parameter (``name``, ``vehicles``, ``targets``,
    ``area``, ``mission_time``, ``reward = [low, high]``, ...); a parameter left out keeps its
    default and ``name`` defaults to the file's stem.

    Parameters
    ----------
    path : str or Path
        The ``.toml`` file.

    Returns
    -------
    Family
        The validated family.

    Raises
    ------
    OptionError
        One line naming the file and the parameter: unknown (with a did-you-mean), of the wrong
        type, out of range, or drawing an invalid scenario; also a missing or unparsable file,
        or a file that reuses the name of a registered family with other parameters.
    """
    p = Path(path)
    where = str(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise OptionError(f"{where}: no such family file") from None
    except OSError as exc:
        raise OptionError(f"{where}: cannot read family file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise OptionError(f"{where}: family file is not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise OptionError(f"{where}: invalid TOML ({exc})") from None
    for key in data:
        if key not in PARAMETERS:
            raise OptionError(f"{where}: {_unknown_parameter(key)}")
    values = {**family_params(Family()), "name": p.stem, **data}
    family = _validated(values, where)
    if (family.name in FAMILIES or family.name in FAMILY_ALIASES) and not is_registered(family):
        raise OptionError(f"{where}: name: {family.name!r} is a registered family with other "
                          "parameters; give this family a name of its own")
    return family


def _unknown_parameter(key: str) -> str:
    allowed = [k for k in PARAMETERS if k != "name"]
    match = difflib.get_close_matches(key, PARAMETERS, n=1, cutoff=0.75)
    hint = f"did you mean {match[0]!r}? " if match else ""
    return f"{key}: unknown family parameter ({hint}parameters: {', '.join(allowed)})"


def _from_text(raw: str, key: str, where: str) -> Any:
    """Convert an override's text by the parameter's type (validated by `_validated`)."""
    if key in _STRINGS:
        return raw
    try:
        if key in _INTS:
            return int(raw)
        if key in _RANGES:
            low, dots, high = raw.partition("..")
            return [float(low), float(high if dots else low)]
        return float(raw)
    except ValueError:
        kind = ("an integer" if key in _INTS else "low..high (or one number)" if key in _RANGES
                else "a number")
        raise OptionError(f"{where}: {key}: expected {kind}, got {raw!r}") from None


def _validated(values: Mapping[str, Any], where: str) -> Family:
    """Type-check every parameter, build the family and draw one mission to check it."""
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        kwargs[key] = _typed(value, key, where)
    try:
        family = Family(**kwargs)
    except OptionError as exc:
        problem = str(exc).removeprefix(f"family {kwargs.get('name')}: ")
        raise OptionError(f"{where}: {problem}") from None
    try:
        family.generate(0)
    except ScenarioError as exc:
        # Family checks only its own ranges; the scenario validator checks the rest (alpha,
        # p_max, ...). Name the family parameter behind the scenario field.
        leaf = exc.field.rsplit(".", 1)[-1]
        name = leaf if leaf in PARAMETERS else exc.field or "(family)"
        raise OptionError(f"{where}: {name}: {exc.problem}") from None
    return family


def _typed(value: Any, key: str, where: str) -> Any:
    what = f"{where}: {key}"
    if key == "name":
        if not isinstance(value, str) or not value.strip():
            raise OptionError(f"{what}: must be a non-empty string, got {value!r}")
        return value
    if key in _STRINGS:
        if not isinstance(value, str):
            raise OptionError(f"{what}: must be a string, got {value!r}")
        return value
    if key in _RANGES:
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(_is_number(v) for v in value)):
            raise OptionError(f"{what}: must be [low, high] (two numbers), got {value!r}")
        return (float(value[0]), float(value[1]))
    if key in _INTS:
        if isinstance(value, bool) or not isinstance(value, int):
            raise OptionError(f"{what}: must be an integer, got {value!r}")
        return value
    if not _is_number(value):
        raise OptionError(f"{what}: must be a finite number, got {value!r}")
    return float(value)


def _is_number(value: Any) -> bool:
    return (not isinstance(value, bool) and isinstance(value, (int, float))
            and math.isfinite(float(value)))

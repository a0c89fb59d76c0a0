"""JSON Schemas (draft 2020-12) of the toolkit's file formats, shipped as package data.

``NAMES`` maps each schema name (what ``crh-opt schema NAME`` takes) to its format and file:
``scenario`` (``crh-scenario/1``), ``result`` (``crh-result/1``) and ``bound`` (``crh-bound/1``).
The files sit beside this module and are read with `importlib.resources`, so an installed wheel
has them as well as an editable checkout.

A schema states what can be checked field by field; the checks that relate several fields (unique
ids, ``p_min <= p_max`` after merging, a registered formulation) stay with the reader, and each
schema's ``description`` says which those are.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

from crh_opt.errors import OptionError

NAMES: dict[str, tuple[str, str]] = {
    "scenario": ("crh-scenario/1", "scenario.json"),
    "result": ("crh-result/1", "result.json"),
    "bound": ("crh-bound/1", "bound.json"),
}


def schema_text(name: str) -> str:
    """The text of one shipped schema, as stored.

    Parameters
    ----------
    name : str
        One of `NAMES`.

    Returns
    -------
    str
        The schema's JSON text.

    Raises
    ------
    OptionError
        If ``name`` is not a schema name.
    """
    if name not in NAMES:
        raise OptionError(f"unknown schema {name!r} (choices: {', '.join(NAMES)})")
    return resources.files(__name__).joinpath(NAMES[name][1]).read_text(encoding="utf-8")


def load_schema(name: str) -> dict[str, Any]:
    """One shipped schema, decoded.

    Parameters
    ----------
    name : str
        One of `NAMES`.

    Returns
    -------
    dict
        The JSON Schema document.
    """
    schema: dict[str, Any] = json.loads(schema_text(name))
    return schema

"""Every public function and method documents each of its arguments (numpydoc Parameters)."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
from collections.abc import Iterator
from types import ModuleType

import pytest

PACKAGES = ["crh_opt", "solvers", "bounds"]


def _modules() -> Iterator[ModuleType]:
    for name in PACKAGES:
        try:
            pkg = importlib.import_module(name)
        except ImportError:
            continue
        yield pkg
        for info in pkgutil.walk_packages(pkg.__path__, prefix=f"{name}."):
            if info.name.endswith("__main__"):
                continue
            yield importlib.import_module(info.name)


def _public_callables() -> Iterator[tuple[str, object]]:
    seen: set[int] = set()
    for module in _modules():
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj) and id(obj) not in seen:
                seen.add(id(obj))
                yield f"{module.__name__}.{name}", obj
            elif inspect.isclass(obj):
                for meth_name, meth in vars(obj).items():
                    if meth_name.startswith("_") and meth_name != "__init__":
                        continue
                    if meth_name == "__init__" and dataclasses.is_dataclass(obj):
                        continue  # generated: the fields are documented as Attributes
                    if inspect.isfunction(meth) and id(meth) not in seen:
                        seen.add(id(meth))
                        owner = obj if meth_name == "__init__" else meth
                        yield f"{module.__name__}.{name}.{meth_name}", (meth, owner)


def _undocumented(item: object) -> list[str]:
    func, doc_owner = item if isinstance(item, tuple) else (item, item)
    params = [
        p for p in inspect.signature(func).parameters.values()
        if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]
    doc = inspect.getdoc(doc_owner) or ""
    if not params:
        return [] if doc else ["(no docstring)"]
    return [p.name for p in params if f"{p.name} :" not in doc and f"{p.name}:" not in doc]


CALLABLES = list(_public_callables())


@pytest.mark.parametrize(("name", "item"), CALLABLES, ids=[c[0] for c in CALLABLES])
def test_public_callable_documents_arguments(name: str, item: object) -> None:
    """Each public function/method has a docstring naming every argument."""
    missing = _undocumented(item)
    assert not missing, f"{name}: undocumented {missing}"

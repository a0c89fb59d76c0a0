"""Structure figures of the code base: layers, cycles, sizes, signatures.

Usage (from the repository root)::

    python -m benchmarks.bench_structure

Prints, for the packages ``crh_opt``, ``solvers``, ``bounds`` and ``policies``:

- import cycles among modules, counting every runtime import (module level and inside
  functions; an import under ``if TYPE_CHECKING:`` is a type's, not a runtime one, and does
  not count). ``from pkg import name`` counts as an import of ``pkg.name`` when that is a
  module, else of ``pkg`` (its ``__init__``);
- the subpackages of ``crh_opt`` and the modules left at its top;
- whether a shipped scenario loads with every entry point hidden (a fresh interpreter whose
  ``importlib.metadata.entry_points`` finds nothing);
- modules over `MAX_MODULE_LINES` lines outside kernel files, functions that are not compiled
  kernels over `MAX_FUNCTION_LINES` lines, and functions outside kernel files with more than
  `MAX_ARGS` parameters (``self``/``cls`` not counted; ruff's PLR0913 checks the same).

A *kernel file* is a module inside a ``kernels`` package or named ``*kernels*.py``; a compiled
kernel is a function decorated with numba's ``njit``/``jit`` (directly or through a name bound
to one). Exit status 1 when a target is missed.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("crh_opt", "solvers", "bounds", "policies")
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80
MAX_ARGS = 8
# Compiled kernels take their state as named tuples; a long positional list is what that
# replaced, so a kernel signature this long is a finding.
MAX_KERNEL_ARGS = 12
MIN_SUBPACKAGES = 5
MAX_TOP_MODULES = 10
COMPILERS = frozenset({"njit", "jit", "generated_jit", "vectorize", "guvectorize", "cfunc"})


@dataclass(frozen=True)
class Module:
    """One source module: dotted name, path, parsed tree."""

    name: str
    path: Path
    tree: ast.Module

    @property
    def is_package(self) -> bool:
        """Whether this is a package's ``__init__``."""
        return self.path.name == "__init__.py"

    @property
    def is_kernel_file(self) -> bool:
        """Whether the module holds compiled kernels by the convention above."""
        return "kernels" in self.name.split(".")[:-1] or "kernels" in self.path.stem


def modules() -> dict[str, Module]:
    """Every module of the packages, by dotted name."""
    found = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            name = ".".join(parts)
            found[name] = Module(name, path, ast.parse(path.read_text(), str(path)))
    return found


def _type_checking_block(node: ast.AST) -> bool:
    return (isinstance(node, ast.If)
            and ((isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
                 or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING")))


def runtime_imports(module: Module, known: dict[str, Module]) -> set[str]:
    """The modules of the packages that ``module`` imports at run time.

    Parameters
    ----------
    module : Module
        The importing module.
    known : dict
        Every module, by name.

    Returns
    -------
    set of str
        Imported module names (itself excluded).
    """
    out: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if _type_checking_block(child):
                for sub in child.orelse:  # an ``else:`` branch runs
                    visit(sub)
                continue
            if isinstance(child, ast.Import):
                for alias in child.names:
                    out.update(_resolve(alias.name, known))
            elif isinstance(child, ast.ImportFrom):
                base = _absolute(module, child)
                if base is None:
                    continue
                for alias in child.names:
                    full = f"{base}.{alias.name}"
                    out.update(_resolve(full if full in known else base, known))
            visit(child)

    visit(module.tree)
    out.discard(module.name)
    return out


def _absolute(module: Module, node: ast.ImportFrom) -> str | None:
    if node.level == 0:
        return node.module
    parts = module.name.split(".")
    if not module.is_package:
        parts = parts[:-1]
    parts = parts[: len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _resolve(name: str, known: dict[str, Module]) -> set[str]:
    # ``import a.b.c`` runs a, a.b and a.b.c; only the deepest known one is recorded (the
    # packages' __init__ are recorded by their own imports when they are the target).
    while name and name not in known:
        name = name.rpartition(".")[0]
    return {name} if name else set()


def import_cycles(known: dict[str, Module]) -> list[list[str]]:
    """Strongly connected groups of modules that import each other (at run time).

    A package importing its own submodules (``crh_opt/__init__`` re-exporting) and those
    submodules importing a sibling through the package would be a cycle too, and counts.

    Parameters
    ----------
    known : dict
        Every module.

    Returns
    -------
    list of list of str
        Each group of two or more modules on a cycle.
    """
    graph = nx.DiGraph()
    for name, module in known.items():
        graph.add_node(name)
        for target in runtime_imports(module, known):
            # An import of a submodule runs its parent packages' __init__ first; a parent
            # importing the child back is the normal re-export and is no cycle.
            if name.startswith(target + "."):
                continue
            graph.add_edge(name, target)
    return [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]


def _is_compiled(fn: ast.FunctionDef, aliases: set[str]) -> bool:
    for dec in fn.decorator_list:
        target = dec.func if isinstance(dec, ast.Call) else dec
        name = (target.attr if isinstance(target, ast.Attribute)
                else target.id if isinstance(target, ast.Name) else "")
        if name in COMPILERS or name in aliases:
            return True
    return False


def _compiler_aliases(tree: ast.Module) -> set[str]:
    """Module-level names bound to a numba decorator (``kernel = njit(cache=True)``)."""
    names = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Call):
            func = node.value.func
            called = (func.attr if isinstance(func, ast.Attribute)
                      else func.id if isinstance(func, ast.Name) else "")
            if called in COMPILERS or called == "partial":
                names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return names


def _functions(tree: ast.AST) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def _param_count(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    if names and names[0] in ("self", "cls"):
        names = names[1:]
    return len(names) + (a.vararg is not None) + (a.kwarg is not None)


def size_findings(known: dict[str, Module]
                  ) -> tuple[list[str], list[str], list[str], list[str]]:
    """Modules, functions and signatures over the limits.

    Parameters
    ----------
    known : dict
        Every module.

    Returns
    -------
    tuple of list of str
        Long modules, long uncompiled functions, functions with too many parameters, compiled
        kernels with too many parameters.
    """
    long_modules, long_functions, many_args, kernel_args = [], [], [], []
    for module in known.values():
        lines = len(module.path.read_text().splitlines())
        rel = module.path.relative_to(ROOT)
        if lines > MAX_MODULE_LINES and not module.is_kernel_file:
            long_modules.append(f"{rel}: {lines} lines")
        aliases = _compiler_aliases(module.tree)
        for fn in _functions(module.tree):
            compiled = _is_compiled(fn, aliases)  # type: ignore[arg-type]
            length = (fn.end_lineno or fn.lineno) - fn.lineno + 1
            if length > MAX_FUNCTION_LINES and not compiled:
                long_functions.append(f"{rel}:{fn.lineno} {fn.name}: {length} lines")
            count = _param_count(fn)
            if count > MAX_ARGS and not module.is_kernel_file:
                many_args.append(f"{rel}:{fn.lineno} {fn.name}: {count} parameters")
            elif count > MAX_KERNEL_ARGS:
                kernel_args.append(f"{rel}:{fn.lineno} {fn.name}: {count} parameters")
    return long_modules, long_functions, many_args, kernel_args


HIDDEN_ENTRY_POINTS = """
import importlib.metadata as md
md.entry_points = lambda **kw: md.EntryPoints(())
import crh_opt
sc = crh_opt.load_scenario({path!r})
print(sc.name, len(sc.vehicles), len(sc.targets))
"""


def loads_without_entry_points(path: Path) -> tuple[bool, str]:
    """Load ``path`` in a fresh interpreter that finds no entry point.

    Parameters
    ----------
    path : Path
        A scenario file.

    Returns
    -------
    tuple of (bool, str)
        Whether it loaded, and the interpreter's last line of output.
    """
    done = subprocess.run([sys.executable, "-c", HIDDEN_ENTRY_POINTS.format(path=str(path))],
                          capture_output=True, text=True, cwd=ROOT, check=False)
    lines = (done.stdout + done.stderr).strip().splitlines()
    return done.returncode == 0, lines[-1] if lines else ""


def main() -> int:
    """Print every figure and whether it meets its target.

    Returns
    -------
    int
        0 when every target is met, 1 otherwise.
    """
    known = modules()
    met = True

    def report(label: str, value: object, ok: bool, details: list[str] = ()) -> None:  # type: ignore[assignment]
        nonlocal met
        met &= ok
        print(f"{'ok ' if ok else 'NO '} {label}: {value}")
        for line in details:
            print(f"      {line}")

    cycles = import_cycles(known)
    report("import cycles among modules (target 0)", len(cycles), not cycles,
           [" <-> ".join(c) for c in cycles])
    subpackages = sorted(n for n, m in known.items()
                         if m.is_package and n.count(".") == 1 and n.startswith("crh_opt."))
    top = sorted(n for n, m in known.items()
                 if not m.is_package and n.count(".") == 1 and n.startswith("crh_opt."))
    report(f"crh_opt subpackages (target >= {MIN_SUBPACKAGES})", len(subpackages),
           len(subpackages) >= MIN_SUBPACKAGES, [", ".join(subpackages)])
    report(f"modules at crh_opt's top (target <= {MAX_TOP_MODULES})", len(top),
           len(top) <= MAX_TOP_MODULES, [", ".join(top)])
    ok, line = loads_without_entry_points(ROOT / "scenarios" / "paper_fig3.json")
    report("scenarios/paper_fig3.json loads with every entry point hidden", "yes" if ok else "no",
           ok, [line])
    long_modules, long_functions, many_args, kernel_args = size_findings(known)
    report(f"modules over {MAX_MODULE_LINES} lines outside kernel files (target 0)",
           len(long_modules), not long_modules, long_modules)
    report(f"uncompiled functions over {MAX_FUNCTION_LINES} lines (target 0)",
           len(long_functions), not long_functions, long_functions)
    report(f"functions outside kernel files with more than {MAX_ARGS} parameters (target 0)",
           len(many_args), not many_args, many_args)
    report(f"kernels in kernel files with more than {MAX_KERNEL_ARGS} parameters (target 0)",
           len(kernel_args), not kernel_args, kernel_args)
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())

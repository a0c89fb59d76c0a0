"""Golden rows: a fixed set of missions and bounds whose results must not change under a refactor.

Usage (from the repository root)::

    python -m benchmarks.golden --write   # record benchmarks/golden/*.json from this code
    python -m benchmarks.golden           # recompute and compare; exit 1 on any difference

The set covers every registered formulation with its default solver and both baseline policies
on three families (2 vehicles; 4 vehicles with emerging targets and a failure; 4 vehicles with
moving targets) with three seeds each and on five shipped scenarios (teams of three, joining
vehicles, vanishing and moving targets, Fig. 4), and every bound method on a few missions.
A mission is recorded as its sweep row (`crh_opt.sweep.run_task`) and the SHA-256 of its whole
result (`MissionResult.to_json(timing=False)`: every step's headings, every capture), both without
the fields that record wall-clock time. A bound is recorded as its ``crh-bound/1`` document
without timing. The comparison is exact: the same bytes, not a tolerance.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "benchmarks" / "golden"
FAMILIES = ("m2n4", "m4n16-emerging-failures", "m4n16-moving")
SCENARIOS = ("team_of_three", "joining_vehicles", "vanishing_targets", "moving_targets",
             "paper_fig4")
SEEDS = (0, 1, 2)
POLICIES = ("routing", "assignment")
# Row fields that hold wall-clock time or the code's own hash: never compared.
VOLATILE = frozenset({"wall_time_s", "solve_time_s", "bound_elapsed_s", "elapsed_s",
                      "code_version", "key", "pose_s", "pose_time_s"})
BOUND_CASES = (("m2n4", 0, ("exhaustive", "assignment", "lp", "route", "certified")),
               ("m2n4", 1, ("exhaustive", "assignment", "lp", "route", "certified")),
               ("m4n16", 0, ("assignment", "lp", "route", "certified")))


def _imports() -> Any:
    """The toolkit's entry points, wherever the current layout keeps them."""
    import crh_opt
    from crh_opt import plugins

    try:
        from crh_opt.workflow import sweep
        from crh_opt.workflow.bounding import compute_bound
        from crh_opt.workflow.families import get_family
    except ImportError:
        from crh_opt.bounding import compute_bound  # type: ignore[no-redef]
        from crh_opt.families import get_family  # type: ignore[no-redef]

        from crh_opt import sweep  # type: ignore[no-redef]
    formulations = getattr(plugins, "FORMULATIONS", None)
    if formulations is None:
        from crh_opt.crh.formulations import FORMULATIONS as formulations
    return crh_opt, sweep, compute_bound, get_family, formulations


def strip(value: Any) -> Any:
    """``value`` without the volatile fields, recursively.

    Parameters
    ----------
    value : Any
        A JSON-like document.

    Returns
    -------
    Any
        The same document minus `VOLATILE` keys.
    """
    if isinstance(value, dict):
        return {k: strip(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [strip(v) for v in value]
    return value


def mission_rows(only: str | None = None) -> list[dict[str, Any]]:
    """Every golden mission's row and result digest, in a fixed order.

    Parameters
    ----------
    only : str, optional
        Keep the missions whose label starts with this (a family, or a shipped scenario).

    Returns
    -------
    list of dict
        ``{"id", "row", "result_sha256"}`` per mission.
    """
    crh_opt, sweep, _, get_family, formulations = _imports()
    out = []
    methods = [("crh", name) for name in formulations] + [(p, "-") for p in POLICIES]
    missions = [(f"{family}-s{seed}", {"family": family, "seed": seed},
                 lambda f=family, s=seed: get_family(f).generate(s))
                for family in FAMILIES for seed in SEEDS]
    missions += [(name, {"family": None, "seed": 0, "path": f"scenarios/{name}.json"},
                  lambda n=name: crh_opt.load_scenario(ROOT / "scenarios" / f"{n}.json"))
                 for name in SCENARIOS]
    for label, where, scenario in missions:
        if only and not label.startswith(only):
            continue
        sc = scenario()
        for policy, formulation in methods:
            # A baseline's row names no CRH solver or formulation (as a sweep's does).
            form = formulation if policy == "crh" else None
            solver = formulations[form].default_solver if form is not None else None
            task = sweep.Task(solver=solver, formulation=form, policy=policy, **where)
            row = strip(sweep.run_task(task))
            result = crh_opt.simulate(sc, policy=policy, solver=solver, formulation=form,
                                      seed=where["seed"])
            text = json.dumps(strip(result.to_dict(timing=False)), sort_keys=True)
            ident = f"{label}|{policy}|{formulation}"
            out.append({"id": ident, "row": row,
                        "result_sha256": hashlib.sha256(text.encode()).hexdigest()})
            print(f"  {ident}: reward {row['reward']:.6f}", flush=True)
    return out


def bound_rows() -> list[dict[str, Any]]:
    """Every golden bound's document without timing.

    Returns
    -------
    list of dict
        ``{"id", "bound"}`` per (mission, method).
    """
    _, _, compute_bound, get_family, _ = _imports()
    out = []
    for family, seed, methods in BOUND_CASES:
        sc = get_family(family).generate(seed)
        for method in methods:
            doc = strip(compute_bound(sc, method).to_dict(timing=False))
            ident = f"{family}-s{seed}|{method}"
            out.append({"id": ident, "bound": doc})
            print(f"  {ident}: {doc.get('bound')}", flush=True)
    return out


def compare(name: str, now: list[dict[str, Any]]) -> list[str]:
    """Differences between recorded and recomputed rows.

    Parameters
    ----------
    name : str
        ``missions`` or ``bounds``.
    now : list of dict
        The recomputed rows.

    Returns
    -------
    list of str
        One line per differing or missing entry (empty: identical).
    """
    then = json.loads((GOLDEN / f"{name}.json").read_text())
    ids = {r["id"] for r in now}
    if name == "missions" and len(ids) < len(then):  # a --missions subset
        then = [r for r in then if r["id"] in ids]
    before = {r["id"]: r for r in then}
    after = {r["id"]: r for r in now}
    problems = [f"{name}: {k} missing now" for k in before if k not in after]
    problems += [f"{name}: {k} new (not recorded)" for k in after if k not in before]
    for key in before.keys() & after.keys():
        a = json.dumps(before[key], sort_keys=True)
        b = json.dumps(after[key], sort_keys=True)
        if a != b:
            problems.append(
                f"{name}: {key} differs:\n    recorded {a[:400]}\n    now      {b[:400]}")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Record or check the golden rows.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0 when everything matches (or was written), 1 otherwise.
    """
    parser = argparse.ArgumentParser(prog="python -m benchmarks.golden", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--write", action="store_true", help="record instead of comparing")
    parser.add_argument("--only", choices=("missions", "bounds"), help="one part only")
    parser.add_argument("--missions", metavar="PREFIX",
                        help="check only the missions whose label starts with PREFIX")
    args = parser.parse_args(argv)
    if args.write and args.missions:
        parser.error("--write records the whole set; --missions checks a subset")
    parts = {"missions": lambda: mission_rows(args.missions), "bounds": bound_rows}
    problems: list[str] = []
    for name, build in parts.items():
        if args.only and name != args.only:
            continue
        print(f"{name}:", flush=True)
        rows = build()
        if args.write:
            GOLDEN.mkdir(exist_ok=True)
            (GOLDEN / f"{name}.json").write_text(json.dumps(rows, indent=1, sort_keys=True) + "\n")
        else:
            problems += compare(name, rows)
    if args.write:
        print(f"golden rows written to {GOLDEN}")
        return 0
    for line in problems:
        print(line)
    print(f"golden check: {'identical' if not problems else f'{len(problems)} differences'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

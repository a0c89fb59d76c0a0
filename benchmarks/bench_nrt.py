"""What compiling the team kernels without numba's runtime (NRT) is worth.

Usage (from the repository root)::

    python -m benchmarks.bench_nrt [--family m10n50] [--seed 0] [--repeats 3]

Runs one team-formulation mission twice, each in a fresh interpreter with its own kernel cache:
once as shipped (the search's inner kernels compiled with ``_nrt=False``,
`crh_opt.team._kernels.hot`) and once with that flag dropped, and prints the CPU time of each
(the fastest of ``--repeats`` runs after a warm-up mission), their ratio, and whether the two
missions' rewards agree. The rewards must be equal: the flag changes reference counting, not
arithmetic.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile

CHILD = """
import json, sys, time
if {drop}:
    import numba
    njit = numba.njit
    def without_nrt(*args, **kwargs):
        kwargs.pop("_nrt", None)
        return njit(*args, **kwargs)
    numba.njit = without_nrt
import crh_opt
from crh_opt.workflow import get_family
crh_opt.simulate(get_family("m4n16").generate(0), formulation="team")
sc = get_family({family!r}).generate({seed})
best = float("inf")
for _ in range({repeats}):
    start = time.process_time()
    result = crh_opt.simulate(sc, formulation="team")
    best = min(best, time.process_time() - start)
print(json.dumps({{"cpu_s": best, "reward": result.total_reward}}))
"""


def run(drop: bool, family: str, seed: int, repeats: int) -> dict[str, float]:
    """One mission's CPU time and reward, in a fresh interpreter with an empty kernel cache.

    Parameters
    ----------
    drop : bool
        Compile without the ``_nrt=False`` flag.
    family : str
        Registered family.
    seed : int
        Its member.
    repeats : int
        Timed runs (the fastest counts).

    Returns
    -------
    dict
        ``cpu_s`` and ``reward``.
    """
    with tempfile.TemporaryDirectory() as cache:
        code = CHILD.format(drop=drop, family=family, seed=seed, repeats=repeats)
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True, env={"NUMBA_CACHE_DIR": cache, "PATH": ""})
    out: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return out


def main(argv: list[str] | None = None) -> int:
    """Print both timings and their ratio.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0, or 1 when the two rewards differ.
    """
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_nrt", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--family", default="m10n50")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    shipped = run(False, args.family, args.seed, args.repeats)
    with_nrt = run(True, args.family, args.seed, args.repeats)
    print(f"{args.family}-s{args.seed} team mission, CPU s (fastest of {args.repeats}): "
          f"without NRT (shipped) {shipped['cpu_s']:.2f}, with NRT {with_nrt['cpu_s']:.2f}, "
          f"ratio {with_nrt['cpu_s'] / shipped['cpu_s']:.2f}x")
    same = shipped["reward"] == with_nrt["reward"]
    verdict = "equal" if same else "DIFFER"
    print(f"rewards {verdict}: {shipped['reward']!r} / {with_nrt['reward']!r}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

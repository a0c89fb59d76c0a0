"""Benchmark scripts, run from the repository root as modules: ``python -m benchmarks.NAME``.

They import the installed packages (``pip install -e .``) and never edit ``sys.path``; the
package form lets a script import its siblings (``benchmarks.bench_solvers_instances``).
"""

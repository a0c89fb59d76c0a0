# Benchmark tracking (docs/benchmarks.md): run the CI suite, which writes the two files in
# github-action-benchmark's format (benchmarks/ci_suite.py: QUALITY_FILE and TIMES_FILE), and
# publish them. The action compares each figure with the last one stored on gh-pages, comments
# and fails on a regression beyond the threshold, and stores the new figures only on a push to
# main. The suite's own gate against benchmarks/baseline.json fails the job too, after the
# figures are published.
name: benchmarks

on:
  push:
    branches: [main]
  pull_request:
  workflow_dispatch:

permissions:
  contents: write       # auto-push to gh-pages, commit comments on an alert
  deployments: write
  pull-requests: write  # comments on an alert in a pull request

concurrency:
  group: benchmarks-${{ github.ref }}
  cancel-in-progress: false

jobs:
  benchmarks:
    name: CI benchmark suite (ubuntu, Python 3.11)
    runs-on: ubuntu-latest
    timeout-minutes: 60
    env:
      MPLBACKEND: Agg
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install
        run: |
          python -m pip install --upgrade pip
          python -m pip install -e .
      - name: Run the CI benchmark suite
        id: suite
        # Publish the figures even when the baseline gate fails; the last step fails the job.
        continue-on-error: true
        run: python -m benchmarks.ci_suite
      - name: Publish quality figures (CRH reward / bound, bigger is better)
        uses: benchmark-action/github-action-benchmark@v1
        with:
          name: crh-opt quality
          tool: customBiggerIsBetter
          output-file-path: reports/bench.json
          github-token: ${{ secrets.GITHUB_TOKEN }}
          gh-pages-branch: gh-pages
          benchmark-data-dir-path: dev/bench
          # The suite's own gate allows 0.02 below the baseline on figures near 1.
          alert-threshold: "103%"
          comment-on-alert: true
          fail-on-alert: true
          auto-push: ${{ github.event_name == 'push' && github.ref == 'refs/heads/main' }}
      - name: Publish times (CPU time / reference and seconds, smaller is better)
        uses: benchmark-action/github-action-benchmark@v1
        with:
          name: crh-opt times
          tool: customSmallerIsBetter
          output-file-path: reports/bench_times.json
          github-token: ${{ secrets.GITHUB_TOKEN }}
          gh-pages-branch: gh-pages
          benchmark-data-dir-path: dev/bench
          # The suite's own gate: TIME_LIMIT = 1.5 times the baseline ratio.
          alert-threshold: "150%"
          comment-on-alert: true
          fail-on-alert: true
          auto-push: ${{ github.event_name == 'push' && github.ref == 'refs/heads/main' }}
      - name: Fail on the suite's baseline gate
        if: steps.suite.outcome == 'failure'
        run: |
          echo "benchmarks.ci_suite failed (a regression against benchmarks/baseline.json, or an error): see its step" >&2
          exit 1

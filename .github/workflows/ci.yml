# CI on GitHub: the same entry point as every other CI run, .ci/run (fresh venv, install,
# ruff, import layers, the benchmark gate, then the README's test command).
name: CI

on:
  push:
    branches: [main]
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

concurrency:
  group: ci-${{ github.ref }}
  cancel-in-progress: true

jobs:
  ci:
    name: .ci/run (ubuntu, Python 3.11)
    runs-on: ubuntu-latest
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install, lint, benchmark gate and tests
        run: bash .ci/run
        env:
          PYTHON: python

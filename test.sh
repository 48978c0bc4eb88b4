#!/usr/bin/env bash
# The whole test suite, after the same set-up as run.sh (ngspice and the package if missing,
# here with the lint extra too). First the tooling gate: ruff check and ruff format --check, mypy (the scope in
# pyproject.toml's [tool.mypy]) and the API reference built from the docstrings by Sphinx with
# warnings as errors (docs/reference, into a temporary folder); a finding stops the run before
# the tests. Long studies are
# marked `slow`; CI runs their short forms (the default). `bash test.sh -m slow` runs the long
# forms; SKIP_LINT=1 runs the tests alone; TEST_WORKERS=N sets the worker processes (default: one a core).
set -euo pipefail
cd "$(dirname "$0")"
EXTRAS=test,lint source scripts/setup.sh
if [ -z "${SKIP_LINT:-}" ]; then
  "$PY" -m ruff check analog tests compare
  "$PY" -m ruff format --check analog tests compare
  "$PY" -m mypy
  rm -rf docs/reference/_generated   # autosummary's pages, written anew (a stale one would warn)
  REF_OUT="$(mktemp -d)"
  trap 'rm -rf "$REF_OUT"' EXIT
  "$PY" -m sphinx -E -W --keep-going -q -b html -d "$REF_OUT/doctrees" docs/reference "$REF_OUT/html"
fi
# one worker per core (pytest-xdist), a file's tests on one worker so that its module fixtures
# run once; TEST_WORKERS=0 runs in this process. pytest-benchmark, where installed, would refuse
# to run beside xdist: this suite has no benchmarks of its own (they are in docs/benchmarks)
"$PY" -m pytest -p no:benchmark -n "${TEST_WORKERS:-auto}" --dist loadfile "$@"

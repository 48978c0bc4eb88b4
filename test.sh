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
WANT_PRECOMPILE=${PRECOMPILE:-now}
EXTRAS=test,lint PRECOMPILE=no source scripts/setup.sh
# the compiled back end's integrators for this installation (analog/cli/precompile.py: minutes the
# first time, then a file check), compiled beside the lint gate; the tests wait for it.
# PRECOMPILE=no leaves it out (the quick tier needs no compiled code)
if [ "$WANT_PRECOMPILE" != "no" ]; then
  "$PY" -m analog.cli.precompile &
  PRECOMPILE_PID=$!
else
  PRECOMPILE_PID=""
fi
trap '[ -z "$PRECOMPILE_PID" ] || kill "$PRECOMPILE_PID" 2>/dev/null || true' EXIT
if [ -z "${SKIP_LINT:-}" ]; then
  "$PY" -m ruff check analog tests compare
  "$PY" -m ruff format --check analog tests compare
  "$PY" -m mypy
  rm -rf docs/reference/_generated   # autosummary's pages, written anew (a stale one would warn)
  REF_OUT="$(mktemp -d)"
  trap 'rm -rf "$REF_OUT"; [ -z "$PRECOMPILE_PID" ] || kill "$PRECOMPILE_PID" 2>/dev/null || true' EXIT
  "$PY" -m sphinx -E -W --keep-going -q -b html -d "$REF_OUT/doctrees" docs/reference "$REF_OUT/html"
fi
precompile_status=0
[ -z "$PRECOMPILE_PID" ] || wait "$PRECOMPILE_PID" || precompile_status=$?
if [ "$precompile_status" -eq 130 ]; then exit 130; fi
[ "$precompile_status" -eq 0 ] || echo "test.sh: the precompile failed (above); compiled tests compile on first use" >&2
# one worker per core (pytest-xdist), a file's tests on one worker so that its module fixtures
# run once; TEST_WORKERS=0 runs in this process. pytest-benchmark, where installed, would refuse
# to run beside xdist: this suite has no benchmarks of its own (they are in docs/benchmarks)
"$PY" -m pytest -p no:benchmark -n "${TEST_WORKERS:-auto}" --dist loadfile "$@"

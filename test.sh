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
# first time, then a file check), compiled beside the lint gate and the first tests: the tests
# that need no compiled code run meanwhile, and each compiled test waits for it
# (tests/conftest.py, by SOFTVALVE_PRECOMPILE_PID). Its lines are shown after the tests, not
# amid their progress. PRECOMPILE=no leaves it out (the quick tier needs no compiled code)
PRECOMPILE_LOG="$(mktemp)"
if [ "$WANT_PRECOMPILE" != "no" ]; then
  "$PY" -m analog.cli.precompile 2>"$PRECOMPILE_LOG" &
  PRECOMPILE_PID=$!
else
  PRECOMPILE_PID=""
fi
trap 'rm -f "$PRECOMPILE_LOG"; [ -z "$PRECOMPILE_PID" ] || kill "$PRECOMPILE_PID" 2>/dev/null || true' EXIT
if [ -z "${SKIP_LINT:-}" ]; then
  "$PY" -m ruff check analog tests compare
  "$PY" -m ruff format --check analog tests compare
  "$PY" -m mypy
  rm -rf docs/reference/_generated   # autosummary's pages, written anew (a stale one would warn)
  REF_OUT="$(mktemp -d)"
  trap 'rm -rf "$REF_OUT" "$PRECOMPILE_LOG"; [ -z "$PRECOMPILE_PID" ] || kill "$PRECOMPILE_PID" 2>/dev/null || true' EXIT
  "$PY" -m sphinx -E -W --keep-going -q -b html -d "$REF_OUT/doctrees" docs/reference "$REF_OUT/html"
fi
# one worker per core (pytest-xdist), a file's tests on one worker so that its module fixtures
# run once; TEST_WORKERS=0 runs in this process. pytest-benchmark, where installed, would refuse
# to run beside xdist: this suite has no benchmarks of its own (they are in docs/benchmarks)
test_status=0
SOFTVALVE_PRECOMPILE_PID="$PRECOMPILE_PID" "$PY" -m pytest -p no:benchmark -n "${TEST_WORKERS:-auto}" \
  --dist loadfile "$@" || test_status=$?
# the precompile's status once it has ended; after passing tests that needed none of it, it is
# waited for (the installation's integrators are compiled, as set-up promises); after failed or
# interrupted tests it is not (the trap ends it, what it compiled is kept)
precompile_status=0
if [ -n "$PRECOMPILE_PID" ] && { [ "$test_status" -eq 0 ] || ! kill -0 "$PRECOMPILE_PID" 2>/dev/null; }; then
  wait "$PRECOMPILE_PID" || precompile_status=$?
  PRECOMPILE_PID=""
fi
cat "$PRECOMPILE_LOG" >&2
if [ "$precompile_status" -ne 0 ] && [ "$precompile_status" -ne 143 ]; then
  echo "test.sh: the precompile failed (above); the compiled tests compiled on first use" >&2
fi
exit "$test_status"

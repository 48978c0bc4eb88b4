#!/usr/bin/env bash
# The whole test suite, after the same set-up as run.sh (ngspice and the package if missing,
# here with the lint extra too). First the tooling gate: ruff check and mypy (the scope in
# pyproject.toml's [tool.mypy]); a finding stops the run before the tests. Long studies are
# marked `slow`; CI runs their short forms (the default). `bash test.sh -m slow` runs the long
# forms; SKIP_LINT=1 runs the tests alone.
set -euo pipefail
cd "$(dirname "$0")"
EXTRAS=test,lint source scripts/setup.sh
if [ -z "${SKIP_LINT:-}" ]; then
  "$PY" -m ruff check analog tests compare
  "$PY" -m mypy
fi
exec "$PY" -m pytest "$@"

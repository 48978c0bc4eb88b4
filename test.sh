#!/usr/bin/env bash
# The whole test suite, after the same set-up as run.sh (ngspice and the package if missing).
# Long studies are marked `slow`; CI runs their short forms (the default). `bash test.sh -m slow`
# runs the long forms.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
exec "$PY" -m pytest "$@"

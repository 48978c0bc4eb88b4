#!/usr/bin/env bash
# Set-up that both README commands share: Debian's ngspice + libngspice0 and this package
# (with its test extras), each installed only when missing. Idempotent; nothing is downloaded
# from anywhere but Debian's archive and PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."

have_ngspice() { command -v ngspice >/dev/null 2>&1 && ldconfig -p 2>/dev/null | grep -q 'libngspice\.so\.0'; }
if ! have_ngspice; then
  echo "setup: installing ngspice and libngspice0 (Debian packages)"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq ngspice libngspice0 >/dev/null
fi
have_ngspice || { echo "setup: ngspice is still missing" >&2; exit 1; }

PY=${PYTHON:-python3}
if ! "$PY" scripts/missing_requirements.py; then
  echo "setup: installing softvalve-analog and its dependencies (PyPI)"
  "$PY" -m pip install -q --disable-pip-version-check -e ".[test]"
fi

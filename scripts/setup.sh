#!/usr/bin/env bash
# Set-up that both README commands share; `source` it (it sets PY, the Python to use).
# Installs, only when missing: Debian's ngspice + libngspice0 (apt-get), and this package with
# its extras $EXTRAS (pip, from PyPI; default "test", test.sh adds "lint"). On a Debian whose python3 is "externally managed" (PEP 668)
# or has no pip, the package goes into ./.venv (python3-venv from apt if needed). $PYTHON
# overrides the choice. Nothing is downloaded from anywhere but Debian's archive and PyPI.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
apt_install() {
  echo "setup: installing $* (Debian packages)"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$@" >/dev/null
}

LDCONFIG=$(command -v ldconfig || echo /sbin/ldconfig)  # not on a non-root user's PATH
# grep reads the whole list (no -q): with -q it stops at the first match, ldconfig then dies of
# SIGPIPE, and under pipefail the pipeline fails although the library is there (seen: a set-up
# that reported ngspice missing on a machine that had it)
have_ngspice() { command -v ngspice >/dev/null 2>&1 && "$LDCONFIG" -p 2>/dev/null | grep 'libngspice\.so\.0' >/dev/null; }
have_ngspice || apt_install ngspice libngspice0
have_ngspice || { echo "setup: ngspice is still missing" >&2; exit 1; }

if [ -n "${PYTHON:-}" ]; then
  PY=$PYTHON
elif [ -x .venv/bin/python ]; then
  PY=.venv/bin/python
else
  command -v python3 >/dev/null 2>&1 || apt_install python3
  managed=$(python3 -c 'import os, sysconfig; print(os.path.exists(os.path.join(sysconfig.get_path("stdlib"), "EXTERNALLY-MANAGED")))')
  if [ "$managed" = "True" ] || ! python3 -m pip --version >/dev/null 2>&1; then
    python3 -m venv .venv 2>/dev/null || { apt_install python3-venv; python3 -m venv .venv; }
    PY=.venv/bin/python
  else
    PY=python3
  fi
fi
EXTRAS=${EXTRAS:-test}
# shellcheck disable=SC2086  # the extras are separate arguments
if ! "$PY" scripts/missing_requirements.py ${EXTRAS//,/ }; then
  echo "setup: installing softvalve-analog and its dependencies (PyPI) into $("$PY" -c 'import sys; print(sys.prefix)')"
  "$PY" -m pip install -q --disable-pip-version-check -e ".[$EXTRAS]"
fi
export PY

# The compiled back end's integrators, compiled once for this installation (a few minutes, on
# every core, the first time; later a file check: analog/cli/precompile.py), so that no user's
# first compiled run or sweep waits for them. PRECOMPILE=no leaves it to the caller (test.sh
# runs it beside its lint gate) or to the first compiled run.
if [ "${PRECOMPILE:-now}" != "no" ]; then
  precompile_status=0
  "$PY" -m analog.cli.precompile || precompile_status=$?
  if [ "$precompile_status" -eq 130 ]; then exit 130; fi
  if [ "$precompile_status" -ne 0 ]; then
    echo "setup: the precompile failed (above); the compiled back end compiles on its first use" >&2
  fi
fi

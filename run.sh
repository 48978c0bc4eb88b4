#!/usr/bin/env bash
# The main job: set up what is missing, then run the paper's single-valve cases in both back
# ends (files in runs/) and print the measured ngspice-vs-scipy differences.
#   bash run.sh                      # the demo below
#   bash run.sh simulate --help      # or any `analog` command
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
if [ $# -gt 0 ]; then exec "$PY" -m analog.cli.main "$@"; fi
"$PY" -m analog.cli.main simulate --model initial --qin 4 --damping 20 --duration 30 --backend both --out runs/osc
"$PY" -m analog.cli.main simulate --model modified --qin 15 --damping 20 --duration 30 --start closed --backend both --out runs/coexistence-closed
"$PY" -m analog.cli.main simulate --model modified --qin 15 --damping 20 --duration 30 --start equilibrium --backend both --out runs/coexistence-equilibrium
"$PY" compare/spice_vs_scipy.py --repeats 5 --csv runs/spice_vs_scipy.csv --figure runs/spice_vs_scipy.png

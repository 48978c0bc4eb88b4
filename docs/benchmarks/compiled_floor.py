"""The floor of a warm compiled run's start-up: what a fresh process pays before the package's
own code, step by step, beside the whole ``analog simulate --backend compiled --json``.

Each case is one fresh process, timed whole (wall time, and the child's CPU time, user + sys: the
machine is shared, so the wall time holds other processes' load); the cases alternate within
every round and the table gives the medians over the rounds:

- ``python -c pass``: the interpreter and its site packages;
- ``import numpy``; ``import numpy, numba``;
- ``import numpy, numba, scipy.linalg``: numba imports ``scipy.linalg`` itself on its first
  compile or cache load, when it loads its implementations (``numba.np.arraymath`` checks for a
  BLAS: ``ensure_blas``) - the package never imports it on this path;
- ``numba + one cached function``: numpy, numba, and the cached machine code of a one-line
  ``@njit(cache=True)`` function (in a temporary folder, compiled by an untimed first run):
  numba's first cache load refreshes its target context (every implementation registry, scipy.linalg
  included), whatever the function;
- ``analog simulate --backend compiled --json``: the single valve's default 30 s run, cache warm
  (an untimed first run); the run's own ``setup_s``, ``compile_s`` (numba's cache load) and
  ``kernel_s`` are read from its JSON.

    python3 docs/benchmarks/compiled_floor.py --rounds 11 > docs/benchmarks/compiled_floor.md
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

FUNCTION = '''import numba


@numba.njit(cache=True)
def f(x):
    return x + 1.0
'''
LOAD = (
    "import sys, floor_function\n"
    "floor_function.f.compile('float64(float64)')\n"
    "sys.exit(0 if floor_function.f.stats.cache_hits or sys.argv[1:] == ['first'] else 3)\n"
)
SIMULATE = ["-m", "analog.cli.main", "simulate", "--backend", "compiled", "--json"]


def cases(folder: Path) -> dict[str, list[str]]:
    """Label -> the argv of each case (after the interpreter)."""
    return {
        "python -c pass": ["-c", "pass"],
        "import numpy": ["-c", "import numpy"],
        "import numpy, numba": ["-c", "import numpy, numba"],
        "import numpy, numba, scipy.linalg": ["-c", "import numpy, numba, scipy.linalg"],
        "numba + one cached function": [str(folder / "load.py")],
        "analog simulate --backend compiled --json": SIMULATE,
    }


def timed(argv: list[str]) -> tuple[float, float, str]:
    """Wall time (s), the child's CPU time (s) and its stdout, of ``python argv`` run in the
    repository root (must exit 0)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    run = subprocess.run([sys.executable, *argv], cwd=ROOT, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, run.stdout


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=11, help="interleaved rounds (default 11)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="compiled-floor-") as tmp:
        folder = Path(tmp)
        (folder / "floor_function.py").write_text(FUNCTION)
        (folder / "load.py").write_text(LOAD)
        subprocess.run([sys.executable, str(folder / "load.py"), "first"], check=True)  # compiles, caches
        table = cases(folder)
        for argv in table.values():  # untimed: files in the page cache, the compiled cache warm
            timed(argv)
        walls: dict[str, list[float]] = {k: [] for k in table}
        cpus: dict[str, list[float]] = {k: [] for k in table}
        parts: dict[str, list[float]] = {k: [] for k in ("wall_s", "setup_s", "compile_s", "kernel_s")}
        for i in range(args.rounds):
            for label, argv in table.items():
                wall, cpu, out = timed(argv)
                walls[label].append(wall)
                cpus[label].append(cpu)
                if argv is SIMULATE:
                    run = json.loads(out)["runs"][0]
                    parts["wall_s"].append(run["wall_s"])
                    for k in ("setup_s", "compile_s", "kernel_s"):
                        parts[k].append(run["stats"][k])
            print(f"round {i + 1}/{args.rounds} done", file=sys.stderr)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()
    bytecode = "not written (PYTHONDONTWRITEBYTECODE set)" if sys.dont_write_bytecode else "written and read"
    # the command as run: the bytecode settings the children inherit are part of it
    env = "" if sys.dont_write_bytecode else "env -u PYTHONDONTWRITEBYTECODE "
    if sys.pycache_prefix:
        env += f"PYTHONPYCACHEPREFIX={sys.pycache_prefix} "
    out = [
        "# The floor of a warm compiled run's start-up",
        "",
        f"GENERATED by `{env}python3 docs/benchmarks/compiled_floor.py --rounds {args.rounds}` on "
        f"{datetime.date.today().isoformat()}, commit {commit}; each case a fresh process, the cases "
        "interleaved in every round (medians over the rounds).",
        "",
        f"Python {platform.python_version()}, {os.cpu_count()} CPUs, load average "
        f"{', '.join(f'{x:.1f}' for x in os.getloadavg())} at the end; the package's bytecode "
        f"{bytecode} (numpy's, numba's and scipy's are installed compiled).",
        "",
        "| case | wall, s | CPU (user + sys), s |",
        "|---|---|---|",
    ]
    for label in table:
        out.append(f"| `{label}` | {statistics.median(walls[label]):.3f} | {statistics.median(cpus[label]):.3f} |")
    out += [
        "",
        "The compiled run's own times (its JSON, medians): "
        + ", ".join(f"`{k}` {statistics.median(v):.3f} s" for k, v in parts.items())
        + ".",
    ]
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Start-up time of the command line, before and after a change, timed side by side.

Usage (from the repository root)::

    git worktree add /tmp/startup-base <commit>      # the code to compare against
    python3 docs/benchmarks/startup.py --base /tmp/startup-base --rounds 15 > docs/benchmarks/startup.md

Each command runs as ``python3 -m analog.cli.main ...`` in a fresh process with the checkout as its
working directory (so each imports its own copy of ``analog``, not the installed one); the row
``console script: analog --help`` runs the installed ``analog`` script's file (the entry point's
wrapper, ``from analog.cli.main import main``) with ``PYTHONPATH`` set to the checkout, by the same
interpreter (not through a shell shim such as pyenv's, whose own start-up is not the package's).
The two checkouts alternate within every round (which goes first alternates too), so a load
change on the machine falls on both alike; the table gives the median wall time of each and the
median of the per-round ratios base / this.

The children inherit the environment: with ``PYTHONDONTWRITEBYTECODE`` set the package's modules
are compiled from source in every process (the report says which). ``--pycache DIR`` has them
write and read bytecode under ``DIR`` instead (``PYTHONPYCACHEPREFIX``), as an installed copy
does, without writing into the checkouts.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

COMMANDS = (
    ("analog --help", ["--help"]),
    ("analog elements", ["elements"]),
    ("analog params", ["params"]),
    ("analog scenes", ["scenes"]),
    ("analog simulate --backend scipy --duration 1 --json", ["simulate", "--backend", "scipy", "--duration", "1",
                                                              "--json"]),
    # the single valve's default 30 s run; the untimed first run of each checkout leaves the cache
    # warm (numba's machine code, and this checkout's kept layout of the circuit)
    ("analog simulate --backend compiled --json", ["simulate", "--backend", "compiled", "--json"]),
)
#: the commands of ``--only compiled``
COMPILED = ("analog simulate --backend compiled --json",)
#: the installed console script (``[project.scripts]``), run by this interpreter
SCRIPT = Path(sysconfig.get_path("scripts")) / "analog"
SCRIPT_LABEL = "console script: analog --help"


def wall_s(root: Path, argv: list[str], env: dict[str, str]) -> float:
    """Wall time, s, of one ``python3 -m analog.cli.main argv`` run in ``root`` (must exit 0);
    ``argv`` starting with ``SCRIPT``: that script instead, importing ``analog`` from ``root``."""
    if argv[:1] == [str(SCRIPT)]:
        cmd, env = [sys.executable, *argv], {**env, "PYTHONPATH": str(root)}
    else:
        cmd = [sys.executable, "-m", "analog.cli.main", *argv]
    start = time.perf_counter()
    subprocess.run(cmd, cwd=root, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    return time.perf_counter() - start


def git_commit(root: Path) -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                          check=True).stdout.strip()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, required=True, help="checkout of the code to compare against")
    ap.add_argument("--this", type=Path, default=Path.cwd(), help="checkout to time (default: here)")
    ap.add_argument("--rounds", type=int, default=15, help="interleaved rounds (default 15)")
    ap.add_argument("--only", choices=("compiled",), help="time only the compiled run")
    ap.add_argument("--pycache", type=Path, default=None,
                    help="write and read the children's bytecode under this folder (default: as the environment says)")
    args = ap.parse_args()
    commands = [c for c in COMMANDS if args.only is None or c[0] in COMPILED]
    if args.only is None and SCRIPT.exists():
        commands.insert(1, (SCRIPT_LABEL, [str(SCRIPT), "--help"]))
    env = dict(os.environ)
    if args.pycache is not None:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(args.pycache.resolve())
    bytecode = ("not written (PYTHONDONTWRITEBYTECODE set): the package's modules compiled from source in every "
                "process" if env.get("PYTHONDONTWRITEBYTECODE") else "written and read"
                + (f" under {args.pycache}" if args.pycache else ""))
    roots = {"base": args.base.resolve(), "this": args.this.resolve()}
    for root in roots.values():   # one untimed run each: bytecode compiled, files in the page cache
        for _, argv in commands:
            wall_s(root, argv, env)
    times = {(label, which): [] for label, _ in commands for which in roots}
    for i in range(args.rounds):
        for label, argv in commands:
            order = ("base", "this") if i % 2 == 0 else ("this", "base")
            for which in order:
                times[label, which].append(wall_s(roots[which], argv, env))
        print(f"round {i + 1}/{args.rounds} done", file=sys.stderr)
    flags = (f"{' --only ' + args.only if args.only else ''}"
             f"{' --pycache ' + str(args.pycache) if args.pycache else ''}")
    out = ["# Start-up time of the command line", "",
           "GENERATED by `python3 docs/benchmarks/startup.py --base /tmp/startup-base --rounds "
           f"{args.rounds}{flags}` on {datetime.date.today().isoformat()}; each command in a fresh process "
           "(`python3 -m analog.cli.main ...`), the two checkouts interleaved in every round.", "",
           f"base: commit {git_commit(roots['base'])}; this: commit {git_commit(roots['this'])}. "
           f"Python {platform.python_version()}, {os.cpu_count()} CPUs, load average "
           f"{', '.join(f'{x:.1f}' for x in os.getloadavg())} at the end (a shared machine: absolute times vary, "
           f"the ratio within a round is the steadier number). Bytecode: {bytecode}.", "",
           "| command | base median, s | this median, s | ratio base/this (median of rounds) |",
           "|---|---|---|---|"]
    for label, _ in commands:
        base, this = times[label, "base"], times[label, "this"]
        ratio = statistics.median(b / t for b, t in zip(base, this))
        out.append(f"| `{label}` | {statistics.median(base):.3f} | {statistics.median(this):.3f} | {ratio:.2f} |")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The compiled back end's shared code compiled for this installation, ahead of the first run.

The integrators (``backends/compiled/kernel.py``), the continuation's segment flow
(``analysis/continuation/segment_kernel.py``) and the Rodas4 steps' LU on scalars for each
state count (``backends/compiled/scalar_lu.py``) are the same machine code for every circuit:
numba compiles them once and keeps them in the cache folder (``backends.compiled.folder.cache_dir()``), and a
new circuit structure then compiles only its own small field, in seconds. Left to the first run,
that one-time compile (about 150 CPU s, Rodas4's integrator 70 of them) falls on a user's first
compiled simulation or sweep. ``scripts/setup.sh`` runs this module after installing the package,
so both README commands pay it once, during set-up, on every core:

    python3 -m analog.cli.precompile          # compile what is missing, a process a core
    python3 -m analog.cli.precompile --check  # exit 0 if nothing is missing, 1 otherwise

Each entry point is compiled in a process of its own (``GROUPS``, run ``--jobs`` at a time), for
the fixed signatures every circuit uses (``kernel.SIGNATURES``); a process that finds an entry
point in the cache loads it instead. When all have compiled, a marker named by the kernel's
hash is written beside the machine code, so that the next set-up's check reads one file and
imports neither numpy nor numba. A changed kernel, package version or numba is a new name, and
compiles anew. Exit status: 0 done, 1 a compile failed (its message on stderr), 130 Ctrl-C.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from analog.backends.atomic import write_atomic
from analog.backends.compiled.folder import cache_dir

#: the entry points a process compiles, in order; the processes run at once. integrate_stiff
#: is the longest (its Rosenbrock methods, 70 CPU s) and goes first; the batch kernels call both
#: integrators and come after them in their own process, which ends last: the LU modules
#: (a few CPU s) go after integrate_stiff
GROUPS: tuple[tuple[str, ...], ...] = (
    ("integrate_stiff", "scalar_lu"),
    ("integrate", "segment", "batch", "basin_batch", "standin_jac", "standin_rodas"),
)
ENTRIES = tuple(e for group in GROUPS for e in group)


def _package_root() -> Path:
    return Path(__file__).resolve().parents[1]


def marker_name() -> str:
    """The marker file's name: the hash of the shared code's text (the kernel, its status codes,
    the segment flow) and of numba's version, read without importing numba."""
    root = _package_root()
    texts = [
        (root / "backends" / "compiled" / "kernel.py").read_text(),
        (root / "backends" / "compiled" / "records.py").read_text(),
        (root / "backends" / "compiled" / "scalar_lu.py").read_text(),
        (root / "analysis" / "continuation" / "segment_kernel.py").read_text(),
        importlib.metadata.version("numba"),
    ]
    return "precompiled_" + hashlib.sha256("\0".join(texts).encode()).hexdigest()[:20]


def is_compiled() -> bool:
    """True when this installation's shared code is in the cache folder (its marker is)."""
    return (cache_dir() / marker_name()).is_file()


def compile_entries(names: tuple[str, ...]) -> None:
    """Compile (or load from the cache) the entry points ``names`` in this process."""
    from analog.backends.compiled import circuit_code

    module = circuit_code.shared_kernel()
    for name in names:
        if name == "segment":
            from analog.analysis.continuation import segment_kernel  # noqa: F401 -- compiled at import
        elif name == "scalar_lu":  # the Rodas4 steps' LU on scalars, one module per state count
            from analog.backends.compiled import kernel, scalar_lu

            scalar_lu.compile_all(kernel.RODAS_SCALAR_STATES)
        else:
            circuit_code.entry(module, name)


def _run_groups(jobs: int, quiet: bool) -> int:
    """Every group in a child process, ``jobs`` at a time: 0, or 1 when one failed."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(_package_root().parent), env.get("PYTHONPATH")]))
    pending: list[tuple[str, ...]] = list(GROUPS)
    running: list[tuple[tuple[str, ...], subprocess.Popen]] = []
    status = 0
    try:
        while pending or running:
            while pending and len(running) < jobs:
                group = pending.pop(0)
                cmd = [sys.executable, "-m", "analog.cli.precompile", "--entries", ",".join(group)]
                running.append((group, subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, text=True)))
            time.sleep(0.2)
            for item in [r for r in running if r[1].poll() is not None]:
                running.remove(item)
                status = max(status, _report(*item, quiet))
    finally:  # on Ctrl-C the children got it too: none is left behind
        for _, proc in running:
            proc.kill()
            proc.wait()
    return status


def _report(group: tuple[str, ...], proc: subprocess.Popen, quiet: bool) -> int:
    """A finished child's one line: 0 when it compiled its group, 1 when it failed."""
    err = proc.stderr.read().strip() if proc.stderr else ""
    if proc.returncode != 0:
        last = err.splitlines()[-1] if err else f"exit status {proc.returncode}"
        print(f"analog precompile: compiling {', '.join(group)} failed: {last}", file=sys.stderr)
        return 1
    if not quiet:
        print(f"analog precompile: {', '.join(group)} ready", file=sys.stderr)
    return 0


def _jobs(text: str) -> int:
    """``--jobs``: a whole number of processes, at least 1."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def _terminated(signum, frame) -> None:
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    """Compile what is missing; see the module docstring for the options and exit statuses."""
    from analog.cli.main import OneLineParser  # the command line's one-line refusals

    ap = OneLineParser(prog="python3 -m analog.cli.precompile", description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only say (exit 0/1) whether all is compiled")
    ap.add_argument("--jobs", type=_jobs, default=os.cpu_count() or 1, help="processes at once, >= 1 (default: cores)")
    ap.add_argument("--quiet", action="store_true", help="print nothing but failures")
    ap.add_argument("--entries", help=argparse.SUPPRESS)  # a child's share, comma-separated
    args = ap.parse_args(argv)
    # test.sh ends a precompile it no longer waits for with SIGTERM: leave as on Ctrl-C, quietly,
    # with no child left compiling
    signal.signal(signal.SIGTERM, _terminated)
    try:
        if args.entries:
            compile_entries(tuple(args.entries.split(",")))
            return 0
        if is_compiled():
            return 0
        if args.check:
            return 1
        folder = cache_dir()
        if not args.quiet:
            print(
                f"analog precompile: compiling the compiled back end's integrators once for this "
                f"installation ({len(ENTRIES)} entry points, a few minutes) into {folder}",
                file=sys.stderr,
            )
        t0 = time.perf_counter()
        status = _run_groups(args.jobs, args.quiet)
        if status == 0:
            folder.mkdir(parents=True, exist_ok=True)
            write_atomic(folder / marker_name(), " ".join(ENTRIES) + "\n")
            if not args.quiet:
                print(f"analog precompile: done in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        return status
    except KeyboardInterrupt:
        if args.entries:  # a child: its parent says it once
            return 130
        print("analog precompile: interrupted; what compiled is kept, the rest compiles on first use", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

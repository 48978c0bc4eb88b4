"""A circuit's Rodas4 step compiled in a helper process beside the rest of its functions.

A new circuit structure's first stiff run compiles five generated functions (``rhs``,
``dp_step``, ``jac``, ``derived``, ``rodas_step``) one after another; the Rodas4 step is the
largest. numba compiles on one core, so while this process compiles the others, a helper
process compiles the Rodas4 step (and what it calls: the field of each branch combination,
which this process compiles for ``rhs`` too) into numba's cache, and this process then loads it
from there. The sequencer's first rodas4 run compiled in 0.73 and 0.81 of the time in one
process in two 5-round runs of ``docs/benchmarks/new_structure.py --base`` (the second
committed), for about 3 CPU s more. The machine code is numba's either way, so the runs are
the same to the bit.

The helper is used only when it can help (``worth_it``): another core is idle and enough other
work is done here meanwhile. That work is certain when this process wrote the module's source
(``run_cache.WRITTEN``: nothing of it is in the cache), and the helper then starts before the
first compile here, its own start overlapping that compile; otherwise the first of the others
being compiled, not loaded from the cache, shows it (``circuit_code._compile``). Should the
helper fail or be slow, this process compiles the step itself (``finish``). The helper ends
when this process does (it watches its parent), so a Ctrl-C that abandons a compile leaves no
process behind. Processes that start compiling one new structure at the same moment each start
their own helper (the load average has not seen them yet); they then compile the step twice,
as they would the rest. With the helper started before the first compile, the first rodas4
run's compile came out at 0.87 and 0.87 (single valve), 0.96 and 1.13 (sequencer) of the time
with it started after, in two 5-round runs of ``new_structure.py --base``
(``new_structure_helper_early.md``, ``new_structure_helper_early_final.md``), where the cases
without a helper came out at 0.95-1.08.

    python3 -m analog.backends.compiled.helper_compile PARENT_PID MODULE PATH FUNCTION SIGNATURE
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

#: the generated function a helper compiles, and the name of its signature in ``kernel``
HELPED = ("rodas_step", "RODAS")
#: the longest a compile waits for its helper (s) before compiling the function itself
WAIT_S = 120.0


#: the fewest other functions compiling here that make a helper worth starting: its own start
#: (Python, numba, its first cache load) takes about 1.5 s, more than a Jacobian's compile, so
#: the Rodas4 pair an auto run compiles when it first needs it (jac, rodas_step) is faster in
#: one process (1.30 of the time with a helper in a 5-round run of new_structure.py before
#: this rule, its output not kept)
MIN_OTHERS = 3


def worth_it(n_others: int) -> bool:
    """Whether a helper would shorten a compile: ``n_others`` (at least ``MIN_OTHERS``) other
    functions compile here meanwhile, and another core is idle: the 1-minute load average,
    which counts this process, leaves at least half a core free (on 2 cores: below 1.5, so a
    test suite on both cores starts no helpers)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return n_others >= MIN_OTHERS and cores >= 2 and os.getloadavg()[0] < cores - 0.5


class Helper:
    """A helper process compiling ``function`` of the generated module ``module``."""

    def __init__(self, module, function: str, signature: str) -> None:
        root = str(Path(__file__).resolve().parents[3])  # the folder holding this package
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p))
        # -P: not the working folder first on sys.path, so the helper imports this package's
        # code (PYTHONPATH), not another checkout's in the folder it was started from
        argv = [sys.executable, "-P", "-m", __name__, str(os.getpid()), module.__name__, module.__file__]
        argv += [function, signature]
        self._process = subprocess.Popen(
            argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )

    def finish(self) -> bool:
        """Wait for the helper (under numba's compiler lock, so that the wait counts as compile
        time); True when it compiled, else it is stopped and the caller compiles."""
        from numba.core.compiler_lock import global_compiler_lock

        with global_compiler_lock:
            try:
                return self._process.wait(WAIT_S) == 0
            except subprocess.TimeoutExpired:
                return False
            finally:
                self.stop()

    def stop(self) -> None:
        """End the helper if it still runs."""
        if self._process.poll() is None:
            self._process.kill()
            self._process.wait()


def start(module, function: str, signature: str) -> Helper | None:
    """A ``Helper``, or None when its process cannot start (the caller then compiles alone)."""
    try:
        return Helper(module, function, signature)
    except OSError:
        return None


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.2)
    os._exit(1)  # the parent is gone: nobody waits for this compile


def main(argv: list[str]) -> int:
    """Compile ``argv``'s function of a generated module into numba's cache (exit 0), for as
    long as the process ``argv[0]`` that started this one is its parent."""
    parent, module_name, path, function, signature = argv
    # the parent's pid from the command line, not getppid() here: the parent may be gone already
    threading.Thread(target=_watch_parent, args=(int(parent),), daemon=True).start()
    from analog.backends.compiled import kernel
    from analog.backends.compiled.run_cache import import_generated

    module = import_generated(module_name, Path(path))
    getattr(module, function).get_compile_result(getattr(kernel, signature).signature)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

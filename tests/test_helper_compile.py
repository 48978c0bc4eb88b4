"""The helper process that compiles a circuit's Rodas4 step beside the rest of its functions
(``backends/compiled/helper_compile``): what it compiles this process loads from numba's
cache, a helper that fails leaves the compile to this process, and a helper whose parent is
gone ends. The modules here are tiny stand-ins with the generated functions' names and
signatures, so nothing large compiles."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
import uuid

import psutil
import pytest

from analog.backends.compiled import circuit_code, helper_compile, kernel
from analog.backends.compiled.run_cache import import_generated

pytestmark = pytest.mark.compiled

STANDIN = textwrap.dedent(
    """
    import numba as nb

    @nb.njit(cache=True, nogil=True, error_model="numpy")
    def rodas_step(code, h, y, f0, T, J, U, kk, ynew, fnew, err, C):
        for i in range(y.shape[0]):
            ynew[i] = y[i] + h * f0[i]
        return True

    @nb.njit(cache=True, nogil=True, error_model="numpy")
    def derived(k):
        return k * 2.0
    """
)


def _standin(tmp_path, text=STANDIN):
    """A fresh module of stand-in generated functions (its own name: numba's cache is by name;
    the helper inherits this process's environment, so both use one numba cache)."""
    name = f"softvalve_circuit_helper_test_{uuid.uuid4().hex[:12]}"
    path = tmp_path / f"{name}.py"
    path.write_text(text)
    return import_generated(name, path)


def _compiled_in_another_process(module) -> None:
    """The stand-in module's ``derived`` and ``rodas_step`` compiled into numba's cache by a
    process of their own, as another run of the same structure would."""
    code = (
        "from pathlib import Path\n"
        "from analog.backends.compiled import kernel\n"
        "from analog.backends.compiled.run_cache import import_generated\n"
        f"m = import_generated({module.__name__!r}, Path({module.__file__!r}))\n"
        "m.derived.get_compile_result(kernel.DERIVED.signature)\n"
        "m.rodas_step.get_compile_result(kernel.RODAS.signature)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_a_helper_is_worth_it_with_an_idle_core_and_enough_other_work_beside_it(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    enough = helper_compile.MIN_OTHERS
    cases = ((0.4, enough, True), (1.4, enough, True), (1.6, enough, False), (0.4, enough - 1, False))
    for load, others, worth in cases:
        monkeypatch.setattr(os, "getloadavg", lambda load=load: (load, load, load))
        assert helper_compile.worth_it(others) is worth, (load, others)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert not helper_compile.worth_it(enough)  # one core: nothing to do it on


def test_what_a_helper_compiles_is_loaded_from_the_cache(tmp_path, monkeypatch):
    module = _standin(tmp_path)
    helper = helper_compile.Helper(module, "rodas_step", "RODAS")
    assert helper.finish()
    module.rodas_step.get_compile_result(kernel.RODAS.signature)
    assert module.rodas_step.stats.cache_hits and not module.rodas_step.stats.cache_misses


def test_a_compile_with_a_helper_loads_its_rodas_step_and_compiles_the_rest(tmp_path, monkeypatch):
    module = _standin(tmp_path)
    monkeypatch.setattr(helper_compile, "worth_it", lambda n: n > 0)
    circuit_code._compile([(module.derived, kernel.DERIVED.signature), (module.rodas_step, kernel.RODAS.signature)])
    assert module.rodas_step.stats.cache_hits and not module.rodas_step.stats.cache_misses
    assert module.derived.stats.cache_misses  # compiled here


def test_a_failed_helper_leaves_the_compile_to_this_process(tmp_path, monkeypatch):
    # the helper is told a signature the kernel does not have: it fails, and the compile goes
    # on here
    module = _standin(tmp_path)
    monkeypatch.setattr(helper_compile, "worth_it", lambda n: n > 0)
    monkeypatch.setattr(helper_compile, "HELPED", ("rodas_step", "NO_SUCH_SIGNATURE"))
    circuit_code._compile([(module.derived, kernel.DERIVED.signature), (module.rodas_step, kernel.RODAS.signature)])
    assert tuple(kernel.RODAS.signature.args) in module.rodas_step.overloads
    assert module.rodas_step.stats.cache_misses  # compiled here, after the helper failed


def test_no_helper_starts_for_a_structure_in_the_cache(tmp_path, monkeypatch):
    # a new process on a structure compiled before loads everything in milliseconds: a helper
    # would only make it wait for its start
    module = _standin(tmp_path)
    _compiled_in_another_process(module)
    started = []
    monkeypatch.setattr(helper_compile, "worth_it", lambda n: True)
    monkeypatch.setattr(helper_compile, "start", lambda *a: started.append(a))
    circuit_code._compile([(module.derived, kernel.DERIVED.signature), (module.rodas_step, kernel.RODAS.signature)])
    assert started == [] and module.derived.stats.cache_hits and module.rodas_step.stats.cache_hits


@pytest.mark.parametrize("written_here", [True, False])
def test_a_module_written_here_starts_its_helper_before_the_first_compile(tmp_path, monkeypatch, written_here):
    # a module whose source this process wrote has nothing in the cache: its helper starts at
    # once; another starts only after its first function was compiled here, not loaded
    from analog.backends.compiled import run_cache

    module = _standin(tmp_path)
    monkeypatch.setattr(run_cache, "WRITTEN", {module.__name__} if written_here else set())
    compiled_when_started = []
    monkeypatch.setattr(helper_compile, "worth_it", lambda n: True)

    def start(*args):
        compiled_when_started.append(bool(module.derived.overloads))
        return None  # no helper: the compile goes on here

    monkeypatch.setattr(helper_compile, "start", start)
    circuit_code._compile([(module.derived, kernel.DERIVED.signature), (module.rodas_step, kernel.RODAS.signature)])
    assert compiled_when_started == [not written_here]
    assert tuple(kernel.RODAS.signature.args) in module.rodas_step.overloads


def test_no_early_helper_starts_when_it_is_not_worth_it(tmp_path, monkeypatch):
    from analog.backends.compiled import run_cache

    module = _standin(tmp_path)
    monkeypatch.setattr(run_cache, "WRITTEN", {module.__name__})
    started = []
    monkeypatch.setattr(helper_compile, "worth_it", lambda n: False)
    monkeypatch.setattr(helper_compile, "start", lambda *a: started.append(a))
    circuit_code._compile([(module.derived, kernel.DERIVED.signature), (module.rodas_step, kernel.RODAS.signature)])
    assert started == [] and tuple(kernel.RODAS.signature.args) in module.rodas_step.overloads


def test_an_early_helper_stops_when_another_process_compiled_the_new_module_first(tmp_path, monkeypatch):
    # two processes wrote the same new module at once: the other compiled it into the cache,
    # so this one loads its first function, and its helper would only be waited for
    from analog.backends.compiled import run_cache

    module = _standin(tmp_path)
    _compiled_in_another_process(module)
    monkeypatch.setattr(run_cache, "WRITTEN", {module.__name__})

    class Recorded:
        stopped = finished = 0

        def stop(self):
            Recorded.stopped += 1

        def finish(self):
            Recorded.finished += 1
            return True

    monkeypatch.setattr(helper_compile, "worth_it", lambda n: True)
    monkeypatch.setattr(helper_compile, "start", lambda *a: Recorded())
    circuit_code._compile([(module.derived, kernel.DERIVED.signature), (module.rodas_step, kernel.RODAS.signature)])
    assert Recorded.stopped >= 1 and Recorded.finished == 0
    assert module.derived.stats.cache_hits and module.rodas_step.stats.cache_hits


def test_codegen_notes_a_generated_module_it_writes(tmp_path):
    # in new processes (this one may have imported the structure's module already): the first
    # on an empty cache folder writes the module's source and notes it, the second finds it there
    code = (
        "from analog.backends.compiled import codegen, run_cache\n"
        "from analog.backends.ode.assemble import assemble\n"
        "from analog.circuit import Chamber, Circuit, FlowSource, Profile, Tube\n"
        "rc = (FlowSource('in', 'n', Profile.constant(2.0)), Chamber('c', 'n', 0.06), Tube('t', 'n', 'atm', 5.0))\n"
        "module = codegen.compiled_module(assemble(Circuit(rc)))\n"
        "print(module.__name__ in run_cache.WRITTEN, len(run_cache.WRITTEN))\n"
    )
    env = dict(os.environ, SOFTVALVE_CACHE_DIR=str(tmp_path / "cache"))
    argv = [sys.executable, "-c", code]
    runs = [subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120) for _ in range(2)]
    assert [(r.returncode, r.stdout.split()) for r in runs] == [(0, ["True", "1"]), (0, ["False", "0"])], runs


def test_a_helper_ends_when_its_parent_is_gone(tmp_path):
    # a parent that starts a helper on a function whose compile does not end (it sleeps in the
    # helper's import of the module) and exits at once: the helper follows within a second
    name = f"softvalve_circuit_helper_test_{uuid.uuid4().hex[:12]}"
    path = tmp_path / f"{name}.py"
    path.write_text("import time\ntime.sleep(60)\n" + STANDIN)
    code = textwrap.dedent(
        f"""
        import os, sys, types
        from analog.backends.compiled import helper_compile
        module = types.SimpleNamespace(__name__={name!r}, __file__={str(path)!r})
        helper = helper_compile.Helper(module, "rodas_step", "RODAS")
        print(helper._process.pid, flush=True)
        os._exit(0)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    pid = int(out.stdout.split()[0])
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:  # ended, not yet reaped
                break
        except psutil.NoSuchProcess:
            break
        time.sleep(0.1)
    else:
        os.kill(pid, 9)
        pytest.fail("the helper outlived its parent by 10 s")

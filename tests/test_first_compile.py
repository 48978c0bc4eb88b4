"""A first compiled run in an empty compile cache, as a user's on a new installation that skipped
``analog.cli.precompile``: what it says, what it leaves in the cache for the next process, and
the precompile step that set-up runs so that no user run pays the integrators' compile.

The suite's one full cold compile is here (``first_compile``); every other compiled test uses the
cache that set-up filled."""

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


#: the first run: Dormand-Prince alone, so that only its integrator compiles cold
DOPRI5_RUN = ("simulate", "--backend", "compiled", "--compiled-method", "dopri5", "--duration", "1", "--json")


@dataclass(frozen=True)
class FirstCompile:
    """The suite's one compile into an empty cache: its environment (``XDG_CACHE_HOME`` on a
    fresh folder), the cache ``folder`` and what the first run printed."""

    env: dict
    folder: Path
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture(scope="module")
def first_compile(tmp_path_factory) -> FirstCompile:
    """``analog simulate --backend compiled --compiled-method dopri5 --duration 1 --json`` in an
    empty cache, once (half a minute or more: the Dormand-Prince integrator too; Rodas4's would
    add a minute and show nothing more): the tests of what a first compile says and of what a
    second process finds in the cache share it, in this one file (one test worker), so the suite
    compiles cold only here and in the Ctrl-C test, which stops its compile after two seconds."""
    cache = tmp_path_factory.mktemp("cold-cache")
    env = {k: v for k, v in os.environ.items() if k != "SOFTVALVE_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(cache)
    proc = subprocess.run(
        [sys.executable, "-m", "analog.cli.main", *DOPRI5_RUN],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        env=env,
    )
    return FirstCompile(env, cache / "softvalve-analog" / "compiled", proc.returncode, proc.stdout, proc.stderr)


@pytest.mark.compiled
def test_a_first_compile_is_announced_and_timed_apart(first_compile):
    code, stdout, stderr = first_compile.returncode, first_compile.stdout, first_compile.stderr
    assert code == 0, stderr
    lines = stderr.strip().splitlines()
    assert "compiling" in lines[0] and "once per circuit structure" in lines[0] and len(lines) == 2
    assert lines[1].startswith("analog: compiled in ")
    [row] = json.loads(stdout)["runs"]
    stats = row["stats"]
    assert stats["compile_s"] > 1.0 > stats["kernel_s"]  # a 1 s run integrates in milliseconds
    assert row["wall_s"] >= stats["compile_s"] + stats["kernel_s"]
    # the second run loads the machine code: nothing to say
    again = subprocess.run(
        [sys.executable, "-m", "analog.cli.main", *DOPRI5_RUN],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=first_compile.env,
    )
    assert again.returncode == 0 and again.stderr == ""


@pytest.mark.compiled
def test_a_second_process_loads_the_compiled_code_from_the_cache(first_compile):
    assert first_compile.returncode == 0, first_compile.stderr
    # the first compile rendered one module (and numba wrote its machine code beside it)
    assert len(list(first_compile.folder.glob("softvalve_circuit_*.py"))) == 1
    code = (
        "import json, sys; from analog.backends.compiled import codegen;"
        "from analog.backends.simulate import simulate;"
        "from analog.circuit import single_valve_circuit;"
        "from analog.model.params import INITIAL, InitialState, ValveSystem;"
        "qin = float(sys.argv[1]);"
        "c = single_valve_circuit(ValveSystem(INITIAL, qin), InitialState.closed(INITIAL));"
        "rendered = [];"
        "render = codegen.module_source;"
        "codegen.module_source = lambda ode: rendered.append(1) or render(ode);"
        "from analog.backends.settings import CompiledSettings;"
        "r = simulate(c, 1.0, 'compiled', settings={'compiled': CompiledSettings(method='dopri5')}).raise_for_status();"
        "fns = [m.integrate for name, m in codegen._LOADED.items() if name.startswith('softvalve_kernel_')]"
        " + [f for name, m in codegen._LOADED.items() if name.startswith('softvalve_circuit_')"
        " for f in (m.rhs, m.dp_step)];"
        "print(json.dumps({'hits': min(sum(f.stats.cache_hits.values()) for f in fns), 'functions': len(fns),"
        " 'misses': sum(sum(f.stats.cache_misses.values()) for f in fns), 'rendered': len(rendered),"
        " 'built': 'analog.circuit.symbols' in sys.modules}))"
    )
    runs = {
        qin: json.loads(
            subprocess.run(
                [sys.executable, "-c", code, qin],
                env=first_compile.env,
                capture_output=True,
                text=True,
                check=True,
                timeout=600,
            ).stdout
        )
        for qin in ("4", "5.5")
    }
    # the circuit of the first run: its kept layout, no law built (the circuit's symbols are
    # made only for its laws); another Q_in: the same structure, found through the index (the
    # laws built, nothing rendered); both load numba's machine code
    # (the integrators' shared machine code, the circuit's field and its Dormand-Prince step all
    # from the cache)
    assert runs["4"]["functions"] == runs["5.5"]["functions"] == 3
    assert runs["4"]["hits"] >= 1 and runs["4"]["misses"] == 0 and runs["4"]["rendered"] == 0
    assert not runs["4"]["built"]
    assert runs["5.5"]["hits"] >= 1 and runs["5.5"]["misses"] == 0 and runs["5.5"]["rendered"] == 0
    assert runs["5.5"]["built"]


# ---------------------------------------------------------------- the precompile of set-up
def _precompile(*args, env=None, **popen):
    return subprocess.Popen(
        [sys.executable, "-m", "analog.cli.precompile", *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **popen,
    )


def test_the_precompile_check_reads_one_file_and_imports_no_numerics(tmp_path):
    env = dict(os.environ, SOFTVALVE_CACHE_DIR=str(tmp_path / "empty"))
    probe = (
        "import sys; from analog.cli import precompile; rc = precompile.main(['--check']);"
        "print(rc, sorted(m for m in ('numpy', 'numba', 'scipy', 'sympy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split(maxsplit=1) == ["1", "[]\n"]
    assert not (tmp_path / "empty").exists()  # a check writes nothing
    # the marker is named by the shared code: another kernel text is another name
    from analog.cli import precompile

    assert precompile.marker_name().startswith("precompiled_")
    # the entry points, and the stand-ins an auto run is given before it needs Rodas4
    entries = {"integrate", "integrate_stiff", "batch", "basin_batch", "segment", "standin_jac", "standin_rodas"}
    entries.add("scalar_lu")  # the Rodas4 steps' LU on scalars, a module per state count
    assert set(precompile.ENTRIES) == entries


@pytest.mark.parametrize("argv", [["--jobs", "0"], ["--jobs", "two"], ["--bogus"]])
def test_a_precompile_refuses_a_bad_option_in_one_line(argv, tmp_path):
    env = dict(os.environ, SOFTVALVE_CACHE_DIR=str(tmp_path / "cache"))
    proc = _precompile(*argv, env=env)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith("python3 -m analog.cli.precompile: error:")
    assert not (tmp_path / "cache").exists()


@pytest.mark.compiled
def test_after_the_precompile_no_entry_point_compiles_again():
    # set-up ran it (test.sh; a no-op when done, minutes when not): a new process that takes
    # every entry point then loads machine code and compiles nothing
    done = _precompile()
    _, err = done.communicate(timeout=1800)
    assert done.returncode == 0, err
    check = _precompile("--check")
    check.communicate(timeout=60)
    assert check.returncode == 0
    probe = "\n".join(
        [
            "from numba.core import event",
            "from analog.cli import precompile",
            "seen = []",
            "class Compiles(event.Listener):",
            "    def on_start(self, ev): seen.append(ev.data['dispatcher'].py_func.__name__)",
            "    def on_end(self, ev): pass",
            "event.register('numba:compile', Compiles())",
            "precompile.compile_entries(precompile.ENTRIES)",
            "print(seen)",
        ]
    )
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


@pytest.mark.compiled
@pytest.mark.parametrize("how", ["ctrl-c", "terminated"])
def test_a_stopped_precompile_is_one_line_and_leaves_no_marker_nor_child(tmp_path, how):
    # Ctrl-C reaches the whole process group, as from a terminal; test.sh ends a precompile it no
    # longer waits for with SIGTERM to the parent alone, which must end its children itself
    import selectors
    import signal
    import time

    cache = tmp_path / "cache"
    env = dict(os.environ, SOFTVALVE_CACHE_DIR=str(cache))
    proc = _precompile(env=env, start_new_session=True)
    assert proc.stderr is not None
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    assert sel.select(timeout=120), "the precompile said nothing"
    first = proc.stderr.readline()
    assert first.startswith("analog precompile: compiling")
    time.sleep(3.0)  # the children are compiling now
    if how == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGTERM)
    _, rest = proc.communicate(timeout=60)
    said = "analog precompile: interrupted; what compiled is kept, the rest compiles on first use"
    assert (proc.returncode, rest.strip().splitlines()) == ((130, [said]) if how == "ctrl-c" else (143, []))
    from analog.cli import precompile

    assert not (cache / precompile.marker_name()).exists()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:  # no child of it left compiling
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        raise AssertionError("a precompile child outlived its parent")

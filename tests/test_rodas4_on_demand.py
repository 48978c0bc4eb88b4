"""An auto run compiles the circuit's Jacobian and Rodas4 step only when it needs them: until they
are compiled it runs on the kernel's stand-ins, and a run (or a batch point) that reaches a
Rodas4 probe is run again with the real ones. The results are those of a run with the real
functions from the start, to the bit, and a run that never probes leaves them uncompiled."""

import subprocess
import sys

import numpy as np
import pytest

from analog.backends.compiled import batch as batch_module
from analog.backends.compiled import circuit_code, kernel
from analog.backends.compiled.backend import kernel_args, prepare, run_kernel
from analog.backends.compiled.circuit_code import CircuitCode
from analog.backends.compiled.records import KernelStatus
from analog.backends.settings import CompiledSettings
from analog.circuit import single_valve_circuit
from analog.model.params import InitialState, ValveSystem, preset
from analog.studies.sweep import SingleValveCase, run_sweep

pytestmark = pytest.mark.compiled

#: an oscillation that Dormand-Prince runs alone, and the low-damping valve whose closed phases
#: are stiff (auto switches to Rodas4 and back; ``test_compiled.py``)
EXPLICIT, STIFF = (20.0, 15.0), (2.0, 1.0)  # (damping N s/mm, Q_in SLPM)


def _prepared(damping: float, q_in: float):
    system = ValveSystem(preset("modified", damping=damping), q_in)
    return prepare(single_valve_circuit(system, InitialState.closed(system.valve)))


def _same(a, b) -> None:
    assert a.status == b.status and a.method == b.method and a.stats == b.stats
    assert np.array_equal(a.t, b.t) and np.array_equal(a.y, b.y)


@pytest.mark.parametrize("point", [EXPLICIT, STIFF], ids=["explicit", "stiff"])
def test_an_auto_run_on_stand_ins_is_the_run_with_the_real_functions(point, monkeypatch):
    p = _prepared(*point)
    settings = CompiledSettings(rtol=1e-4, atol=1e-6)
    real = run_kernel(p, 30.0, settings)
    schemes = []
    original = circuit_code._call

    def spied(module, name, functions, args):
        schemes.append(args[-1])
        return original(module, name, functions, args)

    # as before this circuit's jac and rodas were compiled; each kernel call's scheme noted
    monkeypatch.setattr(CircuitCode, "rodas4_compiled", lambda self: False)
    monkeypatch.setattr(circuit_code, "_call", spied)
    lazy = run_kernel(p, 30.0, settings)
    _same(lazy, real)
    # on the stand-ins first; the stiff run again with the real functions
    assert schemes == ([kernel.AUTO_STANDIN] if point == EXPLICIT else [kernel.AUTO_STANDIN, kernel.AUTO])
    assert real.method == ("dopri5" if point == EXPLICIT else "dopri5 + rodas4 (stiff)")


@pytest.mark.parametrize("point, probes", [(EXPLICIT, False), (STIFF, True)], ids=["explicit", "stiff"])
def test_the_stand_in_run_stops_at_its_first_rodas4_probe(point, probes):
    p = _prepared(*point)
    settings = CompiledSettings(rtol=1e-4, atol=1e-6)
    args = (*kernel_args(p, 30.0, settings), kernel.AUTO_STANDIN)
    functions = circuit_code._functions_of(p.module, "integrate_stiff", standin=True)
    t, y, stats, status, t_end = circuit_code._call(p.module.kernel, "integrate_stiff", functions, args)
    if probes:  # stopped early, where the real run probes Rodas4 (it switches later on)
        assert status == KernelStatus.NEEDS_RODAS4 and 0.0 < t_end < 30.0
    else:
        assert status == KernelStatus.OK and t_end == 30.0


def test_a_batch_on_stand_ins_reruns_only_the_points_that_probe(monkeypatch):
    settings = {"compiled": CompiledSettings(rtol=1e-4, atol=1e-6)}
    case = SingleValveCase(model="modified", start="closed", duration_s=30.0, backend="compiled", settings=settings)
    grid = {"damping": [2.0, 20.0, 200.0], "q_in_slpm": [1.0, 15.0]}
    real = run_sweep(case, grid, progress=False).rows
    rerun = []
    original = batch_module._subset

    def spied(points, rows):
        rerun.append(list(rows))
        return original(points, rows)

    monkeypatch.setattr(CircuitCode, "rodas4_compiled", lambda self: False)
    monkeypatch.setattr(batch_module, "_subset", spied)
    lazy = run_sweep(case, grid, progress=False).rows
    drop = {"wall_s", "pid"}
    assert [{k: v for k, v in r.items() if k not in drop} for r in lazy] == [
        {k: v for k, v in r.items() if k not in drop} for r in real
    ]
    # damping 2 at 1 SLPM is stiff; none of the others (damping 20 and 200) probes
    assert len(rerun) == 1 and 1 <= len(rerun[0]) < len(lazy)


def test_a_new_process_runs_an_explicit_auto_run_without_compiling_rodas4():
    code = (
        "from analog.backends.compiled.backend import prepare, run_kernel\n"
        "from analog.backends.settings import CompiledSettings\n"
        "from analog.circuit import single_valve_circuit\n"
        "from analog.model.params import InitialState, ValveSystem, preset\n"
        "def run(b, q):\n"
        "    s = ValveSystem(preset('modified', damping=b), q)\n"
        "    p = prepare(single_valve_circuit(s, InitialState.closed(s.valve)))\n"
        "    r = run_kernel(p, 30.0, CompiledSettings(rtol=1e-4, atol=1e-6))\n"
        "    return r.method, p.module.rodas4_compiled()\n"
        f"print(run{EXPLICIT}, run{STIFF})\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True)
    assert out.stdout.strip() == "('dopri5', False) ('dopri5 + rodas4 (stiff)', True)"

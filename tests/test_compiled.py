"""The compiled back end, tested as an integrator library would be: order of convergence, event
location against a tight reference, agreement with DOP853 and with the scipy back end, the
on-disk cache, and refusals that name what they refuse."""

import json
from pathlib import Path

import numpy as np
import pytest

from analog.backends.compiled.backend import prepare, run_kernel, simulate_compiled
from analog.backends.compiled.records import KernelStatus
from analog.backends.compiled.codegen import MAX_VALVES, CompileError
from analog.backends.settings import CompiledSettings
from analog.backends.simulate import simulate, simulate_valve
from analog.circuit import Chamber, Circuit, FlowSource, Profile, Tube, Valve, single_valve_circuit
from analog.cli.main import main
from analog.model.params import InitialState, ParameterError, ValveSystem, preset
from analog.results.metrics import compute_metrics
from analog.scenes.run import check_rows, run_scene
from analog.scenes.scene import load_scene
from compare import cases as cs
from compare.errors import errors
from compare.reference import reference

Q, R, C = 2.0, 5.0, 0.06  # SLPM, kPa/SLPM, SLPM s/kPa: tau = R C = 0.3 s


def _rc_circuit():
    return Circuit((FlowSource("in", "n", Profile.constant(Q)), Chamber("c", "n", C), Tube("t", "n", "atm", R)))


def _rc_exact(t):
    return Q * R * (1 - np.exp(-t / (R * C)))


@pytest.mark.compiled
def test_fixed_steps_converge_at_fifth_order():
    # max_step fixes the step and the loose tolerance never rejects one: the global error at
    # t = 1 s must fall as h^5 (Dormand-Prince 5(4) propagates its 5th-order solution)
    p = prepare(_rc_circuit())
    errs = []
    for h in (0.1, 0.05, 0.025):
        t, y, stats, status, _, _ = run_kernel(
            p, 1.0, CompiledSettings(rtol=0.5, atol=1.0, max_step_s=h, method="dopri5")
        )
        assert status == KernelStatus.OK and stats.rejected == 0  # no rejected step
        errs.append(abs(y[0, -1] - _rc_exact(1.0)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 4.6) and np.all(orders < 5.6), orders


@pytest.mark.compiled
@pytest.mark.parametrize("method, order", [("rosenbrock23", 2), ("rodas4", 4)])
def test_the_rosenbrock_methods_converge_at_their_order(method, order):
    p = prepare(_rc_circuit())
    errs = []
    for h in (0.1, 0.05, 0.025):
        t, y, stats, status, _, _ = run_kernel(
            p, 1.0, CompiledSettings(rtol=0.5, atol=1.0, max_step_s=h, method=method)
        )
        assert status == KernelStatus.OK and stats.rejected == 0
        errs.append(abs(y[0, -1] - _rc_exact(1.0)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > order - 0.25) and np.all(orders < order + 0.25), orders


@pytest.mark.compiled
@pytest.mark.parametrize("method", ["rosenbrock23", "rodas4"])
def test_the_continuous_extension_of_the_rosenbrock_methods_is_their_order(method):
    # the inserted turning points and x_open crossings are found on the extension: between
    # step ends it must be accurate to order 2 (2(3)) or 3 (Rodas4), here on the closed form
    # of the RC circuit at the middle of one step of length h
    from analog.backends.compiled.backend import ROSENBROCK

    p = prepare(_rc_circuit())
    kk = p.module.derived(p.k)
    n = p.ode.y0.shape[0]
    errs = []
    for h in (0.2, 0.1, 0.05):
        y0 = p.ode.y0.astype(float)
        f0, J, W, piv = np.empty(n), np.empty((n, n)), np.empty((n, n)), np.empty(n, np.int64)
        S, C = np.empty((8, n)), np.empty((3, n))
        ynew, fnew, err, u = np.empty(n), np.empty(n), np.empty(n), np.empty(0)
        p.module.field(0, 0.0, y0, p.ut, p.uv, p.un, u, kk, f0)
        assert p.module._rstep(
            ROSENBROCK.index(method),
            0,
            0.0,
            y0,
            h,
            f0,
            np.zeros(n),
            p.ut,
            p.uv,
            p.un,
            u,
            kk,
            J,
            W,
            piv,
            S,
            ynew,
            fnew,
            err,
            C,
        )
        errs.append(abs(p.module._poly_dense(y0, C, 0.5, 0) - _rc_exact(0.5 * h)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    expected = {"rosenbrock23": 3, "rodas4": 4}[method]  # local error of an order-p extension: h^(p+1)
    assert np.all(orders > expected - 0.4), orders


@pytest.mark.compiled
@pytest.mark.parametrize("scene", ["sequencer", "pinch-damping", "rho-valve", "pinch-tube"])
def test_generated_field_and_jacobian_equal_the_assembled_ones(scene):
    # the generated numba code against the lambdified expressions of the scipy back end, on
    # every branch combination, at random states
    p = prepare(load_scene(scene).circuit)
    kk = p.module.derived(p.k)
    rng = np.random.default_rng(3)
    nv = len(p.ode.valve_names)
    u = np.array([prof(7.0) for prof in p.ode.inputs])
    for code in range(2**nv):
        rhs, jac = p.ode.functions(["open" if (code >> j) & 1 else "closed" for j in range(nv)])
        for _ in range(3):
            y = p.ode.y0 + rng.uniform(0.5, 20.0, p.ode.y0.shape)
            out, J = np.empty(len(y)), np.empty((len(y), len(y)))
            p.module.rhs(code, 7.0, y, u, kk, out)
            p.module.jac(code, 7.0, y, u, kk, J)
            assert np.allclose(out, rhs(7.0, y), rtol=1e-12, atol=1e-12)
            through = np.empty(len(y))  # the field as the integrators call it: with the inputs at t
            p.module.field(code, 7.0, y, p.ut, p.uv, p.un, np.empty(len(u)), kk, through)
            assert np.allclose(through, out, rtol=1e-12, atol=1e-12)
            assert np.allclose(J, jac(7.0, y), rtol=1e-12, atol=1e-9)


@pytest.mark.compiled
def test_the_rosenbrock_lu_solves_systems_that_need_row_swaps_after_the_first_column():
    # the kernel's LU with partial pivoting and its solve against numpy on random systems of
    # 2-7 unknowns: about half of them swap rows after the first column, where a whole-row
    # swap with this solve (swap, then that column's elimination) used to solve a wrong system
    from analog.backends.compiled import kernel

    rng = np.random.default_rng(11)
    late = 0
    for _ in range(300):
        n = int(rng.integers(2, 8))
        A, b = rng.normal(size=(n, n)), rng.normal(size=n)
        W, piv, x = A.copy(), np.zeros(n, np.int64), b.copy()
        assert kernel._lu(W, piv)
        kernel._lusolve(W, piv, x)
        late += int(np.any(piv[1:] != np.arange(1, n)))
        assert np.allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-9 * np.abs(x).max())
    assert late > 100


@pytest.mark.compiled
@pytest.mark.parametrize("scene", ["valve", "sequencer", "pinch-tube"])
def test_the_generated_rodas4_step_is_the_array_step_to_the_bit(scene):
    # the circuit's generated Rodas4 step (scalars: its stages written out, the LU and solves
    # of its state count's shared module) against the kernel's on arrays, on every branch combination, at random
    # states and steps from 1e-6 to 10 s (the long ones need row swaps, after the first column
    # too: checked), with inputs (the pinch tube's) at the stages' times
    case = cs.oscillator(30.0)
    circuit = single_valve_circuit(case.system, case.start) if scene == "valve" else load_scene(scene).circuit
    p = prepare(circuit)
    kk = p.module.derived(p.k)
    n, nv, ni = len(p.ode.y0), len(p.ode.valve_names), len(p.ode.inputs)
    rng = np.random.default_rng(5)
    swaps = 0
    for code in range(2**nv):
        for h in 10.0 ** np.arange(-6, 2):
            y = p.ode.y0 + rng.uniform(0.5, 20.0, n)
            t = float(rng.uniform(0.0, 10.0))
            # df/dt: any with inputs; zero without (as the kernel's _time_slope gives it), where
            # the generated step leaves its terms out
            f0, T = np.empty(n), (rng.normal(size=n) if ni else np.zeros(n))
            p.module.field(code, t, y, p.ut, p.uv, p.un, np.empty(ni), kk, f0)
            out = []
            for generated in (True, False):
                J, W, piv, S, C = (
                    np.empty((n, n)),
                    np.empty((n, n)),
                    np.zeros(n, np.int64),
                    np.empty((8, n)),
                    np.empty((3, n)),
                )
                ynew, fnew, err = np.empty(n), np.empty(n), np.empty(n)
                step = (t, y, h, f0, T, p.ut, p.uv, p.un, np.empty(ni), kk, J, W, piv, S, ynew, fnew, err, C)
                if generated:
                    ok = p.module._rstep(1, code, *step)
                else:
                    ok = p.module._rodas_step(code, *step)
                    swaps += int(np.any(piv[1:] != np.arange(1, n)))
                out.append((ok, ynew, fnew, err, C))
            (ok_g, *gen), (ok_a, *arr) = out
            assert ok_g == ok_a
            if ok_a:
                assert all(np.array_equal(g, a, equal_nan=True) for g, a in zip(gen, arr)), (code, h)
    assert swaps > 0 or n < 3, "no step took a row swap after the first column: the pivoting went untested"


@pytest.mark.compiled
def test_a_stiff_circuit_switches_to_the_rosenbrock_method_and_agrees_with_radau():
    # a tube of tiny volume between two chambers: tau = r c / 2 = 5e-7 s, 1e-7 of the run
    from analog.backends.settings import ScipySettings

    c = Circuit(
        (
            FlowSource("in", "a", Profile.constant(Q)),
            Chamber("ca", "a", C),
            Tube("t1", "a", "m", 1.0, 1e-6),
            Tube("t2", "m", "b", 1.0, 1e-6),
            Chamber("cb", "b", C),
            Tube("vent", "b", "atm", R),
        )
    )
    r = simulate(c, 2.0, "compiled").raise_for_status()
    # one switch, Dormand-Prince to Rodas4, early, and the rest of the run on Rodas4
    assert r.stats["method"] == "dopri5 + rodas4 (stiff)" and r.stats["switches"] == 1
    assert r.stats["rosenbrock_steps"] > 2 * r.stats["dopri5_steps"]
    ref = simulate(c, 2.0, "scipy", {"scipy": ScipySettings(method="Radau", rtol=1e-10, atol=1e-12)}).raise_for_status()
    assert abs(r.traces["p(b)"][-1] - ref.traces["p(b)"][-1]) < 1e-5 * abs(ref.traces["p(b)"][-1])
    with pytest.raises(ParameterError, match="compiled back end knows"):
        CompiledSettings(method="euler")


@pytest.mark.compiled
def test_a_valve_of_low_damping_switches_to_rodas4_and_keeps_its_numbers():
    # damping 2 N s/mm: the closed phase holds an explicit step to ~1 ms (36 000 steps in 30 s);
    # auto runs most of it by Rodas4
    stiff = ValveSystem(preset("modified", damping=2.0), 1.0)
    r = simulate_valve(stiff, InitialState.closed(stiff.valve), 30.0, "compiled").raise_for_status()
    assert r.stats["method"] == "dopri5 + rodas4 (stiff)" and r.stats["switches"] >= 1
    explicit = simulate_valve(
        stiff,
        InitialState.closed(stiff.valve),
        30.0,
        "compiled",
        settings={"compiled": CompiledSettings(method="dopri5")},
    ).raise_for_status()
    assert explicit.stats["steps"] > 20000 and r.stats["steps"] < explicit.stats["steps"] / 2
    mine, theirs = (compute_metrics(x, stiff.valve, 15.0, 30.0) for x in (r, explicit))
    assert mine.mode == theirs.mode
    assert mine.dp_final_kpa == pytest.approx(theirs.dp_final_kpa, rel=1e-4)


@pytest.mark.compiled
def test_auto_switches_by_cost_mid_run_and_agrees_with_scipy():
    # beside the stable regulation equilibrium Dormand-Prince is held by stability for the
    # whole run (1391 steps at rtol 1e-4) where Rodas4 takes 14: auto switches once, to Rodas4,
    # and goes on from where it is (no restart: fewer steps than the explicit run's)
    from analog.scenes.single_valve import start_state

    system = ValveSystem(preset("modified", damping=20.0), 15.0)
    x0 = start_state(system, "equilibrium")
    loose = {"compiled": CompiledSettings(rtol=1e-4, atol=1e-6)}
    r = simulate_valve(system, x0, 30.0, "compiled", settings=loose).raise_for_status()
    explicit = simulate_valve(
        system, x0, 30.0, "compiled", settings={"compiled": CompiledSettings(rtol=1e-4, atol=1e-6, method="dopri5")}
    ).raise_for_status()
    assert r.stats["switches"] == 1 and r.stats["method"] == "dopri5 + rodas4 (stiff)"
    assert 0 < r.stats["rosenbrock_steps"] < r.stats["steps"] < explicit.stats["steps"] / 10
    assert r.stats["dopri5_steps"] == r.stats["steps"] - r.stats["rosenbrock_steps"] > 0
    for settings in (loose, None):  # rtol 1e-4, and the defaults (rtol 1e-8) against scipy's
        a = simulate_valve(system, x0, 30.0, "scipy").raise_for_status()
        b = simulate_valve(system, x0, 30.0, "compiled", settings=settings).raise_for_status()
        ma, mb = compute_metrics(a, system.valve), compute_metrics(b, system.valve)
        assert ma.mode == mb.mode
        assert abs(ma.dp_final_kpa - mb.dp_final_kpa) < 1e-3 * ma.dp_final_kpa


@pytest.mark.compiled
def test_auto_switches_both_ways_on_a_low_damping_valve():
    # damping 2: each closed phase is stiff (Rodas4), the switches back to Dormand-Prince come
    # where Rodas4's step is predicted the dearer; the same numbers as scipy's
    system = ValveSystem(preset("modified", damping=2.0), 1.0)
    x0 = InitialState.closed(system.valve)
    r = simulate_valve(system, x0, 30.0, "compiled").raise_for_status()
    assert r.stats["switches"] >= 2 and r.stats["rosenbrock_steps"] > 0 and r.stats["dopri5_steps"] > 0
    a = simulate_valve(system, x0, 30.0, "scipy").raise_for_status()
    ma, mb = compute_metrics(a, system.valve, 15.0, 30.0), compute_metrics(r, system.valve, 15.0, 30.0)
    assert ma.mode == mb.mode
    assert abs(ma.dp_final_kpa - mb.dp_final_kpa) < 1e-3 * ma.dp_final_kpa


@pytest.mark.compiled
@pytest.mark.parametrize("method", ["dopri5", "rosenbrock23", "rodas4", "auto"])
def test_a_run_of_many_output_rooms_keeps_every_point(method):
    # the step loops make no arrays (they take no reference counts, ``kernel.uncounted``): they
    # stop when the output (4096 points at first) may not hold one more step, and their segment
    # grows it before they go on. Every accepted step adds one point (its end, or the event it
    # lands on) and every turning point one: a run through several growths (auto: switching
    # between its two segments, 15 times here) holds exactly that many, in time order
    system = ValveSystem(preset("modified", damping=2.0), 1.0)
    p = prepare(single_valve_circuit(system, InitialState.closed(system.valve)))
    settings = CompiledSettings(rtol=1e-6, atol=1e-8, max_step_s=2e-3, method=method)
    t, y, stats, status, _, _ = run_kernel(p, 30.0, settings)
    assert status == KernelStatus.OK and len(t) > 3 * 4096 and y.shape == (2, len(t))
    assert len(t) == 1 + stats.steps + stats.turning_points
    assert np.all(np.diff(t) > 0) and t[-1] == 30.0 and np.all(np.isfinite(y))
    if method == "auto":
        assert stats.switches >= 2 and stats.steps > stats.rosenbrock_steps > 4096


@pytest.mark.compiled
def test_the_step_loops_and_the_circuits_step_functions_take_no_reference_counts():
    # perf put two thirds of a Rodas4 run in numba's reference counting; the functions each
    # step calls are compiled without it (numba then refuses any that makes an array), the
    # ones that make arrays (the segments, the entry points, ``derived``) with it
    from analog.backends.compiled.circuit_code import shared_kernel

    kernel = shared_kernel()
    uncounted = ("_dp_steps", "_ros_steps", "_rstep", "_time_slope", "_norm", "_step_to", "_graze", "_poly_root")
    assert all(getattr(kernel, name).targetoptions.get("_nrt") is False for name in uncounted)
    counted = ("_dp_segment", "_ros_segment", "integrate", "integrate_stiff", "_grow")
    assert all("_nrt" not in getattr(kernel, name).targetoptions for name in counted)
    generated = prepare(_rc_circuit()).module.generated
    steps = ("rhs", "jac", "field_at", "dp_step", "rodas_step")
    assert all(getattr(generated, name).targetoptions.get("_nrt") is False for name in steps)
    assert "_nrt" not in generated.derived.targetoptions


@pytest.mark.compiled
def test_the_circuits_functions_reach_the_integrators_as_their_machine_code_addresses(monkeypatch):
    # numba looked a dispatcher argument up again on every call; an address made once per
    # process is what the entry point gets, the same machine code, the same run to the bit
    from numba.experimental.function_type import _get_wrapper_address

    from analog.backends.compiled import circuit_code, kernel
    from analog.backends.compiled.backend import kernel_args

    case = cs.oscillator(30.0)
    p = prepare(single_valve_circuit(case.system, case.start))
    settings = CompiledSettings(rtol=1e-5, atol=1e-7)
    real_entry, passed = circuit_code.entry, []

    def recording_entry(module, name):
        fn = real_entry(module, name)
        if name != "integrate_stiff":  # the stand-ins an auto run may be given are entries too
            return fn
        return lambda *args: passed.append(args[:5]) or fn(*args)

    monkeypatch.setattr(circuit_code, "entry", recording_entry)
    via_call = run_kernel(p, 30.0, settings)  # compiles (or loads), then passes addresses
    again = len(passed)
    run_kernel(p, 30.0, settings)
    monkeypatch.undo()
    # rhs, the steps and the Jacobian (or their stand-ins) as addresses; derived, which makes an
    # array and so may raise, as its dispatcher (numba's native call passes an exception on)
    kinds = [[type(a).__name__ for a in args] for args in passed]
    assert passed and all(k == ["_Address"] * 4 + ["CPUDispatcher"] for k in kinds)
    assert all(a is b for a, b in zip(passed[again - 1], passed[-1]))  # made once, then kept
    functions = circuit_code._functions_of(p.module, "integrate_stiff")
    addresses = circuit_code._addresses(functions, "integrate_stiff")
    types_ = kernel.SIGNATURES["integrate_stiff"][: len(functions)]
    for f, a, t in list(zip(functions, addresses, types_))[:4]:
        assert a.__wrapper_address__() == _get_wrapper_address(f, t.signature) and a.signature() == t.signature
    assert addresses[4] is functions[4]

    class Mismatched:  # a dispatcher whose machine code is rhs's whatever function type it is asked for
        __name__ = "mismatched"

        def get_compile_result(self, signature):
            return functions[0].get_compile_result(kernel.RHS.signature)

    with pytest.raises(TypeError, match="is compiled as"):  # JAC's out is 2-D, RHS's 1-D
        circuit_code._Address(Mismatched(), kernel.JAC.signature)
    entry = circuit_code.entry(p.module.kernel, "integrate_stiff")
    t, y, stats, status, _ = entry(*functions, *kernel_args(p, 30.0, settings), kernel.AUTO)  # as dispatchers
    assert np.array_equal(t, via_call.t) and np.array_equal(y.T, via_call.y) and status == via_call.status
    assert np.array_equal(stats, np.array(via_call.stats)) and via_call.stats.steps > 1000


@pytest.mark.compiled
def test_the_json_summary_reports_the_switches(capsys):
    argv = ["simulate", "--backend", "compiled", "--model", "modified", "--damping", "20", "--qin", "15"]
    argv += ["--start", "equilibrium", "--duration", "30", "--rtol", "1e-4", "--atol", "1e-6", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out if isinstance(out, list) else out.get("runs", out.get("backends", [out]))
    stats = next(r["stats"] for r in rows if r["backend"] == "compiled")
    assert stats["switches"] == 1 and stats["method"] == "dopri5 + rodas4 (stiff)"
    assert stats["dopri5_steps"] + stats["rosenbrock_steps"] == stats["steps"] and stats["rosenbrock_steps"] > 0


@pytest.mark.compiled
def test_auto_stays_on_dormand_prince_on_the_oscillator(oscillator):
    # at the default tolerances (rtol 1e-8) the explicit step is held by accuracy, not by the
    # closed phase's mild stiffness: no probe, no switch, every step explicit (at rtol 1e-4 the
    # run switches twice a cycle, docs/benchmarks/stiff_choice.md)
    case, _ = oscillator
    r = simulate_valve(case.system, case.start, 30.0, "compiled").raise_for_status()
    assert r.stats["method"] == "dopri5" and r.stats["switches"] == 0 and r.stats["rosenbrock_steps"] == 0


@pytest.mark.compiled
def test_a_forked_child_runs_the_compiled_back_end():
    # the parent's kernel thread does not exist in a forked child: the child starts its own
    import multiprocessing

    s = ValveSystem(preset("initial", damping=20.0), 4.0)
    simulate_valve(s, InitialState.closed(s.valve), 2.0, "compiled").raise_for_status()
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_child_run, args=(queue,))
    child.start()
    child.join(120)
    hung = child.is_alive()
    if hung:
        child.kill()
    assert not hung and queue.get(timeout=5) == "ok"


def _child_run(queue):
    s = ValveSystem(preset("initial", damping=20.0), 4.0)
    queue.put(simulate_valve(s, InitialState.closed(s.valve), 2.0, "compiled").status)


@pytest.mark.compiled
def test_ctrl_c_stops_a_kernel_running_on_the_main_thread():
    # the kernel runs on the main thread; a SIGINT must stop it at its next step and end in a
    # KeyboardInterrupt (Python's own handler, left in place, made numba's return a SystemError)
    import os
    import signal
    import threading
    import time

    from analog.backends.compiled.backend import interruptible
    from analog.backends.compiled.interrupt import on_kernel_thread

    case = cs.oscillator(30.0)
    p = prepare(single_valve_circuit(case.system, case.start))
    dopri5 = CompiledSettings(method="dopri5", rtol=1e-5, atol=1e-7)
    whole = interruptible(lambda control: run_kernel(p, 30.0, dopri5, control))
    controls = []

    def long_run(control):
        controls.append(control)
        return run_kernel(p, 1e5, dopri5, control)  # hours of simulated time: minutes of kernel

    for delay_s in (0.0, 0.2):
        timer = threading.Timer(0.05 + delay_s, os.kill, (os.getpid(), signal.SIGINT))
        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            timer.start()
            interruptible(long_run)
            time.sleep(5)  # (not reached: the signal stops the kernel)
        assert time.monotonic() - t0 < 3.0
        assert controls[-1][0] == 1
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.set_wakeup_fd(-1) == -1  # the wakeup descriptor given back
    assert on_kernel_thread(lambda control: time.sleep(0.2) or 7) == 7  # that Ctrl-C is not seen again
    again = interruptible(lambda control: run_kernel(p, 30.0, dopri5, control))
    assert again.status == KernelStatus.OK and np.array_equal(again.y, whole.y)


@pytest.mark.compiled
def test_tolerance_controls_the_error_against_the_closed_form():
    for rtol in (1e-4, 1e-7, 1e-10):
        r = simulate_compiled(_rc_circuit(), 2.0, CompiledSettings(rtol=rtol, atol=rtol * 1e-2), ["p(n)"])
        err = np.max(np.abs(r.traces["p(n)"] - _rc_exact(r.t_s))) / (Q * R)
        assert err < 30 * rtol, (rtol, err)


@pytest.fixture(scope="module")
def oscillator():
    case = cs.oscillator()
    return case, reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)


@pytest.mark.compiled
@pytest.mark.parametrize("method", ["dopri5", "rodas4"])
def test_event_location_matches_the_reference(oscillator, method):
    # the first x_open crossing (the first opening of the dome) against DOP853 at rtol 1e-13
    case, ref = oscillator
    r = simulate_compiled(
        single_valve_circuit(case.system, case.start),
        case.duration_s,
        CompiledSettings(rtol=1e-10, atol=1e-12, method=method),
    )
    e = errors(r, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)
    assert e["first_open"] < 1e-8 and e["switching"] < 1e-7, e


@pytest.mark.compiled
@pytest.mark.parametrize("method, rtol", [("dopri5", 1e-6), ("dopri5", 1e-8), ("rodas4", 1e-6), ("rodas4", 1e-8)])
def test_period_and_peaks_against_dop853_in_units_of_rtol(oscillator, method, rtol):
    case, ref = oscillator
    r = simulate_compiled(
        single_valve_circuit(case.system, case.start),
        case.duration_s,
        CompiledSettings(rtol=rtol, atol=rtol * 1e-2, method=method),
    )
    e = errors(r, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)
    assert e["period"] < 10 * rtol and e["peaks"] < 30 * rtol, e


@pytest.mark.compiled
def test_turning_points_put_the_peaks_on_the_dense_solution(oscillator):
    # without the inserted turning points the sampled maximum is limited by where steps land
    case, ref = oscillator
    r = simulate_compiled(
        single_valve_circuit(case.system, case.start), case.duration_s, CompiledSettings(rtol=1e-8, atol=1e-10)
    )
    assert r.stats["turning_points"] >= 8
    m = compute_metrics(r, case.system.valve, case.t_from_s, case.t_to_s)
    assert abs(m.dp_max_kpa - ref.features.peak_kpa) / ref.features.peak_kpa < 1e-6


@pytest.mark.compiled
@pytest.mark.parametrize("start", ["closed", "equilibrium"])
def test_same_modes_and_numbers_as_the_scipy_back_end(start):
    from analog.scenes.single_valve import start_state

    system = ValveSystem(preset("modified", damping=20.0), 15.0)
    x0 = start_state(system, start)
    a = simulate_valve(system, x0, 20.0, "scipy").raise_for_status()
    b = simulate_valve(system, x0, 20.0, "compiled").raise_for_status()
    ma, mb = compute_metrics(a, system.valve), compute_metrics(b, system.valve)
    assert ma.mode == mb.mode
    if ma.mode == "oscillation":
        assert abs(ma.period_s - mb.period_s) / ma.period_s < 1e-5
    assert abs(ma.dp_max_kpa - mb.dp_max_kpa) < 1e-3 * ma.dp_max_kpa


@pytest.mark.compiled
@pytest.mark.parametrize("scene", ["pinch-damping", "sequencer", "rho-valve", "pinch-tube"])
def test_built_in_scenes_land_in_the_same_modes_as_scipy(scene):
    sc = load_scene(scene)
    rows = check_rows(sc, run_scene(sc, ("scipy", "compiled")))
    by = {}
    for row in rows:
        by.setdefault((row["valve"], row["t_from_s"]), {})[row["backend"]] = row
    for key, pair in by.items():
        assert pair["compiled"]["status"] == "ok", pair["compiled"]
        assert pair["compiled"]["mode"] == pair["scipy"]["mode"], key


@pytest.mark.compiled
def test_a_circuit_with_too_many_valves_is_refused_by_name():
    v = preset("initial")
    elements = [FlowSource("in", "n0", Profile.constant(4.0))]
    for i in range(MAX_VALVES + 1):
        elements += [Chamber(f"c{i}", f"n{i}", 0.06), Valve(f"v{i}", f"n{i}", f"n{i + 1}", v)]
    elements.append(Chamber("clast", f"n{MAX_VALVES + 1}", 0.06))
    with pytest.raises(CompileError, match=f"{MAX_VALVES + 1} valves"):
        simulate(Circuit(tuple(elements)), 1.0, "compiled")


def test_bad_settings_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--backend", "compiled", "--rtol", "2"])
    assert exc.value.code == 2 and "--rtol: must be > 0 and < 1" in capsys.readouterr().err
    with pytest.raises(ParameterError, match="max_steps"):
        CompiledSettings(max_steps=0)


@pytest.mark.compiled
def test_max_steps_bounds_an_absurd_request():
    r = simulate(_rc_circuit(), 1e6, "compiled", {"compiled": CompiledSettings(max_steps=1000, max_step_s=1e-3)})
    assert r.status == "failed" and "max_steps" in r.message


@pytest.mark.compiled
def test_the_kernel_codes_and_counts_are_the_named_records():
    # the compiled code returns the enum's integers, and a run's counts are the array's slots
    from analog.backends.compiled import kernel as kn
    from analog.backends.compiled.records import STAT_FIELDS, KernelStats, status_message

    assert {s.name: int(s) for s in KernelStatus} == {s.name: getattr(kn, s.name) for s in KernelStatus}
    assert status_message(7.0) == KernelStatus.SINGULAR.message and status_message(99) == "status 99"
    p = prepare(_rc_circuit())
    run = run_kernel(p, 1.0, CompiledSettings(method="dopri5"))
    assert run.status is KernelStatus.OK and run.method == "dopri5"
    assert tuple(run.stats._asdict()) == STAT_FIELDS and run.stats.steps > 0 and run.stats.nfev > run.stats.steps
    assert run.stats + run.stats == KernelStats(*(2 * v for v in run.stats))
    assert run.stats.attempts == run.stats.steps + run.stats.rejected


@pytest.mark.compiled
def test_abort_flag_stops_the_kernel():
    p = prepare(_rc_circuit())
    t, y, stats, status, t_end, _ = run_kernel(p, 100.0, CompiledSettings(max_step_s=1e-4), np.ones(1, np.int64))
    assert status == KernelStatus.ABORTED and t_end == 0.0


def test_no_kernel_call_passes_more_than_30_arguments():
    # Python's bytecode turns a call of more than 30 positional arguments into a call on a tuple
    # of them; numba types that tuple, and warns (an error under the tests' warning filter) when
    # it starts with a circuit function, which every integrator's call does
    import ast

    from analog.backends.compiled import kernel

    tree = ast.parse(Path(kernel.__file__).read_text())
    long = [f"line {c.lineno}: {len(c.args)}" for c in ast.walk(tree) if isinstance(c, ast.Call) and len(c.args) > 30]
    assert not long, long

"""The compiled segment flow (``segment_kernel``: scipy's DOP853 in numba, ``segment_code``: its
field printed from the family's sympy expressions) against scipy's ``solve_ivp`` on the
lambdified field, the path it replaced and keeps as its fallback."""

import numpy as np
import pytest
import sympy as sp

from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hybrid import Segment, SegmentError, scipy_segment_flow, segment_flow
from analog.analysis.continuation.run import single_valve_family_circuit
from analog.analysis.continuation.segment_code import SegmentCodeError, parts_source
from analog.circuit.parameters import with_value
from analog.model.params import ValveSystem, preset


def _family():
    circuit = with_value(single_valve_family_circuit(ValveSystem(preset("modified"), 15.0)), "valve__damping", 200.0)
    return Family(circuit, ["valve__damping", "in__q_slpm"])


@pytest.mark.compiled  # numba compiles the generated module (or loads it from the cache)
@pytest.mark.parametrize(
    "branch, y0, duration",
    [("closed", [16.171838258284332, -3.9], 0.2928), ("open", [89.37673828274902, -3.9], 0.5706)],
)
def test_the_compiled_segment_flow_takes_scipys_steps_to_its_results(branch, y0, duration):
    # one segment of the modified model's cycle at Q_in 15 SLPM, damping 200 (its start on x_open)
    fam, seg = _family(), Segment((branch,), 0)
    args = (fam, seg, np.array(y0), duration, [200.0, 15.0], [1.5, 0.5])
    got, ref = segment_flow(*args, dense=True), scipy_segment_flow(*args, dense=True)
    for a, b in zip(got[:3], ref[:3]):  # end state, Φ, S: agree far inside rtol 1e-10
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
    assert got[3].nfev == ref[3].nfev and len(got[3].t) == len(ref[3].t)  # the same steps
    assert np.allclose(got[3].t, ref[3].t, rtol=1e-4)  # step sizes differ only by the rounding of the error estimate
    tt = np.linspace(0.0, duration, 57)
    assert np.allclose(got[3].sol(tt), ref[3].sol(tt), rtol=1e-10, atol=1e-9)  # the same dense output
    assert np.allclose(got[3].sol(0.1), ref[3].sol(0.1), rtol=1e-10, atol=1e-9)
    without = segment_flow(*args, dense=False)
    assert np.array_equal(without[0], got[0]) and without[3].nfev < got[3].nfev
    with pytest.raises(ValueError, match="without dense output"):
        without[3].sol(0.1)


@pytest.mark.compiled
def test_a_segment_where_the_field_is_not_defined_fails_as_scipys_does():
    # far below vacuum the laws' square roots have no real value: both paths give up
    fam, seg = _family(), Segment(("open",), 0)
    args = (fam, seg, np.array([-5000.0, 10.0]), 0.5, [200.0, 15.0], [1.0, 1.0])
    for flow in (segment_flow, scipy_segment_flow):
        with pytest.raises(SegmentError):
            flow(*args)


@pytest.mark.compiled  # importing the integrator compiles it (or loads it from numba's cache)
def test_the_generated_field_has_the_signature_the_integrator_takes():
    import numba as nb

    from analog.analysis.continuation import segment_code, segment_kernel

    assert nb.core.sigutils.normalize_signature(segment_code.SIGNATURE) == nb.core.sigutils.normalize_signature(
        segment_kernel.PARTS_SIGNATURE
    )


def test_an_expression_the_printer_cannot_write_is_refused_for_the_fallback():
    y, k = sp.symbols("y k_0", real=True)
    law = k * sp.Heaviside(y)  # its derivative, a DiracDelta, has no numba text
    piecewise = sp.Piecewise((y, y > k), (2 * y, True))  # printed as a conditional expression
    assert " if " in parts_source([y, k], 1, [piecewise], [[sp.diff(piecewise, y)]], [[sp.Integer(0)]])
    with pytest.raises(SegmentCodeError):
        parts_source([y, k], 1, [law], [[sp.diff(law, y)]], [[sp.diff(law, k)]])


@pytest.mark.compiled
def test_a_ctrl_c_inside_the_compiled_segment_flow_is_a_keyboard_interrupt():
    """SIGINTs sent while segment flows run back to back on the main thread: most land inside a
    compiled call, where numba alone would return a SystemError; the caller must see a
    KeyboardInterrupt (the continuation then keeps what it traced)."""
    import os
    import signal
    import threading
    import time

    fam, seg = _family(), Segment(("open",), 0)
    args = (fam, seg, np.array([89.37673828274902, -3.9]), 0.5706, [200.0, 15.0], [1.5, 0.5])
    segment_flow(*args, dense=True)  # compiled (or loaded) before the signals start
    stop = threading.Event()

    def send():
        time.sleep(0.2)
        while not stop.is_set():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            for _ in range(100000):
                segment_flow(*args, dense=True)
    finally:
        stop.set()
        sender.join()

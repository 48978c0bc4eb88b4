"""The compiled kernel's step loops stopping for room: re-entered after every accepted step, they
give what one uninterrupted call gives, to the bit, and write nothing past the room they are given.

The loops (``kernel._dp_steps``, ``kernel._ros_steps``) take no reference counts and make no
arrays: they stop with status ROOM when the output may not hold one more step, and their segment
grows the output and calls them again with the state they returned. Here the room is exactly
what one more step may need (count + n_turning + 1), followed by guard cells, so that every
accepted step ends in a stop: a state not carried across a stop changes the numbers, a room too
small for a step writes into the guard. Called from Python with the circuit's dispatchers, the
loops compile a version of their own for them (about half a minute): a long study, ``slow``.
"""

import numpy as np
import pytest

from analog.backends.compiled.backend import kernel_args, prepare
from analog.backends.compiled.circuit_code import shared_kernel
from analog.backends.settings import CompiledSettings
from analog.scenes.scene import load_scene

GUARD = -7.0  # what the guard cells hold
SPARE = 8  # guard cells after the room


def _pinch_tube():
    """The kernel, the generated module, the constants, the start, its branch code, ``run`` and
    ``step_control`` of the loops, for the pinch tube (inputs over time, events, turning points)."""
    scene = load_scene("pinch-tube")
    p = prepare(scene.circuit)
    control = np.zeros(1, np.int64)
    args = kernel_args(p, scene.duration_s, CompiledSettings(rtol=1e-6, atol=1e-8), control)
    y0, code0, t_end, stops, ut, uv, un, k, sw_idx, sw_xo, n_turning, rtol, atol, max_step, max_steps, _ = args
    g = p.module.generated
    run = (t_end, stops, ut, uv, un, np.empty(un.shape[0]), sw_idx, sw_xo, n_turning)
    return shared_kernel(), g, g.derived(k), y0, code0, run, (rtol, atol, max_step, max_steps, control)


def _to_the_end(kernel, loop, y, n_turning: int, tight: bool):
    """Run ``loop(T, Y, count) -> (status, count)`` to its end, growing the output as a segment
    does: by just enough for one more step, guard cells after it (``tight``), or not at all
    from a room that holds the whole run. Returns (status, T, Y, stops, guard cells written)."""
    n = y.shape[0]
    room = n_turning + 2 if tight else 1 << 20
    T, Y = np.empty(room), np.empty((room, n))
    T[0], Y[0] = 0.0, y
    count, stops, grown = 1, 0, []
    while True:
        status, count = loop(T, Y, count)
        assert count <= T.shape[0]
        if status != kernel.ROOM:
            break
        stops += 1
        new = count + n_turning + 1
        BT, BY = np.full(new + SPARE, GUARD), np.full((new + SPARE, n), GUARD)
        BT[:count], BY[:count] = T[:count], Y[:count]
        T, Y = BT[:new], BY[:new]
        grown.append((BT, BY, new))
    written = sum(1 for BT, BY, new in grown if not (np.all(BT[new:] == GUARD) and np.all(BY[new:] == GUARD)))
    return status, T[:count].copy(), Y[:count].copy(), stops, written


@pytest.mark.slow
@pytest.mark.compiled
@pytest.mark.parametrize("need, by_steps", [(0, True), (15, False)])
def test_dormand_prince_steps_stopped_for_room_after_every_step_are_the_same(need, by_steps):
    # need 15: the stiffness test's counts are carried across the stops
    kernel, g, kk, y0, code0, run, step_control = _pinch_tube()
    n = y0.shape[0]

    def whole(tight):
        y, K, stats = y0.copy(), np.empty((7, n)), np.zeros(kernel.N_STATS, np.int64)
        kernel.inputs_at(0.0, run[2], run[3], run[4], run[5])
        g.rhs(code0, 0.0, y, run[5], kk, K[0])
        scratch = kernel.dp_scratch(n, run[4].shape[0])  # what _dp_segment makes
        state = [0.0, code0, 1e-6, 1e-4, 0, (0, 0, 0.0, False)]  # t, code, h, facold, zeno, memory

        def loop(T, Y, count):
            t, code, h, facold, zeno, memory = state
            status, t, code, h, facold, zeno, count, memory = kernel._dp_steps(
                g.rhs, g.dp_step, kk, y, K, t, code, h, facold, zeno, run, step_control, stats, T, Y, count,
                need, by_steps, scratch, memory,
            )  # fmt: skip
            state[:] = [t, code, h, facold, zeno, memory]
            return status, count

        return _to_the_end(kernel, loop, y, run[-1], tight), list(state), stats, K, y

    (sa, Ta, Ya, _, _), end_a, *arrays_a = whole(False)
    (sb, Tb, Yb, stops, written), end_b, *arrays_b = whole(True)
    # need 15 ends where the test holds the step (STIFF), as auto's Dormand-Prince segment does
    assert sa == sb and sa in (kernel.OK, kernel.STIFF) and stops > 50 and written == 0, (sa, stops)
    assert end_a == end_b and all(np.array_equal(a, b) for a, b in zip(arrays_a, arrays_b))
    assert np.array_equal(Ta, Tb) and np.array_equal(Ya, Yb)


@pytest.mark.slow
@pytest.mark.compiled
@pytest.mark.parametrize("scheme, check", [(0, False), (1, True)])
def test_rosenbrock_steps_stopped_for_room_after_every_step_are_the_same(scheme, check):
    # check (auto's Rodas4 segment): the checks' gap and next check are carried across the stops
    kernel, g, kk, y0, code0, run, step_control = _pinch_tube()
    n, ni = y0.shape[0], run[4].shape[0]

    def whole(tight):
        y, f0, stats = y0.copy(), np.empty(n), np.zeros(kernel.N_STATS, np.int64)
        kernel.inputs_at(0.0, run[2], run[3], run[4], run[5])
        g.rhs(code0, 0.0, y, run[5], kk, f0)
        work, scratch, own, v = kernel.ros_scratch(n, ni)  # what _ros_segment makes
        state = [0.0, code0, 1e-6, 0, 0.0, (0, kernel.CHECK_FIRST, kernel.CHECK_FIRST)]  # t, code, h, zeno, h_e, memory

        def loop(T, Y, count):
            t, code, h, zeno, _, memory = state
            status, t, code, h, zeno, count, h_e, memory = kernel._ros_steps(
                g.rhs, g.dp_step, g.jac, g.rodas_step, scheme, kk, y, f0, t, code, h, zeno, run, step_control,
                stats, T, Y, count, check, work, scratch, own, v, memory,
            )  # fmt: skip
            state[:] = [t, code, h, zeno, h_e, memory]
            return status, count

        return _to_the_end(kernel, loop, y, run[-1], tight), list(state), stats, f0, v, y

    (sa, Ta, Ya, _, _), end_a, *arrays_a = whole(False)
    (sb, Tb, Yb, stops, written), end_b, *arrays_b = whole(True)
    # check ends where Dormand-Prince is predicted the cheaper (EXPLICIT), as auto's Rodas4 segment does
    assert sa == sb and sa in (kernel.OK, kernel.EXPLICIT) and stops > 50 and written == 0, (sa, stops)
    assert end_a == end_b and all(np.array_equal(a, b) for a, b in zip(arrays_a, arrays_b))
    assert np.array_equal(Ta, Tb) and np.array_equal(Ya, Yb)

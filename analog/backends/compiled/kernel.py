"""The compiled integrators: Dormand-Prince 5(4) with dense output, and two L-stable Rosenbrock
methods with the exact Jacobian for stiff circuits (Rodas4 of order 4(3), Shampine and Reichelt's
2(3)), each with x_open events, input corners and the turning points of every node pressure, in
numba.

Why our own: no maintained integrator meets the needs together. CyRK's numba solver
(``nbsolve_ivp``) has no events, its C++/Cython solvers take events only for Cython ``cdef``
right-hand sides (a per-circuit Cython build), numbalsoda has no events, numbakit-ode locates
events without a proper interpolant. What is needed here is small: one explicit embedded pair,
its free 4th-order dense output, a terminal event per valve located on that interpolant, a
restart on the valve's other branch, steps that stop at every input corner, and the pressure
turning points found on the interpolant. It is tested as a library would be
(``tests/test_compiled.py``: order of convergence, event location, against DOP853).

Arithmetic is IEEE (``error_model="numpy"``): a division by zero gives inf or NaN, which the
step control rejects like any bad step, instead of raising in the middle of a run.

How it is compiled: once per installation, not per circuit. The circuit's generated field
``rhs``, its Dormand-Prince step ``step``, its Jacobian ``jac``, its Rodas4 step ``rodas`` and its
constants ``derived`` (``codegen.py``: a small module per circuit structure) are arguments of
every integrator, as numba first-class functions of the fixed signatures ``RHS``, ``STEP``,
``JAC``, ``RODAS`` and ``DERIVED``;
``circuit_code.py`` compiles each entry point (``integrate``, ``integrate_stiff``, ``batch``,
``basin_batch``) for ``SIGNATURES`` on first use, from a copy of this file in the cache folder
named by its hash, and numba keeps the machine code there. A new circuit structure then compiles
only its own small functions: about 2 CPU seconds for the two-valve sequencer, against 22 when
every structure compiled its own integrator with the field inlined
(``docs/benchmarks/first_compile.md``). A circuit's function is called through a pointer, never
inlined; the Dormand-Prince step itself is generated per circuit (``codegen._dp_step``), one call
a step: its stages, solution and error norm on local scalars, the field on scalars
(``field_at``) called directly inside it, the same sums in the same order as ``_dp_solution``
and ``_norm`` (the same numbers to the bit); the integrators here keep the step control, events,
turning points and output. Measured (``docs/benchmarks/scalar_stepper.md``, thread CPU): the
kernel's Dormand-Prince run of the 30 s oscillator takes 0.73-0.77x its time with the stages in
arrays and six field calls a step; on steps alone it is 1.46-1.48x a hand-written scalar
stepper (2.26-2.32x before), the generated step with only the step control around it 1.09x,
whether called through its pointer or directly (the pointer was never the cost: the stage loops
on arrays were, and the integrator's own work a step still was, most of it the reference counts
taken off since: "Reference counts" below). The price: the step compiles
with each new structure, about as long as the field or up to 3x (built-in scenes: 1.0-2.6 CPU
s beside the field's 0.4-1.7; six valves in a row: 82 beside 86;
``docs/benchmarks/structure_compile.md``). The rarer field evaluations (the first stage after an
event, the landing and turning-point steps, Hairer's initial step, Rosenbrock 2(3), Rodas4's df/dt)
call ``rhs``. The Rodas4 step is generated likewise (``codegen._rodas_step``, up to
``RODAS_SCALAR_STATES`` states; ``_rodas_step`` on arrays above): from the Jacobian the kernel's
call of ``jac`` leaves in J (the power iteration reads it), W's LU with partial pivoting and the
six solves and stages on scalars, the same operations in the same order as ``_rodas_step``,
``_lu`` and ``_lusolve`` (the same numbers to the bit, tested). Measured
(``docs/benchmarks/rodas_stepper.md``): the kernel's Rodas4 run of the 30 s oscillator takes
0.57-0.58x its time on arrays, the sequencer's 0.56x, ``auto`` 0.76-0.91x; a new structure's
stiff run compiles it too (1.3-4.1 CPU s for the valve, the pinch tube, the sequencer). An auto
run does so only when it reaches a Rodas4 probe: until the circuit's ``jac`` and ``rodas`` are
compiled it runs on ``standin_jac`` and ``standin_rodas`` (scheme ``AUTO_STANDIN``) and, should
it probe, again from its start with them (``circuit_code.CircuitCode.integrate_stiff``, the
batch in ``batch.run_batch``): the sequencer's first auto run compiles 0.44x, the single valve's
0.55x what its first rodas4 run does (``docs/benchmarks/new_structure.md``).

Reference counts: numba counts the references to every array a compiled function is passed
(on entry and on exit, and on each unpacking of a tuple of arrays), by an atomic instruction
each. In one ``perf record`` of a warm loop of the 30 s oscillator's Rodas4 run (not kept), two
thirds of the samples were in ``NRT_incref`` and ``NRT_decref``, about 250 calls a step by a
gdb count of their callers. The steps' loops (``_dp_steps``, ``_ros_steps``) and every function
they call that makes no array, the circuit's generated ones among them
(``codegen.UNCOUNTED``), are compiled with the counting off (``uncounted``): their arrays are
borrowed from the segment that made them (``_dp_segment``, ``_ros_segment``), which also grows
the output arrays whenever a loop stops for room (``ROOM``, ``_no_room``; the loop's state comes
back with it and goes in again, ``tests/test_kernel_rooms.py``). numba refuses to compile an
uncounted function that makes an array, and a function without flags of its own called from
one is compiled uncounted too, so none that returns an array may be called from one (none is
here; ``_grow`` is called from the segments only). The same points to the bit, in 0.43-0.62x
the thread CPU for Rodas4 runs and 0.57-0.82x for Dormand-Prince and auto on the oscillator and
the sequencer, against the tree before, as the ratio of the median times over four runs of
``docs/benchmarks/reference_counts.py`` (the committed one: 0.43-0.49x and 0.57-0.68x). What is left
of a step is mostly the field itself (the same ``perf``: ``atan``, ``exp`` and the field's code
took the most samples after the change, then the step control's two ``pow`` a step).

Method: the Dormand-Prince coefficients and Shampine's dense output (Hairer, Norsett, Wanner,
Solving ODEs I, Sec. II.5 and II.6), Hairer's stabilised (PI) step-size control with safety 0.9
and factors in [0.2, 10], the initial step of Hairer's Sec. II.4. Rodas4: the coefficients and
the order-3 continuous extension of Hairer and Wanner's RODAS (Solving ODEs II, Sec. VI.4).
Measured on the valve (``docs/benchmarks/compiled_speed.md``): Dormand-Prince is the faster at
every tolerance, since a Rodas4 step costs several field evaluations' worth of Jacobian, LU
and solves; Rodas4 is the choice for stiff circuits. ``auto`` (``integrate_stiff``'s scheme
``AUTO``) runs both, each stretch on the one predicted cheaper for the rest of the run: where
Hairer's stiffness test finds Dormand-Prince held by stability, one probe Rodas4 step says how
long Rodas4's accuracy-limited step would be; on Rodas4, a probe Dormand-Prince step and a power
iteration on the Jacobian say how long the explicit step would be (accuracy, and stability:
h |lambda| < 3.3); the costs are steps times ``W_EXPLICIT`` or ``rodas4_weight``, and a switch,
either way, needs a predicted saving of ``SWITCH_MARGIN`` (docs/benchmarks/stiff_choice.md).
A switch goes on from the current state and time, with the same events, turning points and
output points as either method alone. Events: a sign change of
y[k] - x_open across an accepted step, in the direction the valve's branch allows (upward
when closed, downward when open), located by the Illinois method on the interpolant; and a
grazing crossing, one that enters and leaves the other side inside one step (the end values
have the same sign): the interpolant of y[k] - x_open is a polynomial in theta (quartic for
Dormand-Prince, cubic for Rodas4, quadratic for Rosenbrock 2(3)), its extrema inside the step
are the roots of its derivative (split into monotone pieces at the roots of the second
derivative), and the first extremum past x_open gives the bracket of the first crossing
(``_graze``). A bound skips the search when the polynomial cannot reach x_open in the step
(|g0| above the sum of its coefficients' magnitudes), which is every step away from x_open.

Its length: one module holds the integrators and the entry points that numba compiles together,
once per installation, because the compiled copy is this one file in the cache folder, named by
the hash of its text (``circuit_code.shared_kernel``). numba checks a cached function against its
own source file only, not the files of the functions it calls and compiled into it; split over
several modules, a change in a callee's module would leave its callers' cached machine code
stale unless the copy and its hash covered every module. ``SIGNATURES`` names the entry points
of this one module.
"""

import math

import numba as nb
import numpy as np
from numba import types

from analog.backends.compiled.records import STAT_FIELDS, KernelStatus

# the status codes ``integrate`` returns, as plain ints (numba folds module-level ints into the
# machine code) taken from the one enum the readers compare with
OK = int(KernelStatus.OK)
STEP_TOO_SMALL = int(KernelStatus.STEP_TOO_SMALL)
TOO_MANY_STEPS = int(KernelStatus.TOO_MANY_STEPS)
CHATTER = int(KernelStatus.CHATTER)
NON_FINITE = int(KernelStatus.NON_FINITE)
ABORTED = int(KernelStatus.ABORTED)
STIFF = int(KernelStatus.STIFF)
SINGULAR = int(KernelStatus.SINGULAR)
EXPLICIT = int(KernelStatus.EXPLICIT)
NEEDS_RODAS4 = int(KernelStatus.NEEDS_RODAS4)
#: not a run's status: the steps' loops stopped for the output arrays to be grown (``_no_room``)
ROOM = -1
# the slots of the statistics array (``records.KernelStats`` reads them by the same names)
S_NFEV, S_STEPS, S_REJECTED = STAT_FIELDS.index("nfev"), STAT_FIELDS.index("steps"), STAT_FIELDS.index("rejected")
S_EVENTS, S_TURNING = STAT_FIELDS.index("events"), STAT_FIELDS.index("turning_points")
S_ROS_STEPS, S_SWITCHES = STAT_FIELDS.index("rosenbrock_steps"), STAT_FIELDS.index("switches")
N_STATS = len(STAT_FIELDS)
MAX_ZENO = 50
#: explicit steps still to go above which a stiff run switches to the Rosenbrock method. A
#: Rodas4 step costs about 3 explicit steps; on the modified valve at rtol 1e-4 (30 s, closed
#: start), damping 2 N s/mm, Q_in 1 SLPM: 36 350 explicit steps at the stability limit against
#: 689 switched (docs/accuracy.md, "The compiled back end"); near damping 5 the two cost about the same; from 20 the
#: explicit method is the cheaper and stays
STIFF_STEPS = 20_000
#: the PI step control's beta (Hairer, Norsett, Wanner I, Sec. II.4 and DOPRI5's default)
PI_BETA = 0.04
#: the Rosenbrock scheme a stiff ``auto`` run switches to (``integrate_stiff``: 1 is Rodas4)
STIFF_SCHEME = 1
#: ``integrate_stiff``'s scheme for ``auto``: Dormand-Prince and Rodas4, switched by cost mid-run
AUTO = -1
#: ``AUTO`` with stand-ins for the circuit's ``jac`` and ``rodas`` (``standin_jac``,
#: ``standin_rodas``): the same run up to its first Rodas4 probe, where it stops with status
#: NEEDS_RODAS4 (and is run again as ``AUTO``). Most runs never probe, so a new structure's
#: first auto run need not compile its Jacobian and Rodas4 step (two thirds of its compile for
#: the sequencer, ``docs/benchmarks/structure_compile.md``)
AUTO_STANDIN = -2
# -- the costs that choose between them, in field evaluations. A Dormand-Prince step is 6 (its
# 7th stage is the next step's first). A Rodas4 step is one Jacobian, one LU of I / (h gamma) - J,
# 6 solves and 6 fields (5 stages and f at the step's end; one more with inputs: df/dt). The
# weights, measured on the single valve (2 states; docs/benchmarks/stiff_choice.py, "weights":
# a field 210 ns, a Jacobian 183, an LU 64, a solve 80; on the 5-state sequencer 174, 228, 269
# and 222 ns, i.e. 1.3, 1.5, 1.3 fields: the Rodas4 step 16.5 fields there against 9.5 here).
# Measured with the step on arrays: the generated one costs less (rodas_stepper.md), and since
# the steps take no reference counts Rodas4's step has gained more than Dormand-Prince's; not
# re-weighted here, so that auto switches where it did (after that change auto still ran the
# 441-point closed-start map faster than rodas4 or dopri5 alone: 0.22 s against 0.24 and 0.44
# in one run, not kept)
#: a Dormand-Prince step
W_EXPLICIT = 6.0
#: a Jacobian, an LU and a solve, each in field evaluations
W_JAC, W_LU, W_SOLVE = 0.9, 0.3, 0.4
#: the predicted saving a switch needs, either way (rest of the run's cost, old / new): the
#: hysteresis that keeps a run from flip-flopping between two methods of about equal cost
SWITCH_MARGIN = 1.5
#: stiffness-test hits (Hairer's 15) before the first Rodas4 probe of an auto run, doubled after
#: each probe, up to the maximum
PROBE_FIRST, PROBE_WAIT_MAX = 15, 480
#: Rodas4 steps after a switch before the first check of the way back (its step grows from the
#: explicit one at most 5x a step), the gap doubled after each check, up to the maximum
CHECK_FIRST, CHECK_GAP_MAX = 10, 40
#: the decorator of the functions here that make no array: numba's reference counting off
#: (the module's "Reference counts"); numba refuses to compile one of them that makes an array
uncounted = nb.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)  # type: ignore[call-overload]

_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
# error estimate: 5th-order minus embedded 4th-order weights
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])
#: the tableau the generated Dormand-Prince step is written from (``codegen._dp_step``): A, b, e
DP_TABLEAU = (_A, _B, _E)
# Shampine's dense output: y(t + theta h) = y + h sum_j K_j sum_m P[j, m] theta^(m+1)
_P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)


# -- the circuit's functions, as arguments: their signatures, and those of the entry points ----
_F, _I, _V, _M, _IV = types.float64, types.int64, types.float64[::1], types.float64[:, ::1], types.int64[::1]
#: rhs(code, t, y, u, kk, out): the circuit's field on branch combination ``code`` into out (as
#: numpy arrays: passing pointers to their data instead ran slower, 1.26x the inlined kernel
#: against 1.19x, docs/benchmarks/first_compile.md)
RHS = types.FunctionType(types.void(_I, _F, _V, _V, _V, _V))
#: jac(code, t, y, u, kk, out): its exact Jacobian d rhs / d y into out (states x states)
JAC = types.FunctionType(types.void(_I, _F, _V, _V, _V, _M))
#: derived(k): the constants k followed by the laws' constant subexpressions
DERIVED = types.FunctionType(_V(_V))
#: step(code, h, y, K, U, kk, ynew, ytmp, rtol, atol) -> error norm: one Dormand-Prince step,
#: generated per circuit on local scalars (``codegen._dp_step``): K[0] given, stages 2-7 into
#: K[1:7], the 5th-order solution into ynew, the 6th stage's state into ytmp; U[s]: the inputs
#: at stage s's time (``_stage_inputs``). One call through a pointer a step instead of six
STEP = types.FunctionType(_F(_I, _F, _V, _M, _M, _V, _V, _V, _F, _F))
#: rodas(code, h, y, f0, T, J, U, kk, ynew, fnew, err, C) -> False when singular: one Rodas4 step,
#: generated per circuit on local scalars (``codegen._rodas_step``) from J, the Jacobian at the
#: step's start: the LU of I / (h gamma) - J, the six stages, the solution into ynew, f there into
#: fnew, the error estimate into err, the continuous extension into C; U: the inputs at the
#: stages' times (``_rodas_inputs``). Used up to ``RODAS_SCALAR_STATES`` states
RODAS = types.FunctionType(types.boolean(_I, _F, _V, _V, _V, _M, _M, _V, _V, _V, _V, _M))
# y0, code0, t_end, stops, ut, uv, un, k, sw_idx, sw_xo, n_turning, rtol, atol, max_step,
# max_steps, control: what every integrator takes after the circuit's functions
_RUN = (_V, _I, _F, _V, _M, _M, _IV, _V, _IV, _V, _I, _F, _F, _F, _I, _IV)
# the same for many points (Y0, codes, t_end, ..., K, sw_idx, SW_XO, ..., control)
_MANY = (_M, _IV, _F, _V, _M, _M, _IV, _M, _IV, _M, _I, _F, _F, _F, _I, _IV)
#: entry point -> the argument types it is compiled for (``circuit_code.entry``), the same for
#: every circuit
SIGNATURES = {
    "integrate": (RHS, STEP, DERIVED) + _RUN + (types.boolean,),
    "integrate_stiff": (RHS, STEP, JAC, RODAS, DERIVED) + _RUN + (_I,),
    "batch": (RHS, STEP, JAC, RODAS, DERIVED) + _MANY + (_I, _I, _I, _I, _V, _V, _F, _F, _F, _I, _I, _M),
    "basin_batch": (RHS, STEP, JAC, RODAS, DERIVED, _M, _IV, _F) + _MANY[2:] + (_I, _M, _IV, _M, _V, _F, _I, _I, _M),
    # the parts the tests check as a library's: the field with the inputs, one Rosenbrock step,
    # one Rodas4 step on arrays (what the generated one must equal)
    "field": (RHS, _I, _F, _V, _M, _M, _IV, _V, _V, _V),
    "_rstep": (RHS, JAC, RODAS, _I, _I, _F, _V, _F, _V, _V, _M, _M, _IV, _V, _V, types.Tuple((_M, _M, _IV, _M, _M)))
    + (_V, _V, _V, _M),
    "_rodas_step": (RHS, JAC, _I, _F, _V, _F, _V, _V, _M, _M, _IV, _V, _V, _M, _M, _IV, _M, _V, _V, _V, _M),
    # what an auto run is given for a circuit's jac and rodas before they are compiled
    "standin_jac": tuple(JAC.signature.args),
    "standin_rodas": tuple(RODAS.signature.args),
}


@uncounted
def standin_jac(code, t, y, u, kk, out):
    """The stand-in for a circuit's ``jac`` (``AUTO_STANDIN``): never called by the run it is
    given to; NaN should it be."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = np.nan


@uncounted
def standin_rodas(code, h, y, f0, T, J, U, kk, ynew, fnew, err, C):
    """The stand-in for a circuit's ``rodas`` (``AUTO_STANDIN``): never called by the run it is
    given to; a refused step should it be."""
    return False


@uncounted
def inputs_at(t, ut, uv, un, u):
    """Piecewise-linear inputs at time t: row i of ut/uv holds un[i] (time, value) points,
    held constant outside them."""
    for i in range(u.shape[0]):
        u[i] = _input_value(t, ut, uv, un, i)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _input_value(t, ut, uv, un, i):
    """Input i at time t (``inputs_at``)."""
    n = un[i]
    if t <= ut[i, 0]:
        return uv[i, 0]
    if t >= ut[i, n - 1]:
        return uv[i, n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ut[i, mid] <= t:
            lo = mid
        else:
            hi = mid
    w = (t - ut[i, lo]) / (ut[i, hi] - ut[i, lo])
    return uv[i, lo] + w * (uv[i, hi] - uv[i, lo])


@uncounted
def _stage_inputs(t, h, ut, uv, un, U):
    """The inputs at the times of a Dormand-Prince step's stages 2-7 into U[1:7], row s at
    t + c_s h (the 7th at t + h), for the generated ``dp_step``: the values ``field`` gives."""
    for s in range(1, 7):
        ts = t + _C[s] * h if s < 6 else t + h
        for i in range(un.shape[0]):
            U[s, i] = _input_value(ts, ut, uv, un, i)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def field(rhs, code, t, y, ut, uv, un, u, kk, out):
    """The circuit's right-hand side ``rhs`` on branch combination ``code`` with the inputs at t
    (inlined: a call that passes eight arrays costs more than a small circuit's field)."""
    if un.shape[0] > 0:
        inputs_at(t, ut, uv, un, u)
    rhs(code, t, y, u, kk, out)


@uncounted
def dense(y, h, K, theta, i):
    """Component i of the interpolant at theta in [0, 1] of the step (y, h, stages K)."""
    s = 0.0
    for j in range(7):
        p = _P[j]
        s += K[j, i] * theta * (p[0] + theta * (p[1] + theta * (p[2] + theta * p[3])))
    return y[i] + h * s


@uncounted
def dense_slope(K, theta, i):
    """Time derivative of component i of the interpolant at theta."""
    s = 0.0
    for j in range(7):
        p = _P[j]
        s += K[j, i] * (p[0] + theta * (2 * p[1] + theta * (3 * p[2] + theta * 4 * p[3])))
    return s


@uncounted
def _root(kind, y, h, K, i, level, a, b, ga, gb):
    """theta in [a, b] where the interpolant's component i equals ``level`` (kind 0) or where
    its slope vanishes (kind 1); ga, gb are the function's values at a and b (opposite signs
    or ga == 0). Illinois false position, to 1e-15 in theta."""
    if ga == 0.0:
        return a
    side = 0
    for _ in range(200):
        if b - a <= 1e-15:
            break
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        gc = dense(y, h, K, c, i) - level if kind == 0 else dense_slope(K, c, i)
        if gc == 0.0:
            return c
        if (gc > 0) == (gb > 0):
            b, gb = c, gc
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a, ga = c, gc
            if side == -1:
                gb *= 0.5
            side = -1
    return b


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _quartic(g0, a1, a2, a3, a4, s):
    """g0 + a1 s + a2 s^2 + a3 s^3 + a4 s^4 (Horner)."""
    return g0 + s * (a1 + s * (a2 + s * (a3 + s * a4)))


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _quartic_slope(a1, a2, a3, a4, s):
    """d/ds of ``_quartic``."""
    return a1 + s * (2.0 * a2 + s * (3.0 * a3 + s * 4.0 * a4))


@uncounted
def _quartic_root(kind, g0, a1, a2, a3, a4, a, b, ga, gb):
    """s in [a, b] where ``_quartic`` (kind 0) or its slope (kind 1) vanishes; ga, gb: the
    function's values at a and b (opposite signs, or one of them zero). Illinois false
    position, to 1e-15 in s, as ``_root``."""
    if ga == 0.0:
        return a
    if gb == 0.0:
        return b
    side = 0
    for _ in range(200):
        if b - a <= 1e-15:
            break
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        gc = _quartic(g0, a1, a2, a3, a4, c) if kind == 0 else _quartic_slope(a1, a2, a3, a4, c)
        if gc == 0.0:
            return c
        if (gc > 0) == (gb > 0):
            b, gb = c, gc
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a, ga = c, gc
            if side == -1:
                gb *= 0.5
            side = -1
    return b


@uncounted
def _graze(g0, a1, a2, a3, a4, up):
    """The first grazing crossing of a step: s in (0, 1) where the step's interpolant of
    g = y[k] - x_open, g0 + a1 s + ... + a4 s^4 (mm), first reaches zero upward (``up``: a
    closed valve) or downward (an open one) at one of its extrema inside the step, coming from
    a point strictly on the branch's own side; 2.0 when no extremum inside the step reaches
    zero. A crossing whose end values differ in sign without such an extremum is the ordinary
    event (``_root``). Cheap away from x_open: when |g0| exceeds |a1| + ... + |a4|, the
    polynomial cannot reach zero in [0, 1] and nothing else is evaluated."""
    if abs(g0) > abs(a1) + abs(a2) + abs(a3) + abs(a4):
        return 2.0
    sg = 1.0 if up else -1.0  # sg * g < 0: the branch's own side; >= 0: crossed
    # the extrema are the roots of g'; g' is monotone between the roots of g'' = 2 a2 + 6 a3 s
    # + 12 a4 s^2, so each piece holds at most one
    qa, qb, qc = 12.0 * a4, 6.0 * a3, 2.0 * a2
    r1, r2 = 2.0, 2.0
    if qa == 0.0:
        if qb != 0.0:
            r1 = -qc / qb
    else:
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            q = -0.5 * (qb + math.copysign(math.sqrt(disc), qb))
            r1 = q / qa
            r2 = qc / q if q != 0.0 else r1
    if r1 > r2:
        r1, r2 = r2, r1
    ok = sg * g0 < 0.0
    last, g_last = 0.0, g0
    lo = 0.0
    for piece in range(3):
        hi = r1 if piece == 0 else (r2 if piece == 1 else 1.0)
        hi = min(hi, 1.0)
        if not hi > lo:
            continue
        d_lo = _quartic_slope(a1, a2, a3, a4, lo)
        d_hi = _quartic_slope(a1, a2, a3, a4, hi)
        if d_lo * d_hi < 0.0:
            se = _quartic_root(1, g0, a1, a2, a3, a4, lo, hi, d_lo, d_hi)
            if 0.0 < se < 1.0:
                ge = _quartic(g0, a1, a2, a3, a4, se)
                if sg * ge < 0.0:
                    ok = True
                    last, g_last = se, ge
                elif ok:
                    return _quartic_root(0, g0, a1, a2, a3, a4, last, se, g_last, ge)
        lo = hi
    return 2.0


@uncounted
def _step_to(rhs, code, t, y, h, k0, ut, uv, un, u, kk, out, K, ytmp):
    """One Dormand-Prince step of length h from (t, y) whose first stage is k0, into ``out``:
    used to land on an event, and for a turning point's state, with the method's own order
    instead of the interpolant's. K (6 x states) and ytmp: its stages and stage state (scratch)."""
    for i in range(y.shape[0]):
        K[0, i] = k0[i]
    _dp_solution(rhs, code, t, y, h, K, ytmp, out, ut, uv, un, u, kk)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dp_solution(rhs, code, t, y, h, K, ytmp, ynew, ut, uv, un, u, kk):
    """A Dormand-Prince step's stages 2-6 into K (K[0] given) and its 5th-order solution into
    ynew: the one stage loop of the integrator and of the landing step."""
    n = y.shape[0]
    for s in range(1, 6):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += _A[s, j] * K[j, i]
            ytmp[i] = y[i] + h * acc
        field(rhs, code, t + _C[s] * h, ytmp, ut, uv, un, u, kk, K[s])
    for i in range(n):
        acc = 0.0
        for j in range(6):
            acc += _B[j] * K[j, i]
        ynew[i] = y[i] + h * acc


@uncounted
def _norm(e, y, ynew, rtol, atol):
    s = 0.0
    for i in range(e.shape[0]):
        sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        s += (e[i] / sc) ** 2
    return math.sqrt(s / e.shape[0])


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _grow(T, Y, count):
    """Twice the room for output points (the first ``count`` kept)."""
    T2 = np.empty(2 * T.shape[0])
    Y2 = np.empty((2 * T.shape[0], Y.shape[1]))
    T2[:count] = T[:count]
    Y2[:count] = Y[:count]
    return T2, Y2


# -- what both integrators do around a step (inlined into each) -------------------------------
@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _before_step(control, stats, max_steps, stops, istop, t, t_end, h, max_step):
    """The checks before a step: the stop flag, the step budget, the next input corner (the
    step is cut to land on it) and a step too small. Returns (status, istop, t_stop, h)."""
    if control[0] != 0:
        return ABORTED, istop, t_end, h
    if stats[S_STEPS] + stats[S_REJECTED] >= max_steps:
        return TOO_MANY_STEPS, istop, t_end, h
    while istop < stops.shape[0] and stops[istop] <= t:
        istop += 1
    t_stop = stops[istop] if istop < stops.shape[0] else t_end
    h = min(h, max_step)
    if t + h >= t_stop - 1e-12 * max(1.0, abs(t_stop)):
        h = t_stop - t
    if h <= 1e-14 * max(1.0, abs(t)):
        return STEP_TOO_SMALL, istop, t_stop, h
    return OK, istop, t_stop, h


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _first_crossing(rosenbrock, y, ynew, h, K, code, sw_idx, sw_xo):
    """(theta, valve) of the earliest x_open crossing in the accepted step from y to ynew, if
    any (theta 2.0 and valve -1 when none): grazing (in and out inside the step) or across the
    step's ends, in the direction each valve's branch allows. The step's interpolant: the
    Dormand-Prince stages K (``rosenbrock`` False) or a Rosenbrock extension's coefficients."""
    theta_e = 2.0
    j_e = -1
    for j in range(sw_idx.shape[0]):
        ks = sw_idx[j]
        g0 = y[ks] - sw_xo[j]
        g1 = ynew[ks] - sw_xo[j]
        closed = (code >> j) & 1 == 0
        if closed:
            cross = (g0 < 0.0 and g1 >= 0.0) or (g0 == 0.0 and g1 > 0.0)
        else:
            cross = (g0 > 0.0 and g1 <= 0.0) or (g0 == 0.0 and g1 < 0.0)
        if rosenbrock:  # the extension is a polynomial of degree 3 at most in theta
            th = _graze(g0, K[0, ks], K[1, ks], K[2, ks], 0.0, closed)
            if th > 1.0 and cross:
                th = _poly_root(0, y, K, ks, sw_xo[j], 0.0, 1.0, g0, g1)
        else:  # the interpolant's x component minus x_open as a quartic in theta
            a1 = a2 = a3 = a4 = 0.0
            for q in range(7):
                kq = K[q, ks]
                a1 += kq * _P[q, 0]
                a2 += kq * _P[q, 1]
                a3 += kq * _P[q, 2]
                a4 += kq * _P[q, 3]
            th = _graze(g0, h * a1, h * a2, h * a3, h * a4, closed)
            if th > 1.0 and cross:
                th = _root(0, y, h, K, ks, sw_xo[j], 0.0, 1.0, g0, g1)
        if th <= 1.0 and th < theta_e:
            theta_e = th
            j_e = j
    return theta_e, j_e


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _turning_points(rosenbrock, y, h, K, n_turning, th_end, at_event, tp_theta):
    """The turning points of the first ``n_turning`` states inside [0, th_end] of the step, on
    its interpolant (as in ``_first_crossing``), into ``tp_theta`` in time order; returns how
    many. ``at_event``: th_end is an event's theta (else the step's end, 1)."""
    ntp = 0
    for i in range(n_turning):
        if rosenbrock:
            s0 = _poly_slope(K, 0.0, i)
            s1 = _poly_slope(K, th_end, i)
        else:
            s0 = K[0, i]
            s1 = dense_slope(K, th_end, i) if at_event else K[6, i]
        if s0 * s1 < 0.0:
            if rosenbrock:
                tp_theta[ntp] = _poly_root(1, y, K, i, 0.0, 0.0, th_end, s0, s1)
            else:
                tp_theta[ntp] = _root(1, y, h, K, i, 0.0, 0.0, th_end, s0, s1)
            ntp += 1
    for a in range(ntp):  # insertion sort: a handful at most
        b = a
        while b > 0 and tp_theta[b - 1] > tp_theta[b]:
            tp_theta[b - 1], tp_theta[b] = tp_theta[b], tp_theta[b - 1]
            b -= 1
    return ntp


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _put(T, Y, count, t, y):
    """Output point (t, y) after the first ``count``, in room made beforehand (the steps'
    loops make none: ``ROOM``); the new count."""
    T[count] = t
    for i in range(y.shape[0]):  # loops, not slices, in the steps' path: a slice is a view and a broadcast
        Y[count, i] = y[i]
    return count + 1


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _no_room(T, count, n_turning):
    """Whether the output arrays after ``count`` points may not hold what one more step adds:
    a turning point of each of the first ``n_turning`` states and the step's end or event."""
    return count + n_turning + 1 > T.shape[0]


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _land(t, theta_e, h, ye, y, code, j_e, sw_idx, sw_xo, zeno, stats, T, Y, count):
    """After the landing step on valve j_e's crossing (its state ``ye``): put the dome on x_open
    exactly, move (t, y) there, switch the valve's branch, count the event (and a run of
    events too short to be steps: ``zeno``) and add the output point (``_put``). Returns (t,
    code, zeno, count)."""
    ye[sw_idx[j_e]] = sw_xo[j_e]
    short = theta_e * h < 1e-12 * max(1.0, abs(t))
    zeno = zeno + 1 if short else 0
    t = t + theta_e * h
    for i in range(y.shape[0]):  # loops, not slices: a slice assignment may copy (an array made)
        y[i] = ye[i]
    code ^= 1 << j_e
    stats[S_EVENTS] += 1
    return t, code, zeno, _put(T, Y, count, t, y)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _all_finite(y):
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return False
    return True


# -- Dormand-Prince 5(4) -----------------------------------------------------------------------
@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _initial_step(rhs, code, y, K, ytmp, t_end, max_step, ut, uv, un, u, kk, rtol, atol):
    """Hairer's initial step (Sec. II.4) from (0, y) with K[0] = f(0, y); K[1] is overwritten
    by the one field evaluation it takes."""
    n = y.shape[0]
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol + abs(y[i]) * rtol
        d0 += (y[i] / sc) ** 2
        d1 += (K[0, i] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end)
    for i in range(n):
        ytmp[i] = y[i] + h0 * K[0, i]
    field(rhs, code, h0, ytmp, ut, uv, un, u, kk, K[1])
    d2 = 0.0
    for i in range(n):
        sc = atol + abs(y[i]) * rtol
        d2 += ((K[1, i] - K[0, i]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.2
    return min(100 * h0, h1, max_step, t_end)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _stiff_test(K, ynew, ytmp, h, t, t_end, stiff_hits, nonstiff, need, by_steps):
    """Hairer's stiffness test on an accepted Dormand-Prince step (ytmp: its last stage's
    state): h |lambda| > 3.25 on ``need`` steps without 6 non-stiff ones between. With
    ``by_steps`` (the step-count rule of ``detect_stiff``) also the rest of the run would take
    more than ``STIFF_STEPS`` steps at the stability limit h |lambda| ~ 3.3. Returns (held,
    stiff_hits, nonstiff, |lambda| estimate in 1/s, 0 when none)."""
    num = 0.0
    den = 0.0
    for i in range(ynew.shape[0]):
        num += (K[6, i] - K[5, i]) ** 2
        den += (ynew[i] - ytmp[i]) ** 2
    rho = math.sqrt(num / den) if den > 0.0 else 0.0
    if h * rho > 3.25:
        stiff_hits += 1
        held = stiff_hits >= need and (not by_steps or (t_end - t) * rho / 3.3 > STIFF_STEPS)
        return held, stiff_hits, 0, rho
    nonstiff += 1
    return False, 0 if nonstiff == 6 else stiff_hits, nonstiff, rho


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dp_stages(step, code, t, y, h, K, U, ytmp, ynew, ut, uv, un, kk, rtol, atol):
    """One Dormand-Prince step's stages into K (K[0] given), its 5th-order solution into ynew,
    f(t + h, ynew) into K[6]; returns the scaled error norm. The circuit's generated ``step``
    does it on scalars (the same sums as ``_dp_solution`` and ``_norm``, in the same order);
    the inputs at the stages' times come first into U."""
    if un.shape[0] > 0:
        _stage_inputs(t, h, ut, uv, un, U)
    return step(code, h, y, K, U, kk, ynew, ytmp, rtol, atol)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def dp_scratch(n, ni):
    """The scratch of ``_dp_steps`` for n states and ni inputs: ytmp, ynew, the turning points'
    thetas, the inputs at the stages' times, a turning point's or landing step's stages and
    stage state (``_step_to``)."""
    return (np.empty(n), np.empty(n), np.empty(n), np.empty((7, ni)), np.empty((6, n)), np.empty(n))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def ros_scratch(n, ni):
    """The scratch of ``_ros_steps`` for n states and ni inputs: (work, scratch, own, v)."""
    J, W, piv = np.empty((n, n)), np.empty((n, n)), np.empty(n, np.int64)
    U = np.empty((7, ni))  # the inputs at a Rodas4 step's stages' times
    # the step's scratch (J, W, piv, the stages, U), a landing step's, and the turning points'
    # true steps' (work_e, their state, f, error, extension, df/dt, their thetas)
    work, work_e = (J, W, piv, np.empty((8, n)), U), (J, W, piv, np.empty((8, n)), U)
    scratch = (work_e, np.empty(n), np.empty(n), np.empty(n), np.empty((3, n)), np.empty(n), np.empty(n))
    # the step's extension, f at its end, its solution, error and a vector; the probe's stages and inputs
    own = (
        np.empty((3, n)),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty((7, n)),
        np.empty((7, ni)),
    )
    v = np.ones(n)  # the power iteration's vector for |lambda|max of J, carried from step to step
    return work, scratch, own, v


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _dp_segment(
    rhs,
    step,
    kk,
    y,
    K,
    t,
    code,
    h,
    facold,
    zeno,
    t_end,
    stops,
    ut,
    uv,
    un,
    u,
    sw_idx,
    sw_xo,
    n_turning,
    rtol,
    atol,
    max_step,
    max_steps,
    control,
    stats,
    T,
    Y,
    count,
    need,
    by_steps,
):
    """Dormand-Prince from (t, y) on branch code ``code`` (K[0] = f(t, y), h the step to try,
    facold the PI control's memory) to ``t_end``, the output points appended to T, Y after
    ``count`` and the counts added to ``stats``. ``need`` > 0: the segment ends with status
    STIFF after the accepted step on which ``_stiff_test`` (``need`` hits; ``by_steps``: its
    step-count rule) says the step is held by stability, at that step's end, K[0] = f(t, y)
    there. Returns (status, t, code, h, facold, zeno, T, Y, count, |lambda| of the last test).
    The steps are ``_dp_steps``'s; here their scratch is made and the output arrays grown
    whenever it stops for room."""
    scratch = dp_scratch(y.shape[0], un.shape[0])
    run = (t_end, stops, ut, uv, un, u, sw_idx, sw_xo, n_turning)
    step_control = (rtol, atol, max_step, max_steps, control)
    # stiff_hits, nonstiff, rho, rejected. Typed, not literals, as zeno and count: a literal
    # argument is a type of its own, and the loop would compile once for it and once more for
    # the int64 it comes back as (4 versions instead of 2, about 20 s of a cold compile)
    memory = (np.int64(0), np.int64(0), 0.0, np.bool_(False))
    zeno, count = np.int64(zeno), np.int64(count)
    while True:
        status, t, code, h, facold, zeno, count, memory = _dp_steps(
            rhs,
            step,
            kk,
            y,
            K,
            t,
            code,
            h,
            facold,
            zeno,
            run,
            step_control,
            stats,
            T,
            Y,
            count,
            need,
            by_steps,
            scratch,
            memory,
        )
        if status != ROOM:
            return status, t, code, h, facold, zeno, T, Y, count, memory[2]
        T, Y = _grow(T, Y, count)


@uncounted
def _dp_steps(
    rhs,
    step,
    kk,
    y,
    K,
    t,
    code,
    h,
    facold,
    zeno,
    run,
    step_control,
    stats,
    T,
    Y,
    count,
    need,
    by_steps,
    scratch,
    memory,
):
    """The steps of ``_dp_segment`` (its arguments; ``run``: t_end, stops, the inputs, the
    switches and n_turning, ``step_control`` as ``_ros_segment``'s), until the segment ends or
    the output arrays have no room for one more step: status ROOM, the state to go on from in
    the results and ``memory`` (the stiffness test's counts, its last |lambda|, whether the
    last try was rejected). Returns (status, t, code, h, facold, zeno, count, memory)."""
    t_end, stops, ut, uv, un, u, sw_idx, sw_xo, n_turning = run
    rtol, atol, max_step, max_steps, control = step_control
    ytmp, ynew, tp_theta, U, Ks, ys = scratch
    stiff_hits, nonstiff, rho, rejected = memory
    n = y.shape[0]
    status = OK
    istop = 0
    while t < t_end:
        if _no_room(T, count, n_turning):
            status = ROOM
            break
        status, istop, t_stop, h = _before_step(control, stats, max_steps, stops, istop, t, t_end, h, max_step)
        if status != OK:
            break
        en = _dp_stages(step, code, t, y, h, K, U, ytmp, ynew, ut, uv, un, kk, rtol, atol)
        stats[S_NFEV] += 6
        if not math.isfinite(en):
            stats[S_REJECTED] += 1
            h *= 0.2
            rejected = True
            continue
        # Hairer's stabilised (PI) step control of DOPRI5 (beta = 0.04): in the valve's closed
        # phase the step sits at the stability limit, where a plain controller rejects often
        fac11 = en ** (0.2 - 0.75 * PI_BETA)
        if en > 1.0:
            stats[S_REJECTED] += 1
            h /= min(5.0, fac11 / 0.9)
            rejected = True
            continue
        stats[S_STEPS] += 1
        held = False
        if need > 0:
            held, stiff_hits, nonstiff, rho = _stiff_test(
                K, ynew, ytmp, h, t, t_end, stiff_hits, nonstiff, need, by_steps
            )
            if held and by_steps:  # the step-count rule: the run restarts, this step is not kept
                status = STIFF
                break
        theta_e, j_e = _first_crossing(False, y, ynew, h, K, code, sw_idx, sw_xo)
        th_end = theta_e if j_e >= 0 else 1.0
        ntp = _turning_points(False, y, h, K, n_turning, th_end, j_e >= 0, tp_theta)
        for a in range(ntp):
            th = tp_theta[a]
            if 0.0 < th < th_end:  # the time from the interpolant, the state from a true step
                _step_to(rhs, code, t, y, th * h, K[0], ut, uv, un, u, kk, ytmp, Ks, ys)
                stats[S_NFEV] += 5
                count = _put(T, Y, count, t + th * h, ytmp)
                stats[S_TURNING] += 1
        if j_e >= 0:
            # land on the crossing with a step of the method itself (5th order; the
            # interpolant is 4th): the state there is where the other branch starts
            _step_to(rhs, code, t, y, theta_e * h, K[0], ut, uv, un, u, kk, ytmp, Ks, ys)
            stats[S_NFEV] += 5
            t, code, zeno, count = _land(t, theta_e, h, ytmp, y, code, j_e, sw_idx, sw_xo, zeno, stats, T, Y, count)
            if zeno > MAX_ZENO:
                status = CHATTER
                break
            field(rhs, code, t, y, ut, uv, un, u, kk, K[0])
            stats[S_NFEV] += 1
        else:
            t = t + h if t + h < t_stop else t_stop
            for i in range(n):  # loops, not slices (as in ``_put``)
                y[i] = ynew[i]
                K[0, i] = K[6, i]
            count = _put(T, Y, count, t, y)
            zeno = 0
        if not _all_finite(y):
            status = NON_FINITE
            break
        fac = fac11 / facold**PI_BETA
        facold = max(en, 1e-4)
        h_new = h / max(0.1, min(5.0, fac / 0.9))
        h = min(h_new, h) if rejected else h_new  # no growth right after a rejection
        rejected = False
        if held and t < t_end:
            status = STIFF
            break
    return status, t, code, h, facold, zeno, count, (stiff_hits, nonstiff, rho, rejected)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def integrate(
    rhs,
    step,
    derived,
    y0,
    code0,
    t_end,
    stops,
    ut,
    uv,
    un,
    k,
    sw_idx,
    sw_xo,
    n_turning,
    rtol,
    atol,
    max_step,
    max_steps,
    control,
    detect_stiff,
):
    """Integrate the circuit of field ``rhs``, Dormand-Prince step ``step`` and constants
    ``derived`` from t = 0 to ``t_end`` (s) by Dormand-Prince 5(4).

    y0: start; code0: branch combination (bit j set: valve j open); stops: sorted input
    corners in (0, t_end); ut/uv/un: the inputs' PWL points; k: the constants; sw_idx/sw_xo:
    each valve's state index and x_open (mm); the first ``n_turning`` states get their
    turning points on the interpolant added as output points; control[0] != 0 aborts (set by
    another thread); with ``detect_stiff`` the run stops with status STIFF when
    ``_stiff_test`` says the step is held by stability for the rest of the run (the
    step-count rule: more than ``STIFF_STEPS`` steps to go; ``integrate_stiff``'s scheme
    ``AUTO`` chooses by cost instead, without a restart).
    Returns (t, y, stats [the ``STAT_FIELDS`` slots: nfev, accepted, rejected, events, turning
    points, Rosenbrock steps, switches], status, t reached).
    """
    n = y0.shape[0]
    kk = derived(k)  # the constant subexpressions of the laws, once per run
    stats = np.zeros(N_STATS, np.int64)
    T, Y = np.empty(4096), np.empty((4096, n))
    y = y0.copy()
    u = np.empty(un.shape[0])
    K = np.empty((7, n))
    T[0] = 0.0
    Y[0, :] = y
    field(rhs, code0, 0.0, y, ut, uv, un, u, kk, K[0])
    h = _initial_step(rhs, code0, y, K, np.empty(n), t_end, max_step, ut, uv, un, u, kk, rtol, atol)
    stats[S_NFEV] += 2
    status, t, code, h, facold, zeno, T, Y, count, rho = _dp_segment(
        rhs,
        step,
        kk,
        y,
        K,
        0.0,
        code0,
        h,
        1e-4,
        0,
        t_end,
        stops,
        ut,
        uv,
        un,
        u,
        sw_idx,
        sw_xo,
        n_turning,
        rtol,
        atol,
        max_step,
        max_steps,
        control,
        stats,
        T,
        Y,
        1,
        15 if detect_stiff else 0,
        True,
    )
    return T[:count].copy(), Y[:count].copy(), stats, status, t


# -- the stiff method: Rosenbrock 2(3) of Shampine and Reichelt (MATLAB's ode23s) -------------
_D = 1.0 / (2.0 + math.sqrt(2.0))
_E32 = 6.0 + math.sqrt(2.0)


@uncounted
def _lu(W, piv):
    """In-place LU factorisation with partial pivoting; False when singular. The row swap of
    column c exchanges columns c.. only, the multipliers of the earlier columns staying where
    they were computed (LINPACK's ``dgefa``): ``_lusolve`` applies each swap just before its
    column's elimination, which needs them there (a whole-row swap, as LAPACK's, would need all
    swaps applied first: with that swap and this solve, a step whose LU swapped rows after the
    first column solved a wrong system)."""
    n = W.shape[0]
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(W[r, c]) > abs(W[p, c]):
                p = r
        piv[c] = p
        if W[p, c] == 0.0:
            return False
        if p != c:
            for j in range(c, n):
                W[c, j], W[p, j] = W[p, j], W[c, j]
        for r in range(c + 1, n):
            W[r, c] /= W[c, c]
            for j in range(c + 1, n):
                W[r, j] -= W[r, c] * W[c, j]
    return True


@uncounted
def _lusolve(W, piv, b):
    """Solve W x = b in place with the factors of ``_lu``."""
    n = W.shape[0]
    for c in range(n):
        p = piv[c]
        if p != c:
            b[c], b[p] = b[p], b[c]
        for r in range(c + 1, n):
            b[r] -= W[r, c] * b[c]
    for c in range(n - 1, -1, -1):
        for j in range(c + 1, n):
            b[c] -= W[c, j] * b[j]
        b[c] /= W[c, c]


@uncounted
def _ros_step(rhs, jac, code, t, y, h, f0, T, ut, uv, un, u, kk, J, W, piv, S, ynew, fnew, err, C):
    """One Rosenbrock 2(3) step of length h from (t, y), f0 = f(t, y), T = df/dt there: the
    2nd-order solution in ``ynew``, f(t + h, ynew) in ``fnew``, the error estimate in ``err``,
    the continuous extension's coefficients in ``C`` (see ``_poly_dense``); S: scratch rows.
    Returns False when I - h d J is singular."""
    n = y.shape[0]
    k1, k2, f1 = S[0], S[1], S[2]
    if un.shape[0] > 0:  # the Jacobian at t itself, not at the inputs an earlier stage left
        inputs_at(t, ut, uv, un, u)
    jac(code, t, y, u, kk, J)
    for i in range(n):
        for j in range(n):
            W[i, j] = (1.0 if i == j else 0.0) - h * _D * J[i, j]
    if not _lu(W, piv):
        return False
    for i in range(n):
        k1[i] = f0[i] + h * _D * T[i]
    _lusolve(W, piv, k1)
    for i in range(n):
        ynew[i] = y[i] + 0.5 * h * k1[i]
    field(rhs, code, t + 0.5 * h, ynew, ut, uv, un, u, kk, f1)
    for i in range(n):
        k2[i] = f1[i] - k1[i]
    _lusolve(W, piv, k2)
    for i in range(n):
        k2[i] += k1[i]
        ynew[i] = y[i] + h * k2[i]
    field(rhs, code, t + h, ynew, ut, uv, un, u, kk, fnew)
    for i in range(n):
        err[i] = fnew[i] - _E32 * (k2[i] - f1[i]) - 2.0 * (k1[i] - f0[i]) + h * _D * T[i]
    _lusolve(W, piv, err)  # err holds k3 now
    for i in range(n):
        err[i] = h / 6.0 * (k1[i] - 2.0 * k2[i] + err[i])
        # y + h (s (1 - s) k1 + s (s - 2d) k2) / (1 - 2d), a quadratic in s
        C[0, i] = h * (k1[i] - 2.0 * _D * k2[i]) / (1.0 - 2.0 * _D)
        C[1, i] = h * (k2[i] - k1[i]) / (1.0 - 2.0 * _D)
        C[2, i] = 0.0
    return True


# -- Rodas4 (Hairer and Wanner, Solving ODEs II, Sec. VI.4; the coefficients of their RODAS
# code, in its transformed variables): 6 stages, order 4 with an embedded order 3, stiffly
# accurate and L-stable, continuous extension of order 3
_RG = 0.25
_RC = np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0])
_RD = np.array([0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0])
_RA = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1.544, 0.0, 0.0, 0.0, 0.0],
        [0.9466785280815826, 0.2557011698983284, 0.0, 0.0, 0.0],
        [3.314825187068521, 2.896124015972201, 0.9986419139977817, 0.0, 0.0],
        [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 0.0],
        [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0],
    ]
)
_RCC = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [-5.6688, 0.0, 0.0, 0.0, 0.0],
        [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0],
        [-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0],
        [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160, 0.0],
        [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054],
    ]
)
_RH = np.array(
    [
        [10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823, 1.025137723295662],
        [-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386, -6.594389125716872],
    ]
)
#: the coefficients the generated Rodas4 step is written from (``codegen._rodas_step``): gamma,
#: d, the stages' a and C, the continuous extension's H (the stages' times c stay here: ``_rodas_inputs``)
RODAS_TABLEAU = (_RG, _RD, _RA, _RCC, _RH)
#: the most states a circuit's Rodas4 step is generated for on scalars (``codegen._rodas_step``);
#: above it the step runs on arrays (``_rodas_step``). The limit was set when each structure's
#: step carried its written-out LU (8.9 CPU s for 7 states, 13.5 for 9: structure_compile_large.md);
#: the LU and solve are now a module per state count, compiled once by the precompile
#: (``scalar_lu``), and the step alone compiles in 0.5-1.0 CPU s for 2-3 states, 1.2-1.6 for the
#: sequencer's 5 (structure_compile.md), paid by a new structure's stiff run or auto run that
#: reaches Rodas4; above 6 states not measured again
RODAS_SCALAR_STATES = 6


@uncounted
def _rodas_inputs(t, h, ut, uv, un, U):
    """The inputs at the times of a Rodas4 step's stages 2-6 into U[1:6], row s at t + c_s h,
    and at its end t + h into U[6], for the generated ``rodas``: the values ``field`` gives."""
    for s in range(1, 7):
        ts = t + _RC[s] * h if s < 6 else t + h
        for i in range(un.shape[0]):
            U[s, i] = _input_value(ts, ut, uv, un, i)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _rodas_generated(rodas, jac, code, t, y, h, f0, T, ut, uv, un, u, kk, J, U, ynew, fnew, err, C):
    """One Rodas4 step as ``_rodas_step``, by the circuit's generated ``rodas`` on scalars: the
    Jacobian at (t, y) into J (kept for the power iteration of ``_ros_segment``) and the inputs
    at the stages' times into U first."""
    if un.shape[0] > 0:
        inputs_at(t, ut, uv, un, u)
        _rodas_inputs(t, h, ut, uv, un, U)
    jac(code, t, y, u, kk, J)
    return rodas(code, h, y, f0, T, J, U, kk, ynew, fnew, err, C)


@uncounted
def _rodas_step(rhs, jac, code, t, y, h, f0, T, ut, uv, un, u, kk, J, W, piv, S, ynew, fnew, err, C):
    """One Rodas4 step of length h from (t, y), as ``_ros_step`` (the 4th-order solution in
    ``ynew``; ``err``: the last stage, the difference to the embedded 3rd-order one). Stage s
    solves (I / (h gamma) - J) k_s = f(t + c_s h, y + sum a_sj k_j) + sum C_sj k_j / h + h d_s T."""
    n = y.shape[0]
    K = S  # rows 0..5: the stages; row 6: the stage's state; row 7: its field
    yst, fst = S[6], S[7]
    if un.shape[0] > 0:
        inputs_at(t, ut, uv, un, u)
    jac(code, t, y, u, kk, J)
    fac = 1.0 / (h * _RG)
    for i in range(n):
        for j in range(n):
            W[i, j] = (fac if i == j else 0.0) - J[i, j]
    if not _lu(W, piv):
        return False
    for st in range(6):
        if st == 0:
            for i in range(n):
                fst[i] = f0[i]
        else:
            for i in range(n):
                acc = 0.0
                for j in range(st):
                    acc += _RA[st, j] * K[j, i]
                yst[i] = y[i] + acc
            field(rhs, code, t + _RC[st] * h, yst, ut, uv, un, u, kk, fst)
        for i in range(n):
            acc = 0.0
            for j in range(st):
                acc += _RCC[st, j] * K[j, i]
            K[st, i] = fst[i] + acc / h + h * _RD[st] * T[i]
        _lusolve(W, piv, K[st])
    for i in range(n):
        ynew[i] = yst[i] + K[5, i]
        err[i] = K[5, i]
    field(rhs, code, t + h, ynew, ut, uv, un, u, kk, fnew)
    for i in range(n):
        d1 = 0.0
        d2 = 0.0
        for j in range(5):
            d1 += _RH[0, j] * K[j, i]
            d2 += _RH[1, j] * K[j, i]
        # (1 - s) y + s ynew + s (1 - s) (d1 + s d2), a cubic in s
        C[0, i] = ynew[i] - y[i] + d1
        C[1, i] = d2 - d1
        C[2, i] = -d2
    return True


@uncounted
def _poly_dense(y, C, s, i):
    """Component i of a Rosenbrock step's continuous extension at s in [0, 1]:
    y + s (C0 + s (C1 + s C2))."""
    return y[i] + s * (C[0, i] + s * (C[1, i] + s * C[2, i]))


@uncounted
def _poly_slope(C, s, i):
    """d/ds of ``_poly_dense`` (the time derivative times h)."""
    return C[0, i] + s * (2.0 * C[1, i] + s * 3.0 * C[2, i])


@uncounted
def _poly_root(kind, y, C, i, level, a, b, ga, gb):
    """As ``_root``, on a Rosenbrock continuous extension."""
    if ga == 0.0:
        return a
    side = 0
    for _ in range(200):
        if b - a <= 1e-15:
            break
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        gc = _poly_dense(y, C, c, i) - level if kind == 0 else _poly_slope(C, c, i)
        if gc == 0.0:
            return c
        if (gc > 0) == (gb > 0):
            b, gb = c, gc
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a, ga = c, gc
            if side == -1:
                gb *= 0.5
            side = -1
    return b


@uncounted
def _rstep(rhs, jac, rodas, scheme, code, t, y, h, f0, T, ut, uv, un, u, kk, work, ynew, fnew, err, C):
    """The step of ``scheme``: 0 Rosenbrock 2(3), 1 Rodas4: the circuit's generated ``rodas`` on
    scalars (``_rodas_generated``), or on arrays (``_rodas_step``) above ``RODAS_SCALAR_STATES``
    states. ``work``: the scratch (J, W, piv, S, U) of ``_ros_step`` and ``_rodas_step``, U the
    inputs at the stages' times of ``_rodas_generated``."""
    J, W, piv, S, U = work
    if scheme == 0:
        return _ros_step(rhs, jac, code, t, y, h, f0, T, ut, uv, un, u, kk, J, W, piv, S, ynew, fnew, err, C)
    if y.shape[0] > RODAS_SCALAR_STATES:
        return _rodas_step(rhs, jac, code, t, y, h, f0, T, ut, uv, un, u, kk, J, W, piv, S, ynew, fnew, err, C)
    return _rodas_generated(rodas, jac, code, t, y, h, f0, T, ut, uv, un, u, kk, J, U, ynew, fnew, err, C)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def rodas4_weight(inputs):
    """A Rodas4 step's cost in field evaluations (``W_JAC`` + ``W_LU`` + 6 ``W_SOLVE`` + 6 fields,
    one more for df/dt when the circuit has ``inputs``)."""
    return W_JAC + W_LU + 6.0 * W_SOLVE + 6.0 + (1.0 if inputs else 0.0)


@uncounted
def _time_slope(rhs, code, t, y, f0, ut, uv, un, u, kk, tmp, T):
    """df/dt at (t, y) by a forward difference (only the inputs depend on t; between two of
    their corners they are linear, so the difference is exact up to rounding)."""
    n = y.shape[0]
    if un.shape[0] == 0:
        for i in range(n):
            T[i] = 0.0
        return 0
    dt = 1e-7 * max(1.0, abs(t))
    field(rhs, code, t + dt, y, ut, uv, un, u, kk, tmp)
    for i in range(n):
        T[i] = (tmp[i] - f0[i]) / dt
    return 1


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _ros_turning(
    rhs, jac, rodas, scheme, code, t, y, h, f0, ut, uv, un, u, kk, scratch, ntp, th_end, stats, T, Y, count
):
    """The turning points tp_theta[:ntp] before th_end of a Rosenbrock step appended, each state
    from a true step (``_put``); the new count."""
    work, ye, fe, erre, Ce, dfdt, tp_theta = scratch
    per_step = 2 if scheme == 0 else 6  # field evaluations a step
    for a in range(ntp):
        th = tp_theta[a]
        if 0.0 < th < th_end:  # the time from the extension, the state from a true step
            if _rstep(rhs, jac, rodas, scheme, code, t, y, th * h, f0, dfdt, ut, uv, un, u, kk, work, ye, fe, erre, Ce):
                stats[S_NFEV] += per_step
                count = _put(T, Y, count, t + th * h, ye)
                stats[S_TURNING] += 1
    return count


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _ros_segment(
    rhs,
    step,
    jac,
    rodas,
    scheme,
    kk,
    y,
    f0,
    t,
    code,
    h,
    zeno,
    t_end,
    stops,
    ut,
    uv,
    un,
    u,
    sw_idx,
    sw_xo,
    n_turning,
    step_control,
    stats,
    T,
    Y,
    count,
    check,
):
    """The Rosenbrock method ``scheme`` from (t, y) on branch code ``code`` (f0 = f(t, y), h the
    step to try) to ``t_end``, as ``_dp_segment``. With ``check`` (the ``AUTO`` scheme) the
    segment ends with status EXPLICIT after an accepted step where the rest of the run is
    predicted cheaper by Dormand-Prince (``_explicit_cheaper``), f0 = f(t, y) there. ``step_control``:
    (rtol, atol, max_step, max_steps, control) in one argument (no call of more than 30). Returns
    (status, t, code, h, zeno, T, Y, count, the explicit step predicted, s). The steps are
    ``_ros_steps``'s; here their scratch is made and the output arrays grown whenever it stops
    for room."""
    work, scratch, own, v = ros_scratch(y.shape[0], un.shape[0])
    run = (t_end, stops, ut, uv, un, u, sw_idx, sw_xo, n_turning)
    # accepted steps in this segment, the checks' gap, the next check; typed, as in ``_dp_segment``
    memory = (np.int64(0), np.int64(CHECK_FIRST), np.int64(CHECK_FIRST))
    zeno, count = np.int64(zeno), np.int64(count)
    while True:
        status, t, code, h, zeno, count, h_e, memory = _ros_steps(
            rhs,
            step,
            jac,
            rodas,
            scheme,
            kk,
            y,
            f0,
            t,
            code,
            h,
            zeno,
            run,
            step_control,
            stats,
            T,
            Y,
            count,
            check,
            work,
            scratch,
            own,
            v,
            memory,
        )
        if status != ROOM:
            return status, t, code, h, zeno, T, Y, count, h_e
        T, Y = _grow(T, Y, count)


@uncounted
def _ros_steps(
    rhs,
    step,
    jac,
    rodas,
    scheme,
    kk,
    y,
    f0,
    t,
    code,
    h,
    zeno,
    run,
    step_control,
    stats,
    T,
    Y,
    count,
    check,
    work,
    scratch,
    own,
    v,
    memory,
):
    """The steps of ``_ros_segment`` (its arguments; ``run`` as ``_dp_steps``'s), until the
    segment ends or the output arrays have no room for one more step: status ROOM, the state to
    go on from in the results and ``memory`` (accepted steps, the checks' gap, the next check).
    Returns (status, t, code, h, zeno, count, the explicit step predicted, memory)."""
    t_end, stops, ut, uv, un, u, sw_idx, sw_xo, n_turning = run
    rtol, atol, max_step, max_steps, control = step_control
    J = work[0]
    work_e, ye, fe, erre, Ce, dfdt, tp_theta = scratch
    C, fnew, ynew, err, tmp, Kp, Up = own
    since, gap, next_check = memory
    # step control: the error estimate is of order 3 (2(3)) or 4 (Rodas4) in h
    expo = 1.0 / 3.0 if scheme == 0 else 0.25
    per_step = 2 if scheme == 0 else 6
    status, istop, h_e = OK, 0, 0.0
    while t < t_end:
        if _no_room(T, count, n_turning):
            status = ROOM
            break
        status, istop, t_stop, h = _before_step(control, stats, max_steps, stops, istop, t, t_end, h, max_step)
        if status != OK:
            break
        stats[S_NFEV] += _time_slope(rhs, code, t, y, f0, ut, uv, un, u, kk, tmp, dfdt)
        if not _rstep(rhs, jac, rodas, scheme, code, t, y, h, f0, dfdt, ut, uv, un, u, kk, work, ynew, fnew, err, C):
            status = SINGULAR
            break
        stats[S_NFEV] += per_step
        en = _norm(err, y, ynew, rtol, atol)
        if not math.isfinite(en):
            stats[S_REJECTED] += 1
            h *= 0.2
            continue
        if en > 1.0:
            stats[S_REJECTED] += 1
            h *= max(0.2, 0.8 * en**-expo)
            continue
        stats[S_STEPS] += 1
        stats[S_ROS_STEPS] += 1
        since += 1
        theta_e, j_e = _first_crossing(True, y, ynew, h, C, code, sw_idx, sw_xo)
        th_end = theta_e if j_e >= 0 else 1.0
        ntp = _turning_points(True, y, h, C, n_turning, th_end, j_e >= 0, tp_theta)
        count = _ros_turning(
            rhs, jac, rodas, scheme, code, t, y, h, f0, ut, uv, un, u, kk, scratch, ntp, th_end, stats, T, Y, count
        )
        if j_e >= 0:
            # land on the crossing with a step of the method itself
            if not _rstep(
                rhs, jac, rodas, scheme, code, t, y, theta_e * h, f0, dfdt, ut, uv, un, u, kk, work_e, ye, fe, erre, Ce
            ):
                status = SINGULAR
                break
            stats[S_NFEV] += per_step
            t, code, zeno, count = _land(t, theta_e, h, ye, y, code, j_e, sw_idx, sw_xo, zeno, stats, T, Y, count)
            if zeno > MAX_ZENO:
                status = CHATTER
                break
            field(rhs, code, t, y, ut, uv, un, u, kk, f0)
            stats[S_NFEV] += 1
        else:
            t = t + h if t + h < t_stop else t_stop
            for i in range(y.shape[0]):  # loops, not slices (as in ``_put``)
                y[i] = ynew[i]
                f0[i] = fnew[i]
            count = _put(T, Y, count, t, y)
            zeno = 0
        if not _all_finite(y):
            status = NON_FINITE
            break
        h *= 5.0 if en == 0.0 else min(5.0, max(0.2, 0.8 * en**-expo))
        if check:
            rho = _power_step(J, v, tmp)  # J: the Jacobian of the step just taken
            if since >= next_check and t < t_end:
                for _ in range(3):  # a few more iterations before a decision (n^2 each)
                    rho = _power_step(J, v, tmp)
                cheaper, h_e = _explicit_cheaper(
                    step, code, t, y, h, f0, Kp, Up, ynew, fnew, ut, uv, un, kk, rtol, atol, rho, t_end, stats
                )
                if cheaper:
                    status = EXPLICIT
                    break
                gap = min(2 * gap, CHECK_GAP_MAX)
                next_check = since + gap
    return status, t, code, h, zeno, count, h_e, (since, gap, next_check)


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _power_step(J, v, tmp):
    """One power iteration on J with the vector v (normalised in place): the estimate of J's
    largest |lambda| (1/s), which bounds the explicit step by stability (h |lambda| < 3.3)."""
    n = v.shape[0]
    s = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += J[i, j] * v[j]
        tmp[i] = acc
        s += acc * acc
    s = math.sqrt(s)
    if s > 0.0 and math.isfinite(s):
        for i in range(n):
            v[i] = tmp[i] / s
    else:
        for i in range(n):
            v[i] = 1.0 / math.sqrt(n)
    return s


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _explicit_cheaper(step, code, t, y, h, f0, Kp, Up, yp, fp, ut, uv, un, kk, rtol, atol, rho, t_end, stats):
    """On the Rosenbrock method at (t, y), f0 = f(t, y), its next step h: is the rest of the run
    predicted cheaper by Dormand-Prince, by the factor ``SWITCH_MARGIN``? The explicit step: the
    accuracy-limited one from a probe step of length h (its error estimate, as DOPRI5's
    controller: h en^-1/5, in [0.2 h, 10 h]), at most the stability limit 3.3 / |lambda|
    (the larger of ``rho`` and the probe's own estimate). Costs: (t_end - t) / h_e
    ``W_EXPLICIT`` against (t_end - t) / h ``rodas4_weight``. Returns (cheaper, h_e in s)."""
    for i in range(y.shape[0]):
        Kp[0, i] = f0[i]
    en = _dp_stages(step, code, t, y, h, Kp, Up, fp, yp, ut, uv, un, kk, rtol, atol)
    stats[S_NFEV] += 6
    if not math.isfinite(en):
        return False, 0.0
    # the probe's own |lambda| along its step (Hairer's estimate, as in ``_stiff_test``): the
    # power iteration lags when the dominant direction turns (at an event, a new branch's field)
    num = 0.0
    den = 0.0
    for i in range(yp.shape[0]):
        num += (Kp[6, i] - Kp[5, i]) ** 2
        den += (yp[i] - fp[i]) ** 2
    if den > 0.0:
        rho = max(rho, math.sqrt(num / den))
    h_e = 10.0 * h if en == 0.0 else h * min(10.0, max(0.2, 0.9 * en**-0.2))
    if rho > 0.0:
        h_e = min(h_e, 3.3 / rho)
    rest = t_end - t
    return rest / h_e * W_EXPLICIT * SWITCH_MARGIN < rest / h * rodas4_weight(un.shape[0] > 0), h_e


@nb.njit(cache=True, nogil=True, error_model="numpy")
def integrate_stiff(
    rhs,
    step,
    jac,
    rodas,
    derived,
    y0,
    code0,
    t_end,
    stops,
    ut,
    uv,
    un,
    k,
    sw_idx,
    sw_xo,
    n_turning,
    rtol,
    atol,
    max_step,
    max_steps,
    control,
    scheme,
):
    """``integrate`` with an L-stable Rosenbrock method, ``scheme`` 0: Rosenbrock 2(3)
    (Shampine and Reichelt, "The MATLAB ODE suite", 1997), 1: Rodas4 (Hairer and Wanner): the
    exact Jacobian ``jac``, one LU per step, the same events, corners and turning points (on
    the method's continuous extension). ``AUTO``: Dormand-Prince and Rodas4, each stretch of
    the run on the one predicted cheaper (``_auto``). Same arguments and results as
    ``integrate``; its nfev slot counts field evaluations (Jacobians are one per step)."""
    n = y0.shape[0]
    kk = derived(k)
    stats = np.zeros(N_STATS, np.int64)
    T, Y = np.empty(4096), np.empty((4096, n))
    y = y0.copy()
    u = np.empty(un.shape[0])
    T[0] = 0.0
    Y[0, :] = y
    if scheme == AUTO or scheme == AUTO_STANDIN:
        T, Y, count, status, t = _auto(
            rhs,
            step,
            jac,
            rodas,
            kk,
            y,
            code0,
            t_end,
            stops,
            ut,
            uv,
            un,
            u,
            sw_idx,
            sw_xo,
            n_turning,
            rtol,
            atol,
            max_step,
            max_steps,
            control,
            stats,
            T,
            Y,
            scheme == AUTO_STANDIN,
        )
        return T[:count].copy(), Y[:count].copy(), stats, status, t
    f0 = np.empty(n)
    field(rhs, code0, 0.0, y, ut, uv, un, u, kk, f0)
    stats[S_NFEV] += 1
    # initial step: the error of an explicit Euler step ~ h^2 |f'| / 2 (a rough, safe start)
    d1 = 0.0
    for i in range(n):
        d1 = max(d1, abs(f0[i]) / (atol + rtol * abs(y[i])))
    h = max(min(max_step, t_end, 0.01 / d1 if d1 > 0 else 1e-3), 1e-10)
    status, t, code, h, zeno, T, Y, count, h_e = _ros_segment(
        rhs,
        step,
        jac,
        rodas,
        scheme,
        kk,
        y,
        f0,
        0.0,
        code0,
        h,
        0,
        t_end,
        stops,
        ut,
        uv,
        un,
        u,
        sw_idx,
        sw_xo,
        n_turning,
        (rtol, atol, max_step, max_steps, control),
        stats,
        T,
        Y,
        1,
        False,
    )
    return T[:count].copy(), Y[:count].copy(), stats, status, t


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _rodas4_cheaper(
    rhs, jac, rodas, code, t, y, h, t_end, K, f0, ut, uv, un, u, kk, scratch, rtol, atol, w_r, wait, stats
):
    """Whether ``_auto`` switches to Rodas4 at (t, y), by a probe step (a switch counted): (that, step, wait)."""
    work, C, ynew, fnew, err, dfdt, tmp = scratch
    # held by stability: what would Rodas4's step be? A probe at the break-even length
    # times the margin (the step Rodas4 must reach to be worth it)
    rest = t_end - t
    c_e = rest / h * W_EXPLICIT
    if c_e < CHECK_FIRST * w_r:  # too little left to pay for a switch
        return False, 0.0, wait
    wait = min(2 * wait, PROBE_WAIT_MAX)  # undone below when the probe finds the gain
    h_c = min(SWITCH_MARGIN * w_r / W_EXPLICIT * h, rest)
    f0[:] = K[0]
    stats[S_NFEV] += _time_slope(rhs, code, t, y, f0, ut, uv, un, u, kk, tmp, dfdt)
    ok = _rstep(rhs, jac, rodas, STIFF_SCHEME, code, t, y, h_c, f0, dfdt, ut, uv, un, u, kk, work, ynew, fnew, err, C)
    stats[S_NFEV] += 6
    if not ok:
        return False, 0.0, wait
    en = _norm(err, y, ynew, rtol, atol)
    if not math.isfinite(en):
        return False, 0.0, wait
    h_r = 5.0 * h_c if en == 0.0 else h_c * min(5.0, max(0.2, 0.8 * en**-0.25))
    if rest / h_r * w_r * SWITCH_MARGIN >= c_e:
        return False, h_r, wait
    stats[S_SWITCHES] += 1
    return True, h_r, max(PROBE_FIRST, wait // 2)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _auto(
    rhs,
    step,
    jac,
    rodas,
    kk,
    y,
    code,
    t_end,
    stops,
    ut,
    uv,
    un,
    u,
    sw_idx,
    sw_xo,
    n_turning,
    rtol,
    atol,
    max_step,
    max_steps,
    control,
    stats,
    T,
    Y,
    standin,
):
    """The ``AUTO`` scheme from (0, y): Dormand-Prince first; where stability holds it
    (``_stiff_test``, ``wait`` steps) a probe Rodas4 step predicts Rodas4's step, and the run goes
    on by Rodas4 when the rest is predicted cheaper by ``SWITCH_MARGIN`` (``_rodas4_cheaper``);
    ``_ros_segment`` checks the other way. The margin keeps two methods of equal cost from
    flip-flopping; a probe that finds no gain doubles the wait. ``standin``: stand-in ``jac`` and
    ``rodas``, a stop with NEEDS_RODAS4 where it would probe. Returns (T, Y, count, status, t)."""
    n = y.shape[0]
    K, f0, ynew = np.empty((7, n)), np.empty(n), np.empty(n)
    J, W, piv, S, C = np.empty((n, n)), np.empty((n, n)), np.empty(n, np.int64), np.empty((8, n)), np.empty((3, n))
    work = (J, W, piv, S, np.empty((7, un.shape[0])))  # the probe step's
    scratch = (work, C, ynew, np.empty(n), np.empty(n), np.empty(n), np.empty(n))
    field(rhs, code, 0.0, y, ut, uv, un, u, kk, K[0])
    h = _initial_step(rhs, code, y, K, ynew, t_end, max_step, ut, uv, un, u, kk, rtol, atol)
    stats[S_NFEV] += 2
    t, facold, zeno, count = 0.0, 1e-4, 0, 1
    wait, w_r = PROBE_FIRST, rodas4_weight(un.shape[0] > 0)
    while True:
        status, t, code, h, facold, zeno, T, Y, count, rho = _dp_segment(
            rhs,
            step,
            kk,
            y,
            K,
            t,
            code,
            h,
            facold,
            zeno,
            t_end,
            stops,
            ut,
            uv,
            un,
            u,
            sw_idx,
            sw_xo,
            n_turning,
            rtol,
            atol,
            max_step,
            max_steps,
            control,
            stats,
            T,
            Y,
            count,
            wait,
            False,
        )
        if status != STIFF:
            return T, Y, count, status, t
        if standin:
            return T, Y, count, NEEDS_RODAS4, t
        cheaper, h_r, wait = _rodas4_cheaper(
            rhs, jac, rodas, code, t, y, h, t_end, K, f0, ut, uv, un, u, kk, scratch, rtol, atol, w_r, wait, stats
        )
        if not cheaper:
            continue
        status, t, code, h, zeno, T, Y, count, h_e = _ros_segment(
            rhs,
            step,
            jac,
            rodas,
            STIFF_SCHEME,
            kk,
            y,
            f0,
            t,
            code,
            h_r,
            zeno,
            t_end,
            stops,
            ut,
            uv,
            un,
            u,
            sw_idx,
            sw_xo,
            n_turning,
            (rtol, atol, max_step, max_steps, control),
            stats,
            T,
            Y,
            count,
            True,
        )
        if status != EXPLICIT:
            return T, Y, count, status, t
        stats[S_SWITCHES] += 1
        K[0, :] = f0
        h = h_e
        facold = 1e-4


# -- many points of one circuit structure in one call, metrics included ---------------------
#: columns of ``batch``'s result
B_STATUS, B_STEPS, B_NFEV, B_MODE, B_PERIOD, B_NCYC, B_DPMAX, B_DPMIN, B_DPFINAL, B_XFINAL, B_METHOD = range(11)
#: mode codes of ``batch`` (``analog.results.metrics`` names)
M_FAILED, M_OSCILLATION, M_REGULATION, M_OPEN, M_CLOSED, M_UNDETERMINED = 0, 1, 2, 3, 4, 5


@nb.njit(cache=True, nogil=True, error_model="numpy")
def window_metrics(T, Y, i_in, i_out, i_x, x_open, x_min_open, t_from, t_to, threshold, out):
    """The metrics of ``analog.results.metrics.compute_metrics`` for one valve over [t_from,
    t_to] (s), into ``out``: Delta p = Y[:, i_in] - Y[:, i_out] (i_out < 0: the atmosphere),
    mode, median period of the upward crossings of the mid level, cycles, Delta p max, min
    and final, final dome position. The mode by the same rule: closed when the dome never
    rises above x_open; oscillation when Delta p cycles and the dome opens twice or more (or
    stays open); undetermined when it switches with fewer cycles; else by where it rests
    (x_min_open: where the fully open state starts)."""
    lo = 0
    while lo < T.shape[0] and T[lo] < t_from:
        lo += 1
    hi = T.shape[0] - 1
    while hi >= 0 and T[hi] > t_to:
        hi -= 1
    if hi < lo:
        out[B_MODE] = M_FAILED
        return
    dmax, dmin = -np.inf, np.inf
    for j in range(lo, hi + 1):
        d = Y[j, i_in] - (Y[j, i_out] if i_out >= 0 else 0.0)
        dmax = max(dmax, d)
        dmin = min(dmin, d)
    mid = 0.5 * (dmax + dmin)
    ups = np.empty(hi - lo + 1)
    nu = 0
    prev = Y[lo, i_in] - (Y[lo, i_out] if i_out >= 0 else 0.0) - mid
    for j in range(lo + 1, hi + 1):
        cur = Y[j, i_in] - (Y[j, i_out] if i_out >= 0 else 0.0) - mid
        if prev <= 0.0 and cur > 0.0:
            ups[nu] = T[j - 1] + prev / (prev - cur) * (T[j] - T[j - 1])
            nu += 1
        prev = cur
    x_last = Y[hi, i_x]
    switches = 0
    opens = 0  # upward crossings of x_open: the valve's own cycles
    opened = Y[lo, i_x] > x_open  # the dome above x_open somewhere in the window: flow passes
    for j in range(lo + 1, hi + 1):
        a, b = Y[j - 1, i_x] - x_open, Y[j, i_x] - x_open
        if b > 0.0:
            opened = True
        if a <= 0.0 and b > 0.0:
            switches += 1
            opens += 1
        elif a > 0.0 and b <= 0.0:
            switches += 1
    out[B_DPMAX], out[B_DPMIN] = dmax, dmin
    out[B_DPFINAL] = Y[hi, i_in] - (Y[hi, i_out] if i_out >= 0 else 0.0)
    out[B_XFINAL] = x_last
    out[B_PERIOD] = np.nan
    out[B_NCYC] = 0
    if not opened:  # never open: closed, even when Delta p swings (driven by other valves)
        out[B_MODE] = M_CLOSED
    elif dmax - dmin > threshold and nu >= 2 and (opens >= 2 or switches == 0):
        out[B_MODE] = M_OSCILLATION
        out[B_PERIOD] = np.median(np.diff(ups[:nu]))
        out[B_NCYC] = nu - 1
    elif switches > 0:  # the dome switched in the window, but fewer than two cycles
        out[B_MODE] = M_UNDETERMINED
    elif x_last <= x_open:
        out[B_MODE] = M_CLOSED
    elif x_last < x_min_open:
        out[B_MODE] = M_REGULATION
    else:
        out[B_MODE] = M_OPEN


@nb.njit(cache=True, nogil=True, error_model="numpy")
def batch(
    rhs,
    step,
    jac,
    rodas,
    derived,
    Y0,
    codes,
    t_end,
    stops,
    ut,
    uv,
    un,
    K,
    sw_idx,
    SW_XO,
    n_turning,
    rtol,
    atol,
    max_step,
    max_steps,
    control,
    method,
    i_in,
    i_out,
    i_x,
    x_open,
    X_MIN_OPEN,
    t_from,
    t_to,
    threshold,
    w,
    nw,
    res,
):
    """Points w, w + nw, w + 2 nw, ... (rows of Y0, codes, K, SW_XO, X_MIN_OPEN) integrated and
    summarised into those rows of ``res`` (points x 11): worker w of nw, each run on a thread of
    its own (``batch.py``; the GIL released). ``method``: 0 auto, 1 dopri5, 2 rosenbrock23,
    3 rodas4, -1 auto on stand-ins (``AUTO_STANDIN``: a point that would probe Rodas4 ends with
    status NEEDS_RODAS4). Each row: the ``B_*`` columns (status, steps, field evaluations, mode, period, cycles,
    Delta p max/min/final, final x, method used: 1 dopri5, 2 rosenbrock23, 3 rodas4, 4 dopri5
    and rodas4, switched by cost)."""
    # strided, not a contiguous block per worker: neighbouring points of a map cost alike (a
    # low-damping row is 10-100x the others), so blocks came out up to 1.4x unequal; strided,
    # their sums differ by about 2%. Threads of Python's, not numba's ``parallel=True``, whose
    # first compile took 2.2x this one's (docs/benchmarks/cold_compile.md)
    # the metrics' arguments as one tuple: a call of more than 30 arguments is a call on a tuple
    # of them in Python's bytecode, and numba warns of a tuple that starts with a function
    metrics = (i_in, i_out, i_x, x_open, X_MIN_OPEN, t_from, t_to, threshold)
    for p in range(w, K.shape[0], nw):
        _batch_point(
            rhs,
            step,
            jac,
            rodas,
            derived,
            p,
            Y0,
            codes,
            t_end,
            stops,
            ut,
            uv,
            un,
            K,
            sw_idx,
            SW_XO,
            n_turning,
            rtol,
            atol,
            max_step,
            max_steps,
            control,
            method,
            metrics,
            res[p],
        )


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _batch_point(
    rhs,
    step,
    jac,
    rodas,
    derived,
    p,
    Y0,
    codes,
    t_end,
    stops,
    ut,
    uv,
    un,
    K,
    sw_idx,
    SW_XO,
    n_turning,
    rtol,
    atol,
    max_step,
    max_steps,
    control,
    method,
    metrics,
    row,
):
    """Point p of ``batch``: integrated with ``method`` (0, auto: ``integrate_stiff``'s scheme
    ``AUTO``), summarised into ``row`` (``metrics``: ``batch``'s arguments of ``window_metrics``)."""
    i_in, i_out, i_x, x_open, X_MIN_OPEN, t_from, t_to, threshold = metrics
    if method != 1:
        T, Y, st, status, te = integrate_stiff(
            rhs,
            step,
            jac,
            rodas,
            derived,
            Y0[p],
            codes[p],
            t_end,
            stops,
            ut,
            uv,
            un,
            K[p],
            sw_idx,
            SW_XO[p],
            n_turning,
            rtol,
            atol,
            max_step,
            max_steps,
            control,
            AUTO if method == 0 else AUTO_STANDIN if method == -1 else method - 2,
        )
        used = method
        if method <= 0:  # auto: which ran (4: both)
            used = 1 if st[S_SWITCHES] == 0 else 4
    else:
        T, Y, st, status, te = integrate(
            rhs,
            step,
            derived,
            Y0[p],
            codes[p],
            t_end,
            stops,
            ut,
            uv,
            un,
            K[p],
            sw_idx,
            SW_XO[p],
            n_turning,
            rtol,
            atol,
            max_step,
            max_steps,
            control,
            False,
        )
        used = 1
    row[B_STATUS] = status
    row[B_STEPS] = st[S_STEPS]
    row[B_NFEV] = st[S_NFEV]
    row[B_METHOD] = used
    if status == OK:
        window_metrics(T, Y, i_in, i_out, i_x, x_open[p], X_MIN_OPEN[p], t_from, t_to, threshold, row)
    else:
        row[B_MODE] = M_FAILED


# -- basins of attraction: each point run until it settles on an attractor ----------------------
#: columns of ``basin_batch``'s result; then the final state (n columns), then the state where
#: the settling section was hit (n columns)
A_STATUS, A_KIND, A_INDEX, A_SECTION, A_PERIOD, A_T, A_STEPS = range(7)
A_COLUMNS = 7
#: how a point of ``basin_batch`` ended: not settled by t_end, at a steady target, on a cycle
#: target, on a cycle of its own (two successive hits of one section within tol)
SETTLE_NONE, SETTLE_STEADY, SETTLE_CYCLE, SETTLE_NEW_CYCLE = 0, 1, 2, 3


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _within(a, b, tol):
    """True when every |a_i - b_i| <= tol_i."""
    for i in range(a.shape[0]):
        if not abs(a[i] - b[i]) <= tol[i]:
            return False
    return True


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _basin_piece(rhs, step, jac, rodas, derived, y, code, h, left, method, fixed):
    """One piece of ``_basin_point`` by ``method`` (1 dopri5, 2 rosenbrock23, 3 rodas4), ``left`` steps allowed."""
    stops, ut, uv, un, k, sw_idx, sw_xo, n_turning, rtol, atol, max_step, control = fixed
    if method >= 2:
        return integrate_stiff(
            rhs,
            step,
            jac,
            rodas,
            derived,
            y,
            code,
            h,
            stops,
            ut,
            uv,
            un,
            k,
            sw_idx,
            sw_xo,
            n_turning,
            rtol,
            atol,
            max_step,
            left,
            control,
            method - 2,
        )
    return integrate(
        rhs,
        step,
        derived,
        y,
        code,
        h,
        stops,
        ut,
        uv,
        un,
        k,
        sw_idx,
        sw_xo,
        n_turning,
        rtol,
        atol,
        max_step,
        left,
        control,
        False,
    )


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _scan_sections(T, Y, t_abs, sw_idx, sw_xo, n_turning, targets, memory, row, y):
    """The section hits of one piece's rows, read as in ``_basin_point``; True when settled (``row`` and y set)."""
    cyc_section, cyc_y, tol, threshold = targets
    hi, lo, last_y, last_t, agree = memory
    n = Y.shape[1]
    nv = sw_idx.shape[0]
    nsec = nv + 1
    m = T.shape[0]
    done = False
    for r in range(1, m):
        for i in range(n_turning):
            for s in range(nsec):
                hi[s, i] = max(hi[s, i], Y[r, i])
                lo[s, i] = min(lo[s, i], Y[r, i])
        for s in range(nsec):
            if s < nv:
                ks = sw_idx[s]
                hit = Y[r, ks] == sw_xo[s] and Y[r - 1, ks] < sw_xo[s]
            else:
                hit = n_turning > 0 and r + 1 < m and Y[r - 1, 0] < Y[r, 0] and Y[r + 1, 0] < Y[r, 0]
            if not hit:
                continue
            t_hit = t_abs + T[r]
            for c in range(cyc_y.shape[0]):
                if cyc_section[c] == s and _within(Y[r], cyc_y[c], tol):
                    row[A_KIND] = SETTLE_CYCLE
                    row[A_INDEX] = c
                    done = True
                    break
            if not done and last_t[s] == last_t[s]:
                swing = 0.0
                for i in range(n_turning):
                    swing = max(swing, hi[s, i] - lo[s, i])
                if swing > threshold and _within(Y[r], last_y[s], tol):
                    agree[s] += 1
                else:
                    agree[s] = 0
                if agree[s] >= 2:
                    row[A_KIND] = SETTLE_NEW_CYCLE
                    row[A_PERIOD] = t_hit - last_t[s]
                    done = True
            if done:
                row[A_SECTION] = s
                row[A_T] = t_hit
                row[A_COLUMNS + n : A_COLUMNS + 2 * n] = Y[r]
                y[:] = Y[r]
                return True
            last_y[s, :] = Y[r]
            last_t[s] = t_hit
            for i in range(n_turning):
                hi[s, i] = Y[r, i]
                lo[s, i] = Y[r, i]
    return False


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _end_code(y, Y, sw_idx, sw_xo):
    """The branch code a piece ended on (final state y, rows Y), as in ``_basin_point``."""
    m = Y.shape[0]
    code = 0
    for j in range(sw_idx.shape[0]):
        ks = sw_idx[j]
        if y[ks] > sw_xo[j] or (y[ks] == sw_xo[j] and m >= 2 and Y[m - 2, ks] < sw_xo[j]):
            code |= 1 << j
    return code


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _basin_point(
    rhs,
    step,
    jac,
    rodas,
    derived,
    y0,
    code0,
    chunk_s,
    t_end,
    stops,
    ut,
    uv,
    un,
    k,
    sw_idx,
    sw_xo,
    n_turning,
    rtol,
    atol,
    max_step,
    max_steps,
    control,
    method,
    steady,
    cyc_section,
    cyc_y,
    tol,
    threshold,
    row,
):
    """One point of ``basin_batch`` into ``row``. The run goes in pieces of ``chunk_s`` (s; the
    inputs must be constant: each piece starts at t = 0 again), each with the branch code its
    predecessor ended on. Sections: the upward x_open crossing of valve j (section j) and the
    maxima of state 0 (section len(sw_idx)), read off the output rows (events and turning points
    are rows of their own). At a section hit the state is compared with the cycle targets of
    that section and with the previous hit of the same section: a cycle of its own when three
    successive hits agree within ``tol`` and some pressure state swung by more than
    ``threshold`` kPa between each (two agreeing returns, not one: near an unstable cycle one
    return can agree by chance, two only from within tol / multiplier^2 of it); after each
    piece the final state is compared with the steady targets."""
    n = y0.shape[0]
    nv = sw_idx.shape[0]
    nsec = nv + 1
    y = y0.copy()
    code = code0
    t_abs = 0.0
    steps = 0
    last_y = np.full((nsec, n), np.nan)
    last_t = np.full(nsec, np.nan)
    agree = np.zeros(nsec, np.int64)
    hi = np.full((nsec, max(n_turning, 1)), -np.inf)
    lo = np.full((nsec, max(n_turning, 1)), np.inf)
    row[A_STATUS] = OK
    row[A_KIND] = SETTLE_NONE
    row[A_INDEX] = -1
    row[A_SECTION] = -1
    row[A_PERIOD] = np.nan
    fixed = (stops, ut, uv, un, k, sw_idx, sw_xo, n_turning, rtol, atol, max_step, control)
    targets = (cyc_section, cyc_y, tol, threshold)
    memory = (hi, lo, last_y, last_t, agree)  # per section: the swing since and the state of its last hit
    done = False
    while t_abs < t_end and not done:
        h = min(chunk_s, t_end - t_abs)
        if h <= 1e-12 * max(1.0, t_end):
            break
        left = max(1, max_steps - steps)
        T, Y, st, status, te = _basin_piece(rhs, step, jac, rodas, derived, y, code, h, left, method, fixed)
        steps += st[S_STEPS] + st[S_REJECTED]
        if status != OK:
            row[A_STATUS] = status
            break
        m = T.shape[0]
        done = _scan_sections(T, Y, t_abs, sw_idx, sw_xo, n_turning, targets, memory, row, y)
        if done:
            break
        y[:] = Y[m - 1]
        t_abs += te
        # the branch the piece ended on: above x_open open; exactly on it (an event's row),
        # the side it came from tells the direction of the crossing
        code = _end_code(y, Y, sw_idx, sw_xo)
        for q in range(steady.shape[0]):
            if _within(y, steady[q], tol):
                row[A_KIND] = SETTLE_STEADY
                row[A_INDEX] = q
                row[A_T] = t_abs
                done = True
                break
    row[A_STEPS] = steps
    if row[A_KIND] == SETTLE_NONE:
        row[A_T] = t_abs
    row[A_COLUMNS : A_COLUMNS + n] = y


@nb.njit(cache=True, nogil=True, error_model="numpy")
def basin_batch(
    rhs,
    step,
    jac,
    rodas,
    derived,
    Y0,
    codes,
    chunk_s,
    t_end,
    stops,
    ut,
    uv,
    un,
    K,
    sw_idx,
    SW_XO,
    n_turning,
    rtol,
    atol,
    max_step,
    max_steps,
    control,
    method,
    steady,
    cyc_section,
    cyc_y,
    tol,
    threshold,
    w,
    nw,
    res,
):
    """Points w, w + nw, ... (rows of Y0, codes, K, SW_XO) run until they settle
    (``_basin_point``) into those rows of ``res``: worker w of nw, strided as in ``batch``. ``method``:
    1 dopri5, 2 rosenbrock23, 3 rodas4 (no switching: ``auto``'s costs are of the rest of the
    run, and the run goes in pieces; ``analysis.basins`` picks one method for the map).
    ``steady``: the steady targets (rows of states); ``cyc_section``/``cyc_y``: the cycle
    targets' sections and states there; ``tol``: the settling tolerance per state (kPa, mm).
    Each row: the ``A_*`` columns, the final state, the state at the settling section hit (NaN if none;
    ``res`` comes filled with NaN, points x (A_COLUMNS + 2 states))."""
    for p in range(w, K.shape[0], nw):
        _basin_point(
            rhs,
            step,
            jac,
            rodas,
            derived,
            Y0[p],
            codes[p],
            chunk_s,
            t_end,
            stops,
            ut,
            uv,
            un,
            K[p],
            sw_idx,
            SW_XO[p],
            n_turning,
            rtol,
            atol,
            max_step,
            max_steps,
            control,
            method,
            steady,
            cyc_section,
            cyc_y,
            tol,
            threshold,
            res[p],
        )

"""The compiled back end of any circuit: the assembled ODE as generated numba code, integrated by
``kernel.integrate`` compiled once for all circuits (see ``codegen.py``, ``kernel.py`` and
``circuit_code.py``).

numba is imported only here and in the generated modules, when a compiled run is asked for:
``import analog`` and the other back ends never load it. sympy is imported only when a circuit's
ODE is assembled: a run of a circuit whose layout ``run_cache`` keeps goes without it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from analog.backends.compiled.interrupt import interruptible
from analog.backends.compiled.kernel import AUTO, STIFF_SCHEME
from analog.backends.compiled.records import KernelStats, KernelStatus
from analog.backends.result import Run, failed
from analog.backends.settings import CompiledSettings
from analog.circuit.circuit import Circuit
from analog.model.law_constants import OPEN

if TYPE_CHECKING:
    from analog.backends.compiled.circuit_code import CircuitCode
    from analog.backends.compiled.run_cache import CachedOde
    from analog.backends.ode.assemble import CircuitOde

#: the Rosenbrock schemes of ``kernel.integrate_stiff``, by its ``scheme`` number
ROSENBROCK = ("rosenbrock23", "rodas4")


def auto_method(stats: KernelStats) -> str:
    """What an ``auto`` run used, in the words of ``Run.stats["method"]``: ``dopri5`` when it
    never switched, else ``dopri5 + rodas4 (stiff)`` (the steps of each and the switches are
    in the counts)."""
    if stats.switches == 0:
        return "dopri5"
    return f"dopri5 + {ROSENBROCK[STIFF_SCHEME]} (stiff)"


@dataclass
class Prepared:
    """A circuit ready for the kernel: its ODE (assembled, or its layout from ``run_cache``),
    generated module and argument arrays."""

    ode: CircuitOde | CachedOde
    module: CircuitCode
    ut: np.ndarray
    uv: np.ndarray
    un: np.ndarray
    k: np.ndarray
    sw_idx: np.ndarray
    sw_xo: np.ndarray
    code0: int
    n_turning: int


def prepare(circuit: Circuit, kept: bool = False) -> Prepared:
    """Assemble, generate (or load from the cache) and lay out the arrays of ``circuit``.
    ``kept``: take the circuit's layout from ``run_cache`` when it has one (no sympy; ``ode`` is
    then a ``CachedOde``, which has no expressions), and keep it there when it has none."""
    from analog.backends.compiled import run_cache
    from analog.backends.compiled.circuit_code import circuit_code

    hit = run_cache.load(circuit) if kept else None
    if hit is not None:
        module, ode = hit
        return _arrays(circuit, ode, circuit_code(module), ode.code0)
    from analog.backends.compiled.codegen import compiled_module
    from analog.backends.ode.assemble import assemble

    ode = assemble(circuit)
    module = circuit_code(compiled_module(ode))
    code0 = sum(1 << j for j, b in enumerate(ode.initial_branches()) if b == OPEN)
    if kept:
        try:
            run_cache.store(ode, module, code0)
        except OSError:  # a cache it cannot write: the next run takes this path again
            pass
    return _arrays(circuit, ode, module, code0)


def _arrays(circuit: Circuit, ode, module, code0: int) -> Prepared:
    n_in = len(ode.inputs)
    width = max([len(p.points) for p in ode.inputs] + [1])
    ut, uv = np.zeros((n_in, width)), np.zeros((n_in, width))
    un = np.ones(n_in, np.int64)
    for i, prof in enumerate(ode.inputs):
        pts = np.array(prof.points, float)
        ut[i, : len(pts)], uv[i, : len(pts)], un[i] = pts[:, 0], pts[:, 1], len(pts)
    return Prepared(
        ode,
        module,
        ut,
        uv,
        un,
        np.array(ode.constants, float),
        np.array(ode.switch_index, np.int64),
        np.array(ode.x_open_mm, float),
        code0,
        len(circuit.state_nodes()),
    )


class KernelRun(NamedTuple):
    """One kernel run on prepared arrays: the output times (s), the states (states x points),
    the counts, how it ended, the time reached (s) and the method that ran."""

    t: np.ndarray
    y: np.ndarray
    stats: KernelStats
    status: KernelStatus
    t_end: float
    method: str


def run_kernel(
    p: Prepared,
    duration_s: float,
    settings: CompiledSettings,
    control: np.ndarray | None = None,
    k: np.ndarray | None = None,
    y0: np.ndarray | None = None,
) -> KernelRun:
    """The kernel on prepared arrays. ``k``/``y0`` replace the circuit's constants and start (a
    batch point)."""
    args = kernel_args(p, duration_s, settings, control, k, y0)
    method = settings.method
    if method == "dopri5":
        t, y, stats, status, t_end = p.module.integrate(*args, False)
        return KernelRun(t, y.T, KernelStats.from_array(stats), KernelStatus(status), t_end, "dopri5")
    if method == "auto":
        # Dormand-Prince and Rodas4 in one run, each stretch on the one predicted cheaper
        # (``kernel._auto``): a switch goes on from where the run is, no restart
        t, y, stats, status, t_end = p.module.integrate_stiff(*args, AUTO)
        counts = KernelStats.from_array(stats)
        return KernelRun(t, y.T, counts, KernelStatus(status), t_end, auto_method(counts))
    scheme = ROSENBROCK.index(method)
    t, y, stats, status, t_end = p.module.integrate_stiff(*args, scheme)
    return KernelRun(t, y.T, KernelStats.from_array(stats), KernelStatus(status), t_end, method)


def kernel_args(
    p: Prepared,
    duration_s: float,
    settings: CompiledSettings,
    control: np.ndarray | None = None,
    k: np.ndarray | None = None,
    y0: np.ndarray | None = None,
) -> tuple:
    """The arguments of ``integrate`` and ``integrate_stiff`` after the circuit's functions, up
    to the method: start, branch code, duration (s), the inputs' corners, the inputs, the
    constants, the valves' switches, then ``step_control``. ``k``/``y0`` as in ``run_kernel``."""
    control = np.zeros(1, np.int64) if control is None else control
    return (
        p.ode.y0.astype(float) if y0 is None else y0,
        p.code0,
        float(duration_s),
        np.array(p.ode.circuit.breakpoints(duration_s), float),
        p.ut,
        p.uv,
        p.un,
        p.k if k is None else k,
        p.sw_idx,
        p.sw_xo,
        p.n_turning,
        *step_control(settings, control),
    )


def step_control(settings: CompiledSettings, control: np.ndarray) -> tuple:
    """The kernels' step-control arguments, in their order: rtol, atol, the largest step (s; inf
    when the settings leave it unset), the step budget, and the stop flag ``control``."""
    return (settings.rtol, settings.atol, settings.max_step_s or np.inf, settings.max_steps, control)


class CompileWatch:
    """numba's compile events during one compiled call (a numba ``Listener``, registered only
    while the call runs): the first compile says so on stderr, since the integrators' takes 15-90 s
    (once per installation, and again when the stiff method is first needed; a new circuit
    structure then compiles its field in seconds) and looks like a hang otherwise. ``seconds`` is the time
    numba held its compiler lock (compiling and writing machine code to its cache, or loading
    it from there), reported apart from the kernel's. numba fires no compile event when it
    loads machine code from its cache, so a cached structure prints nothing."""

    NOTICE = (
        "analog: compiling the compiled back end's code (its integrators once per installation, "
        "15-90 s; then this circuit's field, seconds once per circuit structure; cached in {where})"
    )

    def __init__(self) -> None:
        from numba.core import event

        self._event = event
        self.seconds = 0.0
        self._lock_depth = 0  # the compiler lock is re-entrant: count its nesting
        self._t0 = 0.0
        self._said = False
        watch = self

        class _Compile(event.Listener):
            def on_start(self, ev) -> None:
                watch._compile_starts()

            def on_end(self, ev) -> None:
                pass

        class _Lock(event.Listener):
            def on_start(self, ev) -> None:
                if watch._lock_depth == 0:
                    watch._t0 = time.perf_counter()
                watch._lock_depth += 1

            def on_end(self, ev) -> None:
                watch._lock_depth -= 1
                if watch._lock_depth == 0:
                    watch.seconds += time.perf_counter() - watch._t0

        self._listeners = (("numba:compile", _Compile()), ("numba:compiler_lock", _Lock()))

    def _compile_starts(self) -> None:
        if not self._said:
            import sys

            from analog.backends.compiled.run_cache import cache_dir

            print(self.NOTICE.format(where=cache_dir()), file=sys.stderr, flush=True)
            self._said = True

    def __enter__(self) -> CompileWatch:
        for kind, listener in self._listeners:
            self._event.register(kind, listener)
        return self

    def __exit__(self, *exc) -> None:
        for kind, listener in self._listeners:
            self._event.unregister(kind, listener)
        if self._said and exc[0] is None:
            import sys

            print(f"analog: compiled in {self.seconds:.1f} s (not counted as kernel time)", file=sys.stderr, flush=True)


def simulate_compiled(
    circuit: Circuit,
    duration_s: float,
    settings: CompiledSettings = CompiledSettings(),
    saves: Sequence[str] | None = None,
) -> Run:
    """Integrate the circuit for ``duration_s`` seconds with the compiled kernel; the requested
    traces (None: ``circuit.default_saves()``), with the pressure turning points as samples."""
    t_wall = time.perf_counter()
    saves = circuit.check_saves(saves)
    valves = {v.name: (v.inlet, v.outlet) for v in circuit.valves}
    p = prepare(circuit, kept=True)
    t_setup = time.perf_counter() - t_wall
    with CompileWatch() as watch:
        run = interruptible(lambda control: run_kernel(p, duration_s, settings, control))
    # wall_s holds everything; kernel_s is the integration alone, compile_s numba's compile (or load)
    t_kernel = time.perf_counter() - t_wall - t_setup - watch.seconds
    counts = {
        **run.stats._asdict(),
        "dopri5_steps": run.stats.dopri5_steps,
        "setup_s": t_setup,
        "kernel_s": t_kernel,
        "compile_s": watch.seconds,
        "method": run.method,
    }
    t, y = run.t, run.y
    if run.status != KernelStatus.OK:
        message = f"compiled kernel stopped at t = {run.t_end:.6g} s: {run.status.message}"
        if not np.all(np.isfinite(y)):
            return failed("compiled", message, time.perf_counter() - t_wall, valves=valves, **counts)
    else:
        message = ""
    traces = {name: p.ode.trace(name, t, y) for name in saves}
    status = "ok" if run.status == KernelStatus.OK else "failed"
    return Run("compiled", t, traces, time.perf_counter() - t_wall, status, message, counts, valves=valves)

"""One entry point for every run: any circuit, any of the three back ends, with the same care.

``simulate(circuit, ...)`` is what the single valve, scenes, netlists, sweeps and studies all
call. ngspice's "timestep too small" is retried along ``spice.retry.retry_ladder`` before it
is reported; ``timeout_s`` runs the back end in an isolated worker process with that time
limit (a hang or crash comes back as status ``timeout``/``crashed``); the solver settings of
both back ends (or a measured preset, ``presets.py``) apply to every circuit.
``simulate_valve`` is the paper's single valve: the same call on ``single_valve_circuit``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from analog.backends.result import Run
from analog.backends.settings import CompiledSettings, ScipySettings, SpiceSettings
from analog.circuit.circuit import Circuit
from analog.circuit.single_valve import single_valve_circuit
from analog.model.params import InitialState, ParameterError, ValveSystem, check_number

BACKENDS = ("spice", "scipy", "compiled")
#: what ``--backend both`` and ``--backend all`` mean
BACKEND_GROUPS = {"both": ("spice", "scipy"), "all": BACKENDS}


def check_backend(backend: str) -> str:
    """``backend`` if it is one of ``BACKENDS``, else ParameterError."""
    if backend not in BACKENDS:
        raise ParameterError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    return backend


#: Saved data above which an ngspice run is refused before it starts, bytes (ngspice keeps every
#: accepted step of every saved vector in memory until the run ends).
MAX_SPICE_BYTES = 4e9


def check_spice_size(duration_s: float, spice: SpiceSettings, n_saves: int) -> None:
    """ParameterError when ngspice would keep more than MAX_SPICE_BYTES: it takes at least
    duration / TMAX steps (TSTEP when there is no TMAX), each storing time and every saved vector."""
    step = spice.tmax_s if spice.tmax_s is not None else spice.tstep_s
    points = duration_s / step
    size = points * (n_saves + 1) * 8
    if size > MAX_SPICE_BYTES:
        raise ParameterError(f"duration: {duration_s:g} s at a largest step of {step:g} s is at least {points:.3g} "
                             f"time points, about {size / 1e9:.3g} GB of saved vectors in ngspice (limit "
                             f"{MAX_SPICE_BYTES / 1e9:g} GB); shorten the run or raise TMAX (--tmax, or tmax_s in a "
                             "scene's [solver.spice])")


def run_here(circuit: Circuit, duration_s: float, backend: str, spice: SpiceSettings, scipy: ScipySettings,
             saves: Sequence[str] | None, lean: bool, measures: Sequence[str],
             compiled: CompiledSettings = CompiledSettings(), progress=None) -> Run:
    """One back end in this process (the retry ladder for ngspice); ``progress`` as in ``simulate``."""
    if backend == "compiled":
        from analog.backends.compiled.backend import simulate_compiled
        return simulate_compiled(circuit, duration_s, compiled, saves)
    if backend == "spice":
        from analog.backends.spice.backend import simulate_spice
        from analog.backends.spice.retry import run_with_retry
        return run_with_retry(lambda s: simulate_spice(circuit, duration_s, s, saves, lean=lean, measures=measures,
                                                             progress=progress),
                              spice)
    from analog.backends.ode.backend import simulate_ode
    return simulate_ode(circuit, duration_s, scipy, saves, progress=progress)


def simulate(circuit: Circuit, duration_s: float, backend: str, spice: SpiceSettings = SpiceSettings(),
             scipy: ScipySettings = ScipySettings(), saves: Sequence[str] | None = None, *,
             timeout_s: float | None = None, isolate: bool = False, worker=None, lean: bool = True,
             measures: Sequence[str] = (), compiled: CompiledSettings = CompiledSettings(),
             progress=None) -> Run:
    """Run ``circuit`` for ``duration_s`` seconds in ``backend`` (``spice``, ``scipy`` or
    ``compiled``; each with its settings).

    ``saves``: the traces to return (None: node pressures, dome positions, valve flows).
    ``timeout_s``: run in an isolated worker process killed after that many seconds;
    ``isolate=True`` (or a ``worker``) isolates with ``isolation.DEFAULT_TIMEOUT_S`` unless
    ``timeout_s`` says otherwise.
    ``lean=False``: ngspice's "everything on" netlist (for cost comparisons). ``measures``:
    ``.meas`` lines added to the netlist (they do not change the run). Invalid arguments raise
    ParameterError before anything runs; a failed run is a Run with its status and message.
    ``progress``: called with the fraction of the simulated time done (0 to 1) while an ngspice
    or scipy run goes on in this process (not in an isolated worker; the compiled back end's runs
    are short and report nothing).
    """
    duration_s = check_number("duration_s", duration_s, positive=True)
    check_backend(backend)
    if not isinstance(circuit, Circuit):
        raise ParameterError(f"circuit: expected a Circuit, got {type(circuit).__name__}")
    if (not isinstance(spice, SpiceSettings) or not isinstance(scipy, ScipySettings)
            or not isinstance(compiled, CompiledSettings)):
        raise ParameterError("settings: expected SpiceSettings, ScipySettings and CompiledSettings")
    saves = circuit.check_saves(saves)
    if backend == "spice":
        check_spice_size(duration_s, spice, len(saves))
    args = (circuit, duration_s, backend, spice, scipy, saves, lean, tuple(measures), compiled)
    if timeout_s is None and not isolate and worker is None:
        run = run_here(*args, progress=progress)
    else:
        from analog.backends.isolation import DEFAULT_TIMEOUT_S, run_isolated
        run = run_isolated(run_here, *args, backend=backend, worker=worker,
                           timeout_s=DEFAULT_TIMEOUT_S if timeout_s is None else timeout_s,
                           valves={v.name: (v.inlet, v.outlet) for v in circuit.valves})
    # the Run knows its circuit, so the metrics read each valve's parameters from it
    return replace(run, circuit=circuit)


def simulate_valve(system: ValveSystem, start: InitialState, duration_s: float, backend: str,
                   spice: SpiceSettings = SpiceSettings(), scipy: ScipySettings = ScipySettings(), *,
                   timeout_s: float | None = None, isolate: bool = False, worker=None,
                   compiled: CompiledSettings = CompiledSettings(), progress=None) -> Run:
    """The paper's single valve (Eqs. 14-15) from ``start``: ``simulate`` on
    ``single_valve_circuit``; the netlist that ran carries the ``.meas`` lines of
    ``valve_measures``, so ``ngspice -b`` on it prints Delta p max/min and the final x."""
    duration_s = check_number("duration_s", duration_s, positive=True)
    circuit = single_valve_circuit(system, start)
    measures = ()
    if backend == "spice":   # the netlist writer loads sympy: only for the run that writes one
        from analog.backends.spice.netlist import valve_measures
        measures = valve_measures(circuit, duration_s)
    return simulate(circuit, duration_s, backend, spice, scipy, timeout_s=timeout_s, isolate=isolate,
                    worker=worker, measures=measures, compiled=compiled, progress=progress)

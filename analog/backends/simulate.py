"""One entry point for every run: any circuit, any back end of ``registry``, with the same care.

``simulate(circuit, ...)`` is what the single valve, scenes, netlists, sweeps and studies all
call. ngspice's "timestep too small" is retried along ``spice.retry.retry_ladder`` before it
is reported; ``timeout_s`` runs the back end in an isolated worker process with that time
limit (a hang or crash comes back as status ``timeout``/``crashed``); the solver settings of
each back end (one mapping ``{back end: settings}``, or a measured preset, ``presets.py``)
apply to every circuit. Which function runs a back end, and what it supports, is its record in
``registry``: no branch here names a back end.
``simulate_valve`` is the paper's single valve: the same call on ``single_valve_circuit``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

from analog.backends import registry
from analog.backends.result import Run
from analog.circuit.circuit import Circuit
from analog.circuit.single_valve import single_valve_circuit
from analog.model.params import InitialState, ParameterError, ValveSystem, check_number


def run_here(
    circuit: Circuit,
    duration_s: float,
    record: registry.Backend,
    settings: Any,
    saves: Sequence[str] | None,
    lean: bool,
    measures: Sequence[str],
    progress=None,
) -> Run:
    """One back end (its registry ``record``) in this process with its own ``settings``: its run
    function with the options it supports (``lean``/``measures`` for a netlist back end,
    ``progress`` for one that reports it, as in ``simulate``)."""
    options: dict[str, Any] = {}
    if record.netlist:
        options.update(lean=lean, measures=measures)
    if record.progress:
        options["progress"] = progress
    return registry.load(record.run)(circuit, duration_s, settings, saves, **options)


def simulate(
    circuit: Circuit,
    duration_s: float,
    backend: str,
    settings: Mapping[str, Any] | None = None,
    saves: Sequence[str] | None = None,
    *,
    timeout_s: float | None = None,
    isolate: bool = False,
    worker=None,
    lean: bool = True,
    measures: Sequence[str] = (),
    progress=None,
) -> Run:
    """Run ``circuit`` for ``duration_s`` seconds in ``backend`` (a name of ``registry.names()``:
    ``spice``, ``scipy`` or ``compiled``).

    ``settings``: back end -> its settings (``SpiceSettings``, ``ScipySettings``,
    ``CompiledSettings`` of ``analog.backends.settings``), e.g. ``{"scipy": ScipySettings(rtol=1e-6)}``;
    the run takes its own back end's entry (its defaults without one), so one mapping serves a
    run of any back end.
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
    record = registry.backend(backend)
    if not isinstance(circuit, Circuit):
        raise ParameterError(f"circuit: expected a Circuit, got {type(circuit).__name__}")
    own = registry.settings_for(backend, settings)
    saves = circuit.check_saves(saves)
    if record.check is not None:
        registry.load(record.check)(circuit, duration_s, own, saves)
    args = (circuit, duration_s, record, own, saves, lean, tuple(measures))
    if timeout_s is None and not isolate and worker is None:
        run = run_here(*args, progress=progress)
    else:
        from analog.backends.isolation import DEFAULT_TIMEOUT_S, run_isolated

        run = run_isolated(
            run_here,
            *args,
            backend=backend,
            worker=worker,
            timeout_s=DEFAULT_TIMEOUT_S if timeout_s is None else timeout_s,
            valves={v.name: (v.inlet, v.outlet) for v in circuit.valves},
        )
    # the Run knows its circuit, so the metrics read each valve's parameters from it
    return replace(run, circuit=circuit)


def simulate_valve(
    system: ValveSystem,
    start: InitialState,
    duration_s: float,
    backend: str,
    settings: Mapping[str, Any] | None = None,
    *,
    timeout_s: float | None = None,
    isolate: bool = False,
    worker=None,
    progress=None,
) -> Run:
    """The paper's single valve (Eqs. 14-15) from ``start``: ``simulate`` on
    ``single_valve_circuit`` (``settings`` as there); the netlist of a netlist back end carries
    the ``.meas`` lines of ``valve_measures``, so ``ngspice -b`` on it prints Delta p max/min and
    the final x."""
    duration_s = check_number("duration_s", duration_s, positive=True)
    circuit = single_valve_circuit(system, start)
    measures: tuple[str, ...] = ()
    if registry.backend(backend).netlist:  # the netlist writer loads sympy: only for the run that writes one
        from analog.backends.spice.netlist import valve_measures

        measures = tuple(valve_measures(circuit, duration_s))
    return simulate(
        circuit,
        duration_s,
        backend,
        settings,
        timeout_s=timeout_s,
        isolate=isolate,
        worker=worker,
        measures=measures,
        progress=progress,
    )

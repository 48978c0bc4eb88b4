"""softvalve-analog: soft hysteretic pneumatic valves as an ngspice analogue, cross-checked
against a scipy reference ODE (van Laake, Comoretto, Overvelde, J. Fluids Struct. 2024).

Importing the package is cheap: PySpice, matplotlib and sympy load only when used, and
``__version__`` is read from the installed metadata on first use (``importlib.metadata`` alone
costs 60-90 ms to import, two hundred times the rest of ``import analog``).
"""

from __future__ import annotations

#: The public API at the top level (``from analog import Circuit, simulate``): each name and the
#: module that defines it, imported on first use, so ``import analog`` stays light (no sympy,
#: numba, PySpice or matplotlib until a name that needs them is used).
PUBLIC = {
    # the circuit and its element kinds
    **{
        name: "analog.circuit"
        for name in (
            "Circuit",
            "Profile",
            "single_valve_circuit",
            "KINDS",
            "Actuator",
            "Bellows",
            "Chamber",
            "CheckValve",
            "Custom",
            "FlowSource",
            "Leak",
            "Orifice",
            "Pinch",
            "PressureSource",
            "RoundOrifice",
            "RoundTube",
            "Tube",
            "Valve",
        )
    },
    # the paper's parameters
    **{
        name: "analog.model.params"
        for name in ("ValveParams", "ValveSystem", "InitialState", "preset", "INITIAL", "MODIFIED", "ParameterError")
    },
    # running a circuit on a back end, and what a run is worth
    "simulate": "analog.backends.simulate",
    "simulate_valve": "analog.backends.simulate",
    "SpiceSettings": "analog.backends.settings",
    "ScipySettings": "analog.backends.settings",
    "CompiledSettings": "analog.backends.settings",
    "compute_metrics": "analog.results.metrics",
    # scenes and netlists
    "load_scene": "analog.scenes.scene",
    "read_netlist": "analog.scenes.reader",
    # analysis
    "equilibria": "analog.analysis.equilibria",
    "continue_circuit": "analog.analysis.continuation.run",
    "continue_single_valve": "analog.analysis.continuation.run",
    # sweeps
    "SingleValveCase": "analog.studies.sweep",
    "run_sweep": "analog.studies.sweep",
}
__all__ = ["__version__", *PUBLIC]


def __getattr__(name: str):
    """A public name (``PUBLIC``), imported from its module on first use; ``__version__``:
    pyproject.toml's version as installed (the one place it is written)."""
    if name in PUBLIC:
        from importlib import import_module

        value = getattr(import_module(PUBLIC[name]), name)
        globals()[name] = value  # looked up once
        return value
    if name != "__version__":
        raise AttributeError(f"module 'analog' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        value = version("softvalve-analog")
    except PackageNotFoundError:  # a source tree on sys.path that was never installed
        value = "0+unknown"
    globals()["__version__"] = value  # looked up once
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

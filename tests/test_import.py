"""Importing the package must stay cheap: no PySpice, matplotlib or numba until they are used."""

import subprocess
import sys

import pytest

HEAVY = ("PySpice", "matplotlib", "numba")


def _loaded_after(statement: str) -> list[str]:
    code = f"{statement}; import sys; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_import_analog_loads_neither_pyspice_nor_matplotlib():
    assert _loaded_after("import analog") == []


def test_physics_and_scipy_backend_do_not_load_them_either():
    stmt = (
        "import analog.model.physics, analog.model.numeric, analog.backends.ode.backend, "
        "analog.backends.spice.netlist, analog.backends.spice.pyspice, analog.cli.main"
    )
    assert _loaded_after(stmt) == []


@pytest.mark.spice
def test_spice_backend_loads_pyspice_when_it_runs():
    stmt = (
        "from analog.model import params as p; from analog.backends.simulate import simulate_valve; "
        "s = p.ValveSystem(p.INITIAL, 4.0); simulate_valve(s, p.InitialState.closed(s.valve), 0.01, 'spice')"
    )
    assert _loaded_after(stmt) == ["PySpice"]


@pytest.mark.compiled
def test_the_compiled_back_end_loads_numba_only_when_it_runs():
    stmt = (
        "from analog.backends.simulate import simulate; from analog.circuit import Chamber, Circuit, FlowSource, "
        "Profile, Tube"
    )
    assert _loaded_after(stmt) == []
    stmt += (
        "; c = Circuit((FlowSource('in', 'n', Profile.constant(1.0)), Chamber('c', 'n', 0.06), "
        "Tube('t', 'n', 'atm', 2.0))); simulate(c, 0.1, 'compiled')"
    )
    assert _loaded_after(stmt) == ["numba"]


def test_the_version_is_pyprojects_read_when_asked_for():
    # one version, pyproject.toml's; importlib.metadata (60-90 ms to import) loads only on demand
    import tomllib
    from pathlib import Path

    import analog

    root = Path(__file__).resolve().parent.parent
    assert analog.__version__ == tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"]
    code = "import analog, sys; print('importlib.metadata' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_public_api_is_at_the_top_level_and_lazy():
    # every public name is the object its module defines, found on first use
    import importlib

    import analog

    for name, module in analog.PUBLIC.items():
        assert getattr(analog, name) is getattr(importlib.import_module(module), name), name
    assert set(analog.PUBLIC) <= set(dir(analog)) and "__version__" in analog.__all__
    with pytest.raises(AttributeError, match="no attribute 'Circut'"):
        _ = analog.Circut  # a typo
    # naming the public names loads no heavy library (a run does)
    assert _loaded_after("from analog import Circuit, Valve, ValveSystem, preset, simulate") == []

"""The back-end registry: a back end declared once is run by every public path.

The toy back end below is this file's own (``scipy.integrate.solve_ivp`` with RK45 on the
assembled ODE, switching each valve's branch at x_open by a terminal event). It is registered
here only, and it runs through ``simulate``, ``simulate_valve``, a scene (its own
``[solver.toy]`` table) and ``analog simulate --backend toy`` without a line of analog/ naming
it, agreeing with the scipy back end.
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest

from analog.backends import registry
from analog.model.params import INITIAL, InitialState, ParameterError, ValveSystem, check_number

TOY = "toy"


@dataclass(frozen=True)
class ToySettings:
    """The toy's settings: RK45's relative and absolute tolerances (atol in kPa and mm)."""

    rtol: float = 1e-9
    atol: float = 1e-11

    def __post_init__(self) -> None:
        for name in ("rtol", "atol"):
            object.__setattr__(self, name, check_number(name, getattr(self, name), positive=True))


def run_toy(circuit, duration_s: float, settings: ToySettings, saves):
    """The toy's run function (the registry's signature): RK45 between input corners and x_open
    crossings, the crossing valve's branch flipped at each."""
    from scipy.integrate import solve_ivp

    from analog.backends.ode.assemble import assemble
    from analog.backends.result import Run
    from analog.model import physics as ph

    t_wall = time.perf_counter()
    ode = assemble(circuit)
    branches = list(ode.initial_branches())
    stops = [*circuit.breakpoints(duration_s), duration_s]
    ts, ys = [np.array([0.0])], [ode.y0.reshape(-1, 1)]
    t, y = 0.0, ode.y0.copy()
    while t < duration_s:
        t_stop = next(s for s in stops if s > t)
        rhs, _ = ode.functions(branches)
        events = []
        for j in range(len(ode.valve_names)):

            def crossing(tt, yy, k=ode.switch_index[j], x_open=ode.x_open_mm[j]):
                return yy[k] - x_open

            crossing.terminal = True
            crossing.direction = 1.0 if branches[j] == ph.CLOSED else -1.0
            events.append(crossing)
        sol = solve_ivp(
            rhs, (t, t_stop), y, method="RK45", rtol=settings.rtol, atol=settings.atol, events=events or None
        )
        ts.append(sol.t[1:])
        ys.append(sol.y[:, 1:])
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        hit = [j for j, te in enumerate(sol.t_events or []) if len(te)]
        if sol.status == 1 and hit:  # on x_open: restart there on the valve's other branch
            j = hit[0]
            y[ode.switch_index[j]] = ode.x_open_mm[j]
            branches[j] = ph.OPEN if branches[j] == ph.CLOSED else ph.CLOSED
        elif sol.status != 0:
            raise RuntimeError(sol.message)
    t_all, y_all = np.concatenate(ts), np.hstack(ys)
    traces = {name: ode.trace(name, t_all, y_all) for name in saves}
    return Run(
        TOY,
        t_all,
        traces,
        time.perf_counter() - t_wall,
        stats={"steps": len(t_all) - 1},
        valves={v.name: (v.inlet, v.outlet) for v in circuit.valves},
    )


@pytest.fixture
def toy():
    """The toy back end, registered for one test (and gone after it)."""
    record = registry.register(
        registry.Backend(
            TOY, "RK45 (a test's own)", f"{__name__}:ToySettings", f"{__name__}:run_toy", assembled_ode=True
        )
    )
    yield record
    registry.unregister(TOY)
    assert TOY not in registry.names()


def _metrics(run):
    from analog.results.metrics import compute_metrics

    return compute_metrics(run, INITIAL)


def test_the_toy_runs_the_single_valve_through_simulate_valve_and_agrees_with_scipy(toy):
    from analog.backends.simulate import simulate_valve

    system = ValveSystem(INITIAL, 4.0)
    start = InitialState.closed(INITIAL)
    runs = {b: simulate_valve(system, start, 8.0, b).raise_for_status() for b in ("scipy", TOY)}
    assert runs[TOY].backend == TOY and runs[TOY].stats["steps"] > 100
    got, ref = _metrics(runs[TOY]), _metrics(runs["scipy"])
    assert got.mode == ref.mode == "oscillation"
    # measured: the periods agree to 3e-8, the peaks to 5e-6 (RK45 at rtol 1e-9 against LSODA at 1e-8)
    assert got.period_s == pytest.approx(ref.period_s, rel=1e-6)
    assert got.dp_max_kpa == pytest.approx(ref.dp_max_kpa, rel=5e-5)
    assert got.dp_min_kpa == pytest.approx(ref.dp_min_kpa, rel=1e-3, abs=1e-3)


def test_the_toys_settings_travel_in_the_one_mapping(toy):
    from analog.backends.simulate import simulate
    from analog.circuit import Chamber, Circuit, FlowSource, Tube
    from analog.circuit.profiles import Profile

    rc = Circuit((FlowSource("in", "n", Profile.constant(1.0)), Chamber("c", "n", 0.05), Tube("t", "n", "atm", 3.0)))
    loose = simulate(rc, 1.0, TOY, {TOY: ToySettings(rtol=1e-3, atol=1e-5)}).raise_for_status()
    tight = simulate(rc, 1.0, TOY, {TOY: ToySettings(), "scipy": registry.backend("scipy").default_settings()})
    ref = simulate(rc, 1.0, "scipy").raise_for_status()
    assert loose.stats["steps"] < tight.stats["steps"]
    # the RC node settles to Q * R = 3 kPa with time constant R C = 0.15 s
    exact = 3.0 * (1 - np.exp(-1.0 / 0.15))
    assert tight.traces["p(n)"][-1] == pytest.approx(exact, rel=1e-7)
    assert ref.traces["p(n)"][-1] == pytest.approx(exact, rel=1e-7)
    with pytest.raises(ParameterError, match="back end 'toy' takes ToySettings, got ScipySettings"):
        simulate(rc, 1.0, TOY, {TOY: registry.backend("scipy").default_settings()})


SCENE = (
    'name = "osc"\nduration_s = 6.0\n'
    '[[elements]]\nkind = "flow_source"\nname = "qin"\nnode = "chamber"\nq_slpm = 4.0\n'
    '[[elements]]\nkind = "chamber"\nname = "c0"\nnode = "chamber"\nc = 0.06\n'
    '[[elements]]\nkind = "valve"\nname = "valve"\ninlet = "chamber"\noutlet = "atm"\n'
    '[[checks]]\nvalve = "valve"\nt_from_s = 3.0\nt_to_s = 6.0\nmode = "oscillation"\n'
)


def test_a_scene_takes_the_toys_own_table_and_runs_it(toy, tmp_path):
    from analog.scenes.run import check_rows, run_scene
    from analog.scenes.scene import load_scene

    path = tmp_path / "osc.toml"
    path.write_text(SCENE + f"[solver.{TOY}]\nrtol = 1e-8\n")
    scene = load_scene(path)
    assert scene.settings_of(TOY) == ToySettings(rtol=1e-8)
    rows = check_rows(scene, run_scene(scene, (TOY, "scipy")))
    by = {r["backend"]: r for r in rows}
    assert by[TOY]["ok"] and by["scipy"]["ok"]
    assert by[TOY]["period_s"] == pytest.approx(by["scipy"]["period_s"], rel=1e-4)
    path.write_text(SCENE + f'[solver.{TOY}]\nmethod = "RK45"\n')
    with pytest.raises(ParameterError, match=r"solver.toy: unknown key\(s\) \['method'\]; allowed: \['atol', 'rtol'\]"):
        load_scene(path)


def test_the_command_line_offers_the_registered_toy(toy, capsys):
    import json

    from analog.cli.main import main

    assert main(["simulate", "--backend", TOY, "--duration", "3", "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["runs"]
    assert row["backend"] == TOY and row["status"] == "ok"
    # a preset has no measured settings for it: refused, not run with the toy's defaults
    assert main(["simulate", "--backend", TOY, "--preset", "fast", "--duration", "1"]) == 2
    assert "preset: 'fast' has no measured settings for back end(s) ['toy']" in capsys.readouterr().err


def test_unknown_taken_and_built_in_names_are_refused(toy):
    with pytest.raises(
        ParameterError,
        match=r"backend: expected one of \('spice', 'scipy', 'compiled', 'toy'\), "
        "got 'ngspice'",
    ):
        registry.backend("ngspice")
    with pytest.raises(ParameterError, match="the name 'toy' is taken"):
        registry.register(toy)
    with pytest.raises(ParameterError, match="the name 'all' is taken"):
        registry.register(registry.Backend("all", "", toy.settings, toy.run))
    with pytest.raises(ParameterError, match="built in"):
        registry.unregister("scipy")
    assert registry.group("all") == ("spice", "scipy", "compiled", TOY) and registry.group("both") == ("spice", "scipy")
    assert registry.supporting("assembled_ode") == ("scipy", "compiled", TOY)


def test_every_built_in_record_loads_and_its_presets_are_its_settings():
    from analog.backends.presets import presets

    for name in registry.BUILTIN_NAMES:
        record = registry.backend(name)
        kind = record.settings_type()
        assert callable(registry.load(record.run))
        assert set(record.table_keys()) <= {f for f in kind.__dataclass_fields__}
        for p in presets().values():
            assert isinstance(p.entries[name].settings, kind)


def test_the_registry_and_presets_load_no_back_end():
    heavy = ("scipy", "sympy", "numba", "matplotlib", "PySpice")
    code = (
        "import sys; from analog.backends import registry; from analog.backends.presets import presets; "
        "presets(); registry.choices(); [registry.backend(n).default_settings() for n in registry.names()]; "
        f"print(' '.join(m for m in {heavy!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == ""

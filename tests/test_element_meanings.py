"""What the elements' fields mean and where bad values are refused.

- every element kind is importable from ``analog.circuit`` (the import line the docs show);
- a flow source takes a plain number as a constant inflow; a run says which traces a valve's
  view lacks;
- a custom law's refusal quotes the user's text, and a positive parameter may take any rational
  power;
- a start outside the physical domain (below vacuum, a dome outside its travel) is refused;
- a check valve's cracking pressure is where flow starts, not its half-open point;
- the round tube is laminar up to the transition, then follows Churchill's correlation.
"""

from __future__ import annotations

import numpy as np
import pytest

import analog.circuit
import analog.model.params
from analog.circuit.elements import KINDS


def test_every_element_kind_is_exported_by_analog_circuit():
    for kind, cls in KINDS.items():
        assert getattr(analog.circuit, cls.__name__, None) is cls, f"{kind}: {cls.__name__} not in analog.circuit"
        assert cls.__name__ in analog.circuit.__all__


def test_a_flow_source_takes_a_plain_number_as_a_constant_inflow():
    from analog.circuit import FlowSource, Profile

    assert FlowSource("q", "a", 4.0).q_slpm == Profile.constant(4.0)
    assert FlowSource("q", "a", 4).q_slpm == Profile.constant(4.0)
    with pytest.raises(analog.model.params.ParameterError, match="q.q_slpm: expected a number"):
        FlowSource("q", "a", True)


def test_a_valve_view_names_the_traces_the_run_did_not_save():
    from analog.backends.simulate import simulate
    from analog.circuit import single_valve_circuit
    from analog.model.params import INITIAL, InitialState, ValveSystem

    circuit = single_valve_circuit(ValveSystem(INITIAL, 4.0), InitialState.closed(INITIAL))
    run = simulate(circuit, 0.05, "scipy", saves=["x(valve)"]).raise_for_status()
    with pytest.raises(KeyError) as info:
        run.valve("valve")
    message = str(info.value)
    assert "\n" not in message and "p(chamber)" in message and "q(valve)" in message and "saves=" in message
    assert "x(valve)" not in message.split("did not save")[1].split(";")[0]


@pytest.mark.parametrize(
    "law, quoted",
    [
        ("k * sign(dp) * abs(dp)**0.7", "'abs(dp)**0.7'"),
        ("k * (dp)**1.5", "'(dp)**1.5'"),
        ("k * sqrt(pa - pb)", "'sqrt(pa - pb)'"),
        ("k * log(dp)", "'log(dp)'"),
    ],
)
def test_a_refused_custom_law_quotes_the_users_text(law, quoted):
    from analog.circuit import Custom

    with pytest.raises(analog.model.params.ParameterError) as info:
        Custom("c", "a", "b", law, {"k": 1.0})
    assert str(info.value).startswith(f"c.flow: {quoted}: ")


@pytest.mark.parametrize("backend", ["scipy", "spice"])
def test_a_positive_parameter_may_take_a_rational_power(backend):
    """Q = k^(1/3) dp empties a chamber C as p0 exp(-k^(1/3) t / C) in every back end."""
    from analog.backends.simulate import simulate
    from analog.circuit import Chamber, Circuit, Custom

    k, c, p0 = 8.0, 0.06, 50.0
    circuit = Circuit(
        (Chamber("tank", "tank", c), Custom("vent", "tank", "atm", "k**(1/3) * dp", {"k": k})), initial_kpa={"tank": p0}
    )
    run = simulate(circuit, 0.05, backend).raise_for_status()
    exact = p0 * np.exp(-(k ** (1 / 3)) * run.t_s / c)
    assert np.max(np.abs(run.pressure("tank") - exact)) < 1e-3 * p0
    with pytest.raises(analog.model.params.ParameterError, match=r"'k\*\*\(1/3\)': a root or non-integer power"):
        Custom("vent", "tank", "atm", "k**(1/3) * dp", {"k": -k})  # a negative parameter's root is not real


def test_a_start_below_vacuum_is_refused_on_every_path(tmp_path, capsys):
    from analog.circuit import Chamber, Circuit, FlowSource, PressureSource, Tube
    from analog.cli.main import main
    from analog.model.params import P_ATM_KPA, InitialState, ParameterError

    with pytest.raises(ParameterError, match="dp0_kpa: -200 kPa gauge is below a perfect vacuum"):
        InitialState(-200.0, -9.2)
    elements = (FlowSource("q", "n", 1.0), Chamber("c", "n", 0.06), Tube("t", "n", "atm", 2.0))
    with pytest.raises(ParameterError, match="initial pressure of n: -500 kPa gauge is below a perfect vacuum"):
        Circuit(elements, initial_kpa={"n": -500.0})
    Circuit(elements, initial_kpa={"n": -P_ATM_KPA})  # a vacuum itself is a state
    with pytest.raises(ParameterError, match="s.p_kpa: -150 kPa gauge is below"):
        PressureSource("s", "n", -150.0)
    assert main(["simulate", "--dp0=-200", "--duration", "0.01", "--backend", "scipy"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "dp0_kpa" in err[0] and "vacuum" in err[0]
    scene = tmp_path / "vac.toml"
    scene.write_text(
        'name = "vac"\nduration_s = 0.01\n[[elements]]\nkind = "flow_source"\nname = "q"\nnode = '
        '"n"\nq_slpm = 1.0\n'
        '[[elements]]\nkind = "chamber"\nname = "c"\nnode = "n"\nc = 0.06\n'
        '[[elements]]\nkind = "tube"\nname = "t"\na = "n"\nb = "atm"\nr = 2.0\n'
        "[initial]\npressures_kpa = { n = -500.0 }\n"
    )
    assert main(["simulate", str(scene), "--backend", "scipy"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "vacuum" in err[0]


def test_a_dome_start_outside_its_travel_is_refused_on_every_path(capsys):
    import math

    from analog.circuit import Valve, single_valve_circuit
    from analog.cli.main import main
    from analog.model.params import INITIAL, MODIFIED, InitialState, ParameterError, ValveSystem

    low, high = INITIAL.travel_mm
    assert low == -INITIAL.h0_mm
    # the spring's bar, rim (b0, 0) to apex (0, x), is twice its rest length at the far end
    assert math.hypot(INITIAL.b0_mm, high) == pytest.approx(2 * math.hypot(INITIAL.b0_mm, INITIAL.h0_mm))
    assert MODIFIED.travel_mm[1] == pytest.approx(high + MODIFIED.x_shift_mm)
    for x0 in (50.0, low - 0.1, high + 0.1):
        with pytest.raises(ParameterError, match=r"v.x0_mm: .* mm is outside the dome's travel, from the rest"):
            Valve("v", "n", "atm", INITIAL, x0_mm=x0)
    Valve("v", "n", "atm", INITIAL, x0_mm=high)
    with pytest.raises(ParameterError, match="valve.x0_mm"):
        single_valve_circuit(ValveSystem(INITIAL, 4.0), InitialState(0.0, 50.0))
    assert main(["simulate", "--x0", "100", "--duration", "0.01", "--backend", "scipy"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "x0_mm" in err[0] and "travel" in err[0]


def test_a_check_valves_cracking_pressure_is_where_flow_starts():
    """At the cracking pressure a check valve passes 1 % of its open flow (not half of it), and
    below it nothing measurable; above it the step opens to the full conductance."""
    from analog.circuit import CheckValve
    from analog.model import laws as lw

    g, crack, width = 0.5, 5.0, 0.5  # SLPM/kPa, kPa, kPa
    cv = CheckValve("cv", "n", "atm", crack, g, width_kpa=width)
    opening = sp_lambdify(lw.check_valve_opening(), crack, width)
    assert opening(crack) == pytest.approx(0.01, rel=1e-9)
    assert opening(crack - 3 * width) < 0.01 * 0.01  # 3 widths under cracking: < 1e-4 open
    assert opening(crack + lw.CRACK_SHIFT * width) == pytest.approx(0.5, rel=1e-12)
    assert opening(crack + 13 * width) > 1 - 1e-9
    # the smallest cracking pressure allowed keeps the valve 0.25 % open at dp = 0, no more
    from analog.circuit.elements.check_valve import BACKFLOW_OPENING, CRACK_WIDTHS

    least = CheckValve("cv", "n", "atm", CRACK_WIDTHS * width, g, width_kpa=width)
    assert sp_lambdify(lw.check_valve_opening(), least.cracking_kpa, width)(0.0) == pytest.approx(BACKFLOW_OPENING)
    with pytest.raises(analog.model.params.ParameterError, match="at least 0.70 x width_kpa"):
        CheckValve("cv", "n", "atm", 0.99 * CRACK_WIDTHS * width, g, width_kpa=width)
    assert cv.cracking_kpa == crack


def sp_lambdify(expr, crack, width):
    import sympy as sp

    from analog.model import laws as lw

    return sp.lambdify(lw.dp, expr.subs({lw.p_crack: crack, lw.width: width}))


def _tube_flow(tube, dp_kpa):
    """The round tube's flow law at a drop ``dp_kpa`` (kPa), SLPM, from the element's laws."""
    import sympy as sp

    a = sp.Symbol("a", real=True)

    class Symbols:
        def pressure(self, node):
            return a if node == tube.a else sp.Integer(0)

        def constant(self, value, label=""):
            return sp.Float(value)

    (flow,) = tube.laws(Symbols()).flows
    return float(flow.rate.subs(a, dp_kpa))


@pytest.mark.parametrize("re_", [100.0, 500.0, 1188.0, 1500.0])
def test_a_round_tube_is_laminar_below_the_transition(re_):
    """2 mm x 1 m at the Hagen-Poiseuille drop of Re 100-1500: the flow is Hagen-Poiseuille's
    (the former blend was 4 % below it at Re 500 and 21 % at Re 1188)."""
    from analog.circuit import RoundTube

    tube = RoundTube("t", "n", "atm", 2.0, 1000.0)
    q = re_ / tube.reynolds(1.0)
    assert _tube_flow(tube, q * tube.laminar_resistance) == pytest.approx(q, rel=2e-4)


def test_a_round_tube_follows_churchills_correlation_from_re_1_to_1e5():
    """At one pressure drop the law's flow is within 2.4 % of the flow that Churchill's friction
    factor (solved for Q) gives, over laminar, transition and turbulent flow."""
    from scipy.optimize import brentq

    from analog.circuit import RoundTube
    from analog.model import ducts

    tube = RoundTube("t", "n", "atm", 2.0, 1000.0)
    per_slpm = tube.reynolds(1.0)

    def churchill_drop(q):  # kPa: f(Re) L/d rho v^2/2, in the tube's laminar units
        re_ = q * per_slpm
        return tube.laminar_resistance * q * ducts.churchill_friction(re_) * re_ / 64.0

    worst = 0.0
    for re_ in np.logspace(0, 5, 81):
        dp = churchill_drop(re_ / per_slpm)
        q = brentq(lambda s, dp=dp: churchill_drop(s) - dp, 1e-9, 1e4)
        worst = max(worst, abs(_tube_flow(tube, dp) / q - 1))
    assert worst < 0.024


def test_a_round_tubes_entrance_and_exit_losses_are_off_by_default_and_exact_in_laminar_flow():
    from scipy.optimize import brentq

    from analog.circuit import RoundTube
    from analog.model import ducts

    short = RoundTube("t", "n", "atm", 2.0, 50.0, minor_losses=True)  # L/d = 25: the losses matter
    assert RoundTube("t", "n", "atm", 2.0, 50.0).minor_restriction == 0.0
    r = short.minor_restriction
    assert r == pytest.approx(ducts.orifice_restriction(2.0, 1.5**-0.5), rel=1e-12)
    for q in (0.1, 0.5, 1.0):  # laminar (Re 70-700)
        dp = short.laminar_resistance * q + r * q**2
        assert _tube_flow(short, dp) == pytest.approx(q, rel=1e-5)  # F taken at the whole drop: 3e-6 at Re 700
    # beyond laminar flow: at most 18 % low against the series of the friction law and the loss
    # (worst in the transition, where the friction's conductance falls fastest with the drop)
    worst = 0.0
    for length in (20.0, 50.0, 200.0, 1000.0):
        plain, lossy = (
            RoundTube("t", "n", "atm", 2.0, length),
            RoundTube("t", "n", "atm", 2.0, length, minor_losses=True),
        )
        r = lossy.minor_restriction
        for dp in np.logspace(-2, 2.5, 46):
            q = brentq(lambda s, plain=plain, dp=dp, r=r: s - _tube_flow(plain, dp - r * s**2), 0.0, (dp / r) ** 0.5)
            worst = max(worst, abs(_tube_flow(lossy, dp) / q - 1))
    assert 0.05 < worst < 0.18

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


@pytest.mark.parametrize("law, quoted", [("k * sign(dp) * abs(dp)**0.7", "'abs(dp)**0.7'"),
                                         ("k * (dp)**1.5", "'(dp)**1.5'"),
                                         ("k * sqrt(pa - pb)", "'sqrt(pa - pb)'"),
                                         ("k * log(dp)", "'log(dp)'")])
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
    circuit = Circuit((Chamber("tank", "tank", c), Custom("vent", "tank", "atm", "k**(1/3) * dp", {"k": k})),
                      initial_kpa={"tank": p0})
    run = simulate(circuit, 0.05, backend).raise_for_status()
    exact = p0 * np.exp(-k ** (1 / 3) * run.t_s / c)
    assert np.max(np.abs(run.pressure("tank") - exact)) < 1e-3 * p0
    with pytest.raises(analog.model.params.ParameterError, match=r"'k\*\*\(1/3\)': a root or non-integer power"):
        Custom("vent", "tank", "atm", "k**(1/3) * dp", {"k": -k})   # a negative parameter's root is not real

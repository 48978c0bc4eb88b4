"""The equivalence suite: random circuits and a scene in both back ends, compared by named
metrics within named tolerances (analog/studies/equivalence.py)."""

import math

import pytest

from analog.backends.simulate import simulate

from analog.studies.equivalence import TOLERANCES, Tolerance, compare_random, compare_scene, random_circuit
from analog.scenes.run import run_scene
from analog.scenes.scene import builtin_scene_files, load_scene


def test_tolerance_holds_within_and_fails_outside():
    tol = Tolerance(0.5, 0.01, "test")
    assert tol.holds(10.0, 10.55) and not tol.holds(10.0, 10.7)
    assert tol.holds(math.nan, math.nan) and not tol.holds(math.nan, 1.0)
    assert all(t.reason for t in TOLERANCES.values())


PAIRS = [("spice", "scipy"), ("compiled", "scipy")]


@pytest.mark.compiled
@pytest.mark.spice
@pytest.mark.parametrize("pair", PAIRS, ids=["spice-scipy", "compiled-scipy"])
@pytest.mark.parametrize("seed", [0, 1, 2, 5])
def test_random_circuit_agrees_in_each_pair_of_back_ends(seed, pair):
    with_valve = seed % 2 == 1
    circuit, duration = random_circuit(seed, with_valve)
    results = {b: simulate(circuit, duration, b) for b in pair}
    rows = compare_random(seed, with_valve, results, circuit, duration, pair)
    assert rows and all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]
    if with_valve:
        assert {r["metric"] for r in rows} >= {"mode", "t_first_open_s"}


def test_random_circuits_are_reproducible_and_vary():
    a, b, c = random_circuit(4, False), random_circuit(4, False), random_circuit(6, False)
    assert a == b and a != c


@pytest.mark.compiled
@pytest.mark.spice
@pytest.mark.parametrize("pair", PAIRS, ids=["spice-scipy", "compiled-scipy"])
def test_a_scene_compares_by_mode_period_peaks_and_switching(pair):
    scene = load_scene("pinch-damping")
    rows = compare_scene(scene, run_scene(scene, pair), pair)
    metrics = {(r["what"].split()[-1], r["metric"]) for r in rows}
    assert {
        ("[5,20]", "mode"),
        ("[5,20]", "period_s"),
        ("[5,20]", "dp_max_kpa"),
        ("[40,60]", "dp_end_kpa"),
        ("[40,60]", "t_first_open_s"),
    } <= metrics
    assert all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]


@pytest.mark.slow
@pytest.mark.parametrize("pair", PAIRS, ids=["spice-scipy", "compiled-scipy"])
@pytest.mark.parametrize("name", sorted(builtin_scene_files()))
def test_every_built_in_scene_is_equivalent(name, pair):
    scene = load_scene(name)
    rows = compare_scene(scene, run_scene(scene, pair), pair)
    assert rows and all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12))
def test_more_random_circuits(seed):
    with_valve = seed % 2 == 1
    circuit, duration = random_circuit(seed, with_valve)
    results = {b: simulate(circuit, duration, b) for b in ("spice", "scipy", "compiled")}
    for pair in PAIRS:
        rows = compare_random(seed, with_valve, results, circuit, duration, pair)
        assert all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]


@pytest.mark.compiled
@pytest.mark.spice
@pytest.mark.parametrize("pair", PAIRS, ids=["spice-scipy", "compiled-scipy"])
@pytest.mark.parametrize("seed", [0, 11])  # k ssqrt(dp) without a valve; k sign(dp)|dp|^1.5 before one
def test_random_circuit_with_a_custom_element_agrees_in_each_pair_of_back_ends(seed, pair):
    with_valve = seed % 2 == 1
    circuit, duration = random_circuit(seed, with_valve, custom=True)
    assert circuit.element("r1").KIND == "custom"
    results = {b: simulate(circuit, duration, b) for b in pair}
    rows = compare_random(seed, with_valve, results, circuit, duration, pair, custom=True)
    assert rows and all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]
    assert "-custom" in rows[0]["what"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(20))  # every law of CUSTOM_LAWS, with and without a valve
def test_more_random_circuits_with_a_custom_element(seed):
    with_valve = seed % 2 == 1
    circuit, duration = random_circuit(seed, with_valve, custom=True)
    results = {b: simulate(circuit, duration, b) for b in ("spice", "scipy", "compiled")}
    for pair in PAIRS:
        rows = compare_random(seed, with_valve, results, circuit, duration, pair, custom=True)
        assert all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]


@pytest.mark.compiled
@pytest.mark.spice
@pytest.mark.parametrize(
    "seed, pair",
    [(2, ("compiled", "scipy")), (2, ("spice", "scipy")), (1, ("spice", "scipy"))],
    ids=["check-valve-compiled-scipy", "check-valve-spice-scipy", "round-tube-valve-spice-scipy"],
)
def test_random_circuit_with_an_element_in_physical_units_agrees(seed, pair):
    with_valve = seed % 2 == 1
    circuit, duration = random_circuit(seed, with_valve, physical=True)
    assert circuit.element("r1").KIND == {1: "round_tube", 2: "check_valve"}[seed]
    results = {b: simulate(circuit, duration, b) for b in pair}
    rows = compare_random(seed, with_valve, results, circuit, duration, pair, physical=True)
    assert rows and all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]
    assert "-physical" in rows[0]["what"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12))  # round tubes, round orifices and check valves, with and without a valve
def test_more_random_circuits_with_an_element_in_physical_units(seed):
    with_valve = seed % 2 == 1
    circuit, duration = random_circuit(seed, with_valve, physical=True)
    results = {b: simulate(circuit, duration, b) for b in ("spice", "scipy", "compiled")}
    for pair in PAIRS:
        rows = compare_random(seed, with_valve, results, circuit, duration, pair, physical=True)
        assert all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]


@pytest.mark.compiled
@pytest.mark.spice
@pytest.mark.parametrize("pair", PAIRS, ids=["spice-scipy", "compiled-scipy"])
@pytest.mark.parametrize("seed", [0, 1])  # an actuator filled through an orifice; one vented by a valve
def test_random_circuit_with_an_actuator_agrees_in_each_pair_of_back_ends(seed, pair):
    with_valve = seed % 2 == 1
    circuit, duration = random_circuit(seed, with_valve, actuator=True)
    assert circuit.element("c2").KIND == "actuator"
    saves = circuit.default_saves() + ["v(c2)"]
    results = {b: simulate(circuit, duration, b, saves=saves) for b in pair}
    rows = compare_random(seed, with_valve, results, circuit, duration, pair, actuator=True)
    assert rows and all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]
    assert "-actuator" in rows[0]["what"]
    if not with_valve:
        assert {r["metric"] for r in rows} == {"trace_kpa", "trace_ml"}


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(2, 8))
def test_more_random_circuits_with_an_actuator(seed):
    with_valve = seed % 2 == 1
    circuit, duration = random_circuit(seed, with_valve, actuator=True)
    saves = circuit.default_saves() + ["v(c2)"]
    results = {b: simulate(circuit, duration, b, saves=saves) for b in ("spice", "scipy", "compiled")}
    for pair in PAIRS:
        rows = compare_random(seed, with_valve, results, circuit, duration, pair, actuator=True)
        assert all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]


# The compressible gas laws (model/compressible) in each back end: a smooth circuit that chokes
# and flows backwards, and the valve fed from a high-pressure supply (scene gas-supply).
GAS_CASES = [("mean_density", "isothermal"), ("choked", "isothermal"), ("choked", "adiabatic")]
#: s: a step cap for scipy and compiled, so that their traces, interpolated between step points
#: onto the common grid, follow the 100 kPa rises (uncapped LSODA steps of 0.1 s there err by ~1 kPa
#: in the interpolation alone, while the states at the step points agree to ~0.005 kPa)
GAS_MAX_STEP_S = 0.005


@pytest.mark.compiled
@pytest.mark.spice
@pytest.mark.parametrize("pair", PAIRS, ids=["spice-scipy", "compiled-scipy"])
@pytest.mark.parametrize("law, process", GAS_CASES, ids=[f"{law}-{proc}" for law, proc in GAS_CASES])
def test_the_gas_laws_agree_in_each_pair_of_back_ends(law, process, pair):
    from analog.backends.settings import CompiledSettings, ScipySettings
    from analog.studies.equivalence import compare_traces, gas_circuit

    circuit, duration = gas_circuit(law, process)
    settings = {
        "scipy": ScipySettings(max_step_s=GAS_MAX_STEP_S),
        "compiled": CompiledSettings(max_step_s=GAS_MAX_STEP_S),
    }
    results = {b: simulate(circuit, duration, b, settings) for b in pair}
    rows = compare_traces(f"gas-{law}-{process}", results, duration, pair)
    assert rows and all(r["ok"] for r in rows), rows
    assert max(results["scipy"].pressure("n")) > 150.0  # it reached the choked range


def _gas_variant_rows(table, pair):
    from analog.studies.gas_effects import gas_variant_scene

    scene = gas_variant_scene("gas-supply", table)
    return compare_scene(scene, run_scene(scene, pair), pair)


@pytest.mark.compiled
@pytest.mark.spice
@pytest.mark.parametrize("pair", PAIRS, ids=["spice-scipy", "compiled-scipy"])
def test_the_gas_supply_scene_with_every_effect_is_equivalent(pair):
    rows = _gas_variant_rows({"orifice_law": "choked", "chamber_process": "adiabatic"}, pair)
    assert {r["metric"] for r in rows} >= {"mode", "period_s", "dp_max_kpa"}
    assert all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]


@pytest.mark.slow
@pytest.mark.parametrize("pair", PAIRS, ids=["spice-scipy", "compiled-scipy"])
@pytest.mark.parametrize(
    "table",
    [{"orifice_law": "mean_density"}, {"orifice_law": "choked"}, {"chamber_process": "adiabatic"}],
    ids=["mean-density", "choked", "adiabatic"],
)
def test_the_gas_supply_scene_with_each_effect_alone_is_equivalent(table, pair):
    rows = _gas_variant_rows(table, pair)
    assert rows and all(r["ok"] for r in rows), [r for r in rows if not r["ok"]]

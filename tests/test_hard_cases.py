"""Hard corners of parameter space, each run in both back ends.

Every case must end with finite values, x and dp within physical bounds derived from the
equations themselves, mass conserved, and the two back ends agreeing on the mode; or with a
clear error. The back ends run at their user-facing defaults (``SpiceSettings()``,
``ScipySettings()``) through ``analog.backends.simulate.simulate``, so ngspice's retry ladder
(``analog.backends.spice.retry``) is part of what is tested.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
from scipy.optimize import brentq

from analog.model import physics as ph
from analog.analysis.equilibria import equilibria, jacobian, spring_extrema
from analog.results.metrics import compute_metrics
from analog.model.numeric import ValveFunctions
from analog.model.params import InitialState, ValveSystem, preset
from analog.backends.result import Run, failed
from analog.backends.spice.retry import retry_ladder, run_with_retry
from analog.backends.settings import ScipySettings, SpiceSettings
from analog.backends.simulate import simulate_valve

#: Mass balance |int(Q_in - Q_out) dt - C0 (dp_end - dp_0)| relative to the flow through the
#: run (int(Q_in + |Q_out|) dt + C0 max|dp|): the trapezoid rule on the back end's own points
#: is O(h^2) on the steep flow pulses of each snap; the worst case measured is ~6e-5.
MASS_RTOL = 1e-3
#: Slack on the physical bounds, kPa and mm: ngspice's VNTOL-level undershoot, far below any
#: physical scale of the valve.
BOUND_SLACK = 1e-4
#: Near the Hopf point the amplitude changes slowly; the ratio of the late to the early
#: peak-to-peak dp must agree between back ends to this (measured difference ~0.5 %).
AMPLITUDE_RATIO_TOL = 0.02

INITIAL, MODIFIED = preset("initial"), preset("modified")


@dataclass(frozen=True)
class HardCase:
    """A system, a start, a duration (s) and optionally settings other than the defaults."""

    name: str
    system: ValveSystem
    start: InitialState
    duration_s: float
    spice: SpiceSettings = SpiceSettings()
    scipy: ScipySettings = ScipySettings()


def hopf_damping(q_in: float) -> float:
    """Damping b (N s/mm) at which tr(J) = 0 at the initial model's open equilibrium (Eq. 35):
    the equilibrium does not depend on b, and tr J = -dQ/ddp / C0 - A_v p_S'(x) / b."""
    system = ValveSystem(INITIAL, q_in)
    eq = equilibria(system)[0]
    fns = ValveFunctions(INITIAL)
    f, a = fns.scalar(ph.OPEN), fns.args
    slope = f["spring_pressure_dx"](0.0, eq.x_mm, *a)
    return -INITIAL.area_mm2 * slope * system.c0 / f["flow_ddp"](eq.dp_kpa, eq.x_mm, *a)


def fold_damping(q_in: float = 15.0, lo: float = 200.0, hi: float = 240.0, tol: float = 0.2) -> float:
    """Damping (N s/mm) of the fold of limit cycles of the modified model (paper: ~220 at
    Q_in = 15): below it the closed start ends on the stable oscillation, above it the
    oscillation is gone and the run ends in regulation. Bisection on that outcome (scipy), to
    0.1 % of b. (Started from a state on the b = 200 cycle instead, the bisection lands on the
    same b to 0.01 %: the boundary is the fold, not the edge of the closed start's basin.)"""
    settings = ScipySettings(rtol=1e-8, atol=1e-10)

    def oscillates(b: float) -> bool:
        system = ValveSystem(MODIFIED.with_overrides(damping=b), q_in)
        r = simulate_valve(system, InitialState.closed(MODIFIED), 30.0, "scipy", {"scipy": settings})
        return compute_metrics(r, system.valve).mode == "oscillation"

    assert oscillates(lo) and not oscillates(hi), "the fold is not bracketed"
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if oscillates(mid) else (lo, mid)
    return 0.5 * (lo + hi)


def _cases() -> list[HardCase]:
    out = []
    for b in (0.1, 10.0, 1e3, 1e6):
        out.append(
            HardCase(
                f"damping={b:g}",
                ValveSystem(INITIAL.with_overrides(damping=b), 4.0),
                InitialState.closed(INITIAL),
                10.0,
            )
        )
    for q in (0.0, 1e-3, 25.0, 100.0):
        out.append(HardCase(f"qin={q:g}", ValveSystem(INITIAL, q), InitialState.closed(INITIAL), 10.0))
    out += [
        HardCase("initial x0=x_open dp0=0", ValveSystem(INITIAL, 4.0), InitialState(0.0, INITIAL.x_open_mm), 10.0),
        HardCase("initial x0=x_open dp0=50", ValveSystem(INITIAL, 4.0), InitialState(50.0, INITIAL.x_open_mm), 10.0),
        HardCase(
            "modified x0=x_open dp0=30", ValveSystem(MODIFIED, 15.0), InitialState(30.0, MODIFIED.x_open_mm), 10.0
        ),
        HardCase("dp0=0 valve open", ValveSystem(INITIAL, 4.0), InitialState(0.0, INITIAL.x_open_mm + 2.0), 10.0),
        HardCase("backflow qin=0", ValveSystem(INITIAL, 0.0), InitialState(-20.0, INITIAL.x_open_mm + 2.0), 10.0),
        HardCase("backflow qin=4", ValveSystem(INITIAL, 4.0), InitialState(-20.0, INITIAL.x_open_mm + 2.0), 10.0),
        HardCase("rho=0", ValveSystem(MODIFIED.with_overrides(rho=0.0), 15.0), InitialState.closed(MODIFIED), 10.0),
        HardCase("rho=1", ValveSystem(MODIFIED.with_overrides(rho=1.0), 15.0), InitialState.closed(MODIFIED), 10.0),
    ]
    return out


def _spring_root(valve, level: float, lo: float, hi: float) -> float:
    fns = ValveFunctions(valve)
    return brentq(lambda xi: float(fns.spring_pressure_kpa(xi)) - level, lo, hi, xtol=1e-12)


def physical_bounds(system: ValveSystem, start: InitialState, r: Run) -> dict[str, tuple[float, float]]:
    """Bounds that follow from Eqs. 14-15 for this run.

    dp: Q_out has the sign of dp, so dp cannot fall below min(dp0, 0) nor rise faster than
    Q_in / C0 once positive. x: dx/dt has the sign of dp - p_S(x); below the rest position p_S
    falls below any dp the run reached, beyond the open curve's minimum it rises above it, so x
    stays between the roots of p_S(x) = min dp and p_S(x) = max dp on those outer flanks.
    """
    v = system.valve
    dp_lo = min(start.dp_kpa, 0.0)
    dp_hi = max(start.dp_kpa, 0.0) + system.q_in_slpm * float(r.t_s[-1]) / system.c0
    dmin, dmax = float(np.min(r.dp_kpa)), float(np.max(r.dp_kpa))
    x_lo = -v.h0_mm if dmin >= 0 else _spring_root(v, dmin, -20 * v.h0_mm, -v.h0_mm)
    ext = spring_extrema(v, ph.OPEN)
    if dmax <= ext.p_min_kpa:
        x_hi = ext.x_min_mm
    else:
        x_hi = _spring_root(v, dmax, ext.x_min_mm, ext.x_min_mm + 50 * v.h0_mm)
    return {"dp": (dp_lo, dp_hi), "x": (min(start.x_mm, x_lo), max(start.x_mm, x_hi))}


def mass_defect(system: ValveSystem, r: Run) -> tuple[float, float]:
    """(|int(Q_in - Q_out) dt - C0 (dp_end - dp_0)|, the flow scale it is judged against), SLPM*s."""
    balance = np.trapezoid(system.q_in_slpm - r.q_out_slpm, r.t_s)
    stored = system.c0 * (r.dp_kpa[-1] - r.dp_kpa[0])
    scale = np.trapezoid(system.q_in_slpm + np.abs(r.q_out_slpm), r.t_s) + system.c0 * np.max(np.abs(r.dp_kpa))
    return abs(balance - stored), float(scale)


def check_run(case: HardCase, r: Run) -> None:
    """Finite, within the physical bounds, mass-conserving (asserts with the case's name)."""
    assert r.ok, f"{case.name}: {r.backend} failed: {r.message}"
    for name in ("t_s", "dp_kpa", "x_mm", "q_out_slpm"):
        assert np.all(np.isfinite(getattr(r, name))), f"{case.name}: {r.backend} {name} not finite"
    assert r.t_s[-1] == pytest.approx(case.duration_s, rel=1e-9), f"{case.name}: {r.backend} stopped early"
    bounds = physical_bounds(case.system, case.start, r)
    for name, arr in (("dp", r.dp_kpa), ("x", r.x_mm)):
        lo, hi = bounds[name]
        assert arr.min() >= lo - BOUND_SLACK and arr.max() <= hi + BOUND_SLACK, (
            f"{case.name}: {r.backend} {name} in [{arr.min():.6g}, {arr.max():.6g}] outside [{lo:.6g}, {hi:.6g}]"
        )
    defect, scale = mass_defect(case.system, r)
    assert defect <= MASS_RTOL * scale + 1e-12, f"{case.name}: {r.backend} mass defect {defect:.3g} of {scale:.3g}"


def run_both(case: HardCase) -> tuple[Run, Run]:
    """The case in ngspice (with the retry ladder) and in scipy."""
    settings = {"spice": case.spice, "scipy": case.scipy}
    return (
        simulate_valve(case.system, case.start, case.duration_s, "spice", settings),
        simulate_valve(case.system, case.start, case.duration_s, "scipy", settings),
    )


@pytest.mark.spice
@pytest.mark.parametrize("case", _cases(), ids=lambda c: c.name)
def test_hard_case_both_back_ends(case):
    spice, scipy = run_both(case)
    check_run(case, spice)
    check_run(case, scipy)
    modes = [compute_metrics(r, case.system.valve).mode for r in (spice, scipy)]
    assert modes[0] == modes[1], f"{case.name}: modes differ: spice {modes[0]}, scipy {modes[1]}"


def _amplitude_ratio(r: Run, t_mid: float) -> float:
    early = (r.t_s >= t_mid / 2) & (r.t_s < t_mid)
    late = r.t_s >= t_mid
    return float(np.ptp(r.dp_kpa[late]) / np.ptp(r.dp_kpa[early]))


@pytest.mark.spice
@pytest.mark.parametrize("factor", (0.99, 1.01), ids=("below-hopf", "above-hopf"))
def test_within_one_percent_of_hopf(factor):
    """Initial model at Q_in = 15: 1 % below the Hopf damping a small cycle survives, 1 % above
    the spiral decays (rate ~0.02 /s, so the amplitude falls only slowly in 40 s). Both back
    ends must agree on the mode and on how fast the amplitude changes."""
    b = hopf_damping(15.0) * factor
    system = ValveSystem(INITIAL.with_overrides(damping=b), 15.0)
    case = HardCase(f"hopf x{factor}", system, InitialState.closed(INITIAL), 40.0)
    spice, scipy = run_both(case)
    check_run(case, spice)
    check_run(case, scipy)
    ratios = [_amplitude_ratio(r, 30.0) for r in (spice, scipy)]
    assert ratios[0] == pytest.approx(ratios[1], abs=AMPLITUDE_RATIO_TOL)
    eq = equilibria(system)[0]
    ev = np.linalg.eigvals(jacobian(system, eq.dp_kpa, eq.x_mm))
    assert (ev.real.max() > 0) == (factor < 1), "the factor is on the wrong side of the Hopf point"
    modes = [compute_metrics(r, system.valve).mode for r in (spice, scipy)]
    assert modes[0] == modes[1]


@pytest.fixture(scope="module")
def b_fold() -> float:
    return fold_damping()


@pytest.mark.spice
@pytest.mark.parametrize(
    "factor, expected", ((0.99, "oscillation"), (1.01, "regulation")), ids=("below-fold", "above-fold")
)
def test_within_one_percent_of_fold_of_limit_cycles(b_fold, factor, expected):
    """Modified model at Q_in = 15 on either side of the fold of limit cycles (located above
    with scipy; the paper reads ~220 N s/mm off Fig. 14): ngspice must see the same side."""
    assert 200.0 < b_fold < 240.0, f"fold of limit cycles at b = {b_fold:.1f}, far from the paper's ~220"
    system = ValveSystem(MODIFIED.with_overrides(damping=b_fold * factor), 15.0)
    case = HardCase(f"fold x{factor}", system, InitialState.closed(MODIFIED), 30.0)
    spice, scipy = run_both(case)
    check_run(case, spice)
    check_run(case, scipy)
    modes = [compute_metrics(r, system.valve).mode for r in (spice, scipy)]
    assert modes == [expected, expected]


def _long_run(duration_s: float) -> None:
    """A long oscillator run at the balanced presets: stays bounded and conserves mass, and
    the two back ends still agree on the period over the last 60 s (phase drift is allowed)."""
    from analog.backends.presets import solver_preset

    p = solver_preset("balanced")
    case = HardCase(
        f"{duration_s:g} s",
        ValveSystem(INITIAL, 4.0),
        InitialState.closed(INITIAL),
        duration_s,
        p.settings["spice"],
        p.settings["scipy"],
    )
    spice, scipy = run_both(case)
    check_run(case, spice)
    check_run(case, scipy)
    ms = [compute_metrics(r, INITIAL, duration_s - 60.0, duration_s) for r in (spice, scipy)]
    assert ms[0].mode == ms[1].mode == "oscillation"
    # both presets state <= 1e-3 period error against the reference, so they agree within 2e-3
    assert ms[0].period_s == pytest.approx(ms[1].period_s, rel=2e-3)


@pytest.mark.spice
def test_600_second_run():
    """The 600 s run (about 500 cycles; ~10 s in ngspice, ~20-30 s in scipy on this machine).
    Not marked slow: the hard-case suite that CI runs includes it on purpose."""
    _long_run(600.0)


# ---- the retry policy ---------------------------------------------------------------------


def _fake_runner(fail_while):
    """A settings -> Run runner that fails with ngspice's words while ``fail_while(s)``."""
    calls = []

    def run(s: SpiceSettings) -> Run:
        calls.append(s)
        if fail_while(s):
            return failed(
                "spice",
                "ngspice command 'run' failed (rc=1): doAnalyses: TRAN:  Timestep too small; "
                "time = 1.1, timestep = 1e-18",
                0.01,
            )
        t = np.array([0.0, 1.0])
        return Run("spice", t, {}, 0.02)

    return run, calls


def test_retry_ladder_order():
    s = SpiceSettings(method="trap", tmax_s=1e-2, reltol=1e-6)
    ladder = [settings for _, settings in retry_ladder(s)]
    assert ladder[0] == s
    assert ladder[1] == replace(s, method="gear")
    assert ladder[2].method == "gear" and ladder[2].tmax_s == pytest.approx(1e-3)
    assert ladder[3].reltol == pytest.approx(1e-5) and ladder[3].tmax_s == pytest.approx(1e-3)


def test_retry_recovers_with_gear_and_reports_it():
    run, calls = _fake_runner(lambda s: s.method == "trap")
    r = run_with_retry(run, SpiceSettings(method="trap"))
    assert r.ok and len(calls) == 2 and calls[1].method == "gear"
    assert r.stats["settings_used"] == "method=gear" and len(r.stats["retries"]) == 1
    assert r.wall_s == pytest.approx(0.03)  # the failed attempt's time is charged too


def test_retry_gives_a_clear_error_when_every_rung_fails():
    run, calls = _fake_runner(lambda s: True)
    r = run_with_retry(run, SpiceSettings(method="trap"))
    assert not r.ok and len(calls) == 4
    assert "scipy back end" in r.message and "tmax" in r.message and r.message.count("Timestep too small") == 4


def test_retry_does_not_hide_other_errors():
    calls = []

    def run(s):
        calls.append(s)
        return failed("spice", "ngspice refused the netlist (rc=1): unknown subckt", 0.0)

    r = run_with_retry(run, SpiceSettings())
    assert not r.ok and len(calls) == 1 and "not a step-size failure" in r.message

"""The work-precision machinery: reference convergence, error metrics, Pareto fronts, one
short measured curve, the headline figure from the committed study. The full study is
``python -m compare.work_precision`` (its quick form runs here under ``-m slow``)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from analog.backends.result import ValveTrace
from analog.backends.registry import BUILTIN_NAMES as BACKENDS
from compare import cases as cs
from compare.errors import errors, headline
from compare.reference import convergence, reference
from compare.work_precision.fronts import front_is_monotone, pareto_front
from compare.work_precision.grid import scipy_config, spice_config
from compare.work_precision.headline import headline_data, headline_figure, read_presets
from compare.work_precision.measure import measure
from compare.work_precision.study import study
from compare.work_precision.table import read_rows

#: The reference must be converged far below the errors studied (the smallest ngspice errors
#: are ~1e-5, the smallest scipy ones ~1e-11); halving its rtol may move a feature by this much.
REFERENCE_CONVERGED = 1e-10
#: A copy of the reference sampled on its own dense output at 0.1 ms must show period,
#: switching and waveform errors far below anything studied (linear crossing interpolation
#: leaves ~1e-8).
SELF_ERROR = 1e-6


@pytest.fixture(scope="module")
def case():
    return cs.oscillator(6.0)


@pytest.fixture(scope="module")
def ref(case):
    return reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)


def _sampled(ref, t: np.ndarray, time_scale: float = 1.0, shift_s: float = 0.0) -> ValveTrace:
    """The reference sampled at ``t`` (s), optionally slowed by ``time_scale`` and delayed."""
    dp, x = ref.dense((t - shift_s) / time_scale)
    return ValveTrace("test", t, dp, x, np.zeros_like(t), 0.0)


def test_reference_converges_when_its_tolerance_is_halved(ref):
    change = convergence(ref)
    assert ref.features.mode == "oscillation"
    assert max(v for v in change.values() if not math.isnan(v)) < REFERENCE_CONVERGED, change


def test_reference_period_matches_the_shooting_analysis(ref):
    # two independent routes to the same limit cycle: the transient reference and the
    # Poincare-section fixed point of analog.analysis.cycles
    from analog.analysis.cycles import principal_cycles

    stable = [c for c in principal_cycles(ref.system) if c.stable]
    assert len(stable) == 1
    assert ref.features.period_s == pytest.approx(stable[0].period_s, rel=1e-6)


def test_errors_of_the_reference_itself_are_negligible(case, ref):
    # 0.1 ms output: crossings interpolated linearly are then exact to ~1e-8 of a period
    cand = _sampled(ref, np.arange(0.0, case.duration_s + 1e-12, 1e-4))
    e = errors(cand, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)
    for name in ("period", "waveform"):
        assert e[name] < SELF_ERROR, (name, e[name])
    # x crosses x_open with a large curvature: linear interpolation of the sampled crossing is
    # second order, ~3e-7 s at 0.1 ms output, i.e. ~2.5e-6 of the 0.12 s open time
    assert e["switching"] < 10 * SELF_ERROR


def test_sampled_peak_error_is_first_order_in_the_output_spacing(case, ref):
    """Peaks are read off a run's own points, as a user reads them. dp turns from rising at
    Q_in/C0 = 67 kPa/s to falling within milliseconds at the snap, so a sampled peak misses
    by about h * 67 kPa/s: first order in the spacing h near the peak, which the parabolic
    refinement cannot repair. This is why long steps near the snap cost peak accuracy."""
    errs = []
    for h in (1e-3, 1e-4):
        cand = _sampled(ref, np.arange(0.0, case.duration_s + 1e-12, h))
        errs.append(errors(cand, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)["peak"])
    q_over_c0 = case.system.q_in_slpm / case.system.c0
    assert errs[0] < 1e-3 * q_over_c0 / ref.features.peak_kpa  # at most h * dp/dt / peak
    assert 3.0 < errs[0] / errs[1] < 30.0  # ~10x for 10x finer output


def test_period_error_of_a_slowed_copy_is_its_slowdown(case, ref):
    """A copy running 1e-3 slower has a period error of 1e-3; after phase alignment its
    waveform error stays small, while the unaligned pointwise error would not."""
    t = np.arange(0.0, case.duration_s + 1e-12, 1e-4)
    cand = _sampled(ref, t, time_scale=1.001)
    e = errors(cand, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)
    assert e["period"] == pytest.approx(1e-3, rel=1e-3)
    # a slower clock does not change the peaks: what is left is the sampling bound h dp/dt
    assert e["peaks"] < 1e-4 * case.system.q_in_slpm / case.system.c0 / ref.features.peak_kpa
    assert e["switching"] == pytest.approx(1e-3, rel=1e-2)
    dp_ref, _ = ref.dense(t)
    pointwise = np.max(np.abs(cand.dp_kpa - dp_ref)) / (ref.features.peak_kpa - ref.features.trough_kpa)
    assert e["waveform"] < 0.05 * pointwise


def test_a_delayed_copy_has_no_waveform_error(case, ref):
    t = np.arange(0.3, case.duration_s + 1e-12, 1e-4)
    cand = _sampled(ref, t, shift_s=0.3)
    e = errors(cand, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)
    assert e["waveform"] < SELF_ERROR and e["period"] < SELF_ERROR


def test_a_wrong_mode_is_an_infinite_error(case, ref):
    t = np.linspace(0.0, case.duration_s, 1000)
    flat = ValveTrace("test", t, np.full_like(t, 30.0), np.full_like(t, 1.5), np.zeros_like(t), 0.0)
    e = errors(flat, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)
    assert headline(e, ref.features.mode) == math.inf


def test_pareto_front_drops_dominated_and_non_finite_points():
    pts = [
        (1.0, 1e-2, "a"),
        (2.0, 1e-3, "b"),
        (1.5, 5e-2, "dominated"),
        (3.0, 1e-3, "no gain"),
        (0.5, math.inf, "failed"),
        (4.0, 1e-5, "c"),
    ]
    front = pareto_front(pts)
    assert [p[2] for p in front] == ["a", "b", "c"]
    assert front_is_monotone(front)
    assert not front_is_monotone([(1.0, 1e-3, "x"), (2.0, 1e-2, "worse for more time")])


@pytest.mark.spice
def test_a_short_measured_curve(case, ref):
    """ngspice (trap, TMAX 10 ms) buys accuracy with RELTOL; every row carries the timing
    split; errors are not asserted against copied numbers, only their ordering."""
    rows = [measure(spice_config("trap", 1e-2, r), case, ref, repeats=5) for r in (1e-4, 1e-7)]
    rows.append(measure(scipy_config("LSODA", 1e-8), case, ref, repeats=5))
    assert all(r["status"] == "ok" and r["repeats"] == 5 for r in rows)
    assert rows[1]["err_headline"] < rows[0]["err_headline"] / 10
    assert rows[2]["err_headline"] < rows[1]["err_headline"]
    for r in rows[:2]:
        assert r["analysis_s"] > 0 and r["load_s"] > 0 and r["fetch_s"] > 0
        assert r["wall_min_s"] <= r["wall_s"] <= r["wall_max_s"]
        assert math.isfinite(r["pyspice_over_analysis"])


@pytest.mark.spice
def test_quick_study_checks_pass(tmp_path):
    """``analog bench --quick``: fronts monotone and presets within their stated error.
    Not marked slow: this is the short form that CI runs (about 30 s)."""
    summary = study(quick=True, out_dir=tmp_path, log=lambda *_: None)
    assert summary["fronts_monotone"]
    assert summary["presets_meet_stated_error"], summary["presets"]
    assert (tmp_path / "work_precision_quick.png").stat().st_size > 10_000


# --- the headline figure, from the committed full study ---------------------------------------

RESULTS = Path(__file__).resolve().parent.parent / "compare" / "results"


@pytest.fixture(scope="module")
def stored():
    """The committed study's rows and the headline figure's data built from them."""
    rows = read_rows(RESULTS / "work_precision.csv")
    return rows, headline_data(rows, read_presets(RESULTS / "presets.csv"))


def test_headline_has_one_front_per_back_end_per_case(stored):
    rows, data = stored
    assert list(data.fronts) == list(dict.fromkeys(r["case"] for r in rows)) and len(data.fronts) == 4
    for case, by_backend in data.fronts.items():
        assert set(by_backend) == {r["backend"] for r in rows if r["case"] == case} == set(BACKENDS)
        for backend, front in by_backend.items():
            assert front and front_is_monotone(front), (case, backend)
            mine = [r for r in rows if r["case"] == case and r["backend"] == backend]
            by_label = {r["label"]: r for r in mine}
            for t, e, label in front:  # every point is a measured row of this back end ...
                assert (by_label[label]["wall_s"], by_label[label]["err_headline"]) == (t, e)
            for r in mine:  # ... and no row of it is cheaper and at least as accurate
                assert not any(r["wall_s"] < t and r["err_headline"] <= e for t, e, _ in front), r["label"]


def test_headline_fronts_are_the_stored_pareto_fronts(stored):
    _, data = stored
    with open(RESULTS / "pareto.csv") as fh:
        saved: dict = {}
        for r in csv.DictReader(fh):
            if r["metric"] == "headline" and r["backends"] != "all":
                saved.setdefault((r["case"], r["backends"]), []).append((int(r["rank"]), r["config"]))
    ours = {(c, b): [p[2] for p in f] for c, fb in data.fronts.items() for b, f in fb.items()}
    assert ours == {k: [label for _, label in sorted(v)] for k, v in saved.items()}


def test_headline_marks_every_preset_of_every_back_end(stored):
    from analog.backends.presets import presets

    known = presets()
    _, data = stored
    assert data.presets_case == cs.oscillator().name
    assert set(data.presets) == set(known)
    for name, points in data.presets.items():
        assert set(points) == set(BACKENDS)
        for backend, (t, e) in points.items():  # the check the study ran: each meets its stated error
            assert t > 0 and e <= known[name].stated_error, (name, backend, e)


def test_headline_figure_draws_the_fronts_and_presets(stored):
    pytest.importorskip("matplotlib")
    from analog.results.plots import pyplot

    _, data = stored
    fig = headline_figure(data)
    try:
        for ax, (case, by_backend) in zip(fig.axes, data.fronts.items()):
            lines = {ln.get_gid(): ln for ln in ax.get_lines() if ln.get_gid()}
            fronts_drawn = {g for g in lines if g.startswith("front:")}
            assert fronts_drawn == {f"front:{b}" for b in by_backend}, case
            for b, front in by_backend.items():
                assert list(lines[f"front:{b}"].get_xdata()) == [p[0] for p in front]
                assert list(lines[f"front:{b}"].get_ydata()) == [p[1] for p in front]
            presets = {g for g in lines if g.startswith("preset:")}
            expected = {f"preset:{n}:{b}" for n, pts in data.presets.items() for b in pts}
            assert presets == (expected if case == data.presets_case else set()), case
        assert len(fig.legends) == 1
    finally:
        pyplot().close(fig)

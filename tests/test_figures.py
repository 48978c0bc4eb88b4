"""The model figures (the gallery analog/studies/figures.py and the *_plot modules it draws
with) show what the paper's figures show: checked on the matplotlib Figure objects (lines,
markers, labels), not on pixels."""

import math

import numpy as np
import pytest

from analog.model.params import ValveSystem, preset

pytest.importorskip("matplotlib")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    from analog.results.plots import pyplot

    pyplot().close("all")


def _lines(ax, gid=None, label=None):
    return [
        ln
        for ln in ax.get_lines()
        if (gid is None or ln.get_gid() == gid) and (label is None or ln.get_label().startswith(label))
    ]


# --- Fig. 7 ---------------------------------------------------------------------------------


def test_regulation_boundary_is_eq35_and_matches_the_inflow_ranges():
    from analog.analysis.stability import min_damping_at, regulation_boundary, stable_inflow_ranges
    from analog.model.modes import folds

    v = preset("initial", psi_per_mm=10.0)
    rb = regulation_boundary(ValveSystem(v, 15.0))
    # the region starts where Eq. 35 meets the Q+ fold (b ~ 606, not the 1e3 of a coarse grid)
    assert rb.b_start == pytest.approx(min_damping_at(ValveSystem(v, 15.0), folds(v).x_plus_mm), rel=1e-3)
    assert 600 < rb.b_start < 612
    assert rb.q_max_slpm == pytest.approx(folds(v).q_plus_slpm, rel=1e-9)
    for b in (700.0, 1e4, 1e6):
        r = stable_inflow_ranges(ValveSystem(v.with_overrides(damping=b), 15.0))[0]
        assert rb.q_lo_at(b) == pytest.approx(r.q_lo_slpm, rel=1e-6)
    assert math.isnan(rb.q_lo_at(500.0))


def test_fig7_is_faceted_over_psi_with_markers_b_min_and_a_whole_title():
    from analog.studies.figures import fig_7
    from analog.studies.stability_plot import B_MARKERS

    fig = fig_7()
    facets, proj = fig.axes[:4], fig.axes[4]
    assert [a.get_xlabel() for a in facets] == ["damping b [N s/mm]"] * 4
    assert proj.get_xlabel() == "ψ [1/mm]"  # the third axis, psi, is read off a panel of its own
    for ax in facets:
        lower = _lines(ax, label="lower end")[0]
        assert lower.get_xdata().min() < 1e3  # drawn from Eq. 35, no grid edge
        assert ax.get_legend() is None  # the legend is the figure's, off the data
    psi10 = facets[2]
    lower = _lines(psi10, label="lower end")[0]
    assert np.nanmin(lower.get_xdata()) == pytest.approx(606, rel=0.01)
    points = _lines(psi10, gid="point")
    assert [p.get_xdata()[0] for p in points] == list(B_MARKERS)
    assert [p.get_color() for p in points] == ["tab:red", "tab:red", "tab:green", "tab:green"]
    assert [t.get_text() for t in psi10.texts] == ["b1", "b2", "b3", "b4"]
    (b_min,) = _lines(psi10, gid="b_min")
    assert b_min.get_xdata()[0] == pytest.approx(1240, rel=1e-3) and b_min.get_ydata()[0] == 15
    assert fig.legends
    fig.canvas.draw()
    box = fig._suptitle.get_window_extent()
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width


def test_stability_figure_marks_the_requested_point():
    from analog.studies.stability_plot import stability_region_figure

    fig = stability_region_figure(preset("initial"), [10.0], point=(20.0, 15.0))
    (star,) = _lines(fig.axes[0], gid="point")
    assert (star.get_xdata()[0], star.get_ydata()[0], star.get_color()) == (20.0, 15.0, "tab:red")
    assert _lines(fig.axes[0], gid="b_min")


# --- Figs. 8 and 13 -------------------------------------------------------------------------


def test_fig8_trajectory_starts_near_the_cycle_and_converges_inside_the_axes():
    from analog.analysis.equilibria import equilibria
    from analog.studies.figures import near_cycle_start, trajectory_figure

    start = near_cycle_start("initial", 1.0, 15.0)
    eq = equilibria(ValveSystem(preset("initial"), 15.0))[0]
    assert start.x_mm == pytest.approx(eq.x_mm) and 65 < start.dp_kpa < 75  # on the b = 1 relaxation cycle
    fig = trajectory_figure("initial", [1e6], 15.0, "b4", duration_s=10.0, cycle_b=1.0)
    qp, xp, tp = fig.axes
    blue, magenta = _lines(tp, gid="trajectory")
    assert blue.get_label().startswith("near the limit cycle")
    # from the closed start Δp reached 2500 kPa in 10 s; from near the cycle it settles
    assert blue.get_ydata()[-1] == pytest.approx(eq.dp_kpa, rel=0.02)
    for ax in (qp, xp):
        lo, hi = ax.get_ylim()
        for ln in _lines(ax, gid="trajectory"):
            assert lo <= ln.get_ydata().min() and ln.get_ydata().max() <= hi
        assert ln.get_xdata().min() >= ax.get_xlim()[0] and ln.get_xdata().max() <= ax.get_xlim()[1]


def test_fig8_colours_the_stable_closed_state():
    from analog.analysis.stability import stable_along
    from analog.studies.figures import trajectory_figure

    v = preset("initial", damping=1e6)
    fig = trajectory_figure("initial", [1e6], 15.0, "b4", duration_s=0.5, cycle_b=1.0)
    qp = fig.axes[0]
    (green,) = _lines(qp, gid="stable")
    q, dp = np.asarray(green.get_xdata(), float), np.asarray(green.get_ydata(), float)
    closed = np.isfinite(q) & (q == 0)
    assert closed.any() and dp[closed].max() > 60  # the closed state, Q_out = 0, up to p+_snap
    assert qp.get_xlim()[0] < 0  # and not hidden under the axis
    # Eq. 21: stable where the spring slope is positive, i.e. left of its maximum at x ~ -4 mm
    x = np.array([-9.0, -5.0, -3.0, 0.5])
    assert list(stable_along(ValveSystem(v, 15.0), x)) == [True, True, False, False]


# --- Figs. 9 and 14 -------------------------------------------------------------------------


def test_fig9_equilibrium_marker_changes_with_b():
    from analog.studies.figures import cycle_vs_b_figure

    fig = cycle_vs_b_figure("initial", [1230.0, 1300.0], "t", {"Hopf": 1240.0})
    a, ev = fig.axes[0], fig.axes[1]
    eq = {ln.get_color(): ln.get_label() for ln in _lines(a, gid="equilibrium")}
    assert set(eq) == {"tab:red", "tab:green"}  # before: drawn red whatever b
    assert "1230" in eq["tab:red"] and "1300" in eq["tab:green"]
    assert len(_lines(a, gid="cycle")) == 1  # the cycle at 1230 only: none past the Hopf point
    (mark,) = _lines(ev, gid="transition")
    assert mark.get_xdata()[0] == 1240.0 and mark.get_ydata()[0] == 0.0
    kinds = [t.get_text() for t in ev.texts if t.get_gid() == "kind"]
    assert kinds == ["unstable node", "unstable spiral", "stable spiral", "stable node"]


# --- Figs. 5 and 12 -------------------------------------------------------------------------


def test_fig12_shows_the_closed_state_on_the_q_dp_panel():
    from analog.studies.figures import fig_12

    qp = fig_12().axes[1]
    (closed,) = _lines(qp, gid="closed")
    q = np.asarray(closed.get_xdata(), float)
    dp = np.asarray(closed.get_ydata(), float)[np.isfinite(q)]
    assert np.all(q[np.isfinite(q)] == 0) and dp.min() == 0 and dp.max() > 70  # up to p+_snap,stiff = 72 kPa
    assert qp.get_xlim()[0] < 0  # visible, not under the spine


def test_fig5_q_dp_panel_leaves_room_for_the_closed_state():
    from analog.studies.figures import fig_5

    assert fig_5().axes[2].get_xlim()[0] < 0


# --- Fig. 16 --------------------------------------------------------------------------------


def test_fig16_marks_the_jumps_and_q_snap():
    from analog.analysis.equilibria import spring_extrema
    from analog.model import physics as ph
    from analog.studies.figures import fig_16

    v = preset("modified")
    fig = fig_16()
    a, b = fig.axes[:2]
    dots = [ln for ln in _lines(a, gid="jump") if ln.get_marker() == "o"]
    jumps = [ln for ln in _lines(a, gid="jump") if ln.get_marker() != "o"]
    assert sorted(d.get_ydata()[0] for d in dots) == pytest.approx([r * v.c_i for r in (0, 0.25, 0.5, 0.75, 1)])
    assert all(list(j.get_xdata()) == [v.x_open_mm] * 2 for j in jumps) and len(jumps) == 5
    snaps = _lines(b, gid="q_snap")
    assert len(snaps) == 5 and all(s.get_marker() == "v" and s.get_color() == "tab:red" for s in snaps)
    ex = spring_extrema(v, ph.OPEN)
    assert all(s.get_ydata()[0] == pytest.approx(ex.p_min_kpa) for s in snaps)  # dp-_snap of the soft curve
    assert len(_lines(b, gid="q_reg")) == 5


# --- analyze bifurcation --out --------------------------------------------------------------


def test_bifurcation_figure_has_units_a_labelled_fold_and_the_unstable_branch_dashed():
    from analog.analysis.bifurcation import bifurcations
    from analog.studies.bifurcation_plot import bifurcation_figure

    res = bifurcations(ValveSystem(preset("modified"), 15.0), "damping", [100.0, 200.0, 300.0])
    assert len(res.lpc) == 1
    fig = bifurcation_figure(res, "t")
    a, b = fig.axes[:2]
    assert a.get_xlabel() == b.get_xlabel() == "damping b [N s/mm]"
    unstable = _lines(a, gid="unstable cycle")
    assert len(unstable) == 2 and all(ln.get_linestyle() == "--" for ln in unstable)
    assert np.isfinite(unstable[0].get_ydata()[:2]).all()  # at b = 100 and 200, inside the stable cycle
    stable = _lines(a, gid="stable cycle")
    assert stable and all(ln.get_linestyle() == "-" for ln in stable)
    (fold,) = _lines(a, gid="lpc")
    # the grazing fold, 218.6533 (docs/benchmarks/grazing_folds.md), labelled to 0.1 N s/mm
    assert fold.get_label().startswith("fold of limit cycles at 218.7 N s/mm")
    assert "fold of limit cycles" in [t.get_text() for t in a.get_legend().get_texts()][-1]
    assert b.get_ylabel() == "Re λ [1/s]"


def test_param_labels_carry_units():
    from analog.studies.bifurcation_plot import param_label

    assert param_label("q_in_slpm") == "Q_in [SLPM]"
    assert param_label("psi_per_mm") == "ψ [1/mm]"
    assert param_label("x_open_mm") == "x_open [mm]"


# --- Fig. 17D and analyze modes --out -------------------------------------------------------


def test_mode_bars_end_at_the_grid_ends():
    from analog.analysis.design import ModeRow
    from analog.studies.mode_map_plot import mode_map_figure

    rows = [ModeRow(q, q <= 3, q >= 3, q == 5, None, None) for q in (1.0, 2.0, 3.0, 4.0, 5.0)]
    ax = mode_map_figure([("d", rows)], "t").axes[0]
    bars = {p.get_gid(): (p.get_x(), p.get_x() + p.get_width()) for p in ax.patches}
    assert bars["bar:d:regulation"] == (1.0, 3.0)  # before: 0.5 .. 3.5
    assert bars["bar:d:open"] == (3.0, 5.0)
    (tick,) = _lines(ax, gid="bar:d:oscillation")  # one inflow: a tick at 5, not a bar 4.5 .. 5.5
    assert tick.get_xdata()[0] == 5.0
    assert "grid step 1 SLPM" in ax.get_xlabel()

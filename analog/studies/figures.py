"""The model figures of the paper (4B, 5-9, 12-17D), regenerated from the package's analysis.

Every figure is computed here from ``analog.analysis`` and the simulators; nothing is read from
the paper except the parameter tables (the presets) and the example data set, which is
generated from the paper's open-state law (``analog/data``). matplotlib is imported lazily.
Each ``fig_*`` function returns a matplotlib Figure titled with what it shows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from analog.model.params import C0_DEFAULT, InitialState, ValveSystem, preset
# to_png is also imported from here by the commands that save these figures
from analog.results.plots import STABLE_COLOUR, UNSTABLE_COLOUR, pyplot, to_png

def _stability_along(system: ValveSystem, x: np.ndarray) -> np.ndarray:
    """True where the equilibrium at x would be stable (``analysis.stability.stable_along``:
    Eq. 25 on the open branch, Eq. 21 on the closed one)."""
    from analog.analysis.stability import stable_along
    return stable_along(system, x)


def _nullcline_panels(axes, system: ValveSystem, q_values, stable_overlay: bool = False):
    """Draw dx/dt = 0 (black) and ddp/dt = 0 for each Q_in (coloured) in x-dp, x-Q, Q-dp."""
    from analog.analysis.equilibria import equilibria
    from analog.analysis.nullclines import nullclines
    base = nullclines(system)
    x, p, q = base.x_mm, base.dp_x_kpa, base.q_x_slpm
    closed = x <= system.valve.x_open_mm
    for ax, (u, w) in zip(axes, ((x, p), (x, q), (q, p))):
        ax.plot(np.where(closed, u, np.nan), np.where(closed, w, np.nan), color="k", lw=1.5)
        ax.plot(np.where(~closed, u, np.nan), np.where(~closed, w, np.nan), color="k", lw=1.5,
                label="dx/dt = 0")
        if stable_overlay:
            st = _stability_along(system, x)
            ax.plot(np.where(st, u, np.nan), np.where(st, w, np.nan), color=STABLE_COLOUR, lw=4, alpha=0.5,
                    label="stable equilibria")
    colors = ["tab:blue", "tab:orange", "tab:purple", "tab:brown"]
    for c, qi in zip(colors, q_values):
        s = ValveSystem(system.valve, qi, system.c0)
        n = nullclines(s, x)
        axes[0].plot(x, n.dp_q_kpa, color=c, lw=1, label=f"ddp/dt = 0, Q_in = {qi:g}")
        axes[1].axhline(qi, color=c, lw=1)
        for e in equilibria(s):
            for ax, (u, w) in zip(axes, ((e.x_mm, e.dp_kpa), (e.x_mm, e.q_out_slpm), (e.q_out_slpm, e.dp_kpa))):
                ax.plot(u, w, "o", color=STABLE_COLOUR if e.stable else UNSTABLE_COLOUR, ms=5)
    axes[0].set_ylim(0, 1.4 * max(np.nanmax(p[closed]), 1.0))
    axes[2].set_ylim(0, 1.4 * max(np.nanmax(p[closed]), 1.0))
    axes[1].set_ylim(0, max(q_values) * 1.6)
    axes[2].set_xlim(-0.025 * max(q_values) * 1.6, max(q_values) * 1.6)   # the closed state lies on Q_out = 0
    for ax, (xl, yl) in zip(axes, (("x [mm]", "Δp [kPa]"), ("x [mm]", "Q_out [SLPM]"), ("Q_out [SLPM]", "Δp [kPa]"))):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
    axes[0].legend(fontsize=7, loc="upper right")


def nullcline_figure(system: ValveSystem, title: str):
    """Both nullclines of one system in the three projections, equilibria marked by stability."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    _nullcline_panels(axes, system, [system.q_in_slpm])
    fig.suptitle(title)
    return fig


def fig_4b():
    """Fig. 4B/C: the spring pressure p_S(x) and the conductance c_v(x) of the initial model."""
    from analog.analysis.equilibria import spring_extrema
    from analog.model.numeric import ValveFunctions
    plt = pyplot()
    v = preset("initial")
    fns = ValveFunctions(v)
    x = np.linspace(-v.h0_mm, 12, 1500)
    ex = spring_extrema(v)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    a.plot(x, fns.spring_pressure_kpa(x), "k")
    a.plot([ex.x_max_mm], [ex.p_max_kpa], "o", color="tab:red", label=f"p+_snap = {ex.p_max_kpa:.1f} kPa")
    a.plot([ex.x_min_mm], [ex.p_min_kpa], "v", color="tab:green", label=f"p-_snap = {ex.p_min_kpa:.2f} kPa")
    a.set_xlabel("x [mm]")
    a.set_ylabel("p_S [kPa]")
    a.legend()
    a.set_title("(B) spring pressure, Eqs. 8 and 10")
    b.plot(x, fns.conductance(x), "k")
    b.axvline(v.x_open_mm, color="grey", ls=":", label="x_open")
    b.set_xlabel("x [mm]")
    b.set_ylabel("c_v [SLPM/√kPa]")
    b.legend()
    b.set_title("(C) conductance, Eq. 13")
    fig.suptitle("Fig. 4B-C: spring model and valve conductance of the initial model (Table 1)")
    return fig


def fig_5():
    """Fig. 5: nullclines of the initial model for Q_in = 10, 20, 30 SLPM in three projections."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.3), constrained_layout=True)
    _nullcline_panels(axes, ValveSystem(preset("initial"), 10.0), [10.0, 20.0, 30.0])
    fig.suptitle("Fig. 5: nullclines of the initial model (Table 1) in the x-Δp, x-Q_out and Q_out-Δp planes; "
                 "dots: equilibria (green stable, red unstable at b = 20)")
    return fig


def _example_data():
    from analog.analysis.fitting import EXAMPLE_CSV, load_csv
    return load_csv(EXAMPLE_CSV)


def fig_6():
    """Fig. 6: effect of x_open (psi = 1) and of psi (x_open = 1) on c_v(x_eq) and on the
    nullcline in the Q_out-dp plane, with c_i and s_inf refitted to the example data each time."""
    from analog.analysis.design import psi_cusp
    from analog.analysis.fitting import fit_open_conductance, refit_for
    from analog.analysis.nullclines import nullclines
    from analog.model.numeric import ValveFunctions
    plt = pyplot()
    data = _example_data()
    base = preset("initial")
    cusp = psi_cusp(base, refit=refit_for(data))
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), constrained_layout=True)
    rows = [("x_open_mm", [0.0, 1.0, 2.0, 3.0], {"psi_per_mm": 1.0}, "x_open = {:g} mm"),
            ("psi_per_mm", [cusp, 1.0, 10.0, 100.0], {"x_open_mm": 1.0}, "ψ = {:.3g} /mm")]
    for (name, values, fixed, label), (ax_c, ax_n) in zip(rows, axes):
        for val in values:
            v = fit_open_conductance(base.with_overrides(**fixed, **{name: val}), data).valve
            n = nullclines(ValveSystem(v, 1.0))
            m = n.x_mm > v.x_open_mm
            ax_c.plot(n.x_mm[m], ValveFunctions(v).conductance(n.x_mm[m]), label=label.format(val))
            ax_n.plot(n.q_x_slpm[m], n.dp_x_kpa[m], label=label.format(val))
        ax_n.plot(data.q_slpm, data.dp_kpa, "k.", label="example data (0.032 Q^1.68)")
        ax_c.set_xlabel("x_eq [mm]")
        ax_c.set_ylabel("c_v(x_eq) [SLPM/√kPa]")
        ax_c.legend(fontsize=8)
        ax_n.set_xlabel("Q_out [SLPM]")
        ax_n.set_ylabel("Δp [kPa]")
        ax_n.set_xlim(0, 60)
        ax_n.set_ylim(0, 80)
        ax_n.legend(fontsize=8)
    axes[0][0].set_title("(A) effect of x_open at ψ = 1 /mm")
    axes[1][0].set_title(f"(B) effect of ψ at x_open = 1 mm (ψ_cusp = {cusp:.3f} /mm here)")
    fig.suptitle("Fig. 6: conduction parameters and equilibria (c_i, s_inf refitted to the example open-state data)")
    return fig


#: the paper's damping axis of Fig. 7, N s/mm
B_RANGE = (1.0, 1e6)
#: the four dampings of Figs. 7 and 8 (b1..b4), N s/mm
B_MARKERS = (1.0, 100.0, 1e4, 1e6)


def _stability_facet(ax, valve, psi: float, c0: float, color: str):
    """One psi of Fig. 7: the stable (b, Q_in) region of the regulation branch, bounded below by
    tr J = 0 (Eq. 35, orange) and above by det J = 0 (Eq. 30, blue); exact along the branch."""
    from analog.analysis.stability import regulation_boundary
    rb = regulation_boundary(ValveSystem(valve.with_overrides(psi_per_mm=float(psi)), 1.0, c0))
    lo, hi = B_RANGE
    keep = rb.b_min < hi
    q, b = rb.q_slpm[keep], rb.b_min[keep]
    ax.fill_betweenx(q, np.clip(b, lo, hi), hi, color=color, alpha=0.35, lw=0,
                     label="stable regulation" if color == "tab:green" else "stable regulation (other ψ)")
    ax.plot(np.clip(b, lo, None), q, color="tab:orange", lw=2, label="lower end: tr J = 0 (Eq. 35)")
    ax.plot([max(rb.b_start, lo), hi], [rb.q_max_slpm] * 2, color="tab:blue", lw=2,
            label="upper end: det J = 0 (Eq. 30)")
    ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    ax.set_xlabel("damping b [N s/mm]")
    ax.set_title(f"ψ = {psi:.3g} /mm: stable from b = {rb.b_start:.0f}", fontsize=10)
    return rb


def _mark_point(ax, valve, psi: float, c0: float, b: float, q_in: float, label: str, marker: str = "o"):
    """A (b, Q_in) point coloured by the stability of its regulation equilibrium (eigenvalues)."""
    from analog.analysis.stability import regulation_damping
    rep = regulation_damping(ValveSystem(valve.with_overrides(psi_per_mm=float(psi), damping=float(b)), q_in, c0))
    color = STABLE_COLOUR if rep.stable_at_b else UNSTABLE_COLOUR
    ax.plot([b], [q_in], marker, color=color, mec="k", ms=9, zorder=5, gid="point", clip_on=False)
    ax.annotate(label, (b, q_in), textcoords="offset points", xytext=(0, 9), ha="center", fontsize=9,
                annotation_clip=False)
    return rep


def _mark_b_min(ax, rep, q_in: float):
    """Eq. 35 at the regulation equilibrium of q_in: an open circle on the lower end."""
    if np.isfinite(rep.b_min) and rep.b_min > 0:
        ax.plot([rep.b_min], [q_in], "o", mfc="none", mec="k", ms=11, mew=1.5, zorder=6, gid="b_min",
                label=f"b_min = {rep.b_min:.0f} N s/mm at Q_in = {q_in:g} (Eq. 35)")


def stability_region_figure(valve, psis, c0: float = 0.06, point=None, b_markers=(), highlight=None,
                            projection: bool = False):
    """Fig. 7 faceted: one (b, Q_in) panel per psi (1/mm) with the region where the regulation
    equilibrium is stable, between tr J = 0 (Eq. 35) and det J = 0 (Eq. 30). ``point`` = (b N s/mm,
    Q_in SLPM) is marked with its b_min (Eq. 35); ``b_markers`` (N s/mm) are marked at that Q_in on
    the ``highlight`` psi (green region, default the first); ``projection`` adds the psi-Q_in plane
    (the upper end for every psi and the lower end at b3, b4), so all three axes read."""
    plt = pyplot()
    psis = [float(p) for p in psis]
    highlight = psis[0] if highlight is None else float(highlight)
    n = len(psis) + (1 if projection else 0)
    fig, axes = plt.subplots(1, n, figsize=(max(8.0, 3.9 * n + 0.6), 4.6 if n > 1 else 5.4), constrained_layout=True,
                             squeeze=False)
    axes = list(axes[0])
    for ax, psi in zip(axes, psis):
        _stability_facet(ax, valve, psi, c0, "tab:green" if psi == highlight else "0.7")
        if point is not None and psi == highlight:
            b, q = point
            reps = [_mark_point(ax, valve, psi, c0, bm, q, f"b{i + 1}") for i, bm in enumerate(b_markers)]
            if b not in b_markers:
                reps.append(_mark_point(ax, valve, psi, c0, b, q, f"b = {b:g}", "*"))
            _mark_b_min(ax, reps[-1], q)
    axes[0].set_ylabel("Q_in [SLPM]")
    ymax = max(ax.get_ylim()[1] for ax in axes[:len(psis)])
    for ax in axes[:len(psis)]:
        ax.set_ylim(0, ymax)
    if projection:
        _projection_panel(axes[-1], valve, c0, psis)
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if point is not None:
        handles += [plt.Line2D([], [], ls="", marker="o", color=c, mec="k") for c in (UNSTABLE_COLOUR, STABLE_COLOUR)]
        labels += ["equilibrium unstable at this b", "equilibrium stable at this b"]
    fig.legend(handles, labels, loc="outside lower center", ncol=min(4 if n > 1 else 2, len(labels)), fontsize=8)
    return fig


def _projection_panel(ax, valve, c0: float, psis):
    """The psi-Q_in plane of Fig. 7: the upper end (det J = 0, the same for every b) against psi
    and the lower end (tr J = 0) at b3 and b4; the facets' psi as dotted lines."""
    from analog.analysis.stability import regulation_boundary
    grid = np.unique(np.concatenate([np.geomspace(min(psis), max(psis), 40), psis]))
    rbs = [regulation_boundary(ValveSystem(valve.with_overrides(psi_per_mm=float(p)), 1.0, c0)) for p in grid]
    q_hi = [r.q_max_slpm for r in rbs]
    ax.plot(grid, q_hi, color="tab:blue", lw=2)
    for b, ls in zip((1e3,) + B_MARKERS[2:], (":", "-", "--")):
        q_lo = [r.q_lo_at(b) for r in rbs]
        ax.plot(grid, q_lo, color="tab:orange", ls=ls, lw=1.5, label=f"lower end at b = {b:.0e} N s/mm")
        if b == B_MARKERS[2]:
            ax.fill_between(grid, q_lo, q_hi, color="tab:green", alpha=0.12, lw=0)
    for p in psis:
        ax.axvline(p, color="grey", ls=":", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("ψ [1/mm]")
    ax.set_ylabel("Q_in [SLPM]")
    ax.set_ylim(0, None)
    ax.set_title("ψ-Q_in plane (shaded: stable at b3)", fontsize=10)


def fig_7():
    """Fig. 7: stable regulation inflows against b for psi = psi_cusp, 1, 10, 100 /mm, with
    b1..b4 of Fig. 8 and b_min at psi = 10, Q_in = 15 SLPM."""
    from analog.analysis.design import psi_cusp
    v = preset("initial")
    fig = stability_region_figure(v, [psi_cusp(v), 1.0, 10.0, 100.0], C0_DEFAULT, point=(B_MARKERS[2], 15.0),
                                  b_markers=B_MARKERS, highlight=10.0, projection=True)
    fig.suptitle("Fig. 7: where the suspected regulation equilibrium of the initial model (Table 1 c_i, s_inf for "
                 "every ψ) is stable, over ψ, b and Q_in; b1-b4 of Fig. 8 at Q_in = 15 SLPM")
    ax = fig.axes[0]
    ax.set_title("ψ = ψ_cusp = " + ax.get_title().removeprefix("ψ = "), fontsize=10)
    return fig


def near_cycle_start(model: str, damping: float, q_in: float) -> InitialState:
    """Where the stable cycle of the model at this damping (N s/mm) and Q_in (SLPM) crosses the
    section through the equilibrium {x = x_eq, dp > dp_eq} (``analysis.cycles``): the start
    "close to the expected limit cycle" of Figs. 8 and 13. x_eq does not depend on b (Eq. 19),
    so the same point lies on the section at every damping."""
    from analog.analysis.cycles import Section
    section = Section(ValveSystem(preset(model, damping=float(damping)), q_in))
    kind, dp = section.attractor_from(section.default_top_kpa())   # as principal_cycles finds it
    if kind != "cycle":
        raise ValueError(f"near_cycle_start: no stable cycle of the {model} model at b = {damping:g}")
    return InitialState(float(dp), section.x_mm)


def _trajectory_figure(model: str, bs, q_in: float, title: str, duration_s: float = 10.0, cycle_b=None):
    """Figs. 8 and 13: two trajectories per damping, one from the stable cycle of the lowest
    damping (near the expected limit cycle, blue) and one beside the equilibrium (magenta), in
    the Q_out-dp and x-dp planes and dp(t), over dx/dt = 0 with its stable part in green
    (closed branch by Eq. 21, open branch by Eq. 25, at each column's b). ``cycle_b`` (N s/mm,
    default the lowest of ``bs``) is the damping whose stable cycle gives the blue start."""
    from analog.analysis.equilibria import equilibria
    from analog.analysis.nullclines import nullclines
    from analog.backends.simulate import simulate_valve
    plt = pyplot()
    fig, axes = plt.subplots(3, len(bs), figsize=(3.6 * len(bs), 9), constrained_layout=True, squeeze=False)
    cycle_b = min(bs) if cycle_b is None else cycle_b
    cycle_start = near_cycle_start(model, cycle_b, q_in)
    q_hi, x_hi = 60.0, 14.0
    for col, b in enumerate(bs):
        s = ValveSystem(preset(model, damping=float(b)), q_in)
        n = nullclines(s)
        st = _stability_along(s, n.x_mm)
        eq = equilibria(s)[0]
        starts = [(f"near the limit cycle of b = {cycle_b:g}", "tab:blue", cycle_start),
                  ("beside the equilibrium", "m", InitialState(eq.dp_kpa * 1.02, eq.x_mm))]
        for k, u in ((0, n.q_x_slpm), (1, n.x_mm)):
            axes[k][col].plot(u, n.dp_x_kpa, "k", lw=1, label="dx/dt = 0")
            axes[k][col].plot(np.where(st, u, np.nan), n.dp_x_kpa, color=STABLE_COLOUR, lw=4, alpha=0.5, gid="stable",
                              label="stable equilibria (if Q_in = Q_out)")
        for label, color, start in starts:
            r = simulate_valve(s, start, duration_s, "scipy")
            if not r.ok:
                continue
            q_hi = max(q_hi, 1.05 * float(np.max(r.q_out_slpm)))
            x_hi = max(x_hi, float(np.max(r.x_mm)) + 0.5)
            axes[0][col].plot(r.q_out_slpm, r.dp_kpa, color=color, lw=0.8, gid="trajectory")
            axes[1][col].plot(r.x_mm, r.dp_kpa, color=color, lw=0.8, gid="trajectory")
            axes[2][col].plot(r.t_s, r.dp_kpa, color=color, lw=0.8, label=label, gid="trajectory")
            for k in (0, 1):
                u = r.q_out_slpm[0] if k == 0 else r.x_mm[0]
                axes[k][col].plot(u, r.dp_kpa[0], "*", color=color, ms=10, gid="start")
        axes[0][col].set_title(f"b = {b:g} N s/mm")
        axes[0][col].set_xlabel("Q_out [SLPM]")
        axes[1][col].set_xlabel("x [mm]")
        axes[2][col].set_xlabel("t [s]")
        for k in range(3):
            axes[k][col].set_ylabel("Δp [kPa]")
        for k in (0, 1):
            axes[k][col].set_ylim(0, 110)
    for col in range(len(bs)):   # a little left of Q = 0, so the closed state's vertical segment shows
        axes[0][col].set_xlim(-0.03 * q_hi, q_hi)
        axes[1][col].set_xlim(-preset(model).h0_mm - 0.5, x_hi)
    axes[0][0].legend(fontsize=7, loc="upper right")
    axes[2][0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


def fig_8():
    """Fig. 8: initial model at Q_in = 15 SLPM for b = 1, 100, 1e4, 1e6 N s/mm."""
    return _trajectory_figure("initial", list(B_MARKERS), 15.0,
                              "Fig. 8: effect of damping on the initial model, Q_in = 15 SLPM "
                              "(green: stable part of dx/dt = 0; scipy transients, 10 s)")


def fig_13():
    """Fig. 13: modified model at Q_in = 15 SLPM for b = 20, 100, 1e3, 1e4 N s/mm."""
    return _trajectory_figure("modified", [20.0, 100.0, 1e3, 1e4], 15.0,
                              "Fig. 13: effect of damping on the modified model, Q_in = 15 SLPM "
                              "(green: stable part of dx/dt = 0; scipy transients, 10 s)")


def cycles_figure(system: ValveSystem, cycles, title: str):
    """Cycles of one system in the Q_out-dp and x-dp planes over the nullcline."""
    from analog.analysis.nullclines import nullclines
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    n = nullclines(system)
    a.plot(n.q_x_slpm, n.dp_x_kpa, "k", lw=1)
    b.plot(n.x_mm, n.dp_x_kpa, "k", lw=1)
    for c in cycles:
        color = "grey" if c.stable else UNSTABLE_COLOUR
        lab = f"{'stable' if c.stable else 'unstable'} cycle, T = {c.period_s:.3f} s"
        a.plot(c.q_slpm, c.dp_kpa, color=color, label=lab)
        b.plot(c.x_mm, c.dp_kpa, color=color)
    a.set_xlabel("Q_out [SLPM]")
    a.set_ylabel("Δp [kPa]")
    b.set_xlabel("x [mm]")
    b.set_ylabel("Δp [kPa]")
    a.legend(fontsize=8)
    fig.suptitle(title)
    return fig


def _kind_bands(ax, bs, kinds):
    """Shade and name the b ranges over which the equilibrium is of one kind (the flow symbols of
    Figs. 9B and 14B): green where stable, red where unstable."""
    i = 0
    while i < len(bs):
        j = i
        while j + 1 < len(bs) and kinds[j + 1] == kinds[i]:
            j += 1
        lo = bs[0] if i == 0 else math.sqrt(bs[i - 1] * bs[i])
        hi = bs[-1] if j == len(bs) - 1 else math.sqrt(bs[j] * bs[j + 1])
        stable = kinds[i].startswith("stable")
        ax.axvspan(lo, hi, color=STABLE_COLOUR if stable else UNSTABLE_COLOUR, alpha=0.08, lw=0, gid="kind")
        ax.text(math.sqrt(lo * hi), 0.02, kinds[i], transform=ax.get_xaxis_transform(), rotation=90,
                fontsize=7, ha="center", va="bottom", color="0.3", gid="kind")
        i = j + 1


def _eigen_panels(ax_ev, ax_td, model: str, q_in: float, bs):
    """Eigenvalues, trace and determinant of J at the equilibrium against b (N s/mm), over bands
    of the equilibrium's kind."""
    from analog.analysis.equilibria import equilibria
    re1, re2, im, tr, det, kinds = [], [], [], [], [], []
    for b in bs:
        e = equilibria(ValveSystem(preset(model, damping=float(b)), q_in))[0]
        re1.append(e.eigenvalues[0].real)
        re2.append(e.eigenvalues[1].real)
        im.append(abs(e.eigenvalues[1].imag))
        tr.append(e.trace)
        det.append(e.det)
        kinds.append(e.kind)
    ax_ev.plot(bs, re1, label="Re λ1")
    ax_ev.plot(bs, re2, label="Re λ2")
    ax_ev.plot(bs, im, label="|Im λ|")
    ax_ev.axhline(0, color="grey", lw=0.7)
    ax_ev.set_xscale("log")
    ax_ev.set_yscale("symlog", linthresh=1.0)
    ax_ev.set_xlabel("b [N s/mm]")
    ax_ev.set_ylabel("eigenvalues [1/s]")
    ax_ev.legend(fontsize=8, loc="upper right")
    ax_td.plot(bs, tr, label="tr J [1/s]")
    ax_td.plot(bs, det, label="det J [1/s²]")
    ax_td.axhline(0, color="grey", lw=0.7)
    ax_td.set_xscale("log")
    ax_td.set_yscale("symlog", linthresh=1.0)
    ax_td.set_xlabel("b [N s/mm]")
    ax_td.legend(fontsize=8, loc="upper right")
    for ax in (ax_ev, ax_td):
        _kind_bands(ax, list(bs), kinds)


def _cycle_vs_b_figure(model: str, bs_cycles, title: str, marks: dict):
    """Figs. 9 and 14: (A) the principal cycles for each b (N s/mm) at Q_in = 15 SLPM, solid
    stable, dashed unstable, and the single equilibrium coloured by its stability at those b
    (red dot: unstable, green ring: stable); (B) eigenvalues, tr J and det J against b."""
    from analog.analysis.cycles import principal_cycles
    from analog.analysis.equilibria import equilibria
    import matplotlib.colors as mcolors
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
    cmap = plt.get_cmap("viridis")
    norm = mcolors.LogNorm(min(bs_cycles), max(bs_cycles))
    by_stability = {True: [], False: []}
    for b in bs_cycles:
        s = ValveSystem(preset(model, damping=float(b)), 15.0)
        for c in principal_cycles(s):
            axes[0].plot(c.q_slpm, c.dp_kpa, color=cmap(norm(b)), ls="-" if c.stable else "--",
                         lw=1.2 if c.stable else 1.0, gid="cycle",
                         label=f"b = {b:g} ({'stable' if c.stable else 'unstable'})")
        e = equilibria(s)[0]
        by_stability[e.stable].append((b, e))
    handles = [plt.Line2D([], [], color="0.4", ls="-", label="stable cycle"),
               plt.Line2D([], [], color="0.4", ls="--", label="unstable cycle")]
    for stable, style in ((True, dict(ms=13, mfc="none", mew=2.5)), (False, dict(ms=6))):
        if by_stability[stable]:
            e = by_stability[stable][0][1]
            names = ", ".join(f"{b:g}" for b, _ in by_stability[stable])
            handles += axes[0].plot(e.q_out_slpm, e.dp_kpa, "o", color=STABLE_COLOUR if stable else UNSTABLE_COLOUR,
                                    gid="equilibrium", label=f"equilibrium {'stable' if stable else 'unstable'} "
                                                         f"at b = {names}", **style)
    axes[0].set_xlabel("Q_out [SLPM]")
    axes[0].set_ylabel("Δp [kPa]")
    axes[0].legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes[0], label="b of the cycle [N s/mm]", pad=0.01)
    axes[0].set_title("(A) limit cycles (solid stable, dashed unstable)")
    _eigen_panels(axes[1], axes[2], model, 15.0, np.geomspace(1.0, 1e6, 200))
    for name, val in marks.items():
        for ax in axes[1:]:
            ax.axvline(val, color="k", ls=":", lw=0.8)
            ax.text(val, 0.98, f" {name} {val:.0f}", fontsize=8, va="top", transform=ax.get_xaxis_transform())
        if name == "Hopf":   # the paper's open circle: where the equilibrium becomes stable
            axes[1].plot([val], [0.0], "o", mfc="none", mec="k", ms=9, gid="transition")
    axes[1].set_title("(B) eigenvalues of J at the equilibrium")
    fig.suptitle(title)
    return fig


def fig_9():
    """Fig. 9: initial model, Q_in = 15: stable cycles for several b, eigenvalues against b,
    and the supercritical Hopf point."""
    from analog.analysis.bifurcation import hopf_points
    h = hopf_points(ValveSystem(preset("initial"), 15.0), "damping", [100.0, 1e3, 3e3])[0]
    # beyond the Hopf point no cycle is left and the equilibrium is stable (b3, b4 of Fig. 7 among them)
    return _cycle_vs_b_figure("initial", [1.0, 10.0, 100.0, 500.0, 1000.0, 1200.0, 1230.0, 1300.0, 1e4, 1e6],
                              f"Fig. 9: initial model, Q_in = 15 SLPM: the cycle vanishes at the {h.kind} "
                              f"Hopf point b = {h.value:.1f} N s/mm (l1 = {h.l1:.2e})", {"Hopf": h.value})


def fig_12():
    """Fig. 12: nullcline dx/dt = 0 of the modified model: stiff (closed) and soft (open)."""
    from analog.analysis.nullclines import nullclines
    plt = pyplot()
    v = preset("modified")
    n = nullclines(ValveSystem(v, 1.0))
    closed = n.x_mm <= v.x_open_mm
    data = _example_data()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    a.plot(np.where(closed, n.x_mm, np.nan), n.dp_x_kpa, color="tab:red", label="stiff curve, x <= x_open (closed)")
    a.plot(np.where(~closed, n.x_mm, np.nan), n.dp_x_kpa, color="tab:green", label="soft curve, x > x_open (open)")
    a.set_xlabel("x [mm]")
    a.set_ylabel("Δp [kPa]")
    a.legend(fontsize=8)
    # the closed state is the vertical segment Q_out = 0 (c_v = 0): open the axis left of 0 to show it
    b.plot(np.where(closed, n.q_x_slpm, np.nan), n.dp_x_kpa, color="tab:red", lw=2.5, gid="closed",
           label="stiff curve (closed): Q_out = 0")
    b.plot(np.where(~closed, n.q_x_slpm, np.nan), n.dp_x_kpa, color="tab:green", gid="open", label="soft curve (open)")
    b.plot(data.q_slpm, data.dp_kpa, "k.", label="example open-state data (0.032 Q^1.68)")
    b.set_xlim(-1.5, 60)
    b.set_ylim(0, 80)
    b.set_xlabel("Q_out [SLPM]")
    b.set_ylabel("Δp [kPa]")
    b.legend(fontsize=8)
    fig.suptitle("Fig. 12: nullcline dx/dt = 0 of the modified model (Table 2)")
    return fig


def fig_14():
    """Fig. 14: modified model, Q_in = 15: stable and unstable cycles for several b, the
    fold of limit cycles, and the equilibrium's eigenvalues (stable for every b)."""
    from analog.analysis.bifurcation import cycle_fold
    fold = cycle_fold(ValveSystem(preset("modified"), 15.0), "damping", 150.0, 300.0, rel_tol=1e-3)
    return _cycle_vs_b_figure("modified", [10.0, 50.0, 100.0, 150.0, 200.0, 215.0],
                              f"Fig. 14: modified model, Q_in = 15 SLPM: stable and unstable cycles meet in a fold "
                              f"at b = {fold:.1f} N s/mm; the equilibrium is stable for every b", {"fold": fold})


def _chain(system_at, spans, start: InitialState):
    """Piecewise-constant parameters: run scipy over consecutive spans (t0, t1, key), each
    with system_at(key), continuing from the previous end state."""
    from analog.backends.simulate import simulate_valve
    ts, dps = [], []
    state = start
    for t0, t1, key in spans:
        r = simulate_valve(system_at(key), state, t1 - t0, "scipy").raise_for_status()
        ts.append(r.t_s + t0)
        dps.append(r.dp_kpa)
        state = InitialState(float(r.dp_kpa[-1]), float(r.x_mm[-1]))
    return np.concatenate(ts), np.concatenate(dps)


def fig_15():
    """Fig. 15: (A) a temporary damping pulse moves the modified model from oscillation to
    regulation; (B) the mode survives an inflow sweep 4 -> 25 -> 0 SLPM (staircase steps)."""
    from analog.analysis.equilibria import equilibria
    plt = pyplot()
    v = preset("modified")
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), constrained_layout=True)
    t, dp = _chain(lambda b: ValveSystem(v.with_overrides(damping=b), 4.0),
                   [(0, 20, 20.0), (20, 30, 1e4), (30, 50, 20.0)], InitialState.closed(v))
    axes[0].plot(t, dp, "k", lw=0.8)
    axes[0].axvspan(20, 30, color="tab:orange", alpha=0.2, label="b = 1e4 N s/mm")
    axes[0].set_ylabel("Δp [kPa]")
    axes[0].legend(fontsize=8)
    axes[0].set_title("(A) Q_in = 4 SLPM, b = 20 N s/mm except 20-30 s")
    step = 0.25

    def q_of(tt):
        return 4.0 if tt < 5 else (4.0 + 21.0 * (tt - 5) / 25 if tt < 30 else max(0.0, 25.0 - 25.0 * (tt - 30) / 25))
    spans = [(a, a + step, q_of(a + 0.5 * step)) for a in np.arange(0, 55, step)]
    axes[1].plot([s[0] for s in spans], [s[2] for s in spans], "k", drawstyle="steps-post")
    axes[1].set_ylabel("Q_in [SLPM]")
    axes[1].set_title(f"(B i) inflow profile, applied as {step:g} s steps")
    eq = equilibria(ValveSystem(v, 4.0))[0]
    for label, color, start in (("from the regulation mode", "tab:green", InitialState(eq.dp_kpa * 1.001, eq.x_mm)),
                                ("from the oscillation mode", "tab:red", InitialState.closed(v))):
        t, dp = _chain(lambda q: ValveSystem(v, q), spans, start)
        axes[2].plot(t, dp, color=color, lw=0.7, label=label)
    axes[2].set_xlabel("t [s]")
    axes[2].set_ylabel("Δp [kPa]")
    axes[2].legend(fontsize=8)
    axes[2].set_title("(B ii-iii) Δp for both starts")
    fig.suptitle("Fig. 15: numerical replication of the disturbance and inflow-sweep experiments (modified model)")
    return fig


def fig_16():
    """Fig. 16: effect of rho on c_v(x) with the jump at x_open (A), on the nullcline with
    Q-_reg at x_open and Q-_snap at the pressure minimum (B), and Q-_reg(rho) (Eq. 38, C)."""
    from analog.analysis.design import q_reg_line, q_reg_minus
    from analog.analysis.equilibria import spring_extrema
    from analog.analysis.nullclines import nullclines
    from analog.model import physics as ph
    from analog.model.numeric import ValveFunctions
    plt = pyplot()
    v = preset("modified")
    x_snap = spring_extrema(v, ph.OPEN).x_min_mm   # the open curve's pressure minimum, dp-_snap
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
    for rho in (0.0, 0.25, 0.5, 0.75, 1.0):
        vr = v.with_overrides(rho=rho)
        fns = ValveFunctions(vr)
        n = nullclines(ValveSystem(vr, 1.0))
        m = n.x_mm > v.x_open_mm
        closed = ~m
        c_v = fns.conductance(n.x_mm)
        line, = axes[0].plot(np.where(closed, n.x_mm, np.nan), c_v, lw=1.5)
        axes[0].plot(np.where(m, n.x_mm, np.nan), c_v, color=line.get_color(), lw=1.5, label=f"ρ = {rho:g}")
        c_open = rho * v.c_i   # c_v(x_open+) (Eq. 37): the jump from the closed c_v = 0
        axes[0].plot([v.x_open_mm] * 2, [0.0, c_open], color=STABLE_COLOUR, lw=2.5, gid="jump")
        axes[0].plot([v.x_open_mm], [c_open], "o", color=STABLE_COLOUR, ms=6, gid="jump")
        axes[1].plot(n.q_x_slpm[m], n.dp_x_kpa[m], color=line.get_color(), label=f"ρ = {rho:g}")
        axes[1].plot([q_reg_minus(vr)], [n.dp_x_kpa[m][0]], "o", color=STABLE_COLOUR, ms=6, gid="q_reg")
        q_snap = float(fns.flow_slpm(fns.spring_pressure_kpa(x_snap), x_snap))
        axes[1].plot([q_snap], [float(fns.spring_pressure_kpa(x_snap))], "v", color=UNSTABLE_COLOUR, ms=8, gid="q_snap")
    axes[0].plot([], [], color=STABLE_COLOUR, lw=2.5, marker="o", label="c_v(x_open) = ρ c_i and the jump")
    axes[0].set_xlabel("x [mm]")
    axes[0].set_ylabel("c_v [SLPM/√kPa]")
    axes[0].legend(fontsize=8)
    axes[0].set_title("(A) conductance, Eq. 37")
    axes[1].plot([], [], "o", color=STABLE_COLOUR, label="Q-_reg at x_open (Eq. 38)")
    axes[1].plot([], [], "v", color=UNSTABLE_COLOUR, label=f"Q-_snap at the pressure minimum (x = {x_snap:.2f} mm)")
    axes[1].set_xlabel("Q_out [SLPM]")
    axes[1].set_ylabel("Δp [kPa]")
    axes[1].set_xlim(-1.5, 60)
    axes[1].legend(fontsize=7, loc="upper left")
    axes[1].set_title("(B) nullcline dx/dt = 0")
    rhos, q = q_reg_line(v, np.linspace(0, 1, 21))
    axes[2].plot(rhos, q, "k")
    axes[2].set_xlabel("ρ")
    axes[2].set_ylabel("Q-_reg [SLPM]")
    axes[2].set_title("(C) Q-_reg = ρ c_i √p_S(x_open), Eq. 38")
    fig.suptitle("Fig. 16: avoiding regulation by avoiding complete closure (modified model)")
    return fig


def mode_map_figure(designs, title: str):
    """Fig. 17D style bars: for each design (label, mode rows) the inflows (SLPM) at which each
    mode exists. A bar spans the first to the last grid inflow of a run where the mode was found,
    no further (the true end lies within one grid step beyond); a run of one inflow is a tick."""
    from analog.analysis.design import ranges_of
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 1.4 + 1.1 * len(designs)), constrained_layout=True)
    colors = {"oscillation": "tab:blue", "regulation": "tab:orange", "open": "tab:green"}
    ticks, labels, steps = [], [], set()
    for i, (name, rows) in enumerate(designs):
        qs = [r.q_in_slpm for r in rows]
        if len(qs) > 1:
            steps.add(round(float(np.median(np.diff(qs))), 12))
        for j, mode in enumerate(("oscillation", "regulation", "open")):
            y = i * 4 + j
            for a, b in ranges_of(rows, mode):
                if b > a:
                    ax.barh(y, b - a, left=a, color=colors[mode], height=0.8, gid=f"bar:{name}:{mode}")
                else:
                    ax.plot([a], [y], "|", color=colors[mode], ms=14, mew=3, gid=f"bar:{name}:{mode}")
            ticks.append(y)
            labels.append(f"{name}: {mode}")
    ax.set_yticks(ticks)
    ax.set_yticklabels(labels, fontsize=8)
    q_all = [r.q_in_slpm for _, rows in designs for r in rows]
    pad = min(steps) if steps else 1.0
    ax.set_xlim(min(q_all) - pad, max(q_all) + pad)   # bars flush with the axis would hide their ends
    step = f" (grid step {min(steps):g} SLPM; bars end at the last inflow computed)" if steps else ""
    ax.set_xlabel("Q_in [SLPM]" + step)
    ax.set_title(title)
    return fig


def fig_17d():
    """Fig. 17D: inflows at which oscillation, regulation and fully open exist, rho = 0 and 1."""
    from analog.analysis.design import mode_map
    qs = np.linspace(1, 40, 40)
    designs = [(f"ρ = {rho:g}", mode_map(ValveSystem(preset("modified", rho=rho), 1.0), qs)) for rho in (0.0, 1.0)]
    return mode_map_figure(designs, "Fig. 17D (model): modes that exist at each inflow, original (ρ = 0) "
                                    "and non-closing (ρ = 1) valve")


def param_label(key: str) -> str:
    """Axis label with unit for a sweep parameter (a ValveParams field or ``q_in_slpm``)."""
    from analog.model.params import ValveParams
    if key == "q_in_slpm":
        return "Q_in [SLPM]"
    sym, unit, _ = ValveParams.DESCRIPTIONS[key]
    sym = {"psi": "ψ", "rho": "ρ"}.get(sym, sym)
    unit = unit.replace(" (as printed)", "")
    return f"damping b [{unit}]" if key == "damping" else f"{sym} [{unit}]"


def _branch(rows, pick):
    """(values, dp max, dp min) of the cycle ``pick(row)`` per row, NaN where there is none, so a
    branch is one line broken where it does not exist."""
    vals, hi, lo = [], [], []
    for r in rows:
        c = pick(r)
        vals.append(r.value)
        hi.append(np.nan if c is None else c.dp_max_kpa)
        lo.append(np.nan if c is None else c.dp_min_kpa)
    return np.array(vals), np.array(hi), np.array(lo)


def bifurcation_figure(res, title: str):
    """A one-parameter sweep: (A) the Δp range (max and min, kPa) of the stable cycle (grey, solid)
    and of the unstable cycle (red, dashed, as Fig. 14) and the equilibrium (green solid where
    stable, red dashed where not) against the parameter, with the Hopf points and the folds of
    limit cycles labelled; (B) the real parts of the equilibrium's eigenvalues (1/s)."""
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5.2), constrained_layout=True)
    rows = res.rows
    label = param_label(res.param)
    unit = label[label.index("[") + 1:-1] if label.endswith("]") else ""
    branches = (("stable cycle", dict(color="0.35", ls="-", lw=2),
                 lambda r: next((c for c in reversed(r.cycles) if c.stable), None)),
                ("unstable cycle", dict(color=UNSTABLE_COLOUR, ls="--", lw=1.5),
                 lambda r: next((c for c in r.cycles if not c.stable), None)))
    for name, style, pick in branches:
        vals, hi, lo = _branch(rows, pick)
        if np.isfinite(hi).any():
            a.plot(vals, hi, marker="o", ms=3, gid=name, label=f"{name}: Δp max and min", **style)
            a.plot(vals, lo, marker="o", ms=3, gid=name, **style)
    vals = np.array([r.value for r in rows])
    dp = np.array([np.nan if r.equilibrium is None else r.equilibrium.dp_kpa for r in rows])
    st = np.array([r.equilibrium is not None and r.equilibrium.stable for r in rows])
    for stable, ls in ((True, "-"), (False, "--")):
        m = st if stable else ~st & np.isfinite(dp)
        if m.any():
            a.plot(vals, np.where(m, dp, np.nan), ls=ls, marker="o", ms=4,
                   color=STABLE_COLOUR if stable else UNSTABLE_COLOUR,
                   gid="equilibrium", label=f"equilibrium ({'stable' if stable else 'unstable'})")
    for ax in (a, b):
        for h in res.hopf:
            ax.axvline(h.value, color="k", ls=":", lw=1, gid="hopf",
                       label=f"Hopf ({h.kind}) at {h.value:.4g} {unit}" if ax is a else None)
            ax.text(h.value, 0.98, " Hopf", transform=ax.get_xaxis_transform(), va="top", fontsize=8)
        for v in res.lpc:
            ax.axvline(v, color="tab:red", ls="-.", lw=1, gid="lpc",
                       label=f"fold of limit cycles at {v:.4g} {unit}" if ax is a else None)
            ax.text(v, 0.98, " fold", transform=ax.get_xaxis_transform(), va="top", fontsize=8, color="tab:red")
        ax.set_xlabel(param_label(res.param))
    a.set_ylabel("Δp [kPa]")
    a.set_title("(A) cycles' Δp range and the equilibrium")
    a.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    re = [[ev.real for ev in r.equilibrium.eigenvalues] if r.equilibrium else [np.nan, np.nan] for r in rows]
    b.plot(vals, [x[0] for x in re], label="Re λ1")
    b.plot(vals, [x[1] for x in re], label="Re λ2")
    b.axhline(0, color="grey", lw=0.7)
    b.set_ylabel("Re λ [1/s]")
    b.set_yscale("symlog", linthresh=1.0)
    b.legend(fontsize=8)
    b.set_title("(B) eigenvalues of J at the equilibrium")
    if res.param in ("damping", "psi_per_mm") and min(vals) > 0:
        a.set_xscale("log")
        b.set_xscale("log")
    fig.suptitle(title)
    return fig


def inflow_figure(res, title: str, valve=None):
    """``analyze inflow``: (A) period and partial cycle times against Q_in (Fig. 2F), (B) the
    regulation and fully open pressures along Eq. 19 (solid where stable at this b) with the
    cycles' Δp ranges, (C) the period approaching the end of the oscillation."""
    from analog.model.modes import mode_bounds
    from analog.model.numeric import ValveFunctions
    plt = pyplot()
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(16, 4.6), constrained_layout=True)
    rows = [r for r in res.rows if r.oscillation]
    q = [r.q_in_slpm for r in rows]
    a.plot(q, [r.period_s for r in rows], "k.-", label="period T")
    if res.end is not None:   # the approach to the end, where the grid is too coarse
        a.plot([res.end.q_end_slpm - d for d in res.end.approach_slpm], res.end.approach_period_s, "k+", ms=8,
               label="period just below the end")
    a.plot(q, [r.t_open_s for r in rows], "-", color="tab:green", label="T_open (x > x_open)")
    a.plot(q, [r.t_closed_s for r in rows], "--", color="tab:red", label="T_closed")
    if res.q_fastest_slpm is not None:
        a.plot([res.q_fastest_slpm], [res.period_fastest_s], "v", color="tab:blue",
               label=f"fastest: {1 / res.period_fastest_s:.3f} Hz at {res.q_fastest_slpm:.2f} SLPM")
    fo = res.folds
    for ax in (a, b):
        if fo.coexistence:
            ax.axvline(fo.q_minus_slpm, color="tab:blue", ls=":", lw=0.9, label=f"Q-_fold = {fo.q_minus_slpm:.3f}")
            ax.axvline(fo.q_plus_slpm, color="tab:orange", ls=":", lw=0.9, label=f"Q+_fold = {fo.q_plus_slpm:.3f}")
    a.set_yscale("log")
    a.set_xlabel("Q_in [SLPM]")
    a.set_ylabel("time [s]")
    a.set_title("(A) oscillation: period and partial cycle times")
    a.legend(fontsize=6.5, loc="center left", bbox_to_anchor=(0.6, 0.6))
    if valve is not None:
        system = ValveSystem(valve, 1.0)
        bounds = mode_bounds(valve)
        fns = ValveFunctions(valve)
        eps = 1e-9 * max(1.0, abs(valve.x_open_mm))
        x_hi = bounds.open_start_mm + 4 * valve.h0_mm
        # regulation: x_open to Q+ and Q- to the pressure minimum (model.modes); fully open from there
        for name, lo, hi, color in (("regulation", valve.x_open_mm + eps, bounds.saddle_start_mm, "tab:orange"),
                                    ("_regulation", bounds.saddle_end_mm, bounds.open_start_mm, "tab:orange"),
                                    ("fully open", bounds.open_start_mm, x_hi, "tab:blue")):
            if hi <= lo:
                continue
            x = np.linspace(lo, hi, 800)
            p = fns.spring_pressure_kpa(x)
            qq = fns.flow_slpm(p, x)
            keep = qq <= max(r.q_in_slpm for r in res.rows)
            ok = _stability_along(system, x)
            b.plot(qq[keep], np.where(ok, p, np.nan)[keep], "-", color=color, lw=2, label=f"{name} (stable)")
            b.plot(qq[keep], np.where(ok, np.nan, p)[keep], "--", color=color, lw=1, label=f"{name} (unstable)")
    for r in rows:
        b.plot([r.q_in_slpm] * 2, [r.cycle_dp_min_kpa, r.cycle_dp_max_kpa], color="grey", lw=2, alpha=0.6)
    b.plot([], [], color="grey", lw=2, alpha=0.6, label="oscillation: Δp range")
    b.set_xlabel("Q_in [SLPM]")
    b.set_ylabel("Δp [kPa]")
    b.set_title("(B) pressures: modes against Q_in")
    b.set_ylim(0, 110)
    b.legend(fontsize=7, ncol=2, loc="upper right")
    e = res.end
    if e is not None:
        d = np.array(e.approach_slpm)
        t = np.array(e.approach_period_s)
        c.semilogx(d, t, "ko", label="period at Q_end − ΔQ")
        if e.saddle_lambda_u:
            c.semilogx(d, t[-1] + np.log(d[-1] / d) / e.saddle_lambda_u, "r--",
                       label=f"slope 1/λ_u = {1 / e.saddle_lambda_u:.3f} s (saddle loop)")
        if np.isfinite(e.period_at_q_minus_s) and e.q_minus_slpm is not None:
            c.axhline(e.period_at_q_minus_s, color="tab:blue", ls=":",
                      label=f"T at Q-_fold = {e.period_at_q_minus_s:.3f} s ({e.q_end_slpm - e.q_minus_slpm:.1e} SLPM "
                            f"below)")
        c.invert_xaxis()
        c.legend(fontsize=7)
        c.set_title(f"(C) end of oscillation at Q_in = {e.q_end_slpm:.5f} SLPM")
    c.set_xlabel("Q_end − Q_in [SLPM]")
    c.set_ylabel("period [s]")
    fig.suptitle(title)
    return fig


def fit_figure(valve, data, title: str):
    """Data points against the fitted model's quasi-static branches."""
    from analog.analysis.fitting import branch_curves
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    curves = branch_curves(valve, float(data.q_slpm.max()) * 1.1)
    for mode, color in (("regulation", "tab:orange"), ("open", "tab:green")):
        q, p = curves[mode]
        ax.plot(q, p, color=color, label=f"model, {mode} branch")
        m = np.array([x == mode for x in data.mode])
        if m.any():
            ax.plot(data.q_slpm[m], data.dp_kpa[m], "k.", label=f"data ({mode})")
    ax.set_xlim(0, float(data.q_slpm.max()) * 1.1)
    ax.set_xlabel("Q_out [SLPM]")
    ax.set_ylabel("Δp [kPa]")
    ax.legend(fontsize=8)
    ax.set_title(title)
    return fig


#: name -> function making the figure; ``analog figures`` writes fig<name>.png for each.
FIGURES: dict[str, Callable] = {"4b": fig_4b, "5": fig_5, "6": fig_6, "7": fig_7, "8": fig_8, "9": fig_9,
                                "12": fig_12, "13": fig_13, "14": fig_14, "15": fig_15, "16": fig_16,
                                "17d": fig_17d}


def write_figures(out_dir: Path, only=None) -> list[Path]:
    """Write fig<name>.png for the named figures (default: all) into out_dir."""
    from analog.results.files import write_atomic
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in (only or list(FIGURES)):
        path = out / f"fig{name}.png"
        write_atomic(path, to_png(FIGURES[name]()))
        written.append(path)
    return written

"""The gallery of the paper's model figures (4B, 5-9, 12-17D) that ``analog figures`` writes,
regenerated from the package's analysis.

Every figure is computed here from ``analog.analysis`` and the simulators; nothing is read from
the paper except the parameter tables (the presets) and the example data set, which is
generated from the paper's open-state law (``analog/data``). matplotlib is imported lazily.
Each ``fig_*`` function returns a matplotlib Figure titled with what it shows. The figures the
analysis commands draw as well (nullclines, stability regions, mode bars) live in their own
``*_plot`` modules and are drawn from here with the paper's values.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from analog.model.params import C0_DEFAULT, InitialState, ValveSystem, preset
from analog.results.plots import STABLE_COLOUR, UNSTABLE_COLOUR, pyplot, to_png
from analog.studies.mode_map_plot import mode_map_figure
from analog.studies.phase_plane_plot import nullcline_panels
from analog.studies.stability_plot import B_MARKERS, stability_region_figure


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
    nullcline_panels(axes, ValveSystem(preset("initial"), 10.0), [10.0, 20.0, 30.0])
    fig.suptitle(
        "Fig. 5: nullclines of the initial model (Table 1) in the x-Δp, x-Q_out and Q_out-Δp planes; "
        "dots: equilibria (green stable, red unstable at b = 20)"
    )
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
    rows = [
        ("x_open_mm", [0.0, 1.0, 2.0, 3.0], {"psi_per_mm": 1.0}, "x_open = {:g} mm"),
        ("psi_per_mm", [cusp, 1.0, 10.0, 100.0], {"x_open_mm": 1.0}, "ψ = {:.3g} /mm"),
    ]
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


def fig_7():
    """Fig. 7: stable regulation inflows against b for psi = psi_cusp, 1, 10, 100 /mm, with
    b1..b4 of Fig. 8 and b_min at psi = 10, Q_in = 15 SLPM."""
    from analog.analysis.design import psi_cusp

    v = preset("initial")
    fig = stability_region_figure(
        v,
        [psi_cusp(v), 1.0, 10.0, 100.0],
        C0_DEFAULT,
        point=(B_MARKERS[2], 15.0),
        b_markers=B_MARKERS,
        highlight=10.0,
        projection=True,
    )
    fig.suptitle(
        "Fig. 7: where the suspected regulation equilibrium of the initial model (Table 1 c_i, s_inf for "
        "every ψ) is stable, over ψ, b and Q_in; b1-b4 of Fig. 8 at Q_in = 15 SLPM"
    )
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
    kind, dp = section.attractor_from(section.default_top_kpa())  # as principal_cycles finds it
    if kind != "cycle":
        raise ValueError(f"near_cycle_start: no stable cycle of the {model} model at b = {damping:g}")
    return InitialState(float(dp), section.x_mm)


def trajectory_figure(model: str, bs, q_in: float, title: str, duration_s: float = 10.0, cycle_b=None):
    """Figs. 8 and 13: two trajectories per damping, one from the stable cycle of the lowest
    damping (near the expected limit cycle, blue) and one beside the equilibrium (magenta), in
    the Q_out-dp and x-dp planes and dp(t), over dx/dt = 0 with its stable part in green
    (closed branch by Eq. 21, open branch by Eq. 25, at each column's b). ``cycle_b`` (N s/mm,
    default the lowest of ``bs``) is the damping whose stable cycle gives the blue start."""
    from analog.analysis.equilibria import equilibria
    from analog.analysis.nullclines import nullclines
    from analog.analysis.stability import stable_along
    from analog.backends.simulate import simulate_valve

    plt = pyplot()
    fig, axes = plt.subplots(3, len(bs), figsize=(3.6 * len(bs), 9), constrained_layout=True, squeeze=False)
    cycle_b = min(bs) if cycle_b is None else cycle_b
    cycle_start = near_cycle_start(model, cycle_b, q_in)
    q_hi, x_hi = 60.0, 14.0
    for col, b in enumerate(bs):
        s = ValveSystem(preset(model, damping=float(b)), q_in)
        n = nullclines(s)
        st = stable_along(s, n.x_mm)
        eq = equilibria(s)[0]
        starts = [
            (f"near the limit cycle of b = {cycle_b:g}", "tab:blue", cycle_start),
            ("beside the equilibrium", "m", InitialState(eq.dp_kpa * 1.02, eq.x_mm)),
        ]
        for k, u in ((0, n.q_x_slpm), (1, n.x_mm)):
            axes[k][col].plot(u, n.dp_x_kpa, "k", lw=1, label="dx/dt = 0")
            axes[k][col].plot(
                np.where(st, u, np.nan),
                n.dp_x_kpa,
                color=STABLE_COLOUR,
                lw=4,
                alpha=0.5,
                gid="stable",
                label="stable equilibria (if Q_in = Q_out)",
            )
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
    for col in range(len(bs)):  # a little left of Q = 0, so the closed state's vertical segment shows
        axes[0][col].set_xlim(-0.03 * q_hi, q_hi)
        axes[1][col].set_xlim(-preset(model).h0_mm - 0.5, x_hi)
    axes[0][0].legend(fontsize=7, loc="upper right")
    axes[2][0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


def fig_8():
    """Fig. 8: initial model at Q_in = 15 SLPM for b = 1, 100, 1e4, 1e6 N s/mm."""
    return trajectory_figure(
        "initial",
        list(B_MARKERS),
        15.0,
        "Fig. 8: effect of damping on the initial model, Q_in = 15 SLPM "
        "(green: stable part of dx/dt = 0; scipy transients, 10 s)",
    )


def fig_13():
    """Fig. 13: modified model at Q_in = 15 SLPM for b = 20, 100, 1e3, 1e4 N s/mm."""
    return trajectory_figure(
        "modified",
        [20.0, 100.0, 1e3, 1e4],
        15.0,
        "Fig. 13: effect of damping on the modified model, Q_in = 15 SLPM "
        "(green: stable part of dx/dt = 0; scipy transients, 10 s)",
    )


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
        ax.text(
            math.sqrt(lo * hi),
            0.02,
            kinds[i],
            transform=ax.get_xaxis_transform(),
            rotation=90,
            fontsize=7,
            ha="center",
            va="bottom",
            color="0.3",
            gid="kind",
        )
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


def cycle_vs_b_figure(model: str, bs_cycles, title: str, marks: dict):
    """Figs. 9 and 14: (A) the principal cycles for each b (N s/mm) at Q_in = 15 SLPM, solid
    stable, dashed unstable, and the single equilibrium coloured by its stability at those b
    (red dot: unstable, green ring: stable); (B) eigenvalues, tr J and det J against b."""
    from analog.analysis.cycles import principal_cycles
    from analog.analysis.equilibria import Equilibrium, equilibria
    import matplotlib.colors as mcolors

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
    cmap = plt.get_cmap("viridis")
    norm = mcolors.LogNorm(min(bs_cycles), max(bs_cycles))
    by_stability: dict[bool, list[tuple[float, Equilibrium]]] = {True: [], False: []}
    for b in bs_cycles:
        s = ValveSystem(preset(model, damping=float(b)), 15.0)
        for c in principal_cycles(s):
            axes[0].plot(
                c.q_slpm,
                c.dp_kpa,
                color=cmap(norm(b)),
                ls="-" if c.stable else "--",
                lw=1.2 if c.stable else 1.0,
                gid="cycle",
                label=f"b = {b:g} ({'stable' if c.stable else 'unstable'})",
            )
        e = equilibria(s)[0]
        by_stability[e.stable].append((b, e))
    handles = [
        plt.Line2D([], [], color="0.4", ls="-", label="stable cycle"),
        plt.Line2D([], [], color="0.4", ls="--", label="unstable cycle"),
    ]
    for stable, style in ((True, dict(ms=13, mfc="none", mew=2.5)), (False, dict(ms=6))):
        if by_stability[stable]:
            e = by_stability[stable][0][1]
            names = ", ".join(f"{b:g}" for b, _ in by_stability[stable])
            handles += axes[0].plot(
                e.q_out_slpm,
                e.dp_kpa,
                "o",
                color=STABLE_COLOUR if stable else UNSTABLE_COLOUR,
                gid="equilibrium",
                label=f"equilibrium {'stable' if stable else 'unstable'} at b = {names}",
                **style,
            )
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
        if name == "Hopf":  # the paper's open circle: where the equilibrium becomes stable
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
    return cycle_vs_b_figure(
        "initial",
        [1.0, 10.0, 100.0, 500.0, 1000.0, 1200.0, 1230.0, 1300.0, 1e4, 1e6],
        f"Fig. 9: initial model, Q_in = 15 SLPM: the cycle vanishes at the {h.kind} "
        f"Hopf point b = {h.value:.1f} N s/mm (l1 = {h.l1:.2e})",
        {"Hopf": h.value},
    )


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
    b.plot(
        np.where(closed, n.q_x_slpm, np.nan),
        n.dp_x_kpa,
        color="tab:red",
        lw=2.5,
        gid="closed",
        label="stiff curve (closed): Q_out = 0",
    )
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
    return cycle_vs_b_figure(
        "modified",
        [10.0, 50.0, 100.0, 150.0, 200.0, 215.0],
        f"Fig. 14: modified model, Q_in = 15 SLPM: stable and unstable cycles meet in a fold "
        f"at b = {fold:.1f} N s/mm; the equilibrium is stable for every b",
        {"fold": fold},
    )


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
    t, dp = _chain(
        lambda b: ValveSystem(v.with_overrides(damping=b), 4.0),
        [(0, 20, 20.0), (20, 30, 1e4), (30, 50, 20.0)],
        InitialState.closed(v),
    )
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
    for label, color, start in (
        ("from the regulation mode", "tab:green", InitialState(eq.dp_kpa * 1.001, eq.x_mm)),
        ("from the oscillation mode", "tab:red", InitialState.closed(v)),
    ):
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
    x_snap = spring_extrema(v, ph.OPEN).x_min_mm  # the open curve's pressure minimum, dp-_snap
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
    for rho in (0.0, 0.25, 0.5, 0.75, 1.0):
        vr = v.with_overrides(rho=rho)
        fns = ValveFunctions(vr)
        n = nullclines(ValveSystem(vr, 1.0))
        m = n.x_mm > v.x_open_mm
        closed = ~m
        c_v = fns.conductance(n.x_mm)
        (line,) = axes[0].plot(np.where(closed, n.x_mm, np.nan), c_v, lw=1.5)
        axes[0].plot(np.where(m, n.x_mm, np.nan), c_v, color=line.get_color(), lw=1.5, label=f"ρ = {rho:g}")
        c_open = rho * v.c_i  # c_v(x_open+) (Eq. 37): the jump from the closed c_v = 0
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


def fig_17d():
    """Fig. 17D: inflows at which oscillation, regulation and fully open exist, rho = 0 and 1."""
    from analog.analysis.design import mode_map

    qs = np.linspace(1, 40, 40)
    designs = [(f"ρ = {rho:g}", mode_map(ValveSystem(preset("modified", rho=rho), 1.0), qs)) for rho in (0.0, 1.0)]
    return mode_map_figure(
        designs, "Fig. 17D (model): modes that exist at each inflow, original (ρ = 0) and non-closing (ρ = 1) valve"
    )


#: name -> function making the figure; ``analog figures`` writes fig<name>.png for each.
FIGURES: dict[str, Callable] = {
    "4b": fig_4b,
    "5": fig_5,
    "6": fig_6,
    "7": fig_7,
    "8": fig_8,
    "9": fig_9,
    "12": fig_12,
    "13": fig_13,
    "14": fig_14,
    "15": fig_15,
    "16": fig_16,
    "17d": fig_17d,
}


def write_figures(out_dir: Path, only=None) -> list[Path]:
    """Write fig<name>.png for the named figures (default: all) into out_dir."""
    from analog.results.files import write_atomic

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in only or list(FIGURES):
        path = out / f"fig{name}.png"
        write_atomic(path, to_png(FIGURES[name]()))
        written.append(path)
    return written

"""Figures in the phase plane of one valve: the nullclines dx/dt = 0 and ddp/dt = 0 in the
x-Δp, x-Q_out and Q_out-Δp projections with the equilibria marked by stability
(``analyze equilibria``, Fig. 5), and limit cycles over the nullcline (``analyze cycles``).
matplotlib loads lazily (``results.plots.pyplot``)."""

from __future__ import annotations

import numpy as np

from analog.model.params import ValveSystem
from analog.results.plots import STABLE_COLOUR, UNSTABLE_COLOUR, pyplot


def nullcline_panels(axes, system: ValveSystem, q_values, stable_overlay: bool = False):
    """Draw dx/dt = 0 (black) and ddp/dt = 0 for each Q_in (SLPM, coloured) on three axes: x-Δp,
    x-Q_out and Q_out-Δp (mm, kPa, SLPM), the equilibria by stability; ``stable_overlay`` adds
    where an equilibrium on dx/dt = 0 would be stable (``analysis.stability.stable_along``)."""
    from analog.analysis.equilibria import equilibria
    from analog.analysis.nullclines import nullclines
    from analog.analysis.stability import stable_along

    base = nullclines(system)
    x, p, q = base.x_mm, base.dp_x_kpa, base.q_x_slpm
    closed = x <= system.valve.x_open_mm
    for ax, (u, w) in zip(axes, ((x, p), (x, q), (q, p))):
        ax.plot(np.where(closed, u, np.nan), np.where(closed, w, np.nan), color="k", lw=1.5)
        ax.plot(np.where(~closed, u, np.nan), np.where(~closed, w, np.nan), color="k", lw=1.5, label="dx/dt = 0")
        if stable_overlay:
            st = stable_along(system, x)
            ax.plot(
                np.where(st, u, np.nan),
                np.where(st, w, np.nan),
                color=STABLE_COLOUR,
                lw=4,
                alpha=0.5,
                label="stable equilibria",
            )
    colors = ["tab:blue", "tab:orange", "tab:purple", "tab:brown"]
    for c, qi in zip(colors, q_values):
        s = ValveSystem(system.valve, qi, system.c0)
        n = nullclines(s, x)
        axes[0].plot(x, n.dp_q_kpa, color=c, lw=1, label=f"ddp/dt = 0, Q_in = {qi:g}")
        axes[1].axhline(qi, color=c, lw=1)
        for e in equilibria(s):
            for ax, (ue, we) in zip(axes, ((e.x_mm, e.dp_kpa), (e.x_mm, e.q_out_slpm), (e.q_out_slpm, e.dp_kpa))):
                ax.plot(ue, we, "o", color=STABLE_COLOUR if e.stable else UNSTABLE_COLOUR, ms=5)
    axes[0].set_ylim(0, 1.4 * max(np.nanmax(p[closed]), 1.0))
    axes[2].set_ylim(0, 1.4 * max(np.nanmax(p[closed]), 1.0))
    axes[1].set_ylim(0, max(q_values) * 1.6)
    axes[2].set_xlim(-0.025 * max(q_values) * 1.6, max(q_values) * 1.6)  # the closed state lies on Q_out = 0
    for ax, (xl, yl) in zip(axes, (("x [mm]", "Δp [kPa]"), ("x [mm]", "Q_out [SLPM]"), ("Q_out [SLPM]", "Δp [kPa]"))):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
    axes[0].legend(fontsize=7, loc="upper right")


def nullcline_figure(system: ValveSystem, title: str):
    """Both nullclines of one system in the three projections, equilibria marked by stability."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    nullcline_panels(axes, system, [system.q_in_slpm])
    fig.suptitle(title)
    return fig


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

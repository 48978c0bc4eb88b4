"""Figure of an inflow sweep (``analyze inflow``): period and partial cycle times, the modes'
pressures against Q_in, and the period near the end of the oscillation. matplotlib loads lazily."""

from __future__ import annotations

import numpy as np

from analog.model.params import ValveSystem
from analog.results.plots import pyplot


def inflow_figure(res, title: str, valve=None):
    """``analyze inflow``: (A) period and partial cycle times against Q_in (Fig. 2F), (B) the
    regulation and fully open pressures along Eq. 19 (solid where stable at this b) with the
    cycles' Δp ranges, (C) the period approaching the end of the oscillation."""
    from analog.analysis.stability import stable_along
    from analog.model.modes import mode_bounds
    from analog.model.numeric import ValveFunctions

    plt = pyplot()
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(16, 4.6), constrained_layout=True)
    rows = [r for r in res.rows if r.oscillation]
    q = [r.q_in_slpm for r in rows]
    a.plot(q, [r.period_s for r in rows], "k.-", label="period T")
    if res.end is not None:  # the approach to the end, where the grid is too coarse
        a.plot(
            [res.end.q_end_slpm - d for d in res.end.approach_slpm],
            res.end.approach_period_s,
            "k+",
            ms=8,
            label="period just below the end",
        )
    a.plot(q, [r.t_open_s for r in rows], "-", color="tab:green", label="T_open (x > x_open)")
    a.plot(q, [r.t_closed_s for r in rows], "--", color="tab:red", label="T_closed")
    if res.q_fastest_slpm is not None:
        a.plot(
            [res.q_fastest_slpm],
            [res.period_fastest_s],
            "v",
            color="tab:blue",
            label=f"fastest: {1 / res.period_fastest_s:.3f} Hz at {res.q_fastest_slpm:.2f} SLPM",
        )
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
        for name, lo, hi, color in (
            ("regulation", valve.x_open_mm + eps, bounds.saddle_start_mm, "tab:orange"),
            ("_regulation", bounds.saddle_end_mm, bounds.open_start_mm, "tab:orange"),
            ("fully open", bounds.open_start_mm, x_hi, "tab:blue"),
        ):
            if hi <= lo:
                continue
            x = np.linspace(lo, hi, 800)
            p = fns.spring_pressure_kpa(x)
            qq = fns.flow_slpm(p, x)
            keep = qq <= max(r.q_in_slpm for r in res.rows)
            ok = stable_along(system, x)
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
            c.semilogx(
                d,
                t[-1] + np.log(d[-1] / d) / e.saddle_lambda_u,
                "r--",
                label=f"slope 1/λ_u = {1 / e.saddle_lambda_u:.3f} s (saddle loop)",
            )
        if np.isfinite(e.period_at_q_minus_s) and e.q_minus_slpm is not None:
            c.axhline(
                e.period_at_q_minus_s,
                color="tab:blue",
                ls=":",
                label=f"T at Q-_fold = {e.period_at_q_minus_s:.3f} s ({e.q_end_slpm - e.q_minus_slpm:.1e} SLPM below)",
            )
        c.invert_xaxis()
        c.legend(fontsize=7)
        c.set_title(f"(C) end of oscillation at Q_in = {e.q_end_slpm:.5f} SLPM")
    c.set_xlabel("Q_end − Q_in [SLPM]")
    c.set_ylabel("period [s]")
    fig.suptitle(title)
    return fig

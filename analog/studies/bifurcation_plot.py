"""Figure of a one-parameter sweep (``analyze bifurcation``): the cycles' Δp range and the
equilibrium against the parameter, with the Hopf points and folds of limit cycles, and the
eigenvalues of J. matplotlib loads lazily."""

from __future__ import annotations

import numpy as np

from analog.results.plots import STABLE_COLOUR, UNSTABLE_COLOUR, pyplot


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
    unit = label[label.index("[") + 1 : -1] if label.endswith("]") else ""
    branches = (
        (
            "stable cycle",
            dict(color="0.35", ls="-", lw=2),
            lambda r: next((c for c in reversed(r.cycles) if c.stable), None),
        ),
        (
            "unstable cycle",
            dict(color=UNSTABLE_COLOUR, ls="--", lw=1.5),
            lambda r: next((c for c in r.cycles if not c.stable), None),
        ),
    )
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
            a.plot(
                vals,
                np.where(m, dp, np.nan),
                ls=ls,
                marker="o",
                ms=4,
                color=STABLE_COLOUR if stable else UNSTABLE_COLOUR,
                gid="equilibrium",
                label=f"equilibrium ({'stable' if stable else 'unstable'})",
            )
    for ax in (a, b):
        for h in res.hopf:
            ax.axvline(
                h.value,
                color="k",
                ls=":",
                lw=1,
                gid="hopf",
                label=f"Hopf ({h.kind}) at {h.value:.4g} {unit}" if ax is a else None,
            )
            ax.text(h.value, 0.98, " Hopf", transform=ax.get_xaxis_transform(), va="top", fontsize=8)
        for v in res.lpc:
            ax.axvline(
                v,
                color="tab:red",
                ls="-.",
                lw=1,
                gid="lpc",
                label=f"fold of limit cycles at {v:.4g} {unit}" if ax is a else None,
            )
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

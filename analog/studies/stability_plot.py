"""Where the regulation equilibrium is stable, over the damping b and Q_in (Fig. 7): one
(b, Q_in) panel per ψ between tr J = 0 (Eq. 35) and det J = 0 (Eq. 30), and optionally the
ψ-Q_in plane (``analyze stability``, ``analog figures``). matplotlib loads lazily."""

from __future__ import annotations

import numpy as np

from analog.model.params import ValveSystem
from analog.results.plots import STABLE_COLOUR, UNSTABLE_COLOUR, pyplot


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
    ax.fill_betweenx(
        q,
        np.clip(b, lo, hi),
        hi,
        color=color,
        alpha=0.35,
        lw=0,
        label="stable regulation" if color == "tab:green" else "stable regulation (other ψ)",
    )
    ax.plot(np.clip(b, lo, None), q, color="tab:orange", lw=2, label="lower end: tr J = 0 (Eq. 35)")
    ax.plot(
        [max(rb.b_start, lo), hi], [rb.q_max_slpm] * 2, color="tab:blue", lw=2, label="upper end: det J = 0 (Eq. 30)"
    )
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
    ax.annotate(
        label, (b, q_in), textcoords="offset points", xytext=(0, 9), ha="center", fontsize=9, annotation_clip=False
    )
    return rep


def _mark_b_min(ax, rep, q_in: float):
    """Eq. 35 at the regulation equilibrium of q_in: an open circle on the lower end."""
    if np.isfinite(rep.b_min) and rep.b_min > 0:
        ax.plot(
            [rep.b_min],
            [q_in],
            "o",
            mfc="none",
            mec="k",
            ms=11,
            mew=1.5,
            zorder=6,
            gid="b_min",
            label=f"b_min = {rep.b_min:.0f} N s/mm at Q_in = {q_in:g} (Eq. 35)",
        )


def stability_region_figure(
    valve, psis, c0: float = 0.06, point=None, b_markers=(), highlight=None, projection: bool = False
):
    """Fig. 7 faceted: one (b, Q_in) panel per psi (1/mm) with the region where the regulation
    equilibrium is stable, between tr J = 0 (Eq. 35) and det J = 0 (Eq. 30). ``point`` = (b N s/mm,
    Q_in SLPM) is marked with its b_min (Eq. 35); ``b_markers`` (N s/mm) are marked at that Q_in on
    the ``highlight`` psi (green region, default the first); ``projection`` adds the psi-Q_in plane
    (the upper end for every psi and the lower end at b3, b4), so all three axes read."""
    plt = pyplot()
    psis = [float(p) for p in psis]
    highlight = psis[0] if highlight is None else float(highlight)
    n = len(psis) + (1 if projection else 0)
    fig, axes = plt.subplots(
        1, n, figsize=(max(8.0, 3.9 * n + 0.6), 4.6 if n > 1 else 5.4), constrained_layout=True, squeeze=False
    )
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
    ymax = max(ax.get_ylim()[1] for ax in axes[: len(psis)])
    for ax in axes[: len(psis)]:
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

"""The study's full figure: error against median wall time for every family of the grid, one
panel per case and metric (``work_precision.png``)."""

from __future__ import annotations

import math

from .fronts import pareto_front


def plot(rows: list[dict], panels: list[tuple[str, str]]) -> bytes:
    """PNG: error against median wall time, log-log, one curve per family, one panel per
    (case, metric); ngspice curves solid, scipy dashed, the compiled back end dotted and black."""
    from analog.results.plots import pyplot, to_png

    plt = pyplot()

    n = len(panels)
    ncol = 2 if n > 1 else 1
    nrow = math.ceil(n / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(7.5 * ncol, 4.6 * nrow), squeeze=False, constrained_layout=True)
    families = sorted({r["family"] for r in rows})
    cmap_s, cmap_q = plt.get_cmap("winter"), plt.get_cmap("autumn")
    spice_f = [f for f in families if f.startswith("spice")]
    scipy_f = [f for f in families if f.startswith("scipy")]
    color = {f: cmap_s(i / max(1, len(spice_f) - 1)) for i, f in enumerate(spice_f)}
    color.update({f: cmap_q(i / max(1, len(scipy_f) - 1) * 0.85) for i, f in enumerate(scipy_f)})
    for ax, (case, metric) in zip(axes.flat, panels):
        key = f"err_{metric}"
        for fam in families:
            pts = sorted(
                (r["tol"], r["wall_s"], r[key])
                for r in rows
                if r["case"] == case and r["family"] == fam and math.isfinite(r[key]) and r[key] > 0
            )
            if not pts:
                continue
            pts.sort(key=lambda p: -p[0])
            ax.loglog(
                [p[1] for p in pts],
                [p[2] for p in pts],
                marker="o",
                ms=3,
                lw=1.1,
                ls="-" if fam.startswith("spice") else ":" if fam.startswith("compiled") else "--",
                color=color.get(fam, "k"),
                label=fam,
            )
        front = pareto_front(
            [
                (r["wall_s"], r[key], r["label"])
                for r in rows
                if r["case"] == case and math.isfinite(r[key]) and r[key] > 0
            ]
        )
        if front:
            ax.step(
                [p[0] for p in front],
                [p[1] for p in front],
                where="post",
                color="k",
                lw=2.2,
                alpha=0.35,
                label="Pareto front",
            )
        ax.set_title(f"{case}: {metric} error")
        ax.set_xlabel("median wall time per run [s]")
        ax.set_ylabel("relative error")
        ax.grid(True, which="both", alpha=0.25)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=7)
    return to_png(fig, dpi=100)

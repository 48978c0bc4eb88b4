"""Figure of a fit (``analyze fit``): the data points against the fitted model's quasi-static
branches. matplotlib loads lazily."""

from __future__ import annotations

import numpy as np

from analog.results.plots import pyplot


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

"""Bars of the inflows at which each mode exists, one group per design (Fig. 17D style;
``analyze modes``, ``analog figures``). matplotlib loads lazily."""

from __future__ import annotations

import numpy as np

from analog.results.plots import MODE_COLOURS, pyplot


def mode_map_figure(designs, title: str):
    """Fig. 17D style bars: for each design (label, mode rows) the inflows (SLPM) at which each
    mode exists. A bar spans the first to the last grid inflow of a run where the mode was found,
    no further (the true end lies within one grid step beyond); a run of one inflow is a tick."""
    from analog.analysis.design import ranges_of

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 1.4 + 1.1 * len(designs)), constrained_layout=True)
    ticks, labels, steps = [], [], set()
    for i, (name, rows) in enumerate(designs):
        qs = [r.q_in_slpm for r in rows]
        if len(qs) > 1:
            steps.add(round(float(np.median(np.diff(qs))), 12))
        for j, mode in enumerate(("oscillation", "regulation", "open")):
            y = i * 4 + j
            for a, b in ranges_of(rows, mode):
                if b > a:
                    ax.barh(y, b - a, left=a, color=MODE_COLOURS[mode], height=0.8, gid=f"bar:{name}:{mode}")
                else:
                    ax.plot([a], [y], "|", color=MODE_COLOURS[mode], ms=14, mew=3, gid=f"bar:{name}:{mode}")
            ticks.append(y)
            labels.append(f"{name}: {mode}")
    ax.set_yticks(ticks)
    ax.set_yticklabels(labels, fontsize=8)
    q_all = [r.q_in_slpm for _, rows in designs for r in rows]
    pad = min(steps) if steps else 1.0
    ax.set_xlim(min(q_all) - pad, max(q_all) + pad)  # bars flush with the axis would hide their ends
    step = f" (grid step {min(steps):g} SLPM; bars end at the last inflow computed)" if steps else ""
    ax.set_xlabel("Q_in [SLPM]" + step)
    ax.set_title(title)
    return fig

"""The figure of ``analyze bifurcation --param2``: the Hopf and LPC curves in the plane of two
parameters over the map of which modes exist there (matplotlib loads lazily)."""

from __future__ import annotations

import numpy as np

#: cell colours of the mode-existence map, by the set of modes that exist at the grid point
_COLOURS = {("oscillation",): "#f4a6a6", ("oscillation", "regulation"): "#e0c0f0", ("open", "oscillation"): "#c8c8f0",
            ("regulation",): "#b8e0b8", ("open",): "#d8d8d8", ("open", "regulation"): "#a8d8d8",
            ("open", "oscillation", "regulation"): "#f0e0a0", (): "white"}


def _modes(cycle: bool, equilibria: str) -> tuple[str, ...]:
    return tuple(sorted(({"oscillation"} if cycle else set()) | set(filter(None, equilibria.split("+")))))
_UNITS = {"damping": "N s/mm", "q_in_slpm": "SLPM", "psi_per_mm": "1/mm", "rho": "1"}


def _label(name: str) -> str:
    unit = _UNITS.get(name)
    return f"{name} [{unit}]" if unit else name


def _edges(values: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around grid values: midpoints inside, the grid's own ends outside (the map
    covers the computed range only)."""
    v = np.log(values) if log else values
    mid = 0.5 * (v[1:] + v[:-1])
    e = np.concatenate([[v[0]], mid, [v[-1]]])
    return np.exp(e) if log else e


def two_parameter_figure(res, title: str):
    """matplotlib Figure: x = the second parameter, y = the first; cells coloured by the modes
    that exist at the grid point, the Hopf curve (solid, supercritical; dashed, subcritical),
    the LPC curve, and the Bautin brackets."""
    from analog.results.plots import pyplot
    plt = pyplot()
    from matplotlib.patches import Patch
    fig, ax = plt.subplots(figsize=(8.5, 5.5), constrained_layout=True)
    v, v2 = np.array(res.values), np.array(res.values2)
    log_y = res.param in ("damping", "psi_per_mm") and v.min() > 0
    log_x = res.param2 in ("damping", "psi_per_mm") and v2.min() > 0
    ye, xe = _edges(v, log_y), _edges(v2, log_x) if len(v2) > 1 else np.array([v2[0] * 0.95, v2[0] * 1.05])
    seen = {}
    for i in range(len(v2)):
        for j in range(len(v)):
            modes = _modes(res.cycle[i][j], res.equilibrium[i][j])
            name, colour = (" + ".join(modes) or "none found"), _COLOURS.get(modes, "yellow")
            seen[name] = colour
            ax.fill_between([xe[i], xe[i + 1]], ye[j], ye[j + 1], color=colour, lw=0)
    for kind, style in (("supercritical", "-"), ("subcritical", "--")):
        pts = [p for p in res.hopf if p.kind == kind]
        if pts:
            ax.plot([p.value2 for p in pts], [p.value for p in pts], "k" + style, marker="o", ms=4,
                    label=f"Hopf ({kind})")
    if res.lpc:
        ax.plot([p.value2 for p in res.lpc], [p.value for p in res.lpc], color="tab:red", marker="s", ms=4,
                label="fold of limit cycles (LPC)")
    for a, b in res.bautin:
        ax.axvspan(a, b, color="gold", alpha=0.4, label="Bautin point (l1 = 0) in here")
    if log_y:
        ax.set_yscale("log")
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel(_label(res.param2))
    ax.set_ylabel(_label(res.param))
    handles = ax.get_legend_handles_labels()[0] + [Patch(color=c, label=n) for n, c in seen.items()]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_title(title, fontsize=9, wrap=True)
    return fig

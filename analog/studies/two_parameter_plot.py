"""The figure of ``analyze bifurcation --param2``: the Hopf and LPC curves in the plane of two
parameters over the map of which modes exist there (matplotlib loads lazily)."""

from __future__ import annotations

import numpy as np

#: cell colours of the mode-existence map, by the set of modes that exist at the grid point
_COLOURS = {
    ("oscillation",): "#f4a6a6",
    ("oscillation", "regulation"): "#e0c0f0",
    ("open", "oscillation"): "#c8c8f0",
    ("regulation",): "#b8e0b8",
    ("open",): "#d8d8d8",
    ("open", "regulation"): "#a8d8d8",
    ("open", "oscillation", "regulation"): "#f0e0a0",
    (): "white",
}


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


def draw_mode_map(ax, values, values2, cycle, equilibrium, param: str, param2: str) -> dict[str, str]:
    """Fill ``ax`` with the mode-existence cells (x: ``values2`` of ``param2``, y: ``values`` of
    ``param``; ``cycle[i][j]``/``equilibrium[i][j]`` at values2[i], values[j]), log axes for
    damping and psi; returns the legend's {modes: colour}."""
    v, v2 = np.array(values), np.array(values2)
    log_y = param in ("damping", "psi_per_mm") and v.min() > 0
    log_x = param2 in ("damping", "psi_per_mm") and v2.min() > 0
    ye = _edges(v, log_y) if len(v) > 1 else np.array([v[0] * 0.95, v[0] * 1.05])
    xe = _edges(v2, log_x) if len(v2) > 1 else np.array([v2[0] * 0.95, v2[0] * 1.05])
    seen = {}
    for i in range(len(v2)):
        for j in range(len(v)):
            modes = _modes(cycle[i][j], equilibrium[i][j])
            name, colour = (" + ".join(modes) or "none found"), _COLOURS.get(modes, "yellow")
            seen[name] = colour
            ax.fill_between([xe[i], xe[i + 1]], ye[j], ye[j + 1], color=colour, lw=0)
    if log_y:
        ax.set_yscale("log")
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel(_label(param2))
    ax.set_ylabel(_label(param))
    return seen


def _legend(ax, seen: dict[str, str]) -> None:
    from matplotlib.patches import Patch

    handles = ax.get_legend_handles_labels()[0] + [Patch(color=c, label=n) for n, c in seen.items()]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)


def two_parameter_figure(res, title: str):
    """matplotlib Figure: x = the second parameter, y = the first; cells coloured by the modes
    that exist at the grid point, the Hopf curve (solid, supercritical; dashed, subcritical),
    the LPC curve, and the Bautin brackets."""
    from analog.results.plots import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 5.5), constrained_layout=True)
    seen = draw_mode_map(ax, res.values, res.values2, res.cycle, res.equilibrium, res.param, res.param2)
    for kind, style in (("supercritical", "-"), ("subcritical", "--")):
        pts = [p for p in res.hopf if p.kind == kind]
        if pts:
            ax.plot(
                [p.value2 for p in pts], [p.value for p in pts], "k" + style, marker="o", ms=4, label=f"Hopf ({kind})"
            )
    if res.lpc:
        ax.plot(
            [p.value2 for p in res.lpc],
            [p.value for p in res.lpc],
            color="tab:red",
            marker="s",
            ms=4,
            label="fold of limit cycles (LPC)",
        )
    for a, b in res.bautin:
        ax.axvspan(a, b, color="gold", alpha=0.4, label="Bautin point (l1 = 0) in here")
    _legend(ax, seen)
    ax.set_title(title, fontsize=9, wrap=True)
    return fig


#: line styles of the traced curves over the map (``plane_figure``)
_PLANE_STYLES = {"hopf": ("k", "-"), "fold": ("tab:green", "-"), "lpc": ("tab:red", "-"), "grazing": ("tab:brown", ":")}


def plane_figure(plane, title: str):
    """matplotlib Figure of an ``analysis.continuation.plane.BifurcationPlane``: the mode map
    (x = the second parameter, y = the first) and over it the traced curves: Hopf (solid where
    supercritical, dashed where subcritical, dotted through neutral saddles), folds of
    equilibria, folds of cycles and grazing cycles, with the codimension-two points marked."""
    from analog.analysis.continuation.plane import CURVES
    from analog.results.plots import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 5.5), constrained_layout=True)
    m = plane.modes
    seen = (
        {} if m is None else draw_mode_map(ax, m.values, m.values2, m.cycle, m.equilibrium, plane.param, plane.param2)
    )
    labelled = set()
    for kind, name in CURVES.items():
        colour, style = _PLANE_STYLES[kind]
        for b in plane.curves(kind):
            for run in _pieces(b, kind):
                ls, label = run["style"] or style, run["label"] or name
                ax.plot(run["x2"], run["x"], color=colour, ls=ls, lw=1.6, label=None if label in labelled else label)
                labelled.add(label)
    for s in plane.codim_two():
        ax.plot(s[plane.param2], s[plane.param], "*", color="k", ms=9, mfc="gold")
        ax.annotate(s["type"], (s[plane.param2], s[plane.param]), textcoords="offset points", xytext=(5, 4), fontsize=8)
    ax.set_xlim(*(plane.run.range2 or ax.get_xlim()))
    ax.set_ylim(*plane.run.range)
    if m is None:  # interrupted: the curves alone, on the axes the map would have set
        ax.set_xlabel(_label(plane.param2))
        ax.set_ylabel(_label(plane.param))
        if plane.param in ("damping", "psi_per_mm") and plane.run.range[0] > 0:
            ax.set_yscale("log")
    _legend(ax, seen)
    ax.set_title(title, fontsize=9, wrap=True)
    return fig


def _pieces(branch, kind: str) -> list[dict]:
    """A curve cut where its drawing changes: on a Hopf curve, neutral saddles (dotted) and the
    sign of l1 (supercritical solid, subcritical dashed); other curves in one piece."""
    param, param2 = branch.param, branch.param2

    def tag(p):
        if kind != "hopf":
            return ""
        if p.get("neutral_saddle"):
            return "neutral"
        l1 = p.get("l1")
        return "sub" if l1 is not None and l1 > 0 else "super"

    names = {
        "neutral": ("Hopf curve: neutral saddles", ":"),
        "sub": ("Hopf curve (subcritical)", "--"),
        "super": ("Hopf curve (supercritical)", "-"),
        "": (None, None),
    }
    out, current = [], None
    for p in branch.points:
        t = tag(p)
        if current is None or current["tag"] != t:
            if current is not None:  # overlap one point so the pieces join
                current["x"].append(p[param])
                current["x2"].append(p[param2])
            label, style = names[t]
            current = {"tag": t, "label": label, "style": style, "x": [], "x2": []}
            out.append(current)
        current["x"].append(p[param])
        current["x2"].append(p[param2])
    return out

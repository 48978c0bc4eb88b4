"""The figure of a continuation run, in the style of the paper's Figs. 9 and 14: equilibrium
branches against the parameter (stable solid, unstable dashed), special points labelled; with
two parameters, the Hopf, fold and grazing curves in the parameter plane beside them.

matplotlib is imported when a figure is drawn, never at import.
"""

from __future__ import annotations

import math

_CURVE_COLOURS = {"hopf": "tab:blue", "fold": "tab:orange", "lpc": "tab:purple", "grazing": "tab:brown"}
#: the branches drawn in the parameter plane: curves of special points in two parameters
_PLANE_KINDS = tuple(_CURVE_COLOURS)
_MARKERS = {
    "LP": "s",
    "H": "o",
    "BEB": "D",
    "BT": "*",
    "GH": "P",
    "CP": "X",
    "LPC": "v",
    "GR": "^",
    "CC": "d",
    "PD": "<",
    "NS": ">",
}


def _runs(values, flags):
    """Consecutive runs of equal flags: (start, stop, flag) index ranges that overlap by one."""
    out, start = [], 0
    for i in range(1, len(flags) + 1):
        if i == len(flags) or flags[i] != flags[start]:
            out.append((start, min(i + 1, len(flags)), flags[start]))
            start = i
    return out


def default_state(run) -> str:
    """The state drawn against the parameter: the first state (a node pressure, kPa)."""
    for b in run.branches:
        if b.points:
            return next(iter(b.points[0]["state"]))
    return ""


def continuation_figure(run, state: str | None = None):
    """A matplotlib figure of ``run`` (an ``analysis.continuation.record.Continuation``)."""
    from analog.results.plots import STABLE_COLOUR, UNSTABLE_COLOUR, pyplot

    plt = pyplot()
    two = run.param2 is not None and any(b.kind in _PLANE_KINDS for b in run.branches)
    fig, axes = plt.subplots(1, 2 if two else 1, figsize=(11 if two else 6.5, 4.2), squeeze=False)
    state = state or default_state(run)
    ax = axes[0][0]
    labelled = set()
    for b in (b for b in run.branches if b.kind == "equilibrium"):
        xs = [p[run.param] for p in b.points]
        ys = [p["state"][state] for p in b.points]
        for i, j, stable in _runs(xs, [p["stable"] for p in b.points]):
            lab = ("stable" if stable else "unstable") if stable not in labelled else None
            labelled.add(stable)
            colour = STABLE_COLOUR if stable else UNSTABLE_COLOUR
            ax.plot(xs[i:j], ys[i:j], "-" if stable else "--", color=colour, lw=1.6, label=lab)
        for s in b.special:
            ax.plot(s[run.param], s["state"][state], _MARKERS.get(s["type"], "o"), color="k", ms=6, mfc="white")
            ax.annotate(
                s["type"], (s[run.param], s["state"][state]), textcoords="offset points", xytext=(4, 4), fontsize=8
            )
    for b in (b for b in run.branches if b.kind == "cycle"):
        # a cycle drawn by the range of its pressure (as the paper's Fig. 14), stable solid
        pts = [p for p in b.points if state in p.get("range", {})]
        xs = [p[run.param] for p in pts]
        for end in (0, 1):
            ys = [p["range"][state][end] for p in pts]
            for i, j, stable in _runs(xs, [p["stable"] for p in pts]):
                lab = f"cycle ({'stable' if stable else 'unstable'})" if ("cycle", stable) not in labelled else None
                labelled.add(("cycle", stable))
                ax.plot(xs[i:j], ys[i:j], "-" if stable else "--", color="tab:blue", lw=1.2, label=lab)
        for s in b.special:
            if state in s.get("range", {}):
                y = s["range"][state][0]
                ax.plot(s[run.param], y, _MARKERS.get(s["type"], "o"), color="k", ms=6, mfc="white")
                ax.annotate(s["type"], (s[run.param], y), textcoords="offset points", xytext=(4, -10), fontsize=8)
    ax.set_xlabel(run.param)
    ax.set_ylabel(state)
    if run.param == "damping" or (run.range[0] > 0 and run.range[1] / run.range[0] > 100):
        ax.set_xscale("log")
    ax.set_title(
        f"equilibria{' and cycles' if any(b.kind == 'cycle' for b in run.branches) else ''} of the {run.circuit}",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="best")
    if two:
        ax2 = axes[0][1]
        seen = set()
        for b in (b for b in run.branches if b.kind in _PLANE_KINDS):
            xs = [p[run.param] for p in b.points]
            ys = [p[run.param2] for p in b.points]
            neutral = [bool(p.get("neutral_saddle")) for p in b.points]
            for i, j, flag in _runs(xs, neutral):
                name = "neutral saddles" if flag else f"{b.kind} curve"
                ax2.plot(
                    xs[i:j],
                    ys[i:j],
                    ":" if flag else "-",
                    color=_CURVE_COLOURS.get(b.kind, "k"),
                    lw=1.6,
                    label=None if name in seen else name,
                )
                seen.add(name)
            for s in b.special:
                if s["type"] in ("BEB",) and not math.isfinite(s[run.param]):
                    continue
                ax2.plot(s[run.param], s[run.param2], _MARKERS.get(s["type"], "o"), color="k", ms=7, mfc="white")
                ax2.annotate(
                    s["type"], (s[run.param], s[run.param2]), textcoords="offset points", xytext=(4, 4), fontsize=8
                )
        ax2.set_xlabel(run.param)
        ax2.set_ylabel(run.param2)
        if run.range[0] > 0 and run.range[1] / run.range[0] > 100:
            ax2.set_xscale("log")
        if run.range2 and run.range2[0] > 0 and run.range2[1] / run.range2[0] > 100:
            ax2.set_yscale("log")
        ax2.set_title("curves of special points in two parameters", fontsize=9)
        ax2.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig

"""One figure per scene that shows what the scene is about: the pressures it saves, the dome
positions, and the inputs and events that drive it (inflow, damping, push, pinch), with each
check window shaded and labelled with the mode the paper reports. matplotlib loads lazily."""

from __future__ import annotations


import numpy as np

from analog.circuit.elements import FlowSource, Pinch, PressureSource, Valve
from analog.backends import registry
from analog.backends.result import Run
from analog.scenes.scene import Scene


def _style(backend: str) -> dict:
    """Line style of a back end's runs (its ``registry`` line); the colour says which trace it
    is, the same in every back end, so an overlay of two back ends reads as one colour with two
    styles (a legend names both). A solid line is drawn wide and translucent, so the dashed and
    dotted ones over it stay visible; a run of no registered back end gets matplotlib's own."""
    if backend not in registry.names():
        return {}
    line = registry.backend(backend).line
    return {"lw": 2.2, "ls": line, "alpha": 0.5} if line == "-" else {"lw": 1.0, "ls": line}


_MODE_COLOUR = {"oscillation": "tab:red", "regulation": "tab:green", "open": "tab:grey", "closed": "tab:blue"}
#: the panels of saved traces, by the trace's kind (``p(node)``, ``q(element)``, ...), in this order
_PANELS = (("p", "pressure"), ("v", "actuator volume"), ("q", "flow"), ("x", "dome x"), ("r", "restriction"))
#: legends sit right of the panels, so they never cover a trace
_LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "fontsize": 7, "borderaxespad": 0.0}


def _inputs(scene: Scene, t: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
    """(axis label, legend, values) of every time-varying input and schedule."""
    out = []
    for e in scene.circuit.elements:
        if isinstance(e, FlowSource) and not e.q_slpm.is_constant:
            out.append(("inflow [SLPM]", f"Q {e.name}", np.array([e.q_slpm(ti) for ti in t])))
        elif isinstance(e, PressureSource) and not e.p_kpa.is_constant:
            out.append(("supply [kPa]", f"p {e.name}", np.array([e.p_kpa(ti) for ti in t])))
        elif isinstance(e, Pinch):
            out.append(("pinch r", f"r {e.name}", np.array([e.r_schedule(ti) for ti in t])))
        elif isinstance(e, Valve):
            if e.damping is not None:
                out.append(("damping b [N s/mm]", f"b {e.name}", np.array([e.damping(ti) for ti in t])))
            if e.push_gain is not None:
                out.append(("push gain [1/s]", f"push {e.name}", np.array([e.push_gain(ti) for ti in t])))
    return out


def plot_scene(scene: Scene, results: dict[str, Run], rows: list[dict] | None = None) -> bytes:
    """PNG of ``scene_figure``."""
    from analog.results.plots import to_png

    return to_png(scene_figure(scene, results, rows), dpi=100)


def scene_figure(scene: Scene, results: dict[str, Run], rows: list[dict] | None = None):
    """matplotlib Figure: one panel for each kind of plotted trace (pressures, flows, dome positions,
    restrictions; only those the scene plots) and one for the time-varying inputs, every back end
    overlaid (one colour per trace, one line style per back end). With the check ``rows``
    (``run.check_rows``) each window is labelled with the mode obtained, and with the expected
    one where they differ."""
    from analog.results.plots import pyplot

    plt = pyplot()
    from matplotlib.lines import Line2D

    panels = [(label, [n for n in scene.plot if n.startswith(kind + "(")]) for kind, label in _PANELS]
    panels = [(label, names) for label, names in panels if names]
    colours = {name: f"C{i % 10}" for i, name in enumerate(scene.plot)}
    t_in = np.linspace(0.0, scene.duration_s, 2001)
    inputs = _inputs(scene, t_in)
    n_axes = max(1, len(panels) + bool(inputs))
    fig, axes = plt.subplots(n_axes, 1, sharex=True, figsize=(10, 2.4 * n_axes + 0.8), constrained_layout=True)
    axes = np.atleast_1d(axes)
    ok = [r for r in results.values() if r.ok]
    for ax, (label, names) in zip(axes, panels):
        units = sorted({scene.circuit.trace_unit(n) for n in names})
        ax.set_ylabel(f"{label} [{', '.join(units)}]")
        for r in ok:
            for name in names:
                ax.plot(r.t_s, r.traces[name], color=colours[name], **_style(r.backend))
        handles = [Line2D([], [], color=colours[n], lw=1.5, label=n) for n in names]
        if label == "dome x":
            for v in scene.circuit.valves:
                if f"x({v.name})" in names:
                    ax.axhline(v.valve.x_open_mm, color="grey", lw=0.7, ls=":")
            handles.append(Line2D([], [], color="grey", lw=0.7, ls=":", label="x_open"))
        if ax is axes[0]:  # which style is which back end, once
            handles += [Line2D([], [], color="k", label=r.backend, **_style(r.backend)) for r in ok]
        ax.legend(handles=handles, **_LEGEND)
    if panels:
        _label_checks(axes[0], scene, rows)
    if inputs:
        ax = axes[len(panels)]
        labels = sorted({label for label, _, _ in inputs})
        twin = None
        for label, legend, values in inputs:
            target = ax if label == labels[0] else (twin or ax.twinx())
            if target is not ax:
                twin = target
                target.set_ylabel(label)
                if values.min() > 0 and values.max() > 100 * values.min():
                    target.set_yscale("log")
            target.plot(t_in, values, label=legend, color="k" if target is ax else "tab:purple", lw=1.0)
        ax.set_ylabel(labels[0])
        handles = ax.get_legend_handles_labels()[0] + (twin.get_legend_handles_labels()[0] if twin else [])
        # right of a twin axis' labels, so the legend does not sit on them
        ax.legend(handles=handles, **dict(_LEGEND, bbox_to_anchor=(1.08 if twin else 1.01, 1.0)))
    if not panels and not inputs:
        axes[0].text(0.5, 0.5, "the scene plots no trace", ha="center", va="center", transform=axes[0].transAxes)
    axes[-1].set_xlabel("t [s]")
    walls = ", ".join(f"{r.backend} {r.wall_s:.2f} s" for r in results.values())
    # constant inputs go into the title: a flat line would take a whole panel
    fixed = [
        f"Q {e.name} = {e.q_slpm(0.0):g} SLPM"
        for e in scene.circuit.elements
        if isinstance(e, FlowSource) and e.q_slpm.is_constant
    ]
    fixed += [
        f"p {e.name} = {e.p_kpa(0.0):g} kPa"
        for e in scene.circuit.elements
        if isinstance(e, PressureSource) and e.p_kpa.is_constant
    ]
    fig.suptitle(f"{scene.name}: {scene.title}\n{walls}" + (f"; {', '.join(fixed)}" if fixed else ""), fontsize=9)
    return fig


def _label_checks(ax, scene: Scene, rows: list[dict] | None) -> None:
    """Shade each check window on ``ax`` in its expected mode's colour and label it with the mode
    obtained (red, with the expected one, where a back end differs)."""
    windows: dict[tuple[float, float], list[tuple[str, str]]] = {}
    for check in scene.checks:
        got = {
            r["backend"]: r["mode"]
            for r in rows or ()
            if r["valve"] == check.valve and r["t_from_s"] == check.t_from_s and r["t_to_s"] == check.t_to_s
        }
        if got and all(m == check.mode for m in got.values()):
            label, colour = f"{check.valve}: {check.mode}", "black"
        elif got:
            label = f"{check.valve}: expected {check.mode}; " + ", ".join(f"{b} {m}" for b, m in got.items())
            colour = "tab:red"
        else:
            label, colour = f"{check.valve}: {check.mode} (expected)", "black"
        if (check.t_from_s, check.t_to_s) not in windows:
            ax.axvspan(check.t_from_s, check.t_to_s, color=_MODE_COLOUR.get(check.mode, "y"), alpha=0.12)
        windows.setdefault((check.t_from_s, check.t_to_s), []).append((label, colour))
    for (t_from, t_to), labels in windows.items():  # checks of one window: one label above the other
        for i, (label, colour) in enumerate(labels):
            ax.annotate(
                label,
                (0.5 * (t_from + t_to), 1.0),
                xycoords=ax.get_xaxis_transform(),
                xytext=(0, 2 + 9 * i),
                textcoords="offset points",
                ha="center",
                va="bottom",
                fontsize=7,
                color=colour,
            )

"""One figure per scene that shows what the scene is about: the pressures it saves, the dome
positions, and the inputs and events that drive it (inflow, damping, push, pinch), with each
check window shaded and labelled with the mode the paper reports. matplotlib loads lazily."""

from __future__ import annotations

import io

import numpy as np

from analog.circuit.elements import FlowSource, Pinch, PressureSource, Valve
from analog.backends.result import Run
from analog.scenes.scene import Scene

_STYLE = {"spice": {"lw": 1.5}, "scipy": {"lw": 1.0, "ls": "--"}, "compiled": {"lw": 1.0, "ls": ":"}}
_MODE_COLOUR = {"oscillation": "tab:red", "regulation": "tab:green", "open": "tab:grey", "closed": "tab:blue"}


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
    """PNG: pressures, dome positions and inputs of the scene, every back end overlaid. With the
    check ``rows`` (``run.check_rows``) each window is labelled with the mode obtained, and with
    the expected one where they differ."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pressures = [n for n in scene.plot if n.startswith("p(")]
    positions = [n for n in scene.plot if n.startswith("x(")]
    t_in = np.linspace(0.0, scene.duration_s, 2001)
    inputs = _inputs(scene, t_in)
    n_axes = 1 + bool(positions) + bool(inputs)
    fig, axes = plt.subplots(n_axes, 1, sharex=True, figsize=(9, 2.6 * n_axes + 0.6), constrained_layout=True)
    axes = np.atleast_1d(axes)
    ok = [r for r in results.values() if r.ok]
    for r in ok:
        for name in pressures:
            axes[0].plot(r.t_s, r.traces[name], label=f"{name} {r.backend}", **_STYLE.get(r.backend, {}))
        if positions:
            for name in positions:
                axes[1].plot(r.t_s, r.traces[name], label=f"{name} {r.backend}", **_STYLE.get(r.backend, {}))
    axes[0].set_ylabel("pressure [kPa]")
    axes[0].legend(loc="upper right", fontsize=7, ncol=2)
    for check in scene.checks:
        got = {r["backend"]: r["mode"] for r in rows or () if r["valve"] == check.valve
               and r["t_from_s"] == check.t_from_s and r["t_to_s"] == check.t_to_s}
        if got and all(m == check.mode for m in got.values()):
            label, colour = f"{check.valve}: {check.mode}", "black"
        elif got:
            label = f"{check.valve}: expected {check.mode}; " + ", ".join(f"{b} {m}" for b, m in got.items())
            colour = "tab:red"
        else:
            label, colour = f"{check.valve}: {check.mode} (expected)", "black"
        axes[0].axvspan(check.t_from_s, check.t_to_s, color=_MODE_COLOUR.get(check.mode, "y"), alpha=0.12)
        axes[0].text(0.5 * (check.t_from_s + check.t_to_s), 1.0, label, transform=axes[0].get_xaxis_transform(),
                     ha="center", va="bottom", fontsize=7, color=colour)
    if positions:
        for v in scene.circuit.valves:
            if f"x({v.name})" in positions:
                axes[1].axhline(v.valve.x_open_mm, color="grey", lw=0.7, ls=":", label=f"x_open {v.name}")
        axes[1].set_ylabel("dome x [mm]")
        axes[1].legend(loc="upper right", fontsize=7, ncol=2)
    if inputs:
        ax = axes[-1]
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
        ax.legend(loc="upper left", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    walls = ", ".join(f"{r.backend} {r.wall_s:.2f} s" for r in results.values())
    # constant inputs go into the title: a flat line would take a whole panel
    fixed = [f"Q {e.name} = {e.q_slpm(0.0):g} SLPM" for e in scene.circuit.elements
             if isinstance(e, FlowSource) and e.q_slpm.is_constant]
    fixed += [f"p {e.name} = {e.p_kpa(0.0):g} kPa" for e in scene.circuit.elements
              if isinstance(e, PressureSource) and e.p_kpa.is_constant]
    fig.suptitle(f"{scene.name}: {scene.title}\n{walls}" + (f"; {', '.join(fixed)}" if fixed else ""), fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()

"""The figure of a basin map (``analysis.basins``): cells coloured by the attractor they end
on, a legend by mode, the steady states marked, and for the single valve its unstable limit
cycle (the separatrix) and stable cycle drawn over the cells. matplotlib is imported lazily
(``results.plots.pyplot``)."""

from __future__ import annotations


from analog.results.plots import MODE_COLOURS, STABLE_COLOUR, UNSTABLE_COLOUR, pyplot

#: attractors of several valves: one colour each, in order
_MORE = ["tab:purple", "tab:brown", "tab:cyan", "gold", "darkblue", "darkred", "lime", "navy"]
_UNSETTLED, _FAILED = "white", "black"


def _colours(res) -> list[str]:
    """A colour per attractor: by its mode for one valve, from ``_MORE`` otherwise (repeated
    labels share a colour)."""
    out: list[str] = []
    seen: dict[int, str] = {}
    for a in res.attractors:
        label = a.label(res.valve_names)
        if len(a.modes) == 1 and label in MODE_COLOURS and label not in seen.values():
            colour = MODE_COLOURS[label]
        else:
            colour = _MORE[len(seen) % len(_MORE)]
        seen[len(out)] = label
        out.append(colour)
    return out


def _axis_label(name: str) -> str:
    return {"dp0": "Δp0 [kPa]", "x0": "x0 [mm]"}.get(name, f"{name} [{'kPa' if name.startswith('p(') else 'mm'}]")


def _state_of(res, name: str) -> int:
    """Index into ``res.state_names`` of an axis name (the single valve's dp0 and x0 too)."""
    from analog.analysis.basins import SINGLE_VALVE_VARS

    return res.state_names.index(SINGLE_VALVE_VARS.get(name, name))


def basins_figure(res, title: str):
    """Cells coloured by attractor (legend: each attractor's label and cell count; white
    unsettled, black failed), stable steady states as green stars, the single valve's
    unstable cycle (red, dashed: the separatrix) and stable cycle (grey) when present."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.6), constrained_layout=True)
    colours = _colours(res)
    palette = [_FAILED, _UNSETTLED] + colours
    xs, ys = res.x.values, res.y.values
    ax.pcolormesh(
        xs,
        ys,
        res.cells + 2,
        cmap=ListedColormap(palette),
        vmin=-0.5,
        vmax=len(palette) - 0.5,
        shading="nearest",
        rasterized=True,
        gid="cells",
    )
    handles = [
        Patch(color=c, label=f"{a.label(res.valve_names)} ({a.kind}, {a.cells} cells)")
        for a, c in zip(res.attractors, colours)
    ]
    counts = res.counts()
    for key, colour in (("unsettled", _UNSETTLED), ("failed", _FAILED)):
        if counts[key]:
            handles.append(Patch(facecolor=colour, edgecolor="k", label=f"{key} ({counts[key]} cells)"))
    ix, iy = _state_of(res, res.x.name), _state_of(res, res.y.name)
    for a in res.attractors:
        if a.kind == "steady":
            ax.plot(a.state[ix], a.state[iy], "*", color=STABLE_COLOUR, mec="k", ms=13, gid="steady")
    names = {"dp0": "dp_kpa", "x0": "x_mm"}
    for key, colour, style, label in (
        ("separatrix", UNSTABLE_COLOUR, "--", "unstable limit cycle (separatrix)"),
        ("stable_cycle", "0.25", "-", "stable limit cycle"),
    ):
        c = getattr(res, key)
        if c is not None and res.x.name in names and res.y.name in names:
            (line,) = ax.plot(
                getattr(c, names[res.x.name]),
                getattr(c, names[res.y.name]),
                style,
                color=colour,
                lw=1.6,
                gid=key,
                label=label,
            )
            handles.append(line)
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    ax.set_xlabel(_axis_label(res.x.name))
    ax.set_ylabel(_axis_label(res.y.name))
    ax.legend(handles=handles, fontsize=8, loc="upper right", framealpha=0.9)
    ax.set_title(title, fontsize=10)
    return fig

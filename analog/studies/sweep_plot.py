"""Figure of a sweep table: the mode of every point on a two-axis grid (matplotlib lazily)."""

from __future__ import annotations

from collections.abc import Sequence

#: Colours of the modes (metrics.MODES) and of points that did not give a mode.
MODE_COLOURS = {
    "oscillation": "tab:red",
    "regulation": "tab:green",
    "open": "tab:blue",
    "closed": "tab:grey",
    "undetermined": "tab:olive",
    "failed": "black",
    "invalid": "white",
}
LOG_AXES = ("damping",)


def plot_mode_map(rows: Sequence[dict], x_axis: str, y_axis: str, title: str) -> bytes:
    """PNG of the mode of each row at (x_axis, y_axis); the damping axis is drawn on a log
    scale. Rows whose status is not ``ok`` are drawn as their status (failed/invalid/...)."""
    from analog.results.plots import pyplot, to_png

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7.5, 5.5), constrained_layout=True)
    groups: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        label = r.get("mode") if r.get("status") == "ok" else r.get("status")
        groups.setdefault(label or "failed", []).append((r[x_axis], r[y_axis]))
    for label, pts in sorted(groups.items(), key=lambda kv: kv[0]):
        xs, ys = zip(*pts)
        ax.scatter(
            xs,
            ys,
            s=22,
            marker="s",
            color=MODE_COLOURS.get(label, "tab:purple"),
            edgecolors="k",
            linewidths=0.3,
            label=f"{label} ({len(pts)})",
        )
    if x_axis in LOG_AXES:
        ax.set_xscale("log")
    if y_axis in LOG_AXES:
        ax.set_yscale("log")
    units = {"damping": "b [N s/mm]", "q_in_slpm": "Q_in [SLPM]", "c0": "C0 [SLPM s/kPa]", "rho": "ρ"}
    ax.set_xlabel(units.get(x_axis, x_axis))
    ax.set_ylabel(units.get(y_axis, y_axis))
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, title="mode")
    return to_png(fig)


def plot_two_starts(
    rows_a: Sequence[dict], rows_b: Sequence[dict], x_axis: str, y_axis: str, labels: tuple[str, str], title: str
) -> bytes:
    """PNG of the pair of modes reached from two starts at each grid point ("oscillation /
    regulation" marks coexistence); rows are matched by their axis values."""
    from analog.results.plots import pyplot, to_png

    plt = pyplot()

    def mode(r: dict) -> str | None:
        return r.get("mode") if r.get("status") == "ok" else str(r.get("status"))

    b_by_point = {(r[x_axis], r[y_axis]): r for r in rows_b}
    groups: dict[str, list[tuple[float, float]]] = {}
    for r in rows_a:
        other = b_by_point.get((r[x_axis], r[y_axis]))
        if other is None:
            continue
        groups.setdefault(f"{mode(r)} / {mode(other)}", []).append((r[x_axis], r[y_axis]))
    palette = ["tab:red", "tab:green", "tab:blue", "tab:orange", "tab:purple", "tab:grey", "tab:olive", "black"]
    fig, ax = plt.subplots(figsize=(8.0, 5.5), constrained_layout=True)
    for i, (label, pts) in enumerate(sorted(groups.items(), key=lambda kv: -len(kv[1]))):
        xs, ys = zip(*pts)
        ax.scatter(
            xs,
            ys,
            s=22,
            marker="s",
            color=palette[i % len(palette)],
            edgecolors="k",
            linewidths=0.3,
            label=f"{label} ({len(pts)})",
        )
    if x_axis in LOG_AXES:
        ax.set_xscale("log")
    units = {"damping": "b [N s/mm]", "q_in_slpm": "Q_in [SLPM]"}
    ax.set_xlabel(units.get(x_axis, x_axis))
    ax.set_ylabel(units.get(y_axis, y_axis))
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, title=f"{labels[0]} / {labels[1]}")
    return to_png(fig)

"""Figures of runs, and the one matplotlib set-up every figure of the package goes through:
``pyplot()`` (matplotlib imported on first use, on the Agg back end, so that ``import analog``
and the help pages never load it and no figure needs a display) and ``to_png``."""

from __future__ import annotations

import io
from collections.abc import Sequence

from analog.backends import registry
from analog.backends.result import Run

#: the colours of stable and unstable objects (equilibria, branches, cycles) in every figure
STABLE_COLOUR = "tab:green"
UNSTABLE_COLOUR = "tab:red"
#: one colour per mode, in the basin maps and the mode bars alike
MODE_COLOURS = {
    "oscillation": "tab:blue",
    "regulation": "tab:orange",
    "open": "tab:green",
    "closed": "tab:grey",
    "saddle": "tab:pink",
    "undetermined": "tab:olive",
}


def pyplot():
    """matplotlib's pyplot on the Agg back end (imported here, when a figure is made)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def to_png(fig, dpi: int = 110) -> bytes:
    """PNG bytes of a matplotlib figure (closed afterwards)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    pyplot().close(fig)
    return buf.getvalue()


def backend_style(backend: str) -> dict:
    """Colour and line of a back end's runs wherever runs or studies of several back ends are
    overlaid (its ``registry`` record; a solid line drawn wider, so the dashed and dotted ones over
    it stay visible); a run of no registered back end gets matplotlib's own."""
    if backend not in registry.names():
        return {}
    b = registry.backend(backend)
    return {"color": b.colour, "lw": 1.6 if b.line == "-" else 1.0, "ls": b.line}


def plot_run(results: Sequence[Run], title: str, x_open_mm: float) -> bytes:
    """PNG of Delta p(t), x(t) and Q_out(t), every back end overlaid."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7), constrained_layout=True)
    for r in results:
        if not r.ok:
            continue
        style = backend_style(r.backend)
        axes[0].plot(r.t_s, r.dp_kpa, label=r.backend, **style)
        axes[1].plot(r.t_s, r.x_mm, **style)
        axes[2].plot(r.t_s, r.q_out_slpm, **style)
    axes[1].axhline(x_open_mm, color="grey", lw=0.8, ls=":", label="x_open")
    axes[0].set_ylabel("Δp [kPa]")
    axes[1].set_ylabel("x [mm]")
    axes[2].set_ylabel("Q_out [SLPM]")
    axes[2].set_xlabel("t [s]")
    axes[0].legend(loc="upper right")
    axes[1].legend(loc="upper right")
    axes[0].set_title(title)
    return to_png(fig)

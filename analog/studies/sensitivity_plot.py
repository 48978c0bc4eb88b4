"""Figure of a sensitivity analysis (``analysis.sensitivity``): one-at-a-time bars beside the
box's range, and the samples against the dominant parameter (matplotlib lazily)."""

from __future__ import annotations


def sensitivity_figure(res, title: str):
    """A matplotlib figure of a ``Sensitivity``: (left) for each parameter the output at the
    low and high end of its interval, others nominal, over the band of the box's range, with
    the nominal value and the paper's; (right) every sample against the dominant parameter."""
    from analog.results.plots import pyplot
    plt = pyplot()

    unit = f" [{res.unit}]"
    effects = sorted(res.effects, key=lambda e: e.span if e.span == e.span else -1.0)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 0.9 + 0.45 * max(4, len(effects))), constrained_layout=True)
    ax.axvspan(res.minimum, res.maximum, color="0.9",
               label=f"range over the box ({res.minimum:.4g}..{res.maximum:.4g})")
    for i, e in enumerate(effects):
        ax.plot([e.y_lo, e.y_hi], [i, i], color="0.55", lw=5, solid_capstyle="butt")
        ax.plot([e.y_lo], [i], "o", color="tab:blue", ms=7)
        ax.plot([e.y_hi], [i], "s", color="tab:red", ms=7)
    ax.plot([], [], "o", color="tab:blue", label="parameter at the low end")
    ax.plot([], [], "s", color="tab:red", label="parameter at the high end")
    ax.axvline(res.nominal_value, color="k", lw=1, label=f"nominal {res.nominal_value:.4g}")
    if res.paper is not None:
        ax.axvline(res.paper, color="tab:green", lw=1.5, ls="--", label=f"paper {res.paper:g}")
    ax.set_yticks(range(len(effects)))
    ax.set_yticklabels([f"{e.name} {e.lo:.6g}..{e.hi:.6g}" for e in effects], fontsize=8)
    ax.set_xlabel(res.symbol + unit)
    ax.set_title("one at a time, others nominal", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)

    dom = res.dominant
    xs = [p[dom] for p, _ in res.samples]
    ys = [v for _, v in res.samples]
    bx.scatter(xs, ys, s=12, color="tab:purple", label=f"{res.n_corners} corners + {res.n_lhs} hypercube points")
    de = next(e for e in res.effects if e.name == dom)
    bx.plot([de.lo, de.nominal, de.hi], [de.y_lo, res.nominal_value, de.y_hi], "k-o", ms=4,
            label="one at a time")
    if res.paper is not None:
        bx.axhline(res.paper, color="tab:green", lw=1.5, ls="--", label=f"paper {res.paper:g}")
    bx.set_xlabel(f"{dom} (dominant)")
    bx.set_ylabel(res.symbol + unit)
    bx.set_title("samples of the box against the dominant parameter", fontsize=9)
    bx.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.suptitle(title, fontsize=10)
    return fig

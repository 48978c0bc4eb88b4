"""Figure of a sensitivity analysis (``analysis.sensitivity``): one-at-a-time bars beside the
box's range, the Sobol' indices with their confidence intervals, the Morris screening plane and
the samples against the dominant parameter (matplotlib lazily)."""

from __future__ import annotations


def sensitivity_figure(res, title: str):
    """A matplotlib figure of a ``Sensitivity``: (top left) for each parameter the output at
    the low and high end of its interval, others nominal, over the band of the box's range,
    with the nominal value and the paper's; (top right) the Sobol' first-order and total
    indices with their confidence intervals, in the same order; (bottom left) Morris mu*
    against sigma; (bottom right) every sample against the dominant parameter. The global
    panels say why they are empty where the analysis has no global indices."""
    from analog.results.plots import pyplot

    plt = pyplot()

    unit = f" [{res.unit}]"
    effects = sorted(res.effects, key=lambda e: e.span if e.span == e.span else -1.0)
    fig, ((ax, sx), (mx, bx)) = plt.subplots(
        2, 2, figsize=(12, 2 * (1.2 + 0.45 * max(4, len(effects)))), constrained_layout=True
    )
    ax.axvspan(
        res.minimum, res.maximum, color="0.9", label=f"range over the box ({res.minimum:.4g}..{res.maximum:.4g})"
    )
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

    _sobol_panel(sx, res, effects)
    _morris_panel(mx, res, unit)

    dom = res.dominant
    xs = [p[dom] for p, _ in res.samples]
    ys = [v for _, v in res.samples]
    bx.scatter(xs, ys, s=12, color="tab:purple", label=f"{res.n_corners} corners + {res.n_saltelli} Saltelli points")
    de = next(e for e in res.effects if e.name == dom)
    bx.plot([de.lo, de.nominal, de.hi], [de.y_lo, res.nominal_value, de.y_hi], "k-o", ms=4, label="one at a time")
    if res.paper is not None:
        bx.axhline(res.paper, color="tab:green", lw=1.5, ls="--", label=f"paper {res.paper:g}")
    bx.set_xlabel(f"{dom} (dominant one at a time)")
    bx.set_ylabel(res.symbol + unit)
    bx.set_title("samples of the box against the dominant parameter", fontsize=9)
    bx.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.suptitle(title, fontsize=10)
    return fig


def _no_indices(ax, res, what: str) -> None:
    why = res.global_note or f"no {what} (base N = 0)"
    ax.text(0.5, 0.5, why, ha="center", va="center", fontsize=8, wrap=True, transform=ax.transAxes)
    ax.set_axis_off()


def _sobol_panel(ax, res, effects) -> None:
    """S1 and ST of each parameter as bars with their confidence half-widths as error bars."""
    if any(e.st is None for e in effects):
        _no_indices(ax, res, "Sobol' indices")
        return
    pos = range(len(effects))
    ax.barh(
        [i + 0.2 for i in pos],
        [e.s1 for e in effects],
        height=0.4,
        xerr=[e.s1_conf for e in effects],
        color="tab:blue",
        ecolor="0.3",
        capsize=2,
        label="first order S1",
    )
    ax.barh(
        [i - 0.2 for i in pos],
        [e.st for e in effects],
        height=0.4,
        xerr=[e.st_conf for e in effects],
        color="tab:orange",
        ecolor="0.3",
        capsize=2,
        label="total ST",
    )
    ax.axvline(0, color="k", lw=0.8)
    ax.set_yticks(list(pos))
    ax.set_yticklabels([e.name for e in effects], fontsize=8)
    ax.set_xlabel("share of the variance over the box")
    ax.set_title(
        f"Sobol' indices, Saltelli base N = {res.n_base} ({res.n_saltelli} points), "
        f"{100 * res.conf_level:g} % intervals",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="lower right")


def _morris_panel(ax, res, unit: str) -> None:
    """Morris mu* (with its confidence half-width) against sigma, each point named."""
    if any(e.mu_star is None for e in res.effects):
        _no_indices(ax, res, "Morris indices")
        return
    # names alternately above and below their points: neighbours in mu* would overprint
    for i, e in enumerate(sorted(res.effects, key=lambda e: e.mu_star)):
        ax.errorbar(
            [e.mu_star], [e.sigma], xerr=[e.mu_star_conf], fmt="o", color="tab:green", ecolor="0.5", ms=5, capsize=2
        )
        ax.annotate(
            e.name, (e.mu_star, e.sigma), textcoords="offset points", xytext=(4, 4 if i % 2 else -10), fontsize=7
        )
    top = max(e.mu_star + e.mu_star_conf for e in res.effects)
    ax.plot([0, top], [0, top], color="0.7", lw=0.8, ls=":", label="sigma = mu*")
    # the sigmas' own scale (the diagonal, a guide, is cut): sigma is often a small part of mu*
    ax.set_xlim(0, 1.1 * top)
    ax.set_ylim(0, 1.3 * max(e.sigma for e in res.effects) or 1.0)
    ax.set_xlabel("mu*, mean |elementary effect| per full interval" + unit)
    ax.set_ylabel("sigma (per full interval)" + unit)
    ax.set_title(f"Morris screening, {res.n_base} trajectories ({res.n_morris} points)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")

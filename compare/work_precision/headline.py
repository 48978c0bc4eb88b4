"""The headline work-precision figure (the README's): per case, the Pareto front of each back end,
headline error against median wall time, with the presets marked, drawn from a finished study's
table (``work_precision.csv``); nothing is rerun.

    python -m compare.work_precision.headline [--results compare/results] [--out docs/img/work_precision_headline.png]

The fronts are the study's own (``fronts.fronts``, as in its ``pareto.csv``); the presets are
marked where the study's preset check (``presets.csv``) measured them, on the oscillator case
that defines them (the compiled presets' ``auto`` method is no point of the grid).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from .. import cases as cs
from .fronts import fronts
from .table import read_rows

ROOT = Path(__file__).resolve().parents[2]
#: where the committed full study and the README's figure live
RESULTS = ROOT / "compare" / "results"
FIGURE = ROOT / "docs" / "img" / "work_precision_headline.png"
#: one marker per preset, in the order of ``analog.backends.presets.STATED_ERRORS``
PRESET_MARKERS = {"fast": "v", "balanced": "s", "accurate": "^"}


@dataclass(frozen=True)
class Headline:
    """What the figure shows: ``fronts[case][backend]``, per case in the study's order, the back
    end's Pareto front as (median wall time s, headline error, configuration) by increasing time;
    ``presets[preset][backend]``, (median wall time s, headline error) of each preset as the
    study's preset check measured it on ``presets_case``, the case that defines the presets."""

    fronts: dict[str, dict[str, list[tuple[float, float, str]]]]
    presets: dict[str, dict[str, tuple[float, float]]]
    presets_case: str


def read_presets(path: Path) -> dict[str, dict[str, tuple[float, float]]]:
    """{preset: {backend: (median wall time s, headline error)}} from a study's ``presets.csv``."""
    with open(path) as fh:
        out: dict[str, dict[str, tuple[float, float]]] = {}
        for r in csv.DictReader(fh):
            out.setdefault(r["preset"], {})[r["backend"]] = (float(r["wall_s"]), float(r["err_headline"]))
    return out


def headline_data(rows: list[dict], presets: dict[str, dict[str, tuple[float, float]]]) -> Headline:
    """The fronts of each back end per case from the study's rows (``table.read_rows``), and the
    presets (``read_presets``), which the study checks on its oscillator case."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fr = fronts(rows, ("headline",))
    return Headline(
        {c: {b: f for b, f in fr[c]["headline"].items() if b != "all"} for c in cases if c in fr},
        presets,
        cs.oscillator().name,
    )


def case_title(name: str) -> str:
    """A panel's title: the case and what it is (``compare.cases``)."""
    known = {
        c.name: c.description for c in (cs.oscillator(), cs.coexistence_oscillation(), cs.coexistence_regulation())
    }
    if name == "inflow-sweep":
        qs = ", ".join(f"{q:g}" for q in cs.SWEEP_QIN)
        return f"inflow-sweep\ninitial model, Q_in = {qs} SLPM: time summed, worst error"
    return f"{name}\n{known[name]}" if name in known else name


def headline_figure(data: Headline):
    """The matplotlib Figure: one log-log panel per case, each back end's front as a staircase
    (the smallest error a time budget buys), the presets as markers in the back end's colour,
    one legend for all panels. Lines carry gid ``front:<backend>``, markers ``preset:<name>:<backend>``."""
    from analog.results.plots import backend_style, pyplot

    plt = pyplot()
    from matplotlib.ticker import NullFormatter

    cases = list(data.fronts)
    ncol = 2 if len(cases) > 1 else 1
    nrow = math.ceil(len(cases) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.4 * nrow + 0.9), squeeze=False, constrained_layout=True)
    for ax, case in zip(axes.flat, cases):
        for b, front in data.fronts[case].items():
            colour = backend_style(b).get("color", "k")
            ax.plot(
                [p[0] for p in front],
                [p[1] for p in front],
                drawstyle="steps-post",
                marker="o",
                ms=2.5,
                lw=1.4,
                color=colour,
                gid=f"front:{b}",
                label=f"{b}: Pareto front",
            )
        for name, points in data.presets.items() if case == data.presets_case else ():
            for b, (t, e) in points.items():
                ax.plot(
                    [t],
                    [e],
                    PRESET_MARKERS.get(name, "o"),
                    ms=7,
                    mec="k",
                    mew=0.8,
                    zorder=5,
                    color=backend_style(b).get("color", "k"),
                    gid=f"preset:{name}:{b}",
                )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(case_title(case), fontsize=8)
        ax.set_xlabel("median wall time per run [s]", fontsize=8.5)
        ax.set_ylabel("headline error (relative)", fontsize=8.5)
        ax.tick_params(labelsize=8)
        ax.xaxis.set_minor_formatter(NullFormatter())  # labelled minor ticks collide on a short decade
        ax.grid(True, which="major", alpha=0.3)
    for ax in list(axes.flat)[len(cases) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    for name, marker in PRESET_MARKERS.items():
        handles.append(plt.Line2D([], [], ls="", marker=marker, color="0.6", mec="k", ms=7))
        labels.append(f"preset {name}")
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8.5)
    return fig


def main(argv: list[str] | None = None) -> int:
    """``python -m compare.work_precision.headline``: write the figure (PNG) from a study folder."""
    from analog.results.files import write_atomic
    from analog.results.plots import to_png

    p = argparse.ArgumentParser(
        prog="python -m compare.work_precision.headline",
        description="the headline work-precision figure, from a finished study's table",
    )
    p.add_argument("--results", default=str(RESULTS), help="folder of a finished study (its work_precision.csv)")
    p.add_argument("--out", default=str(FIGURE), help="the PNG to write")
    args = p.parse_args(argv)
    table = Path(args.results) / "work_precision.csv"
    if not table.is_file():
        print(f"headline: no study table {table} (run python -m compare.work_precision first)", file=sys.stderr)
        return 2
    data = headline_data(read_rows(table), read_presets(Path(args.results) / "presets.csv"))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, to_png(headline_figure(data), dpi=100))
    print(
        f"wrote {out}: {len(data.fronts)} cases, fronts of "
        + ", ".join(f"{c} ({', '.join(data.fronts[c])})" for c in data.fronts)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

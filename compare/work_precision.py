"""Work-precision study: how much wall time buys how much accuracy, in ngspice and in scipy.

    python -m compare.work_precision [--quick] [--out compare/results]   (or: analog bench)

Every configuration of the grid (``grid``) is run on every case (``compare.cases``): one warm-up
run, then ``repeats`` (>= 5) timed runs in this one process; the median wall time is the cost.
The errors (``compare.errors``) against the case's reference (``compare.reference``) come from
the warm-up run (both back ends are deterministic: every repeat returns the same numbers). For
ngspice the cost is split into netlist text + PySpice load/run/fetch (``RunStats``) against
ngspice's own "Total analysis time".

Outputs in ``--out``: ``work_precision.csv`` (one row per case and configuration),
``work_precision.png`` (error against median wall time, log-log, one curve per back end /
method / TMAX, one panel per case and metric), ``pareto.csv`` (the front of each case and
metric), ``study.json`` (references, their convergence, presets, targets, scaling). The
``--quick`` form runs a subset in well under 3 minutes and checks that each front is monotone
and that the presets of ``analog.backends.presets`` still meet their stated error.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from analog.backends import registry
from analog.backends.simulate import run_here
from analog.backends.spice.netlist import valve_measures
from analog.circuit.single_valve import single_valve_circuit
from analog.results.files import to_json, write_atomic
from analog.model.params import ValveSystem
from analog.backends.result import Run, failed
from analog.backends.settings import CompiledSettings, ScipySettings, SpiceSettings

from . import cases as cs
from .errors import METRICS, errors, headline
from .reference import Reference, convergence, reference

DEFAULT_OUT = Path(__file__).resolve().parent / "results"
#: Timed repeats per point (after one warm-up run); the issue asks for at least 5.
REPEATS = 5

SPICE_RELTOLS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
SPICE_TMAX = (1e-1, 1e-2, 1e-3)
#: Regularisation scales of the signed square root studied (kPa); 1e-3 is the model's default,
#: the others change the model slightly and are judged against the default's reference.
SQRT_EPS = (1e-2, 1e-1)
SCIPY_RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
#: Radau and BDF are pure Python per step (~100-200 us a step): below this rtol one 10 s run
#: takes tens of seconds, and the study's time budget does not allow 6 of them per point.
IMPLICIT_PY_MIN_RTOL = 1e-7
#: Once a family's warm-up run exceeds this (s), its tighter tolerances are skipped (each only
#: costs more); the skip is recorded in the CSV as status "skipped".
SLOW_POINT_S = 6.0
#: Error bounds (worst of period and peaks, oscillator case) that name the presets.
PRESET_BOUNDS = {"fast": 1e-2, "balanced": 1e-3, "accurate": 1e-4}
#: A preset is the cheapest point whose error is at most its bound / PRESET_MARGIN: both back
#: ends are deterministic, the margin is for other versions of ngspice, scipy and libm.
PRESET_MARGIN = 1.25
#: atol = rtol * ATOL_RATIO (kPa and mm; both states are O(1..100) away from their zeros).
ATOL_RATIO = 1e-2


@dataclass(frozen=True)
class Config:
    """One point of the grid: a back end with its settings. ``family`` names the curve it
    belongs to (same method and structural options, tolerance varying); ``tol`` is the swept
    tolerance; ``sqrt_eps_kpa`` (when set) overrides the valve's regularisation scale."""

    backend: str
    family: str
    tol: float
    spice: SpiceSettings | None = None
    scipy: ScipySettings | None = None
    sqrt_eps_kpa: float | None = None
    compiled: CompiledSettings | None = None

    def settings(self):
        """The settings of this point's back end."""
        return {"spice": self.spice, "scipy": self.scipy, "compiled": self.compiled}[self.backend]

    def label(self) -> str:
        """Short unique name of the point."""
        return f"{self.family}@{self.tol:g}"


def spice_config(method: str, tmax: float, reltol: float, eps: float | None = None) -> Config:
    """An ngspice point: TSTEP = min(1 ms, TMAX) (the output grid and the unchecked first step)."""
    s = SpiceSettings(reltol=reltol, method=method, tmax_s=tmax, tstep_s=min(1e-3, tmax))
    fam = f"spice {method} tmax={tmax:g}" + (f" eps={eps:g}" if eps else "")
    return Config("spice", fam, reltol, spice=s, sqrt_eps_kpa=eps)


def scipy_config(method: str, rtol: float, jac: bool = True, max_step: float | None = None) -> Config:
    """A scipy point, atol = rtol * ATOL_RATIO."""
    s = ScipySettings(method=method, rtol=rtol, atol=rtol * ATOL_RATIO, use_jacobian=jac, max_step_s=max_step)
    fam = f"scipy {method}" + ("" if method in ("RK45", "DOP853") else (" jac" if jac else " fd-jac"))
    fam += f" max_step={max_step:g}" if max_step else ""
    return Config("scipy", fam, rtol, scipy=s)


def compiled_config(rtol: float, method: str = "dopri5") -> Config:
    """A point of the compiled back end (numba; Dormand-Prince 5(4) or Rodas4), atol = rtol * ATOL_RATIO."""
    return Config("compiled", f"compiled {method}", rtol,
                  compiled=CompiledSettings(rtol=rtol, atol=rtol * ATOL_RATIO, method=method))


def grid(quick: bool = False) -> list[Config]:
    """The configurations studied. Full: ngspice trap/gear x TMAX x RELTOL 1e-2..1e-8, plus the
    regularisation scale at TMAX = 10 ms; scipy RK45, DOP853, LSODA, Radau, BDF x rtol
    1e-3..1e-10, with and without the analytic Jacobian where the method uses one; compiled
    Dormand-Prince and Rodas4 x rtol 1e-3..1e-10.
    Quick: the TMAX = 10 ms ngspice curves and the RK45, DOP853, LSODA curves."""
    out: list[Config] = []
    if quick:
        for method in ("trap", "gear"):
            out += [spice_config(method, 1e-2, r) for r in SPICE_RELTOLS[2:]]
        out += [scipy_config("RK45", r) for r in SCIPY_RTOLS[:3]]
        out += [scipy_config("LSODA", r) for r in SCIPY_RTOLS[:5]]
        out += [compiled_config(r) for r in SCIPY_RTOLS[:5]]
        return out
    for method in ("trap", "gear"):
        for tmax in SPICE_TMAX:
            out += [spice_config(method, tmax, r) for r in SPICE_RELTOLS]
        for eps in SQRT_EPS:
            out += [spice_config(method, 1e-2, r, eps) for r in SPICE_RELTOLS]
    for method in ("RK45", "DOP853"):
        out += [scipy_config(method, r) for r in SCIPY_RTOLS]
    for jac in (True, False):
        out += [scipy_config("LSODA", r, jac) for r in SCIPY_RTOLS]
    for method in ("Radau", "BDF"):
        for jac in (True, False):
            out += [scipy_config(method, r, jac) for r in SCIPY_RTOLS if r >= IMPLICIT_PY_MIN_RTOL]
    out += [compiled_config(r) for r in SCIPY_RTOLS]
    out += [compiled_config(r, "rodas4") for r in SCIPY_RTOLS]
    return out


def run_once(cfg: Config, case: cs.Case) -> Run:
    """One run of a configuration on a case, through the back end itself (no retry ladder:
    the study measures each setting as it is)."""
    system = case.system
    if cfg.sqrt_eps_kpa is not None:
        system = ValveSystem(system.valve.with_overrides(sqrt_eps_kpa=cfg.sqrt_eps_kpa), system.q_in_slpm, system.c0)
    t0 = time.perf_counter()
    try:
        circuit = single_valve_circuit(system, case.start)
        measures = valve_measures(circuit, case.duration_s) if cfg.backend == "spice" else ()
        if cfg.backend == "spice":   # no retry ladder: the study measures each setting as it is
            from analog.backends.spice.backend import simulate_spice
            return simulate_spice(circuit, case.duration_s, cfg.spice, measures=measures)
        record = registry.backend(cfg.backend)
        return run_here(circuit, case.duration_s, record, cfg.settings() or record.default_settings(), None, True,
                        measures)
    except (ArithmeticError, ValueError, RuntimeError) as exc:  # one bad point must not end the study
        return failed(cfg.backend, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)


def _median(values: list[float]) -> float:
    real = [v for v in values if v is not None and not math.isnan(v)]
    return statistics.median(real) if real else float("nan")


def measure(cfg: Config, case: cs.Case, ref: Reference, repeats: int = REPEATS) -> dict:
    """One CSV row: errors of the warm-up run, median (and min, max) wall time of ``repeats``
    timed runs, and for ngspice the medians of its phases and of its own analysis time."""
    first = run_once(cfg, case)
    errs = errors(first, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s)
    row = {"case": case.name, "backend": cfg.backend, "family": cfg.family, "tol": cfg.tol,
           "label": cfg.label(), "status": first.status, "message": first.message[:200],
           "steps": first.stats.get("steps"), "rejected": first.stats.get("rejected"),
           "nfev": first.stats.get("nfev"), "settings": repr(cfg.settings())
           + (f" sqrt_eps_kpa={cfg.sqrt_eps_kpa:g}" if cfg.sqrt_eps_kpa else "")}
    walls, phases = [], {"analysis_s": [], "load_s": [], "run_s": [], "fetch_s": []}
    if first.ok:
        for _ in range(repeats):
            r = run_once(cfg, case)
            walls.append(r.wall_s)
            for k in phases:
                phases[k].append(r.stats.get(k, float("nan")))
    row.update({"repeats": len(walls), "wall_s": _median(walls),
                "wall_min_s": min(walls) if walls else float("nan"),
                "wall_max_s": max(walls) if walls else float("nan")})
    for k, v in phases.items():
        row[k] = _median(v) if cfg.backend == "spice" else float("nan")
    if cfg.backend == "spice" and first.ok:
        pyspice = row["load_s"] + row["run_s"] + row["fetch_s"]
        row["pyspice_over_analysis"] = pyspice / row["analysis_s"] if row["analysis_s"] > 0 else float("nan")
        row["wall_over_analysis"] = row["wall_s"] / row["analysis_s"] if row["analysis_s"] > 0 else float("nan")
    else:
        row["pyspice_over_analysis"] = row["wall_over_analysis"] = float("nan")
    for k in METRICS:
        row[f"err_{k}"] = errs[k] if first.ok else float("inf")
    row["err_headline"] = headline(errs, ref.features.mode) if first.ok else float("inf")
    return row


def skipped_row(cfg: Config, case: cs.Case) -> dict:
    """A CSV row for a point not run because a looser point of its family was already slow."""
    row = {c: float("nan") for c in COLUMNS}
    row.update({"case": case.name, "backend": cfg.backend, "family": cfg.family, "tol": cfg.tol,
                "label": cfg.label(), "status": "skipped", "repeats": 0,
                "message": f"skipped: a looser point of this family took > {SLOW_POINT_S:g} s",
                "steps": None, "rejected": None, "nfev": None, "settings": ""})
    return row


def combine_sweep(rows: list[dict], name: str) -> list[dict]:
    """Rows of the inflow-sweep sub-cases folded into one row per configuration: time is the
    sum of the sub-cases' median times, each error the worst over the sub-cases."""
    by_label: dict[str, list[dict]] = {}
    for r in rows:
        by_label.setdefault(r["label"], []).append(r)
    out = []
    for group in by_label.values():
        row = dict(group[0], case=name)
        row["wall_s"] = sum(g["wall_s"] for g in group)
        row["status"] = "ok" if all(g["status"] == "ok" for g in group) else "failed"
        for k in [*(f"err_{m}" for m in METRICS), "err_headline"]:
            vals = [g[k] for g in group if not math.isnan(g[k])]
            row[k] = max(vals) if vals else float("nan")
        for k in ("analysis_s", "load_s", "run_s", "fetch_s", "steps"):
            vals = [g[k] for g in group if g[k] is not None and not (isinstance(g[k], float) and math.isnan(g[k]))]
            row[k] = sum(vals) if vals else float("nan")
        out.append(row)
    return out


def pareto_front(points: list[tuple[float, float, str]]) -> list[tuple[float, float, str]]:
    """The non-dominated (time, error, label) points, by increasing time: each buys a strictly
    smaller error than every cheaper point. Non-finite points are left out."""
    finite = sorted((p for p in points if math.isfinite(p[0]) and math.isfinite(p[1])), key=lambda p: (p[0], p[1]))
    front, best = [], math.inf
    for p in finite:
        if p[1] < best:
            front.append(p)
            best = p[1]
    return front


def front_is_monotone(front: list[tuple[float, float, str]]) -> bool:
    """True when along the front more time never buys a worse (or equal) error."""
    return all(b[0] >= a[0] and b[1] < a[1] for a, b in zip(front, front[1:]))


def fronts(rows: list[dict], metrics: tuple[str, ...] = ("headline", *METRICS)) -> dict:
    """{case: {metric: {"all": front over every back end, "spice": ..., "scipy": ..., "compiled": ...}}}."""
    out: dict = {}
    for case in sorted({r["case"] for r in rows}):
        out[case] = {}
        for m in metrics:
            key = f"err_{m}"
            sel = [r for r in rows if r["case"] == case and not math.isnan(r[key])]
            if not sel:
                continue
            out[case][m] = {b: pareto_front([(r["wall_s"], r[key], r["label"]) for r in sel
                                             if b == "all" or r["backend"] == b])
                            for b in ("all", *registry.BUILTIN_NAMES)
                            if b == "all" or any(r["backend"] == b for r in sel)}
    return out


def cheapest(rows: list[dict], case: str, backend: str, max_error: float, metric: str = "headline") -> dict | None:
    """The cheapest row of a back end on a case whose error is at most ``max_error``."""
    ok = [r for r in rows if r["case"] == case and r["backend"] == backend and r[f"err_{metric}"] <= max_error]
    return min(ok, key=lambda r: r["wall_s"]) if ok else None


#: CSV columns, in order.
COLUMNS = ("case", "backend", "family", "tol", "label", "status", "repeats", "wall_s", "wall_min_s",
           "wall_max_s", "analysis_s", "load_s", "run_s", "fetch_s", "pyspice_over_analysis",
           "wall_over_analysis", "steps", "rejected", "nfev", "err_headline",
           *(f"err_{m}" for m in METRICS), "settings", "message")


def to_csv(rows: list[dict]) -> str:
    """The table as CSV text (floats in repr, missing as empty)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        cells = []
        for c in COLUMNS:
            v = r.get(c)
            cells.append("" if v is None or (isinstance(v, float) and math.isnan(v)) else
                         (repr(v) if isinstance(v, float) else v))
        w.writerow(cells)
    return buf.getvalue()


def plot(rows: list[dict], panels: list[tuple[str, str]]) -> bytes:
    """PNG: error against median wall time, log-log, one curve per family, one panel per
    (case, metric); ngspice curves solid, scipy dashed, the compiled back end dotted and black."""
    from analog.results.plots import pyplot, to_png
    plt = pyplot()

    n = len(panels)
    ncol = 2 if n > 1 else 1
    nrow = math.ceil(n / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(7.5 * ncol, 4.6 * nrow), squeeze=False, constrained_layout=True)
    families = sorted({r["family"] for r in rows})
    cmap_s, cmap_q = plt.get_cmap("winter"), plt.get_cmap("autumn")
    spice_f = [f for f in families if f.startswith("spice")]
    scipy_f = [f for f in families if f.startswith("scipy")]
    color = {f: cmap_s(i / max(1, len(spice_f) - 1)) for i, f in enumerate(spice_f)}
    color.update({f: cmap_q(i / max(1, len(scipy_f) - 1) * 0.85) for i, f in enumerate(scipy_f)})
    for ax, (case, metric) in zip(axes.flat, panels):
        key = f"err_{metric}"
        for fam in families:
            pts = sorted((r["tol"], r["wall_s"], r[key]) for r in rows
                         if r["case"] == case and r["family"] == fam and math.isfinite(r[key]) and r[key] > 0)
            if not pts:
                continue
            pts.sort(key=lambda p: -p[0])
            ax.loglog([p[1] for p in pts], [p[2] for p in pts], marker="o", ms=3, lw=1.1,
                      ls="-" if fam.startswith("spice") else ":" if fam.startswith("compiled") else "--",
                      color=color.get(fam, "k"), label=fam)
        front = pareto_front([(r["wall_s"], r[key], r["label"]) for r in rows
                              if r["case"] == case and math.isfinite(r[key]) and r[key] > 0])
        if front:
            ax.step([p[0] for p in front], [p[1] for p in front], where="post", color="k", lw=2.2,
                    alpha=0.35, label="Pareto front")
        ax.set_title(f"{case}: {metric} error")
        ax.set_xlabel("median wall time per run [s]")
        ax.set_ylabel("relative error")
        ax.grid(True, which="both", alpha=0.25)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=7)
    return to_png(fig, dpi=100)


def check_presets(case: cs.Case, ref: Reference, repeats: int) -> list[dict]:
    """Run each preset of ``analog.backends.presets`` on the oscillator case: its measured
    error and median time now, against the error it states."""
    from analog.backends.presets import presets
    out = []
    for name, p in presets().items():
        for backend, settings in p.settings.items():
            cfg = Config(backend, f"preset {name} {backend}", 0.0, **{backend: settings})
            row = measure(cfg, case, ref, repeats)
            row["preset"], row["stated_error"] = name, p.stated_error
            row["meets"] = row["err_headline"] <= p.stated_error
            out.append(row)
    return out


def scaling(durations: tuple[float, ...], repeats: int) -> list[dict]:
    """Median time of the balanced presets on the oscillator for each simulated duration, and
    time per simulated second (flat when cost grows linearly). The two back ends alternate run
    by run, so that a change of the machine's load hits both alike."""
    from analog.backends.presets import solver_preset
    p = solver_preset("balanced")
    cfgs = [Config("spice", "balanced spice", 0.0, spice=p.settings["spice"]), Config("scipy", "balanced scipy", 0.0,
                                                                          scipy=p.settings["scipy"])]
    out = []
    for d in durations:
        case = cs.oscillator(d)
        walls: dict[str, list[float]] = {c.backend: [] for c in cfgs}
        for c in cfgs:
            run_once(c, case)
        for _ in range(repeats):
            for c in cfgs:
                walls[c.backend].append(run_once(c, case).wall_s)
        for backend, w in walls.items():
            med = statistics.median(w)
            out.append({"backend": backend, "duration_s": d, "wall_s": med, "wall_per_sim_s": med / d})
    return out


def recheck_targets(out_dir: Path, repeats: int = REPEATS, pairs: int = 15) -> dict:
    """Re-measure only the timing targets from a finished study's table: the balanced ngspice
    preset against the fastest scipy point at its error (interleaved pairs), and the scaling
    with simulated time. Written to ``targets_recheck.json``; the grid is not rerun."""
    with open(out_dir / "work_precision.csv") as fh:
        rows = []
        for r in csv.DictReader(fh):
            for k, v in r.items():
                if k.startswith("err_") or k in ("wall_s", "tol"):
                    r[k] = float(v) if v not in ("", "inf") else (math.inf if v == "inf" else math.nan)
            rows.append(r)
    case = cs.oscillator()
    from analog.backends.presets import solver_preset
    p = solver_preset("balanced")
    bal = next(r for r in rows if r["case"] == case.name and r["settings"] == repr(p.settings["spice"]))
    fastest = cheapest(rows, case.name, "scipy", max(1e-3, bal["err_headline"]))
    cfg = next(c for c in grid() if c.label() == fastest["label"])
    h = head_to_head(Config("spice", "preset balanced spice", 0.0, spice=p.settings["spice"]), cfg, case, pairs)
    h.update(spice_error=bal["err_headline"], scipy_error=fastest["err_headline"])
    out = {"command": "python -m compare.work_precision --recheck-targets", "head_to_head": h,
           "scaling": scaling((10.0, 100.0, 1000.0), repeats)}
    write_atomic(out_dir / "targets_recheck.json", to_json(out) + "\n")
    return out


def study(quick: bool, out_dir: Path, repeats: int = REPEATS, log=print) -> dict:
    """Run the study, write its outputs and return the summary (also written as study.json)."""
    t_start = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    configs = grid(quick)
    case_list = [cs.oscillator()] if quick else [cs.oscillator(), cs.coexistence_oscillation(),
                                                  cs.coexistence_regulation()]
    sweep = [] if quick else cs.inflow_sweep(8.0)
    refs, conv, rows = {}, {}, []
    for case in [*case_list, *sweep]:
        t0 = time.perf_counter()
        refs[case.name] = reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)
        if not quick:   # the quick form leaves the reference's convergence to the test suite
            conv[case.name] = convergence(refs[case.name])
            log(f"reference {case.name}: {time.perf_counter() - t0:.1f} s, halving rtol moves features by "
                f"at most {max(v for v in conv[case.name].values() if not math.isnan(v)):.1e}")
    csv_name = "work_precision_quick.csv" if quick else "work_precision.csv"
    for case in case_list:
        slow_families: set[str] = set()
        for cfg in configs:
            if cfg.family in slow_families:
                rows.append(skipped_row(cfg, case))
                continue
            rows.append(measure(cfg, case, refs[case.name], repeats))
            r = rows[-1]
            if r["wall_s"] > SLOW_POINT_S:
                slow_families.add(cfg.family)
            log(f"{case.name:24s} {r['label']:42s} {r['wall_s']:.4f} s  err {r['err_headline']:.2e}")
        write_atomic(out_dir / csv_name, to_csv(rows))   # partial table after each case
    if sweep:
        sweep_rows = []
        sweep_cfgs = [c for c in configs if c.sqrt_eps_kpa is None and (
            c.backend == "spice" and c.spice.method == "trap" and c.spice.tmax_s == 1e-2
            or c.backend == "scipy" and c.scipy.method in ("RK45", "LSODA") and c.scipy.use_jacobian
            and c.scipy.rtol >= 1e-8 or c.backend == "compiled")]
        for case in sweep:
            for cfg in sweep_cfgs:
                sweep_rows.append(measure(cfg, case, refs[case.name], repeats))
        rows += combine_sweep(sweep_rows, "inflow-sweep")
        log(f"inflow sweep: {len(sweep_cfgs)} configurations x {len(sweep)} inflows")
    fr = fronts(rows)
    monotone = {f"{c}/{m}/{b}": front_is_monotone(f) for c, ms in fr.items() for m, bs in ms.items() for b,
                f in bs.items()}
    osc = case_list[0]
    presets = check_presets(osc, refs[osc.name], repeats)
    candidates = {}
    for name, bound in PRESET_BOUNDS.items():
        for backend in registry.BUILTIN_NAMES:
            best = cheapest([r for r in rows if "eps=" not in r["family"]], osc.name, backend, bound / PRESET_MARGIN)
            candidates[f"{name} {backend}"] = None if best is None else {
                k: best[k] for k in ("label", "settings", "wall_s", "err_headline", "err_period", "err_peaks")}
    summary = {
        "command": "python -m compare.work_precision" + (" --quick" if quick else ""),
        "repeats": repeats, "configs": len(configs),
        "reference": {n: {"method": r.method, "rtol": r.rtol, "features": r.features.as_dict(),
                          "convergence_halving_rtol": conv.get(n), "wall_s": r.wall_s} for n, r in refs.items()},
        "fronts": {c: {m: {b: [list(p) for p in f] for b, f in bs.items()} for m, bs in ms.items()} for c,
                   ms in fr.items()},
        "fronts_monotone": all(monotone.values()),
        "presets": [{k: p[k] for k in ("preset", "backend", "stated_error", "err_headline", "err_period",
                                          "err_peaks", "wall_s", "meets")} for p in presets],
        "presets_meet_stated_error": all(p["meets"] for p in presets),
        "targets": targets(rows, osc.name, presets),
        "head_to_head": head_to_head_balanced(rows, osc, configs),
        "preset_candidates": candidates,
    }
    smallest = min((r["err_headline"] for r in rows if r["err_headline"] > 0 and math.isfinite(r["err_headline"])),
                   default=float("nan"))
    summary["smallest_error"] = smallest
    summary["reference_floor"] = max((v for c in conv.values() for v in c.values() if not math.isnan(v)), default=None)
    summary["study_wall_s"] = time.perf_counter() - t_start
    write_atomic(out_dir / csv_name, to_csv(rows))
    write_atomic(out_dir / ("presets_quick.csv" if quick else "presets.csv"), to_csv_presets(presets))
    panels = [(c.name, m) for c in case_list for m in
              (("period", "peaks", "switching", "waveform") if refs[c.name].features.mode == "oscillation"
               else ("equilibrium", "waveform"))]
    if sweep:
        panels.append(("inflow-sweep", "headline"))
    write_atomic(out_dir / ("work_precision_quick.png" if quick else "work_precision.png"), plot(rows, panels))
    write_atomic(out_dir / ("pareto_quick.csv" if quick else "pareto.csv"), pareto_csv(fr))
    json_path = out_dir / ("study_quick.json" if quick else "study.json")
    write_atomic(json_path, to_json(summary) + "\n")
    if not quick:   # last, so that a long scaling run cannot cost the study's outputs
        summary["scaling"] = scaling((10.0, 100.0, 1000.0), repeats)
        summary["study_wall_s"] = time.perf_counter() - t_start
        write_atomic(json_path, to_json(summary) + "\n")
    return summary


def head_to_head(a: Config, b: Config, case: cs.Case, pairs: int = 9) -> dict:
    """Time ratio b / a measured in interleaved pairs (a, b, a, b, ...) after one warm-up of each,
    so that a change of the shared machine's load hits both alike: median of the per-pair ratios,
    and the medians of each side."""
    run_once(a, case)
    run_once(b, case)
    ta, tb = [], []
    for _ in range(pairs):
        ta.append(run_once(a, case).wall_s)
        tb.append(run_once(b, case).wall_s)
    return {"a": a.label(), "b": b.label(), "pairs": pairs, "a_wall_s": statistics.median(ta),
            "b_wall_s": statistics.median(tb), "ratio_b_over_a": statistics.median(y / x for x, y in zip(ta, tb))}


def head_to_head_balanced(rows: list[dict], case: cs.Case, configs: list[Config]) -> dict | None:
    """The balanced ngspice preset against the fastest scipy point of the grid that reaches
    the same error (or 1e-3, whichever is larger), timed in interleaved pairs."""
    from analog.backends.presets import solver_preset
    p = solver_preset("balanced")
    spice = Config("spice", "preset balanced spice", 0.0, spice=p.settings["spice"])
    bal = next((r for r in rows if r["case"] == case.name and r["backend"] == "spice"
                and r["settings"] == repr(p.settings["spice"])), None)
    bound = max(1e-3, bal["err_headline"]) if bal else 1e-3
    fastest = cheapest(rows, case.name, "scipy", bound)
    cfg = next((c for c in configs if fastest and c.label() == fastest["label"]), None)
    if cfg is None:
        return None
    out = head_to_head(spice, cfg, case)
    out["error_bound"] = bound
    out["scipy_error"] = fastest["err_headline"]
    out["spice_error"] = bal["err_headline"] if bal else None
    return out


def targets(rows: list[dict], case: str, presets: list[dict]) -> dict:
    """The issue's targets, measured: PySpice overhead, balanced preset against the fastest
    scipy configuration of the grid at the same error."""
    spice = [r for r in rows
             if r["backend"] == "spice" and r["status"] == "ok" and math.isfinite(r["pyspice_over_analysis"])]
    ratios = sorted(r["pyspice_over_analysis"] for r in spice)
    walls = sorted(r["wall_over_analysis"] for r in spice)
    # ngspice reports its analysis time in whole milliseconds: only runs of >= 50 ms say much
    long_runs = sorted(r["pyspice_over_analysis"] for r in spice if r["analysis_s"] >= 0.05)
    bal = next((p for p in presets if p["preset"] == "balanced" and p["backend"] == "spice"), None)
    out = {"pyspice_over_analysis_median": statistics.median(ratios) if ratios else None,
           "pyspice_over_analysis_max": ratios[-1] if ratios else None,
           "pyspice_over_analysis_max_runs_over_50ms": long_runs[-1] if long_runs else None,
           "pyspice_over_analysis_median_runs_over_50ms": statistics.median(long_runs) if long_runs else None,
           "pyspice_over_analysis_p90_runs_over_50ms":
               long_runs[int(0.9 * (len(long_runs) - 1))] if long_runs else None,
           "spice_runs_over_50ms": len(long_runs),
           "wall_over_analysis_median": statistics.median(walls) if walls else None}
    if bal is not None:
        target = 1e-3
        fastest = cheapest(rows, case, "scipy", max(target, bal["err_headline"]))
        out["balanced_spice_error"] = bal["err_headline"]
        out["balanced_spice_wall_s"] = bal["wall_s"]
        out["balanced_meets_1e-3"] = bal["err_headline"] <= target
        if fastest:
            out["fastest_scipy_at_that_error"] = fastest["label"]
            out["fastest_scipy_wall_s"] = fastest["wall_s"]
            out["fastest_scipy_error"] = fastest["err_headline"]
            out["speedup_balanced_vs_fastest_scipy"] = fastest["wall_s"] / bal["wall_s"]
    return out


def to_csv_presets(presets: list[dict]) -> str:
    """The preset check as CSV."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = ("preset", "backend", "stated_error", "err_headline", "err_period", "err_peaks", "err_switching",
            "err_waveform", "wall_s", "repeats", "meets")
    w.writerow(cols)
    for p in presets:
        w.writerow([repr(p[c]) if isinstance(p[c], float) else p[c] for c in cols])
    return buf.getvalue()


def pareto_csv(fr: dict) -> str:
    """The fronts as CSV: case, metric, back end set, rank, time, error, configuration."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("case", "metric", "backends", "rank", "wall_s", "error", "config"))
    for case, ms in fr.items():
        for m, bs in ms.items():
            for b, front in bs.items():
                for i, (t, e, label) in enumerate(front):
                    w.writerow((case, m, b, i, repr(t), repr(e), label))
    return buf.getvalue()


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The study's command-line options (shared by ``python -m`` and ``analog bench``)."""
    p.add_argument("--quick", action="store_true",
                   help="subset for CI (< 3 min): oscillator case, TMAX = 10 ms and RK45/DOP853/LSODA curves")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="folder for the CSV, PNG and JSON outputs")
    p.add_argument("--repeats", type=int, default=REPEATS, help="timed repeats per point after one warm-up (>= 5)")
    p.add_argument("--recheck-targets", action="store_true",
                   help="only re-time the targets (interleaved head-to-head, scaling) from the table in --out")


def run(args) -> int:
    """Run the study from parsed arguments; exit status 1 when a check fails."""
    if args.repeats < 5:
        print("analog bench: --repeats must be at least 5 (the median of fewer is not a timing)", file=sys.stderr)
        return 2
    if getattr(args, "recheck_targets", False):
        out = recheck_targets(Path(args.out), args.repeats)
        h = out["head_to_head"]
        print(f"interleaved pairs ({h['pairs']}): {h['b']} takes {h['ratio_b_over_a']:.2f}x the time of {h['a']}")
        for sc in out["scaling"]:
            print(f"  {sc['backend']:5s} {sc['duration_s']:6g} s simulated: median {sc['wall_s']:.3f} s, "
                  f"{1e3 * sc['wall_per_sim_s']:.2f} ms per simulated s")
        return 0
    summary = study(args.quick, Path(args.out), args.repeats)
    t = summary["targets"]
    print(f"fronts monotone: {summary['fronts_monotone']}; presets meet stated error: "
          f"{summary['presets_meet_stated_error']}")
    for p in summary["presets"]:
        print(f"  preset {p['preset']:9s} {p['backend']:5s} stated <= {p['stated_error']:.0e}  measured "
              f"{p['err_headline']:.2e}  median {p['wall_s']:.4f} s  {'ok' if p['meets'] else 'MISSES'}")
    print(f"PySpice load+run+fetch / ngspice analysis time: median {t['pyspice_over_analysis_median']:.3f}, "
          f"max {t['pyspice_over_analysis_max']:.3f}")
    if "speedup_balanced_vs_fastest_scipy" in t:
        print(f"balanced spice ({t['balanced_spice_error']:.2e}) vs fastest scipy at that error "
              f"({t['fastest_scipy_at_that_error']}): {t['speedup_balanced_vs_fastest_scipy']:.2f}x")
    h = summary.get("head_to_head")
    if h:
        print(f"interleaved pairs: {h['b']} ({h['scipy_error']:.2e}) takes {h['ratio_b_over_a']:.2f}x the time of "
              f"the balanced ngspice preset ({h['spice_error']:.2e})")
    print(f"study took {summary['study_wall_s']:.0f} s; outputs in {args.out}")
    return 0 if summary["fronts_monotone"] and summary["presets_meet_stated_error"] else 1


def main(argv: list[str] | None = None) -> int:
    """``python -m compare.work_precision``."""
    p = argparse.ArgumentParser(prog="python -m compare.work_precision", description=__doc__.splitlines()[0])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())

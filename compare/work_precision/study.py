"""The study itself: every configuration on every case, then the fronts, the preset check,
the targets and the summary, written into the output folder; and the re-timing of the targets
from a finished study's table."""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

from analog.backends.registry import BUILTIN_NAMES
from analog.results.files import to_json, write_atomic

from .. import cases as cs
from ..reference import convergence, reference
from .fronts import cheapest, front_is_monotone, fronts
from .grid import Config, grid
from .measure import REPEATS, SLOW_POINT_S, check_presets, combine_sweep, head_to_head, measure, scaling, skipped_row
from .plot import plot
from .table import pareto_csv, read_rows, to_csv, to_csv_presets


#: Error bounds (worst of period and peaks, oscillator case) that name the presets.
PRESET_BOUNDS = {"fast": 1e-2, "balanced": 1e-3, "accurate": 1e-4}
#: A preset is the cheapest point whose error is at most its bound / PRESET_MARGIN: both back
#: ends are deterministic, the margin is for other versions of ngspice, scipy and libm.
PRESET_MARGIN = 1.25


def _in_sweep(c) -> bool:
    """The configurations the inflow sweep measures: ngspice's trap at TMAX 10 ms, scipy's RK45
    and LSODA with the Jacobian down to rtol 1e-8, and every compiled one (no regularisation)."""
    return c.sqrt_eps_kpa is None and (
        c.backend == "spice"
        and c.spice.method == "trap"
        and c.spice.tmax_s == 1e-2
        or c.backend == "scipy"
        and c.scipy.method in ("RK45", "LSODA")
        and c.scipy.use_jacobian
        and c.scipy.rtol >= 1e-8
        or c.backend == "compiled"
    )


def _preset_candidates(rows: list[dict], case: str) -> dict:
    """Per preset and back end, the cheapest configuration of the grid (no regularisation) whose
    error on ``case`` is within the preset's bound over ``PRESET_MARGIN``; None where none is."""
    candidates = {}
    for name, bound in PRESET_BOUNDS.items():
        for backend in BUILTIN_NAMES:
            best = cheapest([r for r in rows if "eps=" not in r["family"]], case, backend, bound / PRESET_MARGIN)
            candidates[f"{name} {backend}"] = (
                None
                if best is None
                else {k: best[k] for k in ("label", "settings", "wall_s", "err_headline", "err_period", "err_peaks")}
            )
    return candidates


def study(quick: bool, out_dir: Path, repeats: int = REPEATS, log=print) -> dict:
    """Run the study, write its outputs and return the summary (also written as study.json)."""
    t_start = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    configs = grid(quick)
    case_list = (
        [cs.oscillator()] if quick else [cs.oscillator(), cs.coexistence_oscillation(), cs.coexistence_regulation()]
    )
    sweep = [] if quick else cs.inflow_sweep(8.0)
    refs, conv, rows = {}, {}, []
    for case in [*case_list, *sweep]:
        t0 = time.perf_counter()
        refs[case.name] = reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)
        if not quick:  # the quick form leaves the reference's convergence to the test suite
            conv[case.name] = convergence(refs[case.name])
            log(
                f"reference {case.name}: {time.perf_counter() - t0:.1f} s, halving rtol moves features by "
                f"at most {max(v for v in conv[case.name].values() if not math.isnan(v)):.1e}"
            )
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
        write_atomic(out_dir / csv_name, to_csv(rows))  # partial table after each case
    if sweep:
        sweep_rows = []
        sweep_cfgs = [c for c in configs if _in_sweep(c)]
        for case in sweep:
            for cfg in sweep_cfgs:
                sweep_rows.append(measure(cfg, case, refs[case.name], repeats))
        rows += combine_sweep(sweep_rows, "inflow-sweep")
        log(f"inflow sweep: {len(sweep_cfgs)} configurations x {len(sweep)} inflows")
    fr = fronts(rows)
    monotone = {
        f"{c}/{m}/{b}": front_is_monotone(f) for c, ms in fr.items() for m, bs in ms.items() for b, f in bs.items()
    }
    osc = case_list[0]
    presets = check_presets(osc, refs[osc.name], repeats)
    candidates = _preset_candidates(rows, osc.name)
    summary = {
        "command": "python -m compare.work_precision" + (" --quick" if quick else ""),
        "repeats": repeats,
        "configs": len(configs),
        "reference": {
            n: {
                "method": r.method,
                "rtol": r.rtol,
                "features": r.features.as_dict(),
                "convergence_halving_rtol": conv.get(n),
                "wall_s": r.wall_s,
            }
            for n, r in refs.items()
        },
        "fronts": {
            c: {m: {b: [list(p) for p in f] for b, f in bs.items()} for m, bs in ms.items()} for c, ms in fr.items()
        },
        "fronts_monotone": all(monotone.values()),
        "presets": [
            {
                k: p[k]
                for k in (
                    "preset",
                    "backend",
                    "stated_error",
                    "err_headline",
                    "err_period",
                    "err_peaks",
                    "wall_s",
                    "meets",
                )
            }
            for p in presets
        ],
        "presets_meet_stated_error": all(p["meets"] for p in presets),
        "targets": targets(rows, osc.name, presets),
        "head_to_head": head_to_head_balanced(rows, osc, configs),
        "preset_candidates": candidates,
    }
    smallest = min(
        (r["err_headline"] for r in rows if r["err_headline"] > 0 and math.isfinite(r["err_headline"])),
        default=float("nan"),
    )
    summary["smallest_error"] = smallest
    summary["reference_floor"] = max((v for c in conv.values() for v in c.values() if not math.isnan(v)), default=None)
    summary["study_wall_s"] = time.perf_counter() - t_start
    write_atomic(out_dir / csv_name, to_csv(rows))
    write_atomic(out_dir / ("presets_quick.csv" if quick else "presets.csv"), to_csv_presets(presets))
    panels = [
        (c.name, m)
        for c in case_list
        for m in (
            ("period", "peaks", "switching", "waveform")
            if refs[c.name].features.mode == "oscillation"
            else ("equilibrium", "waveform")
        )
    ]
    if sweep:
        panels.append(("inflow-sweep", "headline"))
    write_atomic(out_dir / ("work_precision_quick.png" if quick else "work_precision.png"), plot(rows, panels))
    write_atomic(out_dir / ("pareto_quick.csv" if quick else "pareto.csv"), pareto_csv(fr))
    json_path = out_dir / ("study_quick.json" if quick else "study.json")
    write_atomic(json_path, to_json(summary) + "\n")
    if not quick:  # last, so that a long scaling run cannot cost the study's outputs
        summary["scaling"] = scaling((10.0, 100.0, 1000.0), repeats)
        summary["study_wall_s"] = time.perf_counter() - t_start
        write_atomic(json_path, to_json(summary) + "\n")
    return summary


def recheck_targets(out_dir: Path, repeats: int = REPEATS, pairs: int = 15) -> dict:
    """Re-measure only the timing targets from a finished study's table: the balanced ngspice
    preset against the fastest scipy point at its error (interleaved pairs), and the scaling
    with simulated time. Written to ``targets_recheck.json``; the grid is not rerun."""
    rows = read_rows(out_dir / "work_precision.csv")
    case = cs.oscillator()
    from analog.backends.presets import solver_preset

    p = solver_preset("balanced")
    bal = next(r for r in rows if r["case"] == case.name and r["settings"] == repr(p.settings["spice"]))
    fastest = cheapest(rows, case.name, "scipy", max(1e-3, bal["err_headline"]))
    assert fastest is not None  # a finished study has a scipy point within the bound
    cfg = next(c for c in grid() if c.label() == fastest["label"])
    h = head_to_head(Config("spice", "preset balanced spice", 0.0, spice=p.settings["spice"]), cfg, case, pairs)
    h.update(spice_error=bal["err_headline"], scipy_error=fastest["err_headline"])
    out = {
        "command": "python -m compare.work_precision --recheck-targets",
        "head_to_head": h,
        "scaling": scaling((10.0, 100.0, 1000.0), repeats),
    }
    write_atomic(out_dir / "targets_recheck.json", to_json(out) + "\n")
    return out


def head_to_head_balanced(rows: list[dict], case: cs.Case, configs: list[Config]) -> dict | None:
    """The balanced ngspice preset against the fastest scipy point of the grid that reaches
    the same error (or 1e-3, whichever is larger), timed in interleaved pairs."""
    from analog.backends.presets import solver_preset

    p = solver_preset("balanced")
    spice = Config("spice", "preset balanced spice", 0.0, spice=p.settings["spice"])
    bal = next(
        (
            r
            for r in rows
            if r["case"] == case.name and r["backend"] == "spice" and r["settings"] == repr(p.settings["spice"])
        ),
        None,
    )
    bound = max(1e-3, bal["err_headline"]) if bal else 1e-3
    fastest = cheapest(rows, case.name, "scipy", bound)
    cfg = next((c for c in configs if fastest and c.label() == fastest["label"]), None)
    if cfg is None:
        return None
    assert fastest is not None  # cfg was found from it
    out = head_to_head(spice, cfg, case)
    out["error_bound"] = bound
    out["scipy_error"] = fastest["err_headline"]
    out["spice_error"] = bal["err_headline"] if bal else None
    return out


def targets(rows: list[dict], case: str, presets: list[dict]) -> dict:
    """The study's targets, measured: PySpice overhead, balanced preset against the fastest
    scipy configuration of the grid at the same error."""
    spice = [
        r for r in rows if r["backend"] == "spice" and r["status"] == "ok" and math.isfinite(r["pyspice_over_analysis"])
    ]
    ratios = sorted(r["pyspice_over_analysis"] for r in spice)
    walls = sorted(r["wall_over_analysis"] for r in spice)
    # ngspice reports its analysis time in whole milliseconds: only runs of >= 50 ms say much
    long_runs = sorted(r["pyspice_over_analysis"] for r in spice if r["analysis_s"] >= 0.05)
    bal = next((p for p in presets if p["preset"] == "balanced" and p["backend"] == "spice"), None)
    out = {
        "pyspice_over_analysis_median": statistics.median(ratios) if ratios else None,
        "pyspice_over_analysis_max": ratios[-1] if ratios else None,
        "pyspice_over_analysis_max_runs_over_50ms": long_runs[-1] if long_runs else None,
        "pyspice_over_analysis_median_runs_over_50ms": statistics.median(long_runs) if long_runs else None,
        "pyspice_over_analysis_p90_runs_over_50ms": long_runs[int(0.9 * (len(long_runs) - 1))] if long_runs else None,
        "spice_runs_over_50ms": len(long_runs),
        "wall_over_analysis_median": statistics.median(walls) if walls else None,
    }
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

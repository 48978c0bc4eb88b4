"""The one writer of run files, and the one JSON-safe conversion (``write_atomic``, the atomic
writer every file goes through, lives in ``analog.backends.atomic`` and is re-exported here).

A run folder (``--out DIR``) is either complete and consistent or absent: the files are
written into a hidden temporary folder beside it, which then replaces the folder in one
rename, so an interrupted run never leaves a half-written file, and a rerun never keeps a
stale file of another run (an old ``netlist.cir`` beside new scipy-only results). A folder
that holds anything but run files is refused before anything is simulated
(``check_out_folder``), so no user file is ever replaced.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from analog.backends.atomic import write_atomic
from analog.backends.result import Run
from analog.model.params import ParameterError

__all__ = [
    "RUN_FILES",
    "SWEEP_FILES",
    "check_out_folder",
    "check_writable",
    "check_writable_file",
    "json_safe",
    "netlist_file",
    "to_json",
    "trace_timeseries_csv",
    "valve_timeseries_csv",
    "write_atomic",
    "write_run",
    "write_run_files",
    "wrote_line",
]

#: the files a run folder may hold (anything else makes ``check_out_folder`` refuse it)
RUN_FILES = ("timeseries.csv", "summary.json", "plot.png", "netlist.cir")
#: the files a sweep folder may hold (``studies.sweep``: the description, the table, the figure)
SWEEP_FILES = ("sweep.json", "points.csv", "modes.png")


def json_safe(value: Any) -> Any:
    """``value`` as what ``json.dumps(allow_nan=False)`` accepts, recursively through dicts,
    lists and tuples: the one JSON conversion of the package (every ``--json`` print and every
    written ``.json`` file goes through it).

    The rule: NaN, +inf and -inf all become ``null`` (JSON has none of them; a reader takes
    ``null`` as "no finite value", and where an infinity's meaning matters the record says it in
    words of its own, as the stability report's ``b_min`` does); numpy scalars and arrays become
    Python numbers and lists, tuples lists, a complex number ``[real, imag]``, dict keys strings.
    Anything else is passed through (``json.dumps`` then refuses it by its type)."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, (np.floating, np.integer, np.bool_, np.complexfloating)):
        value = value.item()
    if isinstance(value, complex):
        return [json_safe(value.real), json_safe(value.imag)]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def to_json(value: Any, indent: int = 2) -> str:
    """Indented JSON of ``json_safe(value)`` (never NaN, which is not JSON)."""
    return json.dumps(json_safe(value), indent=indent, allow_nan=False)


def check_writable(path: str | Path) -> Path:
    """A folder path that can be created or written into: not a file, and the nearest existing
    folder on the way accepts a new entry (a real probe: permission bits say nothing to root or
    on a read-only mount). ParameterError naming the path otherwise."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"out: {out} exists and is not a folder")
    probe_in = out if out.is_dir() else out.resolve().parent
    while not probe_in.exists():
        probe_in = probe_in.parent
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".probe.", dir=probe_in))
    except OSError as exc:
        raise ParameterError(f"out: cannot write into {out} ({exc.strerror or exc})") from None
    return out


def check_writable_file(path: str | Path) -> Path:
    """A file path that can be (re)written: not a folder, in an existing folder that accepts a
    new entry (probed). ParameterError naming the path otherwise; called before the work that
    fills it, so nothing computed is lost behind a bad destination."""
    out = Path(path)
    if out.is_dir():
        raise ParameterError(f"out: {out} is a folder; give a file name")
    if not out.resolve().parent.is_dir():
        raise ParameterError(f"out: the folder of {out} does not exist")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".probe.", dir=out.resolve().parent))
    except OSError as exc:
        raise ParameterError(f"out: cannot write {out} ({exc.strerror or exc})") from None
    return out


def check_out_folder(
    path: str | Path, own: Sequence[str] = RUN_FILES, kind: str = "run", written_in_place: bool = False
) -> Path:
    """An output folder that a command may (re)write: new, or holding only the files of its
    own ``kind`` (``own``: ``RUN_FILES`` for ``simulate``, ``SWEEP_FILES`` for ``sweep``; the
    temporary files ``write_atomic`` leaves when killed aside), with a writable parent. ParameterError
    naming the path otherwise; called before simulating, so a finished run is never lost behind
    an unwritable destination and no user file (notes, another command's results) is replaced
    or mixed in. The one rule of every ``--out DIR``. ``written_in_place``: the folder is
    written into (a sweep's table grows in it) rather than replaced whole from beside it."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"out: {out} exists and is not a folder")
    if out.is_dir():
        other = sorted(
            p.name for p in out.iterdir() if p.name not in own and not any(p.name.startswith(f".{n}.tmp") for n in own)
        )
        if other:
            raise ParameterError(
                f"out: {out} holds other files ({', '.join(other[:3])}"
                f"{', ...' if len(other) > 3 else ''}); give a new folder or one with only {kind} files"
            )
    # a run's temporary folder is made beside it; a sweep writes into it
    check_writable(out if written_in_place else out.resolve().parent)
    return out


def write_run_files(out_dir: str | Path, files: Mapping[str, str | bytes]) -> list[Path]:
    """Write ``files`` (name -> text or bytes) as the folder ``out_dir``, replacing a previous
    run's folder there as a whole (see the module docstring); returns the paths written."""
    out = check_out_folder(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    old = None
    try:
        for name, data in files.items():
            write_atomic(tmp / name, data)
        os.chmod(tmp, 0o755)
        if out.exists():
            old = out.with_name(f".{out.name}.old{os.getpid()}")
            os.rename(out, old)
        os.rename(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
        if old is not None:
            if out.exists():
                shutil.rmtree(old, ignore_errors=True)
            else:  # the rename into place failed: put the previous run back
                os.rename(old, out)
    return [out / name for name in files]


def valve_timeseries_csv(results: Sequence[Run]) -> str:
    """Tidy CSV of single-valve runs: one row per back end and time point (each back end keeps
    its own time points), columns ``backend, t_s, dp_kpa, x_mm, q_out_slpm``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["backend", "t_s", "dp_kpa", "x_mm", "q_out_slpm"])
    for r in results:
        if not r.ok:
            continue
        for row in zip(r.t_s, r.dp_kpa, r.x_mm, r.q_out_slpm):
            w.writerow([r.backend, *(repr(float(v)) for v in row)])
    return buf.getvalue()


def trace_timeseries_csv(results: Sequence[Run], names: Sequence[str], units: Sequence[str] | None = None) -> str:
    """Tidy CSV of circuit runs: one row per back end and time point, one column per trace,
    headed ``name [unit]`` when ``units`` are given."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    heads = list(names) if units is None else [f"{n} [{u}]" for n, u in zip(names, units)]
    w.writerow(["backend", "t_s", *heads])
    for r in results:
        if not r.ok:
            continue
        cols = [r.traces[n] for n in names]
        for i, t in enumerate(r.t_s):
            w.writerow([r.backend, repr(float(t)), *(repr(float(c[i])) for c in cols)])
    return buf.getvalue()


def netlist_file(results: Sequence[Run]) -> dict[str, str]:
    """``{"netlist.cir": text}`` of the (first) SPICE run among ``results``, else empty."""
    for r in results:
        if r.netlist:
            return {"netlist.cir": r.netlist}
    return {}


def write_run(out_dir: Path, results: Sequence[Run], summaries: list[dict], title: str, x_open_mm: float) -> list[Path]:
    """The single valve's run folder: timeseries.csv and plot.png (when a back end produced a
    time series), summary.json (always: it says why a run failed; ``{"runs": [one per back
    end]}``, the shape of ``--json`` and of a scene's summary), netlist.cir (when ngspice ran);
    returns the paths written."""
    from analog.results.plots import plot_run

    files: dict[str, str | bytes] = {}
    if any(r.ok for r in results):  # a folder of failed runs holds no empty table or figure
        files["timeseries.csv"] = valve_timeseries_csv(results)
    files["summary.json"] = to_json({"runs": summaries}) + "\n"
    if any(r.ok for r in results):
        files["plot.png"] = plot_run(results, title, x_open_mm)
    return write_run_files(out_dir, {**files, **netlist_file(results)})


def wrote_line(paths: Sequence[Path]) -> str:
    """``wrote DIR/a, b, c``: the files a command wrote, as ``write_run_files`` returned them."""
    if not paths:
        return "wrote nothing"
    return f"wrote {paths[0]}" + "".join(f", {p.name}" for p in paths[1:])

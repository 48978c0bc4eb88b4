"""Files a run leaves in ``--out DIR``, each written to a temporary name and then renamed, so an
interrupted run never leaves a half-written file."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Sequence

from analog.backends.result import Run


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(tmp, mode) as fh:
        fh.write(data)
    os.replace(tmp, path)


def timeseries_csv(results: Sequence[Run]) -> str:
    """Tidy CSV: one row per back end and time point (each back end keeps its own time points)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["backend", "t_s", "dp_kpa", "x_mm", "q_out_slpm"])
    for r in results:
        for row in zip(r.t_s, r.dp_kpa, r.x_mm, r.q_out_slpm):
            w.writerow([r.backend, *(repr(float(v)) for v in row)])
    return buf.getvalue()


def write_run(out_dir: Path, results: Sequence[Run], summaries: list[dict], title: str,
              x_open_mm: float) -> list[Path]:
    """Write timeseries.csv, summary.json, plot.png and (for SPICE) netlist.cir into out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "timeseries.csv", out / "summary.json", out / "plot.png"]
    write_atomic(written[0], timeseries_csv(results))
    write_atomic(written[1], json.dumps(summaries, indent=2) + "\n")
    from analog.results.plots import plot_run
    write_atomic(written[2], plot_run(results, title, x_open_mm))
    for r in results:
        if r.netlist:
            written.append(out / "netlist.cir")
            write_atomic(written[-1], r.netlist)
    return written

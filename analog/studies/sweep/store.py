"""The resumable store of a sweep: ``sweep.json`` (the case and the grid, written once,
atomically) and ``points.csv`` (one line appended and flushed per finished point; a line cut
short by a kill is dropped on reopening, the table rewritten atomically first). A different
sweep into the same folder is refused rather than mixed in; a restart discards the table and
the figure drawn from it (``modes.png``)."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from analog.model.params import ParameterError
from analog.results.files import write_atomic
from analog.studies.sweep.cases import METRIC_COLUMNS

STATUS_COLUMNS = ("status", "message")
TABLE_NAME = "points.csv"
META_NAME = "sweep.json"
#: the mode map the CLI's ``--plot`` draws from the table: removed with it on a restart
FIGURE_NAME = "modes.png"


def table_columns(grid: Mapping[str, Sequence[float]]) -> list[str]:
    """Columns of the tidy table: index, the axes, status, message, metrics, pid."""
    return ["index", *grid, *STATUS_COLUMNS, *METRIC_COLUMNS, "pid"]


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return " | ".join(str(value).splitlines())


def csv_line(columns: list[str], row: Mapping[str, Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_format(row.get(c)) for c in columns])
    return buf.getvalue()


_NUMERIC = {"index", "n_cycles", "steps", "pid"}


def _parse_row(columns: list[str], cells: list[str]) -> dict:
    row: dict[str, Any] = {}
    for c, text in zip(columns, cells):
        if c in ("status", "message", "mode"):
            row[c] = text
        elif text == "":
            row[c] = None
        elif c in _NUMERIC:
            row[c] = int(text)
        else:
            row[c] = float(text)
    return row


def read_table(path: Path) -> tuple[list[str], list[dict]]:
    """Columns and rows of a sweep table; a last line cut short (no newline, wrong number of
    cells, unparsable) is dropped, as is any other malformed line."""
    text = Path(path).read_text()
    if not text:
        return [], []
    complete = text if text.endswith("\n") else text[: text.rfind("\n") + 1]
    lines = list(csv.reader(io.StringIO(complete)))
    if not lines:
        return [], []
    columns, rows = lines[0], []
    for cells in lines[1:]:
        if len(cells) != len(columns):
            continue
        try:
            rows.append(_parse_row(columns, cells))
        except ValueError:
            continue
    return columns, rows


def _differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    """The keys in which two sweep descriptions differ, a nested one as ``case.duration_s``: the
    settings a user changed, not the section that holds them."""
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k), new.get(k)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{k}.")
        else:
            out.append(f"{prefix}{k}")
    return out


def prepare_out(out: Path, meta: dict, columns: list[str], restart: bool) -> dict[int, dict]:
    """Create or reopen ``out``; return the rows already done (by index)."""
    out.mkdir(parents=True, exist_ok=True)
    meta_path, table_path = out / META_NAME, out / TABLE_NAME
    meta_text = json.dumps(meta, indent=2, sort_keys=True) + "\n"
    if restart or not meta_path.exists():
        write_atomic(meta_path, meta_text)
        write_atomic(table_path, ",".join(columns) + "\n")
        (out / FIGURE_NAME).unlink(missing_ok=True)  # drawn from the table just discarded
        return {}
    try:
        old = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ParameterError(
            f"out: {meta_path} is not a sweep description ({exc}); choose another folder or restart the sweep"
        ) from None
    new = json.loads(meta_text)
    if old != new:
        raise ParameterError(
            f"out: {out} holds a different sweep (differs in {', '.join(_differences(old, new))}); "
            "choose another folder or restart the sweep (--restart)"
        )
    done: dict[int, dict] = {}
    if table_path.exists():
        old_columns, rows = read_table(table_path)
        if old_columns == columns:
            for r in rows:
                done[r["index"]] = r
    # Rewrite the table without any cut-short line, so appending continues on a clean line.
    write_atomic(table_path, "".join([",".join(columns) + "\n", *(csv_line(columns, done[i]) for i in sorted(done))]))
    return done

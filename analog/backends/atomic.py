"""The one atomic file writer: a file is either its old self or wholly new, never half-written.

It sits in the back ends' layer because the lowest user is the compiled back end's code cache
(a second process may read a generated module while the first writes it); run folders, sweep
tables, figures and the netlist library take it from ``analog.results.files``.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` (text or bytes) to ``path`` via a temporary file in the same folder and a
    rename. The temporary name is ``.<name>.tmp<pid>-<random>``: unique per process and thread
    (two writers of one path never share a temporary file), and of the form that
    ``results.files.check_out_folder`` recognises as a killed writer's leftover. The file gets
    the permissions of a plain ``open`` (0666 less the umask)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}-{secrets.token_hex(4)}")
    raw = data.encode() if isinstance(data, str) else data
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()

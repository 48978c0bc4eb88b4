"""Where the compiled back end keeps its code: one rule, in a module that imports nothing heavy, so
that set-up's precompile check (``analog.cli.precompile``) reads it without numpy or numba."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """Where generated modules, numba's machine code and the run entries live:
    ``$SOFTVALVE_CACHE_DIR``, else ``$XDG_CACHE_HOME/softvalve-analog/compiled``, else
    ``~/.cache/softvalve-analog/compiled``."""
    if os.environ.get("SOFTVALVE_CACHE_DIR"):
        return Path(os.environ["SOFTVALVE_CACHE_DIR"])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "softvalve-analog" / "compiled"

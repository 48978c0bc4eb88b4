"""softvalve-analog: soft hysteretic pneumatic valves as an ngspice analogue, cross-checked
against a scipy reference ODE (van Laake, Comoretto, Overvelde, J. Fluids Struct. 2024).

Importing the package is cheap: PySpice, matplotlib and sympy load only when used, and
``__version__`` is read from the installed metadata on first use (``importlib.metadata`` alone
costs 60-90 ms to import, two hundred times the rest of ``import analog``).
"""

from __future__ import annotations


def __getattr__(name: str) -> str:
    """``analog.__version__``: pyproject.toml's version as installed (the one place it is written)."""
    if name != "__version__":
        raise AttributeError(f"module 'analog' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version
    try:
        value = version("softvalve-analog")
    except PackageNotFoundError:   # a source tree on sys.path that was never installed
        value = "0+unknown"
    globals()["__version__"] = value   # looked up once
    return value

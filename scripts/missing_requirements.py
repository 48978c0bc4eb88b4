"""Exit 1 when this checkout's package or any requirement named in pyproject.toml (run-time and
the extras named as arguments, ``test`` when none) is not installed for this Python; print what
is missing. Used by setup.sh so that a dependency added to pyproject.toml is installed on
machines that already have the rest."""

import importlib.metadata as md
import pathlib
import re
import sys
import tomllib

root = pathlib.Path(__file__).resolve().parent.parent
project = tomllib.loads((root / "pyproject.toml").read_text())["project"]
extras = sys.argv[1:] or ["test"]
wanted = project["dependencies"] + [r for e in extras for r in project["optional-dependencies"][e]]
try:  # version specifiers too, where packaging is there (pip and setuptools bring it)
    from packaging.requirements import Requirement
except ImportError:
    Requirement = None
missing = []
for req in wanted:
    if Requirement is not None:
        r = Requirement(req)
        try:
            if not r.specifier.contains(md.version(r.name), prereleases=True):
                missing.append(f"{req} (have {md.version(r.name)})")
        except md.PackageNotFoundError:
            pass  # reported below
    name = re.match(r"[A-Za-z0-9_.\-]+", req).group(0)
    extras = re.search(r"\[([^\]]+)\]", req)
    names = [name] + ([] if not extras or name != "dask" else ["distributed"])
    for n in names:
        try:
            md.version(n)
        except md.PackageNotFoundError:
            missing.append(n)
try:
    import analog
    if pathlib.Path(analog.__file__).resolve().parent.parent != root:
        missing.append(f"softvalve-analog (installed from {analog.__file__}, not this checkout)")
except ImportError:
    missing.append("softvalve-analog")
if missing:
    print("missing: " + ", ".join(missing))
    sys.exit(1)

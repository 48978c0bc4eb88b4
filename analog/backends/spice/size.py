"""The size of an ngspice run, checked before it starts (light: no ngspice, no sympy)."""

from __future__ import annotations

from collections.abc import Sequence

from analog.backends.settings import SpiceSettings
from analog.model.params import ParameterError

#: Saved data above which an ngspice run is refused before it starts, bytes (ngspice keeps every
#: accepted step of every saved vector in memory until the run ends).
MAX_SPICE_BYTES = 4e9


def check_spice_size(circuit, duration_s: float, spice: SpiceSettings, saves: Sequence[str]) -> None:
    """ParameterError when ngspice would keep more than MAX_SPICE_BYTES: it takes at least
    duration / TMAX steps (TSTEP when there is no TMAX), each storing time and every saved vector
    (``circuit`` is the registry's check signature; the size does not depend on it)."""
    step = spice.tmax_s if spice.tmax_s is not None else spice.tstep_s
    points = duration_s / step
    size = points * (len(saves) + 1) * 8
    if size > MAX_SPICE_BYTES:
        raise ParameterError(
            f"duration: {duration_s:g} s at a largest step of {step:g} s is at least {points:.3g} "
            f"time points, about {size / 1e9:.3g} GB of saved vectors in ngspice (limit "
            f"{MAX_SPICE_BYTES / 1e9:g} GB); shorten the run or raise TMAX (--tmax, or tmax_s in a "
            "scene's [solver.spice])"
        )

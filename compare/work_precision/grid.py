"""The grid of the work-precision study: every configuration (a back end with its settings)
whose cost and error are measured, grouped into families (one curve each, tolerance varying)."""

from __future__ import annotations

from dataclasses import dataclass

from analog.backends.settings import CompiledSettings, ScipySettings, SpiceSettings


SPICE_RELTOLS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
SPICE_TMAX = (1e-1, 1e-2, 1e-3)
#: Regularisation scales of the signed square root studied (kPa); 1e-3 is the model's default,
#: the others change the model slightly and are judged against the default's reference.
SQRT_EPS = (1e-2, 1e-1)
SCIPY_RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
#: Radau and BDF are pure Python per step (~100-200 us a step): below this rtol one 10 s run
#: takes tens of seconds, and the study's time budget does not allow 6 of them per point.
IMPLICIT_PY_MIN_RTOL = 1e-7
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
    return Config(
        "compiled",
        f"compiled {method}",
        rtol,
        compiled=CompiledSettings(rtol=rtol, atol=rtol * ATOL_RATIO, method=method),
    )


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

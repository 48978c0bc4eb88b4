"""Solver settings of the three back ends (ngspice, scipy, compiled), frozen and validated where they enter."""

from __future__ import annotations

from dataclasses import dataclass

from analog.model.params import ParameterError, check_number

SPICE_METHODS = ("trap", "gear")
SCIPY_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
COMPILED_METHODS = ("auto", "dopri5", "rosenbrock23", "rodas4")


@dataclass(frozen=True)
class SpiceSettings:
    """ngspice transient settings.

    ``abstol`` is an absolute flow tolerance (SLPM, ngspice's A), ``vntol`` an absolute
    pressure/position tolerance (kPa or mm, ngspice's V), ``chgtol`` an absolute
    volume tolerance (SLPM*s, ngspice's C): they are chosen for these scales, not inherited
    from electronics (docs/model.md). ``tstep_s`` is the output grid and sets the first,
    unchecked step; ``tmax_s`` caps the internal step (None: ngspice's own cap, TSTEP).
    ``maxord`` is the gear order cap (ngspice raises it to 2 at most in practice).
    """

    reltol: float = 1e-6
    abstol: float = 1e-9
    vntol: float = 1e-9
    chgtol: float = 1e-14
    method: str = "gear"
    tstep_s: float = 1e-3
    tmax_s: float | None = 1e-3
    maxord: int = 2

    def __post_init__(self) -> None:
        for name in ("reltol", "abstol", "vntol", "chgtol", "tstep_s"):
            object.__setattr__(self, name, check_number(name, getattr(self, name), positive=True))
        if self.reltol >= 1:
            raise ParameterError(f"reltol: must be < 1, got {self.reltol}")
        if self.tmax_s is not None:
            object.__setattr__(self, "tmax_s", check_number("tmax_s", self.tmax_s, positive=True))
        if self.method not in SPICE_METHODS:
            raise ParameterError(f"method: ngspice knows {SPICE_METHODS}, got {self.method!r}")
        if self.maxord not in (1, 2, 3, 4, 5, 6):
            raise ParameterError(f"maxord: must be 1..6, got {self.maxord!r}")


def _check_ode_tolerances(settings) -> None:
    """Validate ``rtol`` (> 0, < 1), ``atol`` (> 0) and ``max_step_s`` (None or > 0) of a frozen
    ODE settings object in place: scipy's and the compiled back end's share the rule."""
    for name in ("rtol", "atol"):
        object.__setattr__(settings, name, check_number(name, getattr(settings, name), positive=True))
    if settings.rtol >= 1:
        raise ParameterError(f"rtol: must be < 1, got {settings.rtol}")
    if settings.max_step_s is not None:
        object.__setattr__(settings, "max_step_s", check_number("max_step_s", settings.max_step_s, positive=True))


def _check_max_steps(value) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ParameterError(f"max_steps: expected a whole number >= 1, got {value!r}")


@dataclass(frozen=True)
class ScipySettings:
    """scipy ``solve_ivp`` settings: method, tolerances, analytic Jacobian on/off.

    ``atol`` applies to both states (kPa and mm, of similar magnitude here).
    ``max_step_s`` caps the step (None: no cap). ``max_steps`` bounds the accepted steps of one
    run (each kept in memory): an absurd request (a 1e9 s run) ends as a failed run that says
    how far it got, after about a minute, instead of filling memory for hours.
    """

    method: str = "LSODA"
    rtol: float = 1e-8
    atol: float = 1e-10
    use_jacobian: bool = True
    max_step_s: float | None = None
    max_steps: int = 2_000_000

    def __post_init__(self) -> None:
        if self.method not in SCIPY_METHODS:
            raise ParameterError(f"method: scipy knows {SCIPY_METHODS}, got {self.method!r}")
        _check_ode_tolerances(self)
        _check_max_steps(self.max_steps)


@dataclass(frozen=True)
class CompiledSettings:
    """Settings of the compiled back end (numba).

    ``method``: ``dopri5`` (Dormand-Prince 5(4), explicit), ``rosenbrock23`` (Shampine and
    Reichelt's L-stable Rosenbrock 2(3) with the exact Jacobian), ``rodas4`` (Hairer and
    Wanner's L-stable Rodas4, order 4(3), exact Jacobian: fewer steps than dopri5 in the valve's
    mildly stiff closed phase, but each costs more, so dopri5 is the faster there; the choice
    for stiff circuits) or ``auto`` (dopri5 and rodas4 in one run, switching mid-run either way
    to the one predicted cheaper for the rest of it: tubes with small volumes make time
    constants of microseconds, a start beside a stable equilibrium holds dopri5's step by
    stability). ``rtol``/``atol`` as in ``solve_ivp`` (atol in kPa and mm); ``max_step_s`` caps
    the step (None: no cap); ``max_steps`` bounds the work of one run (accepted plus rejected
    steps), so an absurd request ends as a failed run instead of running for hours.
    """

    rtol: float = 1e-8
    atol: float = 1e-10
    max_step_s: float | None = None
    max_steps: int = 20_000_000
    method: str = "auto"

    def __post_init__(self) -> None:
        if self.method not in COMPILED_METHODS:
            raise ParameterError(f"method: the compiled back end knows {COMPILED_METHODS}, got {self.method!r}")
        _check_ode_tolerances(self)
        _check_max_steps(self.max_steps)

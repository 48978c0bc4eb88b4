"""Parameter sets of the valve model, as frozen dataclasses validated where they enter.

Units follow the paper (see ``analogue.py`` and docs/model.md): lengths in mm, pressures in kPa,
flows in SLPM, time in s, spring constants as printed in Tables 1 and 2 (``k_s`` in N/mm,
``k_r`` in N mm/rad), damping ``b`` in N s/mm, conductances in SLPM/sqrt(kPa).

The field names are also the parameter names of the ngspice subcircuits in ``netlists/valve.lib``
(see ``physics.SPICE_NAMES``), so one name means one thing in Python and in SPICE.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar


class ParameterError(ValueError):
    """A parameter value is missing, non-finite, out of range or of an unknown name."""


def check_gauge_kpa(name: str, value: float) -> float:
    """A gauge pressure (kPa), refused below a perfect vacuum (-P_ATM_KPA)."""
    v = check_number(name, value)
    if v < -P_ATM_KPA:
        raise ParameterError(
            f"{name}: {v:g} kPa gauge is below a perfect vacuum (-{P_ATM_KPA:g} kPa, the "
            f"atmosphere's own pressure); gauge pressures lie at or above it"
        )
    return v


def check_number(
    name: str,
    value: Any,
    *,
    positive: bool = False,
    nonneg: bool = False,
    lo: float | None = None,
    hi: float | None = None,
) -> float:
    """Return ``value`` as a float (bools and strings refused), or raise ParameterError naming
    the field and the rule: finite, optionally > 0, >= 0, >= lo, <= hi. The one number rule of
    every parameter where it enters."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name}: must be finite, got {value!r}")
    if positive and not v > 0:
        raise ParameterError(f"{name}: must be > 0, got {v!r}")
    if nonneg and v < 0:
        raise ParameterError(f"{name}: must be >= 0, got {v!r}")
    if lo is not None and v < lo:
        raise ParameterError(f"{name}: must be >= {lo}, got {v!r}")
    if hi is not None and v > hi:
        raise ParameterError(f"{name}: must be <= {hi}, got {v!r}")
    return v


#: Plausibility limits where values enter: far beyond any soft valve (the paper's inflows are
#: up to 40 SLPM, its pressures up to ~100 kPa, its dome moves by ~10 mm), so that an absurd
#: value is refused at once instead of making a solver grind on overflow.
MAX_FLOW_SLPM = 1e5
MAX_PRESSURE_KPA = 1e5
#: kPa: the standard atmosphere. Gauge pressures are relative to it, so none lies below
#: -P_ATM_KPA (a perfect vacuum); ``air`` takes the same number from here
P_ATM_KPA = 101.325
#: the stretching spring of Eq. 8 is a bar from the dome's rim to its apex, rest length
#: sqrt(b0^2 + h0^2); the dome's travel ends where that bar is twice as long (docs/model.md)
TRAVEL_STRETCH = 2.0
MAX_POSITION_MM = 1e4
#: the dome's dimensions (b0, h0) and positions (x_open, x_shift): a soft valve is centimetres
MAX_LENGTH_MM = 1e3


@dataclass(frozen=True)
class ValveParams:
    """One soft hysteretic valve: dome spring model, conductance and damping.

    The initial model (Sec. 3, Table 1) has one spring (``k_s_soft``/``k_r_soft`` are None).
    The modified model (Sec. 5.1, Eq. 36, Table 2) uses the stiff spring for x <= x_open and the
    soft spring, shifted by ``x_shift_mm``, for x > x_open. ``rho`` is the design factor of
    Eq. 37 (0 gives Eq. 13). ``sqrt_eps_kpa`` is the scale of the signed, regularised square
    root used for the orifice flow (see ``physics.signed_sqrt``).
    """

    b0_mm: float  # dome radius (width of the spring model), mm
    h0_mm: float  # dome height; rest position is x = -h0, mm
    k_s: float  # stretching spring, N/mm
    k_r: float  # rotational (bending) spring, N mm/rad
    x_open_mm: float  # position where the slit starts to open, mm
    psi_per_mm: float  # rate at which c_v approaches c_i, 1/mm
    c_i: float  # conductance scale, SLPM/sqrt(kPa)
    s_inf: float  # remaining conductance slope, SLPM/sqrt(kPa)/mm
    # b, "N s/mm" as printed; used so that A_v/b (dp - p_S) with dp in kPa is mm/s (docs/model.md)
    damping: float = 20.0
    rho: float = 0.0  # Eq. 37 minimum-opening factor, 0..1
    k_s_soft: float | None = None  # soft stretching spring for x > x_open (modified model), N/mm
    k_r_soft: float | None = None  # soft rotational spring for x > x_open, N mm/rad
    x_shift_mm: float = 0.0  # shift of the soft curve (modified model), mm
    sqrt_eps_kpa: float = 1e-3  # regularisation scale of the signed square root, kPa

    def __post_init__(self) -> None:
        for name in ("b0_mm", "h0_mm", "k_s", "k_r", "c_i", "damping", "sqrt_eps_kpa"):
            object.__setattr__(self, name, check_number(name, getattr(self, name), positive=True))
        object.__setattr__(self, "psi_per_mm", check_number("psi_per_mm", self.psi_per_mm, positive=True))
        object.__setattr__(self, "s_inf", check_number("s_inf", self.s_inf, nonneg=True))
        object.__setattr__(self, "rho", check_number("rho", self.rho, lo=0.0, hi=1.0))
        object.__setattr__(self, "x_open_mm", check_number("x_open_mm", self.x_open_mm))
        object.__setattr__(self, "x_shift_mm", check_number("x_shift_mm", self.x_shift_mm))
        if (self.k_s_soft is None) != (self.k_r_soft is None):
            raise ParameterError("k_s_soft and k_r_soft: give both (modified model) or neither")
        if self.k_s_soft is not None:
            object.__setattr__(self, "k_s_soft", check_number("k_s_soft", self.k_s_soft, positive=True))
            object.__setattr__(self, "k_r_soft", check_number("k_r_soft", self.k_r_soft, positive=True))
        elif self.x_shift_mm != 0.0:
            raise ParameterError("x_shift_mm: only the modified model (k_s_soft/k_r_soft) has a shift")
        if not self.x_open_mm > -self.h0_mm:
            raise ParameterError(
                f"x_open_mm: must lie above the rest position -h0 = {-self.h0_mm} mm (set by h0_mm), "
                f"got {self.x_open_mm}"
            )
        for name in ("b0_mm", "h0_mm", "x_open_mm", "x_shift_mm"):
            if abs(getattr(self, name)) > MAX_LENGTH_MM:
                raise ParameterError(
                    f"{name}: {getattr(self, name):g} mm is beyond any soft valve (limit +-{MAX_LENGTH_MM:g} mm)"
                )
        if self.sqrt_eps_kpa > 1.0:
            raise ParameterError(f"sqrt_eps_kpa: must be <= 1 kPa to keep the orifice law, got {self.sqrt_eps_kpa}")

    #: field -> (the paper's symbol, unit, meaning): for ``analog params`` and the docs
    DESCRIPTIONS: ClassVar[dict[str, tuple[str, str, str]]] = {
        "b0_mm": ("b0", "mm", "dome radius (width of the spring model)"),
        "h0_mm": ("h0", "mm", "dome height; the rest position is x = -h0"),
        "k_s": ("k_s", "N/mm (as printed)", "stretching spring (Eq. 8)"),
        "k_r": ("k_r", "N mm/rad (as printed)", "rotational (bending) spring (Eq. 8)"),
        "x_open_mm": ("x_open", "mm", "position where the slit starts to open (Eq. 13)"),
        "psi_per_mm": ("psi", "1/mm", "rate at which c_v approaches c_i (Eq. 13)"),
        "c_i": ("c_i", "SLPM/sqrt(kPa)", "conductance scale (Eq. 13)"),
        "s_inf": ("s_inf", "SLPM/sqrt(kPa)/mm", "remaining conductance slope (Eq. 13)"),
        "damping": ("b", "N s/mm (as printed)", "dome damping (Eq. 15)"),
        "rho": ("rho", "-", "minimum-opening factor, 0..1 (Eq. 37)"),
        "k_s_soft": ("k_s,soft", "N/mm", "soft stretching spring for x > x_open (Eq. 36, Table 2)"),
        "k_r_soft": ("k_r,soft", "N mm/rad", "soft rotational spring for x > x_open (Eq. 36, Table 2)"),
        "x_shift_mm": ("x_shift", "mm", "shift of the soft curve (Eq. 36)"),
        "sqrt_eps_kpa": ("eps", "kPa", "scale of the signed, regularised square root of the orifice law"),
    }

    @property
    def piecewise(self) -> bool:
        """True for the modified model (Eq. 36): the spring switches curves at x_open."""
        return self.k_s_soft is not None

    @property
    def travel_mm(self) -> tuple[float, float]:
        """The dome's travel (mm): from its rest position -h0 to the apex position where the
        spring's bar (rim to apex, rest length sqrt(b0^2 + h0^2), Eq. 8) is stretched to
        ``TRAVEL_STRETCH`` times its length, x = sqrt(4 h0^2 + 3 b0^2), on the soft curve
        shifted by x_shift when it lies further (the modified model). Far beyond any position a
        run reaches (Table 1: 27.8 mm, where p_S is 909 kPa; Table 2: 31.5 mm, 502 kPa on the
        soft curve), it refuses slips of unit."""
        stretched = math.sqrt(TRAVEL_STRETCH**2 * (self.b0_mm**2 + self.h0_mm**2) - self.b0_mm**2)
        return (-self.h0_mm, stretched + max(0.0, self.x_shift_mm))

    def check_position(self, name: str, x_mm: float) -> float:
        """A dome position (mm) inside ``travel_mm``, else ParameterError naming the bound."""
        x = check_number(name, x_mm)
        low, high = self.travel_mm
        if not low <= x <= high:
            raise ParameterError(
                f"{name}: {x:g} mm is outside the dome's travel, from the rest position -h0 = "
                f"{low:g} mm to {high:.3g} mm (the spring's bar stretched to twice its length; "
                "docs/model.md)"
            )
        return x

    @property
    def area_mm2(self) -> float:
        """Projected valve area A_v = pi b0^2, mm^2 (Eq. 9)."""
        return math.pi * self.b0_mm**2

    def with_overrides(self, **overrides: Any) -> ValveParams:
        """Return a copy with the named fields replaced (validated again); unknown names raise."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ParameterError(f"unknown valve parameter(s) {unknown}; known: {sorted(known)}")
        return replace(self, **overrides)


#: Table 1 of the paper: the initial model.
INITIAL = ValveParams(b0_mm=12.0, h0_mm=9.2, k_s=2.9e7, k_r=3.6e8, x_open_mm=1.0, psi_per_mm=10.0, c_i=4.5, s_inf=0.7)

#: Table 2 of the paper: the modified model (stiff loading curve, soft shifted unloading curve).
MODIFIED = ValveParams(
    b0_mm=12.0,
    h0_mm=9.2,
    k_s=3.0e7,
    k_r=3.7e8,
    k_s_soft=1.6e7,
    k_r_soft=2.2e8,
    x_shift_mm=3.7,
    x_open_mm=-3.9,
    psi_per_mm=1.1,
    c_i=3.9,
    s_inf=0.3,
)

PRESETS: dict[str, ValveParams] = {"initial": INITIAL, "modified": MODIFIED}

#: Chamber capacitance of both tables, in SLPM*s/kPa ("1/60 SL/kPa" in the paper).
C0_DEFAULT = 0.06


def preset(name: str, **overrides: Any) -> ValveParams:
    """The named preset (``initial`` or ``modified``) with optional field overrides."""
    try:
        base = PRESETS[name]
    except KeyError:
        raise ParameterError(f"model: unknown preset {name!r}; known: {sorted(PRESETS)}") from None
    return base.with_overrides(**overrides) if overrides else base


@dataclass(frozen=True)
class ValveSystem:
    """The paper's single-valve circuit (Eqs. 14-15): a constant inflow into a chamber C0,
    through the valve, venting freely to the atmosphere."""

    valve: ValveParams
    q_in_slpm: float
    c0: float = C0_DEFAULT  # chamber capacitance, SLPM*s/kPa

    def __post_init__(self) -> None:
        if not isinstance(self.valve, ValveParams):
            raise ParameterError(f"valve: expected ValveParams, got {type(self.valve).__name__}")
        object.__setattr__(self, "q_in_slpm", check_number("q_in_slpm", self.q_in_slpm, nonneg=True))
        if self.q_in_slpm > MAX_FLOW_SLPM:
            raise ParameterError(
                f"q_in_slpm: {self.q_in_slpm:g} SLPM is beyond any soft valve (limit "
                f"{MAX_FLOW_SLPM:g} SLPM); the solvers would only grind on overflow"
            )
        object.__setattr__(self, "c0", check_number("c0", self.c0, positive=True))


@dataclass(frozen=True)
class InitialState:
    """Initial chamber pressure difference (kPa) and dome position (mm)."""

    dp_kpa: float
    x_mm: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "dp_kpa", check_gauge_kpa("dp0_kpa", self.dp_kpa))
        object.__setattr__(self, "x_mm", check_number("x0_mm", self.x_mm))
        if abs(self.dp_kpa) > MAX_PRESSURE_KPA:
            raise ParameterError(
                f"dp0_kpa: {self.dp_kpa:g} kPa is beyond any soft valve (limit +-{MAX_PRESSURE_KPA:g} kPa)"
            )
        if abs(self.x_mm) > MAX_POSITION_MM:
            raise ParameterError(f"x0_mm: {self.x_mm:g} mm is beyond any soft valve (limit +-{MAX_POSITION_MM:g} mm)")

    @classmethod
    def closed(cls, valve: ValveParams) -> InitialState:
        """The valve at rest and the chamber at atmosphere: dp = 0, x = -h0."""
        return cls(0.0, -valve.h0_mm)

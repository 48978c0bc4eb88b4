"""The constants of Tables 1 and 2 as the paper prints them, and the rounding interval of each.

A printed constant is known only to half a unit of its last printed digit: Table 1's
k_s = 2.9 x 10^7 N/mm stands for any value in 2.85e7..2.95e7, c_i = 4.5 for 4.45..4.55, and
x_open = 1 mm for 0.5..1.5 mm. The tables are kept here as the text they print, because a float
forgets the digits: 3.0e7 (Table 2's k_s, two figures) and 3e7 are the same float, and "10"
(Table 1's psi) would read as one figure from the value alone.

For a value no table prints (a ``--set`` override, the damping b) the digits are those of the
shortest repr of the float with trailing zeros dropped (``shortest_digits``): 20.0 -> "2E+1",
so +-5; 1.25 -> "1.25", so +-0.005. Trailing zeros of an integer are then not significant.

Table 1 prints both b0 = 12 mm and A_v = pi b0^2 = 452.4 mm^2; the second pins b0 far tighter
(11.9995..12.0008 mm) than "12" does (11.5..12.5), so b0's interval is the one A_v implies.
theta = 75 deg with h0 = b0 (1 - cos theta)/sin theta gives 9.13..9.29 mm, looser than h0's own
"9.2" (9.15..9.25), which therefore stands.
"""

from __future__ import annotations

import math
from decimal import Decimal

#: Table 1 (initial model), field name -> the digits as printed; ``c0`` is C0 of both tables
#: (SLPM s/kPa), ``A_v`` the projected area (mm^2), which the model derives from b0.
TABLE_1 = {
    "b0_mm": "12",
    "h0_mm": "9.2",
    "A_v": "452.4",
    "k_s": "2.9e7",
    "k_r": "3.6e8",
    "c0": "0.06",
    "x_open_mm": "1",
    "psi_per_mm": "10",
    "c_i": "4.5",
    "s_inf": "0.7",
}
#: Table 2 (modified model), as printed.
TABLE_2 = {
    "b0_mm": "12",
    "h0_mm": "9.2",
    "A_v": "452.4",
    "k_s": "3.0e7",
    "k_r": "3.7e8",
    "k_s_soft": "1.6e7",
    "k_r_soft": "2.2e8",
    "c0": "0.06",
    "x_open_mm": "-3.9",
    "x_shift_mm": "3.7",
    "psi_per_mm": "1.1",
    "c_i": "3.9",
    "s_inf": "0.3",
}
#: preset name (``params.PRESETS``) -> its table
TABLES = {"initial": TABLE_1, "modified": TABLE_2}
#: the table's name, for messages and docs
TABLE_NAMES = {"initial": "Table 1", "modified": "Table 2"}


def rounding_interval(text: str) -> tuple[float, float]:
    """(lo, hi) of a number printed as ``text``: the value +- half a unit of its last printed
    digit ("2.9e7" -> 2.85e7..2.95e7, "0.06" -> 0.055..0.065, "-3.9" -> -3.95..-3.85)."""
    d = Decimal(text.strip())
    if not d.is_finite():
        raise ValueError(f"rounding_interval: not a finite number: {text!r}")
    half = Decimal(5).scaleb(int(d.as_tuple().exponent) - 1)  # an int: d is finite
    return float(d - half), float(d + half)


def shortest_digits(value: float) -> str:
    """The digits of ``value`` as the shortest repr of the float with trailing zeros dropped
    (29000000.0 -> "2.9E+7", 12.0 -> "12", 20.0 -> "2E+1"): the rule for unprinted values."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"shortest_digits: not a finite number: {value!r}")
    if v == 0:
        return "0"
    return str(Decimal(repr(v)).normalize())


def printed_interval(model: str, name: str, value: float) -> tuple[float, float, str]:
    """(lo, hi, where it comes from) for parameter ``name`` of preset ``model`` at ``value``:
    the rounding interval of the table's printed digits when ``value`` is the printed value,
    else that of ``shortest_digits(value)``. b0 takes the tighter interval implied by A_v."""
    table = TABLES.get(model, {})
    text = table.get(name)
    if text is not None and float(Decimal(text)) == float(value):
        lo, hi = rounding_interval(text)
        source = f"{TABLE_NAMES[model]} prints {text}"
        if name == "b0_mm" and "A_v" in table:
            a_lo, a_hi = rounding_interval(table["A_v"])
            lo, hi = max(lo, math.sqrt(a_lo / math.pi)), min(hi, math.sqrt(a_hi / math.pi))
            source += f"; A_v = pi b0^2 printed {table['A_v']} pins it to sqrt(A_v/pi)"
        return lo, hi, source
    digits = shortest_digits(value)
    lo, hi = rounding_interval(digits)
    if value == 0:  # "0" carries no digit to round: no interval
        lo = hi = 0.0
    return lo, hi, f"not printed at this value: the digits of {digits}"

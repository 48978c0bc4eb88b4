"""What the elements' fields mean and where bad values are refused.

- every element kind is importable from ``analog.circuit`` (the import line the docs show);
- a flow source takes a plain number as a constant inflow; a run says which traces a valve's
  view lacks;
- a custom law's refusal quotes the user's text, and a positive parameter may take any rational
  power;
- a start outside the physical domain (below vacuum, a dome outside its travel) is refused;
- a check valve's cracking pressure is where flow starts, not its half-open point;
- the round tube is laminar up to the transition, then follows Churchill's correlation.
"""

from __future__ import annotations

import numpy as np
import pytest

import analog.circuit
from analog.circuit.elements import KINDS


def test_every_element_kind_is_exported_by_analog_circuit():
    for kind, cls in KINDS.items():
        assert getattr(analog.circuit, cls.__name__, None) is cls, f"{kind}: {cls.__name__} not in analog.circuit"
        assert cls.__name__ in analog.circuit.__all__

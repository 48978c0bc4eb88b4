"""One grid grammar (``analysis/grid_spec.py``) read by ``analog sweep --grid`` and the basin map's
``--x``/``--y``: each accepts what it accepted before, plus the other's notations where they mean
the same (``:lin``, N written ``2e2``), and refuses in its own words."""

from __future__ import annotations

import math

import pytest

from analog.analysis.basin_axes import parse_axis as basin_axis
from analog.analysis.grid_spec import GridSpecError, parse_grid_spec
from analog.model.params import ParameterError
from analog.studies.sweep import parse_axis as sweep_axis


def test_the_grammar_reads_lists_and_ranges():
    listed = parse_grid_spec(" damping = 1, 2.5,4")
    assert listed.name == "damping" and not listed.is_range and listed.points() == (1.0, 2.5, 4.0)
    lin = parse_grid_spec("dp0=0:90:4")
    assert lin.is_range and (lin.start, lin.stop, lin.n, lin.spacing) == (0.0, 90.0, 4, "lin")
    assert lin.points() == (0.0, 30.0, 60.0, 90.0)
    log = parse_grid_spec("b=2:2000:4:log")
    assert all(math.isclose(b / a, 10.0) for a, b in zip(log.points(), log.points()[1:]))
    assert parse_grid_spec("x=1:2:2e2").n == parse_grid_spec("x=1:2:200.0").n == 200
    for text, kind in (
        ("damping", "form"),
        ("damping=", "form"),
        ("d=1:2", "range"),
        ("d=1:2:3:cubic", "range"),
        ("d=1,x", "number"),
        ("d=a:2:3", "number"),
        ("d=1:2:2.5", "whole"),
        ("d=1:2:inf", "whole"),
    ):
        with pytest.raises(GridSpecError) as info:
            parse_grid_spec(text)
        assert info.value.kind == kind, text


def test_both_commands_take_the_union_of_their_notations():
    # the sweep's own: lists, lin and log ranges; now also N written as a whole number in e-notation
    assert sweep_axis("damping=1,2.5,4") == ("damping", (1.0, 2.5, 4.0))
    assert sweep_axis("qin=1:40:2e1") == sweep_axis("qin=1:40:20")
    # the basin map's own VAR=LO:HI:N (N possibly 2e2), now also with the sweep's explicit :lin
    a, b = basin_axis("dp0=0:90:2e2", "x"), basin_axis("dp0=0:90:200:lin", "x")
    assert a == b and (a.name, a.lo, a.hi, a.n) == ("dp0", 0.0, 90.0, 200)
    assert basin_axis(" x0 = -9 : 9 : 10 ", "y").values.tolist() == pytest.approx([-9 + 2 * i for i in range(10)])


@pytest.mark.parametrize(
    "text, words",
    [
        ("dp0=0,30,60", "--x: expected VAR=LO:HI:N (e.g. dp0=0:90:200), got 'dp0=0,30,60'"),  # no list: even cells
        ("dp0=1:90:10:log", "--x: expected VAR=LO:HI:N (e.g. dp0=0:90:200), got 'dp0=1:90:10:log'"),
        ("dp0=:90:10", "--x: expected VAR=LO:HI:N (e.g. dp0=0:90:200), got 'dp0=:90:10'"),
        ("=0:90:10", "--x: expected VAR=LO:HI:N (e.g. dp0=0:90:200), got '=0:90:10'"),
        ("dp0=a:90:10", "--x: LO and HI must be numbers, got 'a' and '90'"),
        ("dp0=0:90:2.5", "--x: N must be a whole number, got '2.5'"),
    ],
)
def test_the_basin_map_refuses_in_its_own_words(text, words):
    # the messages of the parser before the grammar was shared (the same six texts gave these)
    with pytest.raises(ParameterError) as info:
        basin_axis(text, "x")
    assert str(info.value) == words


@pytest.mark.parametrize(
    "text, words",
    [
        ("damping", "grid: expected NAME=v1,v2,... or NAME=START:STOP:N[:log], got 'damping'"),
        ("damping=1:2", "grid damping: expected START:STOP:N[:lin|log], got '1:2'"),
        ("damping=1,x", "grid damping: expected a number, got 'x'"),
        ("damping=1:2:0", "grid damping: N must be a whole number 1..1000000, got '0'"),
        ("damping=1:2:2.5", "grid damping: N must be a whole number 1..1000000, got '2.5'"),
        ("damping=0:10:5:log", "grid damping: a log axis needs START and STOP > 0, got 0.0, 10.0"),
    ],
)
def test_the_sweep_refuses_in_its_own_words(text, words):
    with pytest.raises(ParameterError) as info:
        sweep_axis(text)
    assert str(info.value) == words

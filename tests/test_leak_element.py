"""A kind added as one module (analog/circuit/elements/leak.py): the registry finds it, scenes
load it from its fields, both back ends run it (ngspice through the writer's generic form)
and agree with the closed form of a chamber filled through a leak."""

import numpy as np
import pytest

from analog.backends.simulate import simulate
from analog.circuit import KINDS, Chamber, Circuit, FlowSource, Profile
from analog.circuit.elements.leak import Leak
from analog.cli.main import main
from analog.model.params import ParameterError
from analog.scenes.scene import parse_scene

Q, C, G = 2.0, 0.06, 0.1  # SLPM, SLPM s/kPa, SLPM/kPa


def test_registry_finds_the_new_kind():
    assert KINDS["leak"] is Leak


@pytest.mark.parametrize("backend", ["spice", "scipy"])
def test_leak_matches_the_closed_form_in_both_back_ends(backend):
    c = Circuit((FlowSource("in", "n", Profile.constant(Q)), Chamber("c", "n", C), Leak("l", "n", G)))
    r = simulate(c, 2.0, backend, saves=["p(n)", "q(l)"]).raise_for_status()
    exact = Q / G * (1 - np.exp(-G * r.t_s / C))
    assert np.max(np.abs(r.traces["p(n)"] - exact)) < 1e-4  # kPa, of 19.3 kPa
    assert np.allclose(r.traces["q(l)"], G * r.traces["p(n)"], rtol=1e-6, atol=1e-9)


def test_a_scene_takes_the_new_kind_by_its_fields():
    scene = parse_scene(
        {
            "name": "leaky",
            "duration_s": 1.0,
            "elements": [
                {"kind": "flow_source", "name": "in", "node": "n", "q_slpm": Q},
                {"kind": "chamber", "name": "c", "node": "n", "c": C},
                {"kind": "leak", "name": "l", "a": "n", "g": G},
            ],
        }
    )
    assert isinstance(scene.circuit.element("l"), Leak)
    with pytest.raises(ParameterError, match="unknown key"):
        parse_scene(
            {
                "name": "leaky",
                "duration_s": 1.0,
                "elements": [
                    {"kind": "flow_source", "name": "in", "node": "n", "q_slpm": Q},
                    {"kind": "chamber", "name": "c", "node": "n", "c": C},
                    {"kind": "leak", "name": "l", "a": "n", "gg": G},
                ],
            }
        )


def test_analog_elements_lists_it_with_units(capsys):
    assert main(["elements", "leak"]) == 0
    out = capsys.readouterr().out
    assert "leak:" in out and "g [SLPM/kPa], required" in out and "b [node], default atm" in out
    assert main(["elements", "nosuch"]) == 2


def test_the_docs_table_is_generated_from_the_registry():
    from pathlib import Path

    from analog.cli.elements import element_markdown

    text = (Path(__file__).resolve().parent.parent / "docs" / "elements.md").read_text()
    assert text == element_markdown() + "\n", "docs/elements.md is stale: analog elements --markdown > docs/elements.md"
    assert "## `leak`" in text

"""The scene figure shows what the scene plots: a panel for each kind of
plotted trace and only those, one colour per trace in every back end with the back ends told
apart by line style, legends outside the data, every check window's labels readable."""

from __future__ import annotations

import tomllib

import pytest

from analog.scenes.plot import scene_figure
from analog.scenes.run import check_rows, run_scene
from analog.scenes.scene import builtin_scene_files, parse_scene


def _sequencer(**outputs):
    data = tomllib.loads(builtin_scene_files()["sequencer"].read_text())
    data["outputs"].update(outputs)
    return parse_scene(data, "test")


@pytest.fixture(scope="module")
def sequencer_runs():
    scene = _sequencer()
    results = run_scene(scene, ("scipy", "compiled"))
    return scene, results, check_rows(scene, results)


def _data_axes(fig):
    return [ax for ax in fig.axes if ax.get_ylabel() and ax.lines]


@pytest.mark.compiled
def test_a_flows_only_scene_draws_one_flow_panel_and_no_empty_pressure_panel(sequencer_runs):
    _, results, _ = sequencer_runs
    scene = _sequencer(plot=["q(v1)", "q(v2)"])
    fig = scene_figure(scene, results, check_rows(scene, results))
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["flow [SLPM]"]
    assert len(fig.axes[0].lines) == 2 * 2  # two flows, two back ends


@pytest.mark.compiled
def test_each_trace_keeps_its_colour_across_back_ends_and_the_styles_are_named(sequencer_runs):
    scene, results, rows = sequencer_runs
    fig = scene_figure(scene, results, rows)
    top = fig.axes[0]
    assert top.get_ylabel() == "pressure [kPa]"
    lines = top.lines
    assert len(lines) == 3 * 2
    by_colour = {}
    for line in lines:
        by_colour.setdefault(line.get_color(), set()).add(line.get_linestyle())
    assert len(by_colour) == 3  # one colour per pressure
    assert all(len(styles) == 2 for styles in by_colour.values())  # one style per back end
    names = [t.get_text() for t in top.get_legend().get_texts()]
    assert names == ["p(chamber)", "p(act1)", "p(act2)", "scipy", "compiled"]


@pytest.mark.compiled
def test_legends_sit_outside_the_data_and_window_labels_do_not_overlap(sequencer_runs):
    scene, results, rows = sequencer_runs
    fig = scene_figure(scene, results, rows)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in _data_axes(fig):
        legend = ax.get_legend().get_window_extent(renderer)
        assert legend.x0 >= ax.get_window_extent(renderer).x1, ax.get_ylabel()
    # the sequencer checks both valves over one window: two labels, one above the other
    texts = [t for t in fig.axes[0].texts if t.get_text().endswith("oscillation")]
    assert sorted(t.get_text() for t in texts) == ["v1: oscillation", "v2: oscillation"]
    a, b = (t.get_window_extent(renderer) for t in texts)
    assert not a.overlaps(b)

"""Progress of one long run: both back ends report the fraction done while they run, and the
CLI's bar stays quiet when stderr is not a terminal."""

from __future__ import annotations

import pytest

from analog.backends.simulate import simulate_valve
from analog.backends.spice.runner import stat_fraction
from analog.cli.common import RunBar
from analog.model.params import InitialState, ValveSystem, preset


@pytest.mark.parametrize(
    "message, fraction",
    [
        ("tran: 45.2%", 0.452),
        ("tran: 100%", 1.0),
        ("--ready--", None),
        ("Source Deck", None),
        ("tran: x%", None),
        ("tran: 250%", 1.0),
    ],
)
def test_ngspice_status_messages_read_as_fractions(message, fraction):
    assert stat_fraction(message) == (None if fraction is None else pytest.approx(fraction))


@pytest.mark.parametrize("backend", ["spice", "scipy"])
def test_a_run_reports_rising_fractions_while_it_goes(backend):
    system = ValveSystem(preset("initial", damping=20.0), 4.0)
    seen = []
    # ngspice sends its status about every 0.15 s of wall time: a 30 s run can end within one of
    # those on a fast machine, so the ngspice run is long enough (about 1.8 s here) to see several
    duration_s = 120.0 if backend == "spice" else 30.0
    run = simulate_valve(system, InitialState.closed(system.valve), duration_s, backend, progress=seen.append)
    run.raise_for_status()
    assert len(seen) >= 3, seen  # ngspice reports a few times a second; scipy at each segment
    assert all(0.0 <= f <= 1.0 for f in seen)
    assert seen == sorted(seen)
    # fractions while it goes (not only the end), and a finished run reported as done
    assert seen[0] < 0.5 and len({f for f in seen if f < 1.0}) >= 2
    assert seen[-1] == pytest.approx(1.0)


def test_the_bar_prints_nothing_when_stderr_is_not_a_terminal(capsys):
    with RunBar("spice") as bar:
        for i in range(11):
            bar.update(i / 10)
    assert capsys.readouterr().err == ""


def test_the_bar_is_drawn_on_a_terminal(monkeypatch):
    # the other side of the one above: on a terminal tqdm draws the bar (after DELAY_S)
    import io
    import sys

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setattr(RunBar, "DELAY_S", 0.0)
    with RunBar("spice") as bar:
        for i in range(11):
            bar.update(i / 10)
    assert "spice:   0%|" in terminal.getvalue()  # drawn at once (later redraws are rate-limited)

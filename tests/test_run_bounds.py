"""A scipy run asked for absurd work ends as a failed run that says where it stopped, within
its step bound; the bound is a setting and a flag the user can raise."""

from __future__ import annotations

import pytest

from analog.backends.settings import CompiledSettings, ScipySettings
from analog.backends.simulate import simulate_valve
from analog.cli.main import main
from analog.model.params import InitialState, ParameterError, ValveSystem, preset


def test_a_huge_scipy_run_stops_at_its_step_bound_and_says_where():
    system = ValveSystem(preset("initial", damping=20.0), 4.0)
    run = simulate_valve(
        system, InitialState.closed(system.valve), 1e9, "scipy", {"scipy": ScipySettings(max_steps=3000)}
    )
    assert run.status == "failed"
    assert "max_steps = 3000" in run.message and "of 1e+09 s" in run.message
    assert run.stats["steps"] <= 3000


def test_the_step_bound_is_validated_and_defaults_to_millions():
    assert ScipySettings().max_steps == 2_000_000 and CompiledSettings().max_steps == 20_000_000
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ParameterError, match="max_steps"):
            ScipySettings(max_steps=bad)


@pytest.mark.compiled
def test_max_steps_flag_reaches_both_ode_back_ends(capsys):
    assert main(["simulate", "--backend", "scipy", "--duration", "1e6", "--max-steps", "2e3"]) == 1
    assert "max_steps = 2000" in capsys.readouterr().err
    assert main(["simulate", "--backend", "compiled", "--duration", "1e6", "--max-steps", "2e3"]) == 1
    assert "more than max_steps" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(["simulate", "--max-steps", "0.5"])
    assert exit_.value.code == 2 and "--max-steps" in capsys.readouterr().err


def test_a_long_segment_reports_progress_before_it_ends(monkeypatch):
    # regulation from beside the equilibrium: one long segment without x_open crossings (a
    # report every 10 steps here instead of every PROGRESS_STEPS, so the segment is long enough)
    from analog.backends.ode import integrate

    monkeypatch.setattr(integrate, "PROGRESS_STEPS", 10)
    system = ValveSystem(preset("modified", damping=20.0), 15.0)
    from analog.scenes.single_valve import start_state

    start = start_state(system, "equilibrium", None, None)
    seen = []
    run = simulate_valve(system, start, 2000.0, "scipy", progress=seen.append)
    run.raise_for_status()
    assert len(seen) >= 2 and seen[0] < 0.99

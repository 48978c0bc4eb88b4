"""The PySpice runner: ngspice's failures become exceptions with ngspice's words, and the
stderr notes of newer ngspice (42+) do not fail a run as they do in plain PySpice 1.5."""

import pytest

from analog.backends.spice.runner import NgspiceSession, SpiceError, error_lines

CHARGE = """* constant current into 1 F
I1 0 n DC 1
C1 n 0 1 ic=0
.tran 1m 1 uic
.end
"""


def test_error_lines_tolerate_notes_and_keep_errors():
    stderr = [
        "Using SPARSE 1.3 as Direct Linear Solver",
        "Warning: no DC path to ground",
        "Note: x",
        "Error: -1 out of range for sqrt",
        "Error: -1 out of range for sqrt",
        "in line b1",
    ]
    stdout = ["Circuit: test", "doAnalyses: TRAN:  Timestep too small; time = 1e-9", "No. of Data Rows : 3"]
    assert error_lines(stderr, stdout) == [
        "Error: -1 out of range for sqrt",
        "in line b1",
        "doAnalyses: TRAN:  Timestep too small; time = 1e-9",
    ]


@pytest.mark.spice
def test_a_run_returns_arrays_and_statistics():
    data, stats = NgspiceSession.get().run(CHARGE, ["v(n)"])
    assert data["time"][-1] == pytest.approx(1.0)
    assert data["v(n)"][-1] == pytest.approx(1.0, rel=1e-9)  # 1 A into 1 F for 1 s
    assert stats.accepted_steps > 0 and stats.analysis_s >= 0 and stats.run_s > 0


@pytest.mark.spice
def test_refused_netlist_raises_with_ngspice_message():
    with pytest.raises(SpiceError, match="unknown parameter"):
        NgspiceSession.get().run("* bad\nR1 a 0 xyz\n.tran 1m 1\n.end\n", ["v(a)"])


@pytest.mark.spice
def test_failed_run_raises_with_ngspice_message():
    bad = "* sqrt of a falling node\nI1 n 0 DC 1\nC1 n 0 1 ic=1\nB1 n 0 I = sqrt(V(n))\n.tran 1m 3 uic\n.end\n"
    with pytest.raises(SpiceError, match="out of range for sqrt"):
        NgspiceSession.get().run(bad, ["v(n)"])


@pytest.mark.spice
def test_missing_vector_is_an_error_not_an_empty_result():
    with pytest.raises(SpiceError, match="no real vector"):
        NgspiceSession.get().run(CHARGE, ["v(nowhere)"])


@pytest.mark.spice
def test_session_survives_failures():
    session = NgspiceSession.get()
    with pytest.raises(SpiceError):
        session.run("* bad\nR1 a 0 xyz\n.tran 1m 1\n.end\n", ["v(a)"])
    data, _ = session.run(CHARGE, ["v(n)"])
    assert data["v(n)"][-1] == pytest.approx(1.0, rel=1e-9)


@pytest.mark.spice
def test_ngspice_42_stderr_note_fails_plain_pyspice_but_not_this_runner():
    # ngspice 42+ prints "Using SPARSE 1.3 as Direct Linear Solver" on stderr. Inject that line
    # through PySpice's own output callback (its send_char hook) while a real run executes.
    from PySpice.Spice.NgSpice.Shared import NgSpiceCommandError, NgSpiceShared

    session = NgspiceSession.get()
    shared = session._shared

    def noisy_send_char(message, ngspice_id):
        if "SPARSE" not in " ".join(shared._stderr):
            shared._stderr.append("Using SPARSE 1.3 as Direct Linear Solver")
            shared._error_in_stderr = True  # what PySpice 1.5's callback sets for such a line
        return 0

    shared.send_char = noisy_send_char
    try:
        with pytest.raises(NgSpiceCommandError):
            NgSpiceShared.exec_command(shared, "echo hello")  # PySpice 1.5's own judgement
        data, _ = session.run(CHARGE, ["v(n)"])  # ours: the note is tolerated
        assert data["v(n)"][-1] == pytest.approx(1.0, rel=1e-9)
    finally:
        del shared.send_char

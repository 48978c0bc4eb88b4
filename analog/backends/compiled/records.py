"""What the compiled kernel reports, named: its status codes and its run statistics.

Light on purpose (no numba, no numpy): the kernel takes its integer codes from ``KernelStatus``
(numba folds the module-level ints as constants, so the machine code still returns a plain
int), and every reader (the back end, the batch rows, the shooting and the basin maps) compares
with the same members and reads the statistics by name instead of by position.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any, NamedTuple


class KernelStatus(IntEnum):
    """How a kernel run ended (the integer the compiled code returns)."""

    OK = 0
    STEP_TOO_SMALL = 1
    TOO_MANY_STEPS = 2
    CHATTER = 3
    NON_FINITE = 4
    ABORTED = 5
    #: the explicit method is held by stability (``detect_stiff``, or an auto run's test before
    #: its Rodas4 probe); the run goes on by Rodas4 or explicitly, so this code never reaches a user
    STIFF = 6
    SINGULAR = 7
    #: an auto run's Rosenbrock stretch ends where the explicit method is predicted cheaper; the
    #: run goes on explicitly, so this code never reaches a user either
    EXPLICIT = 8
    #: an auto run given stand-ins for the circuit's Jacobian and Rodas4 step (not compiled yet,
    #: ``circuit_code``) reached its first Rodas4 probe; it is run again with the real ones, so
    #: this code never reaches a user either
    NEEDS_RODAS4 = 9

    @property
    def message(self) -> str:
        """What this status means, in the words a failed run's message uses."""
        return _MESSAGES[self]


_MESSAGES = {
    KernelStatus.OK: "ok",
    KernelStatus.STEP_TOO_SMALL: "the step size fell below 1e-14 of t",
    KernelStatus.TOO_MANY_STEPS: "the run took more than max_steps steps",
    KernelStatus.CHATTER: "a dome chatters at x_open (50 zero-length segments); perturb the start or change damping",
    KernelStatus.NON_FINITE: "non-finite state",
    KernelStatus.ABORTED: "interrupted",
    KernelStatus.STIFF: "the explicit method is held by stability (stiff)",
    KernelStatus.SINGULAR: "the Rosenbrock matrix I - h d J is singular",
    KernelStatus.EXPLICIT: "the explicit method is predicted cheaper (the run goes on explicitly)",
    KernelStatus.NEEDS_RODAS4: "Rodas4 is needed and its functions were not compiled (the run is repeated with them)",
}


def status_message(code: Any) -> str:
    """The message of a status code (an int or a float from a batch row); ``status N`` for a
    code the kernel does not define."""
    try:
        return KernelStatus(int(code)).message
    except ValueError:
        return f"status {code}"


#: the kernel's statistics array, slot by slot (``kernel.integrate`` counts into these)
STAT_FIELDS = ("nfev", "steps", "rejected", "events", "turning_points", "rosenbrock_steps", "switches")


class KernelStats(NamedTuple):
    """A kernel run's counts: field evaluations, accepted and rejected steps, x_open events, the
    pressure turning points inserted as samples, the accepted steps of a Rosenbrock method (of
    ``steps``) and an auto run's switches between Dormand-Prince and Rodas4 (either way)."""

    nfev: int
    steps: int
    rejected: int
    events: int
    turning_points: int
    rosenbrock_steps: int
    switches: int

    @classmethod
    def from_array(cls, stats: Any) -> KernelStats:
        """From the kernel's int array (slots in ``STAT_FIELDS`` order): the one place that
        knows the layout."""
        return cls(*(int(stats[i]) for i in range(len(STAT_FIELDS))))

    def __add__(self, other: object) -> KernelStats:
        """Slot-wise sum (a stiff run's explicit attempt plus its Rosenbrock restart), not the
        tuple concatenation."""
        if not isinstance(other, KernelStats):
            return NotImplemented
        return KernelStats(*(a + b for a, b in zip(self, other, strict=True)))

    @property
    def dopri5_steps(self) -> int:
        """The accepted steps of Dormand-Prince."""
        return self.steps - self.rosenbrock_steps

    @property
    def attempts(self) -> int:
        """Steps tried, accepted or not (what ``max_steps`` bounds)."""
        return self.steps + self.rejected

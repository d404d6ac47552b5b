"""The kinds of error a user meets: bad input, and a run that fails.

A run ends with one status (``summary.json``, the CLI's exit code):

| status | meaning | exit |
|---|---|---|
| ``ok`` | simulated to the end within the scenario's tracking limits | 0 |
| ``diverged`` | the state became non-finite or left the 1 km box | 1 |
| ``tracking_lost`` | tracking error, tilt or saturation past ``run.limits`` | 1 |
| ``qp_failed`` | a controller's QP failed more ticks in a row than it may | 1 |
| ``failed`` | any other error during the run (a controller singularity, ...) | 1 |
| ``interrupted`` | Ctrl-C, SIGTERM, SIGHUP, or "Stop and save" (interactive) | 130/143/129/0 |

Bad input (``ConfigError``) is found before simulating and exits with status 2; a run
folder that cannot be written (a full disk: ``OutputError``) exits with status 1.
"""

import signal
from typing import Any

#: How many characters of a refused value an error message quotes.
QUOTED_CHARS = 80

#: Exit code of the CLI per status.
EXIT_CODES = {
    "ok": 0,
    "diverged": 1,
    "tracking_lost": 1,
    "qp_failed": 1,
    "failed": 1,
    "interrupted": 130,
}


class ConfigError(ValueError):
    """Bad input, found before any simulation starts.

    ``field`` is the dotted path of the offending entry (e.g. ``controller.k_pp``),
    ``expected`` says what would have been accepted.
    """

    def __init__(self, field: str, expected: str, got: Any = None) -> None:
        self.field = field
        self.expected = expected
        self.got = got
        message = f"{field}: expected {expected}"
        if got is not None:
            message += f", got {quoted(got)}"
        super().__init__(message)


def quoted(value: Any) -> str:
    """``repr(value)``, cut to ``QUOTED_CHARS`` characters (a huge or expanded value is
    not printed whole)."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 -- a value whose repr fails is still named
        text = f"<{type(value).__name__}>"
    if len(text) > QUOTED_CHARS:
        text = f"{text[:QUOTED_CHARS]}... ({len(text)} characters)"
    return text


class OutputError(OSError):
    """A file of a run folder that could not be written (a full disk, a read-only
    folder): ``path`` and ``reason``; nothing half-written is left under its name."""

    def __init__(self, path: Any, error: OSError) -> None:
        self.path, self.reason = path, error.strerror or str(error)
        super().__init__(error.errno, f"could not write {path}: {self.reason}")


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal: SIGTERM (a job scheduler, ``docker stop``) or SIGHUP (a
    closed terminal) end a run as Ctrl-C does; ``signum`` is the signal."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


#: How an interruption is named in a run's cause, and the exit code it gives.
STOP_SIGNALS = {"Ctrl-C": 130, "SIGTERM": 143, "SIGHUP": 129}


def interruption(error: BaseException) -> str:
    """The name of what interrupted a run (a key of ``STOP_SIGNALS``)."""
    if isinstance(error, Interrupted):
        return signal.Signals(error.signum).name
    return "Ctrl-C"


def interruption_in(cause: str) -> str:
    """What interrupted a run, from its cause (``interrupted (SIGTERM)`` -> ``SIGTERM``;
    a key of ``STOP_SIGNALS``, Ctrl-C when it names none)."""
    return next((name for name in STOP_SIGNALS if f"({name}" in cause), "Ctrl-C")


def interrupted_exit_code(cause: str) -> int:
    """The exit code of an interrupted run from its cause (``interrupted (SIGTERM)``)."""
    return STOP_SIGNALS[interruption_in(cause)]


def interruption_from(cause: str) -> KeyboardInterrupt:
    """The exception an interruption with ``cause`` is raised as again (a sweep stopping
    when its point was interrupted)."""
    name = interruption_in(cause)
    return KeyboardInterrupt() if name == "Ctrl-C" else Interrupted(signal.Signals[name])


class SimulationFailure(RuntimeError):
    """A run that stopped early (QP failure, divergence, a controller singularity).

    ``time`` is the simulated time (s) at which it stopped, ``cause`` what happened and
    ``status`` the run status it gives (``failed``, ``diverged``, ``qp_failed``,
    ``tracking_lost``, ``interrupted``).
    """

    status = "failed"

    def __init__(self, time: float, cause: str, status: str | None = None) -> None:
        self.time = time
        self.cause = cause
        if status is not None:
            self.status = status
        super().__init__(f"simulation stopped ({self.status}) at t = {time:.4f} s: {cause}")


class QpFailure(SimulationFailure):
    """A controller's QP failed more ticks in a row than its policy allows."""

    status = "qp_failed"


def qp_failure_cause(solution_result: Any) -> str:
    """The likely cause of a failed OSQP solve, in words, from Drake's SolutionResult."""
    name = str(solution_result).split(".")[-1]
    causes = {
        "kInfeasibleConstraints": "infeasible constraint set",
        "kIterationLimit": "iteration limit reached",
        "kUnbounded": "unbounded problem",
        "kDualInfeasible": "dual infeasible",
        "kSolverSpecificError": "solver error",
    }
    return f"{causes.get(name, 'solver failure')} ({name})"

"""The two kinds of error a user meets: bad input, and a run that fails."""


class ConfigError(ValueError):
    """Bad input, found before any simulation starts.

    ``field`` is the dotted path of the offending entry (e.g. ``controller.k_pp``),
    ``expected`` says what would have been accepted.
    """

    def __init__(self, field, expected, got=None):
        self.field = field
        self.expected = expected
        self.got = got
        message = f"{field}: expected {expected}"
        if got is not None:
            message += f", got {got!r}"
        super().__init__(message)


class SimulationFailure(RuntimeError):
    """A run that stopped early (QP failure, divergence, a controller singularity).

    ``time`` is the simulated time (s) at which it stopped, ``cause`` what happened.
    """

    def __init__(self, time, cause):
        self.time = time
        self.cause = cause
        super().__init__(f"simulation failed at t = {time:.4f} s: {cause}")

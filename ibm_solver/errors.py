"""Exceptions with a user-facing meaning.  The CLI turns each into a one-line message and an exit status."""


class CaseError(ValueError):
    """A case file (or command-line option) is malformed or asks for something impossible.

    ``key`` is the dotted path of the offending key (e.g. ``"grid.x.n"``); the message says what is
    allowed.  The CLI prints ``case error: <key>: <message>`` and exits with status 2.
    """

    def __init__(self, key: str, message: str):
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}" if key else message)


class DivergenceError(RuntimeError):
    """The time integration blew up (NaN, or the CFL number ran away).  Exit status 3."""


class RunInterrupted(RuntimeError):
    """A run stopped on SIGINT or SIGTERM after finishing its step and writing a checkpoint.

    ``signum``: the signal; ``summary``: the run loop's summary at the stop (status "interrupted").  The
    CLI prints the message and exits with 128 + signum (130 for Ctrl-C, 143 for SIGTERM).
    """

    def __init__(self, message: str, signum: int, summary: dict | None = None):
        super().__init__(message)
        self.signum = signum
        self.summary = summary or {}

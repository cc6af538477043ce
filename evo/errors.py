"""Errors that reach a user: each says which file, line, column or key is wrong.

The CLI prints ``str(error)`` of an :class:`EvoError` and exits non-zero, with no traceback.
"""


class EvoError(Exception):
    """Base class of every error meant for the user."""


def one_line(exc: BaseException) -> str:
    """A library's exception text on one line (parsers put newlines in theirs)."""
    return " ".join(str(exc).split())


class ConfigError(EvoError):
    """An estimator configuration (or search space) file or value is invalid."""


class FramesError(EvoError):
    """A frames file (simulated or logged readings) is malformed."""


class ScenarioError(EvoError):
    """A scenario spec, regime or scenario set is unknown or invalid."""


class StreamError(EvoError, ValueError):
    """A stream an estimator cannot run on (a ValueError too, as estimators raise for bad input):
    for example a config with a gyro term given frames without gyro columns."""

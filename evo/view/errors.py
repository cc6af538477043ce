"""The view's user errors (one line each, exit code 2 through the CLI)."""

from evo.errors import EvoError


class ViewError(EvoError):
    """A frame, time, output file, size or display the view cannot use."""

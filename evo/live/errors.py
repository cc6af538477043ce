"""Errors of the live path (issue 8): each names the device, file or line that is wrong."""

from evo.errors import EvoError


class LiveError(EvoError):
    """A device, a session log or a truth file is unusable."""


class DeviceError(LiveError):
    """A WiiMote is missing, stopped answering or sent something the driver cannot use."""


class SessionError(LiveError):
    """A session folder or log is malformed, or would be overwritten."""

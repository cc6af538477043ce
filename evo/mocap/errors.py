"""The error of the motion-capture path (SPEC §7: mocap ground truth; issue 4)."""

from evo.errors import EvoError


class MocapError(EvoError):
    """A motion-capture file, its skeleton or a mocap scenario spec is invalid.

    The message names the file and the line (parse errors) or the joint (skeleton errors).
    """

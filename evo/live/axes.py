"""The map from a WiiMote's accelerometer axes into the model's sensor frame (SPEC §3, §2;
thesis "Reproducing WiiMote readings": "the axes of the system are oriented as the
following left-handed system").

**Device axes** (wiibrew "Accelerometer"; the thesis's figure): hold the remote buttons
up with the IR camera pointing away from you: +X points to your left, +Y forward (towards
the IR camera), +Z up out of the button face. X-left, Y-forward, Z-up is left-handed.
A count above the zero point means the unit is pushed towards that axis; at rest the axis
pointing up reads +1 g.

**Model sensor frames** (:mod:`evo.arm.kinematics`): upper arm and forearm: y along the
bone away from the shoulder, z out of the skin on the mount side (the mounts sit at
z = +4 cm), x completing a right-handed frame. Hand: y along the held object (the
remote's pointing direction), z up out of the back of the hand, x (right-handed) back
towards the wrist.

**Mounts** (how a unit is strapped; docs/live.md shows each):

* ``along`` (default): buttons facing out of the limb (model +z), IR end pointing along the
  bone towards the hand (upper arm, forearm) or along the held object (hand).
* ``reversed``: buttons facing out, IR end pointing back towards the shoulder.

**The map** for a left arm, ``along``: model (x, y, z) = (−X, +Y, +Z): Y and Z coincide,
and the left-pointing X is the model's −x (one sign flip turns the left-handed device
frame into a right-handed one). ``reversed`` turns the unit 180° about z: (+X, −Y, +Z).
A right arm's sensor frame is the left arm's mirrored in Y (SPEC §2: the estimator mirrors
Y of right-arm readings), and the physical unit on it is mirrored too, so its rows are the
left arm's with x and y negated: ``along`` (+X, −Y, +Z), ``reversed`` (−X, +Y, +Z).
Every map has determinant −1 (it turns a left-handed frame into a right-handed one).
The readings it gives are in the arm's own sensor frame, which is what
:class:`evo.estimator.Estimator` expects for an arm of that side.
"""

from __future__ import annotations

import numpy as np

from evo.live.errors import LiveError

ROLES: tuple[str, ...] = ("upper", "fore", "hand")
MOUNTS: tuple[str, ...] = ("along", "reversed")

_LEFT = {"along": (-1.0, 1.0, 1.0), "reversed": (1.0, -1.0, 1.0)}


def axis_map(side: str, mount: str = "along") -> np.ndarray:
    """The 3×3 matrix A with ``model = A @ device`` for a unit on a ``side`` arm."""
    if side not in ("left", "right"):
        raise LiveError(f"side must be 'left' or 'right', got {side!r}")
    if mount not in MOUNTS:
        raise LiveError(f"unknown mount {mount!r}; known: {', '.join(MOUNTS)}")
    signs = np.array(_LEFT[mount])
    if side == "right":
        signs = signs * np.array([-1.0, -1.0, 1.0])
    return np.diag(signs)


def to_model(device: np.ndarray, side: str, mount: str = "along") -> np.ndarray:
    """Readings (..., 3) in device axes to the model's sensor frame."""
    return np.asarray(device, dtype=float) @ axis_map(side, mount).T


def to_device(model: np.ndarray, side: str, mount: str = "along") -> np.ndarray:
    """Readings (..., 3) in the model's sensor frame to device axes (the map is its own inverse)."""
    return np.asarray(model, dtype=float) @ axis_map(side, mount)


def parse_mounts(text: str | None) -> dict[str, str]:
    """``"upper=along,hand=reversed"`` → a mount for every role (default ``along``)."""
    mounts = {r: "along" for r in ROLES}
    if not text:
        return mounts
    for item in text.split(","):
        role, _, mount = item.partition("=")
        role, mount = role.strip(), mount.strip()
        if role not in ROLES:
            raise LiveError(f"--mounts: unknown role {role!r}; roles: {', '.join(ROLES)}")
        if mount not in MOUNTS:
            raise LiveError(f"--mounts: unknown mount {mount!r} for {role}; mounts: {', '.join(MOUNTS)}")
        mounts[role] = mount
    return mounts

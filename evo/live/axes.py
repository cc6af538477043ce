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

**The MotionPlus's rates** (issue 13). The M+ reports pitch, roll and yaw: the rates about
the remote's x, y and z (Dolphin ``MotionPlus.cpp`` ``GetGyroscopeData``: pitch =
``angular_velocity.x``, roll = ``.y``, yaw = ``.z``, the same vector frame as its
accelerometer's ``ConvertAccelData``), positive by the right-hand rule about each axis's
positive direction. evo orders them as the device vector (pitch, roll, yaw) = (w·X̂, w·Ŷ,
w·Ẑ): the components of the angular velocity w along the *same three physical directions*
as the accelerometer's X (left), Y (forward) and Z (up). A component along a direction is a
projection, whatever the handedness of the set of directions, so the map is the same
matrix: if model x̂ = s_x·X̂ (and so on, the diagonal signs above), then
w_model_x = w·x̂ = s_x·(w·X̂) = s_x·pitch. Derivation for each case:

* left, ``along``: x̂ = −X̂, ŷ = Ŷ, ẑ = Ẑ, so w_model = (−pitch, +roll, +yaw);
* left, ``reversed`` (180° about z): x̂ = +X̂, ŷ = −Ŷ: (+pitch, −roll, +yaw);
* right arm: its model frame is the left's mirrored in Y and then y negated (a right-handed
  frame again; SPEC §2), with the unit on it mirrored too. Its accelerometer rows are the
  left's with x and y negated; an axial vector picks up the mirror's sign (−1) on every
  component and then the y flip, so the model's w on a right arm is the left one's with
  x and z negated (:func:`evo.arm.kinematics.sensor_angular_velocity`). The physical unit's
  directions are the accelerometer rows, so the device-to-model map is again the
  accelerometer's: ``along`` (+pitch, −roll, +yaw), ``reversed`` (−pitch, +roll, +yaw).

The map is diagonal, so each model axis is one device axis, with the same slow flag; a
reversed axis turns the 14-bit count c (zero 8192) into 16384 − c, exact because the
counts are clipped symmetrically to 1..16383 (:mod:`evo.arm.gyro`; a device count of 0,
saturated below that, becomes 16383). The sign convention is the one assumption not checked
on hardware here: turn a unit lying flat (buttons up) anticlockwise seen from above and its
yaw count must rise above 8192 (``tests/test_live_motionplus.py`` checks the model side of
that with the arm's kinematics).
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


def gyro_to_model(device: np.ndarray, side: str, mount: str = "along") -> np.ndarray:
    """M+ rates (..., 3) in device order (pitch, roll, yaw) to the model's sensor frame (the
    accelerometer's map; see the module docstring)."""
    return to_model(device, side, mount)


def gyro_counts_to_model(counts: np.ndarray, side: str, mount: str = "along") -> np.ndarray:
    """14-bit M+ counts (..., 3) in device order to model axes: a reversed axis is 16384 − c."""
    signs = np.diag(axis_map(side, mount))
    c = np.asarray(counts, dtype=np.int64)
    return np.where(signs > 0, c, np.minimum(16384 - c, 16383)).astype(np.int64)


def gyro_counts_to_device(counts: np.ndarray, side: str, mount: str = "along") -> np.ndarray:
    """Model-axis counts (..., 3) to the device's (the map is its own inverse)."""
    return gyro_counts_to_model(counts, side, mount)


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

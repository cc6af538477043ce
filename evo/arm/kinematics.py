"""Forward kinematics of the arm chain (thesis: "Pose definition", "Acceleration
calculations"; SPEC §2 with errata E1 and E2).

    J1 = Ry(a1) Rx(a2) Ry(a3 - a1)     (E1: the text's Y-X-Y, not the printed X-Y-X)
    J2 = Rz(a4)
    J3 = Ry(a5) Rz(a6) Rx(a7)          (E2: the printed singular middle matrix read as Rz)
    W3 = Rz(pi/2) T(x3, y3, z3)

    L1 = J1 W1 o,  L2 = J1 B1 J2 W2 o,  L3 = J1 B1 J2 B2 J3 W3 o
    O1 = R(J1) T1, O2 = R(J1 J2) T2,  O3 = R(J1 J2 J3 W3) T3    (Tn: mount tilt, identity nominally)
    elbow = J1 B1 o, wrist = J1 B1 J2 B2 o, tip = L3 + R(J1 J2 J3 W3) (0, object_length, 0)

:func:`sensor_angular_velocity` gives each unit's angular velocity in its own frame, exact
from the angles and their rates ([ω]× = Oᵀ dO/dt: what a gyro on the unit measures).

A right arm is the left arm mirrored in Y: positions M p and frames M O M with
M = diag(1, -1, 1), so its readings are the left arm's with Y negated.
All functions take stacks of poses, shape (N, 7), and are vectorised over N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evo.arm import rotations as rot
from evo.arm.geometry import ArmGeometry

_RZ90 = rot.matrix("z", np.pi / 2)  # printed: [[0,1,0],[-1,0,0],[0,0,1]]


@dataclass(frozen=True)
class Pose:
    """Sensor positions ``(N, 3, 3)`` [sensor, xyz], sensor frames ``(N, 3, 3, 3)``
    (columns are the sensor's axes in world coordinates) and end points ``(N, 3, 3)``
    [elbow, wrist, tip]."""

    sensors: np.ndarray
    frames: np.ndarray
    ends: np.ndarray


def _tilt(t: tuple[float, float, float]) -> np.ndarray:
    return rot.matrix("x", t[0]) @ rot.matrix("y", t[1]) @ rot.matrix("z", t[2])


def _as_poses(angles: np.ndarray) -> np.ndarray:
    a = np.asarray(angles, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.shape[-1] != 7:
        raise ValueError(f"poses need 7 angles, got shape {a.shape}")
    return a


def forward_kinematics(angles: np.ndarray, geometry: ArmGeometry) -> Pose:
    """Sensor positions, sensor frames and end points of each pose in ``angles`` (N, 7)."""
    a = _as_poses(angles)
    r1 = rot.matrix("y", a[:, 0]) @ rot.matrix("x", a[:, 1]) @ rot.matrix("y", a[:, 2] - a[:, 0])
    r12 = r1 @ rot.matrix("z", a[:, 3])
    r123 = r12 @ rot.matrix("y", a[:, 4]) @ rot.matrix("z", a[:, 5]) @ rot.matrix("x", a[:, 6])
    hand = r123 @ _RZ90
    m1, m2, m3 = (np.asarray(m) for m in geometry.mounts)
    b1 = np.array([0.0, geometry.upper_arm, 0.0])
    b2 = np.array([0.0, geometry.forearm, 0.0])
    elbow = r1 @ b1
    wrist = elbow + r12 @ b2
    l1 = r1 @ m1
    l2 = elbow + r12 @ m2
    l3 = wrist + hand @ m3
    tip = l3 + hand @ np.array([0.0, geometry.object_length, 0.0])
    t1, t2, t3 = (_tilt(t) for t in geometry.tilts)
    frames = np.stack([r1 @ t1, r12 @ t2, hand @ t3], axis=1)
    sensors = np.stack([l1, l2, l3], axis=1)
    ends = np.stack([elbow, wrist, tip], axis=1)
    if geometry.side == "right":
        sensors, frames, ends = _mirror_points(sensors), _mirror_frames(frames), _mirror_points(ends)
    return Pose(sensors=sensors, frames=frames, ends=ends)


def end_points(angles: np.ndarray, geometry: ArmGeometry) -> np.ndarray:
    """Elbow, wrist and tip positions, shape (N, 3, 3)."""
    return forward_kinematics(angles, geometry).ends


def _mirror_points(p: np.ndarray) -> np.ndarray:
    out = p.copy()
    out[..., 1] *= -1.0
    return out


def _mirror_frames(o: np.ndarray) -> np.ndarray:
    out = o.copy()
    out[..., 1, :] *= -1.0
    out[..., :, 1] *= -1.0
    return out


def sensor_jets(
    angles: np.ndarray, rates: np.ndarray, accels: np.ndarray, geometry: ArmGeometry
) -> rot.Jet:
    """Sensor positions, velocities and accelerations in world coordinates, each (N, 3, 3).

    Exact: the chain rule through the joint angles carried by :func:`rotations.apply_jet`,
    from the angles, their first (``rates``) and second (``accels``) time derivatives.
    """
    jets = _sensor_jets_first(_as_poses(angles).T, _as_poses(rates).T, _as_poses(accels).T, geometry)
    out = tuple(np.ascontiguousarray(j.transpose(2, 1, 0)) for j in jets)
    if geometry.side == "right":
        out = tuple(_mirror_points(j) for j in out)
    return out


def _sensor_jets_first(a: np.ndarray, da: np.ndarray, dda: np.ndarray, geometry: ArmGeometry) -> rot.Jet:
    """Left-arm sensor jets in components-first layout (3 xyz, 3 sensors, N) from (7, N) angles."""
    n = a.shape[1]

    def ang(i: int) -> rot.Jet:
        return a[i], da[i], dda[i]

    def const(v: np.ndarray) -> rot.Jet:
        return np.repeat(np.asarray(v, float)[:, None], n, axis=1), np.zeros((3, n)), np.zeros((3, n))

    m1, m2, m3 = (np.asarray(m) for m in geometry.mounts)
    hand = const(_RZ90 @ m3)
    for axis, i in (("x", 6), ("z", 5), ("y", 4)):
        hand = rot.apply_jet(axis, ang(i), hand)
    hand[0][1] += geometry.forearm
    stack = tuple(np.stack([f, h], axis=1) for f, h in zip(const(m2), hand))  # (3, 2, N)
    stack = rot.apply_jet("z", ang(3), stack)
    stack[0][1] += geometry.upper_arm
    stack = tuple(np.concatenate([u[:, None, :], s], axis=1) for u, s in zip(const(m1), stack))
    stack = rot.apply_jet("y", (a[2] - a[0], da[2] - da[0], dda[2] - dda[0]), stack)
    stack = rot.apply_jet("x", ang(1), stack)
    return rot.apply_jet("y", ang(0), stack)


def _to_sensor_frames(a: np.ndarray, v: np.ndarray, geometry: ArmGeometry) -> np.ndarray:
    """O_n^T v_n for world vectors v (3 xyz, 3 sensors, N) of a left arm with angles (7, N)."""
    c, s = np.cos(a), np.sin(a)
    tw = a[2] - a[0]
    v = rot.apply_first("y", c[0], -s[0], v)
    v = rot.apply_first("x", c[1], -s[1], v)
    v = rot.apply_first("y", np.cos(tw), -np.sin(tw), v)
    v[:, 1:] = rot.apply_first("z", c[3], -s[3], v[:, 1:])
    v3 = v[:, 2]
    for axis, i in (("y", 4), ("z", 5), ("x", 6)):
        v3 = rot.apply_first(axis, c[i], -s[i], v3)
    v[:, 2] = _RZ90.T @ v3
    for k, t in enumerate(geometry.tilts):
        if any(t):
            v[:, k] = _tilt(t).T @ v[:, k]
    return v


def sensor_readings_first(
    a: np.ndarray, da: np.ndarray, dda: np.ndarray, geometry: ArmGeometry, gravity: float = 9.81
) -> np.ndarray:
    """Exact readings ``O_n^T (g + a_n)`` (3 xyz, 3 sensors, N) from angle-first (7, N) arrays."""
    acc = _sensor_jets_first(a, da, dda, geometry)[2]
    acc[2] += gravity
    out = _to_sensor_frames(a, acc, geometry)
    if geometry.side == "right":
        out[1] *= -1.0
    return out


def sensor_readings(
    angles: np.ndarray, rates: np.ndarray, accels: np.ndarray, geometry: ArmGeometry,
    gravity: float = 9.81,
) -> np.ndarray:
    """Exact readings ``O_n^T (g + a_n)`` in m/s², shape (N, 3, 3).

    The same quantity as ``readings_from_motion(forward_kinematics(...).frames, sensor_jets(...)[2])``,
    computed without matrices.
    """
    a, da, dda = (np.ascontiguousarray(_as_poses(x).T) for x in (angles, rates, accels))
    return sensor_readings_first(a, da, dda, geometry, gravity).transpose(2, 1, 0).copy()


#: The sensor frames' rotation chains (before the constant mounts, the hand's Rz(π/2) and the
#: tilts): per sensor, (axis, coefficients c) with the factor's angle θ = c · a (issue 13).
_UNIT = np.eye(7)
_CHAINS: tuple[tuple[tuple[str, np.ndarray], ...], ...] = (
    (("y", _UNIT[0]), ("x", _UNIT[1]), ("y", _UNIT[2] - _UNIT[0])),
    (("y", _UNIT[0]), ("x", _UNIT[1]), ("y", _UNIT[2] - _UNIT[0]), ("z", _UNIT[3])),
    (("y", _UNIT[0]), ("x", _UNIT[1]), ("y", _UNIT[2] - _UNIT[0]), ("z", _UNIT[3]),
     ("y", _UNIT[4]), ("z", _UNIT[5]), ("x", _UNIT[6])),
)
_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def _d_matrix(axis: str, angle: np.ndarray) -> np.ndarray:
    """dR/dθ of the printed rotation matrix: R(θ + π/2) with its constant 1 made 0."""
    d = rot.matrix(axis, angle + np.pi / 2)
    i = _AXIS_INDEX[axis]
    d[..., i, i] = 0.0
    return d


def sensor_angular_velocity(angles: np.ndarray, rates: np.ndarray, geometry: ArmGeometry) -> np.ndarray:
    """Each sensor's angular velocity in its own frame, exact from the angles and their rates
    (N, 7): ω with [ω]× = Oᵀ dO/dt, shape (N, 3 sensors, 3 axes), rad/s (what a gyroscope on the
    unit measures; issue 13). The derivative of each frame's chain is the product rule over
    its elementary rotations; a right arm is the mirrored left one."""
    a, da = _as_poses(angles), _as_poses(rates)
    consts = (_tilt(geometry.tilts[0]), _tilt(geometry.tilts[1]), _RZ90 @ _tilt(geometry.tilts[2]))
    out = np.empty((len(a), 3, 3))
    for k, (chain, tail) in enumerate(zip(_CHAINS, consts)):
        theta = [a @ c for _, c in chain]
        rate = [da @ c for _, c in chain]
        mats = [rot.matrix(ax, th) for (ax, _), th in zip(chain, theta)]
        o = mats[0]
        for m in mats[1:]:
            o = o @ m
        do = np.zeros_like(o)
        for j, ((ax, _), th, w) in enumerate(zip(chain, theta, rate)):
            left = np.broadcast_to(np.eye(3), o.shape).copy()
            for m in mats[:j]:
                left = left @ m
            right = np.broadcast_to(np.eye(3), o.shape).copy()
            for m in mats[j + 1:]:
                right = right @ m
            do += left @ (_d_matrix(ax, th) * w[:, None, None]) @ right
        o, do = o @ tail, do @ tail
        if geometry.side == "right":
            m = np.diag([1.0, -1.0, 1.0])
            o, do = m @ o @ m, m @ do @ m
        s = np.swapaxes(o, -1, -2) @ do
        out[:, k] = 0.5 * np.stack([s[:, 2, 1] - s[:, 1, 2], s[:, 0, 2] - s[:, 2, 0], s[:, 1, 0] - s[:, 0, 1]], axis=1)
    return out

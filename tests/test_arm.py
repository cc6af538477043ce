"""Arm model (SPEC §2, errata E1 and E2)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from evo.arm import ArmGeometry, forward_kinematics, readings_from_motion, sensor_jets
from evo.arm import rotations as rot
from evo.arm.kinematics import sensor_readings

GEOM = ArmGeometry()
poses = arrays(np.float64, (7,), elements=st.floats(-4.0, 4.0, allow_nan=False))


def homogeneous(r: np.ndarray | None = None, t=(0.0, 0.0, 0.0)) -> np.ndarray:
    m = np.eye(4)
    if r is not None:
        m[:3, :3] = r
    m[:3, 3] = t
    return m


def literal_chain(a: np.ndarray, g: ArmGeometry) -> dict[str, np.ndarray]:
    """The SPEC's 4x4 chain, multiplied out literally (independent of evo.arm.kinematics)."""
    R = {ax: (lambda v, ax=ax: homogeneous(rot.matrix(ax, v))) for ax in "xyz"}
    J1 = R["y"](a[0]) @ R["x"](a[1]) @ R["y"](a[2] - a[0])
    B1, W1 = homogeneous(t=(0, g.upper_arm, 0)), homogeneous(t=g.mount_upper)
    J2 = R["z"](a[3])
    B2, W2 = homogeneous(t=(0, g.forearm, 0)), homogeneous(t=g.mount_fore)
    J3 = R["y"](a[4]) @ R["z"](a[5]) @ R["x"](a[6])
    W3 = homogeneous(np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float)) @ homogeneous(t=g.mount_hand)
    o = np.array([0, 0, 0, 1.0])
    L3 = J1 @ B1 @ J2 @ B2 @ J3 @ W3 @ o
    O3 = (J1 @ J2 @ J3 @ W3)[:3, :3]
    return {
        "L1": (J1 @ W1 @ o)[:3], "L2": (J1 @ B1 @ J2 @ W2 @ o)[:3], "L3": L3[:3],
        "O1": J1[:3, :3], "O2": (J1 @ J2)[:3, :3], "O3": O3,
        "elbow": (J1 @ B1 @ o)[:3], "wrist": (J1 @ B1 @ J2 @ B2 @ o)[:3],
        "tip": L3[:3] + O3 @ np.array([0, g.object_length, 0]),
    }


def test_printed_rotation_convention():
    np.testing.assert_allclose(rot.matrix("z", np.pi / 2), [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)
    c, s = np.cos(0.3), np.sin(0.3)
    np.testing.assert_allclose(rot.matrix("x", 0.3), [[1, 0, 0], [0, c, s], [0, -s, c]])
    np.testing.assert_allclose(rot.matrix("y", 0.3), [[c, 0, s], [0, 1, 0], [-s, 0, c]])


@settings(max_examples=60, deadline=None)
@given(poses)
def test_kinematics_equal_the_literal_4x4_chain(a):
    pose = forward_kinematics(a, GEOM)
    ref = literal_chain(a, GEOM)
    for n in range(3):
        np.testing.assert_allclose(pose.sensors[0, n], ref[f"L{n + 1}"], atol=1e-12)
        np.testing.assert_allclose(pose.frames[0, n], ref[f"O{n + 1}"], atol=1e-12)
    for k, name in enumerate(("elbow", "wrist", "tip")):
        np.testing.assert_allclose(pose.ends[0, k], ref[name], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(poses, st.floats(-6.0, 6.0))
def test_e1_a3_leaves_the_elbow_where_it_is(a, a3):
    b = a.copy()
    b[2] = a3
    np.testing.assert_allclose(forward_kinematics(a, GEOM).ends[0, 0], forward_kinematics(b, GEOM).ends[0, 0], atol=1e-12)


def test_e1_a3_does_move_the_forearm():
    a = np.array([0.0, 0.5, 0.0, 1.0, 0, 0, 0])
    b = a.copy()
    b[2] = 0.7
    assert np.linalg.norm(forward_kinematics(a, GEOM).ends[0, 1] - forward_kinematics(b, GEOM).ends[0, 1]) > 0.05


def test_zero_pose_is_the_arm_straight_out_along_y():
    ends = forward_kinematics(np.zeros(7), GEOM).ends[0]
    np.testing.assert_allclose(ends[0], [0, 0.30, 0], atol=1e-15)
    np.testing.assert_allclose(ends[1], [0, 0.57, 0], atol=1e-15)
    # the held object points forward, perpendicular to the forearm (W3 = Rz(pi/2))
    np.testing.assert_allclose(ends[2], [0.5, 0.57 + 0.08, 0], atol=1e-15)


def test_a2_half_pi_hangs_the_upper_arm_down():
    a = np.zeros(7)
    a[1] = np.pi / 2
    np.testing.assert_allclose(forward_kinematics(a, GEOM).ends[0, 0], [0, 0, -0.30], atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(poses)
def test_frames_are_orthonormal_rotations(a):
    g = replace(GEOM, tilt_fore=(0.1, -0.2, 0.05))
    for side in ("left", "right"):
        frames = forward_kinematics(a, replace(g, side=side)).frames[0]
        for o in frames:
            np.testing.assert_allclose(o.T @ o, np.eye(3), atol=1e-12)
            assert np.linalg.det(o) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(poses, poses, poses)
def test_right_arm_is_the_exact_mirror_of_the_left(a, da, dda):
    left, right = GEOM, replace(GEOM, side="right")
    m = np.diag([1.0, -1.0, 1.0])
    pl, pr = forward_kinematics(a, left), forward_kinematics(a, right)
    np.testing.assert_array_equal(pr.sensors, pl.sensors @ m)
    np.testing.assert_array_equal(pr.ends, pl.ends @ m)
    np.testing.assert_array_equal(pr.frames, m @ pl.frames @ m)
    rl = sensor_readings(a[None], da[None], dda[None], left)
    rr = sensor_readings(a[None], da[None], dda[None], right)
    np.testing.assert_array_equal(rr, rl @ m)


@settings(max_examples=30, deadline=None)
@given(poses, poses, poses)
def test_fast_readings_equal_the_matrix_form(a, da, dda):
    g = replace(GEOM, tilt_hand=(0.05, 0.1, -0.2))
    expected = readings_from_motion(forward_kinematics(a, g).frames, sensor_jets(a[None], da[None], dda[None], g)[2])
    np.testing.assert_allclose(sensor_readings(a[None], da[None], dda[None], g), expected, atol=1e-9)


def test_geometry_validation():
    with pytest.raises(ValueError, match="upper_arm"):
        ArmGeometry(upper_arm=-0.3)
    with pytest.raises(ValueError, match="side"):
        ArmGeometry(side="middle")

"""Each sensor's angular velocity from the angles and their rates against a central
difference of the sensor frames (issue 13, first piece: what a gyro on each unit measures;
evo/arm/kinematics.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.arm.kinematics import forward_kinematics, sensor_angular_velocity


@pytest.mark.parametrize("side", ["left", "right"])
def test_angular_velocity_equals_a_central_difference_of_the_frames(side):
    rng = np.random.default_rng(4)
    geometry = replace(DEFAULT_GEOMETRY, side=side, tilt_hand=(0.05, -0.02, 0.03), tilt_upper=(0.01, 0.0, -0.04))
    a0, v, acc = rng.uniform(-1.5, 1.5, (3, 50, 7))
    t, h = 0.4, 1e-5

    def angles(s: float) -> np.ndarray:
        return a0 + v * s + 0.5 * acc * s * s

    w = sensor_angular_velocity(angles(t), v + acc * t, geometry)
    o_minus, o, o_plus = (forward_kinematics(angles(s), geometry).frames for s in (t - h, t, t + h))
    s = np.swapaxes(o, -1, -2) @ ((o_plus - o_minus) / (2 * h))
    fd = 0.5 * np.stack([s[..., 2, 1] - s[..., 1, 2], s[..., 0, 2] - s[..., 2, 0], s[..., 1, 0] - s[..., 0, 1]], axis=-1)
    rel = np.linalg.norm(w - fd, axis=-1) / np.maximum(np.linalg.norm(fd, axis=-1), 1e-9)
    assert rel.max() < 1e-6
    assert np.abs(w).max() > 0.5  # the units do turn


def test_a_unit_at_rest_turns_not_and_one_joint_turns_its_own_axis():
    a = np.random.default_rng(1).uniform(-1, 1, (5, 7))
    assert np.abs(sensor_angular_velocity(a, np.zeros((5, 7)), DEFAULT_GEOMETRY)).max() == 0.0
    rates = np.zeros((5, 7))
    rates[:, 6] = 2.0  # only the wrist's last angle moves: only the hand unit turns, at 2 rad/s
    w = sensor_angular_velocity(a, rates, DEFAULT_GEOMETRY)
    assert np.abs(w[:, :2]).max() == 0.0
    np.testing.assert_allclose(np.linalg.norm(w[:, 2], axis=-1), 2.0, rtol=1e-12)

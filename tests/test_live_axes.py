"""The axis map: a unit lying flat, on its side and on its end reads the way the model's
sensor frame says (evo.arm.kinematics), for the arm poses that put it there."""

from __future__ import annotations

import numpy as np
import pytest

from evo.arm.geometry import DEFAULT_GEOMETRY
from evo.arm.kinematics import sensor_readings
from evo.arm.sensor import G
from evo.live.axes import axis_map, to_device, to_model
from dataclasses import replace


def still(angles, side="left"):
    a = np.array([angles], dtype=float)
    return sensor_readings(a, np.zeros_like(a), np.zeros_like(a), replace(DEFAULT_GEOMETRY, side=side))[0]


def device_at_rest(up_axis: int, sign: float) -> np.ndarray:
    """What a unit at rest reads (g) when its axis ``up_axis`` points up (sign +1) or down (-1)."""
    g = np.zeros(3)
    g[up_axis] = sign
    return g


def test_flat_left_upper_arm():
    # arm stretched sideways (all angles 0): the upper-arm unit lies flat, buttons up -> device Z reads +1 g
    model = to_model(device_at_rest(2, 1.0) * G, "left", "along")
    assert np.allclose(model, still([0] * 7)[0], atol=1e-9)


def test_on_its_side_left_upper_arm():
    # twist the stretched arm by a3 = +90°: buttons face forward, the IR end still points out along the arm.
    # Looking at the face with the IR end pointing away, the unit's left (+X) is then straight up: X reads +1 g.
    model = to_model(device_at_rest(0, 1.0) * G, "left", "along")
    assert np.allclose(model, still([0, 0, np.pi / 2, 0, 0, 0, 0])[0], atol=1e-9)


def test_on_its_end_left_upper_arm():
    # upper arm hanging (a2 = 90°): the IR end points down -> device Y reads -1 g
    model = to_model(device_at_rest(1, -1.0) * G, "left", "along")
    assert np.allclose(model, still([0, np.pi / 2, 0, 0, 0, 0, 0])[0], atol=1e-9)


def test_hand_held_pointing_forward():
    # the remote held pointing forward, buttons up (all angles 0): flat -> Z reads +1 g
    assert np.allclose(to_model(device_at_rest(2, 1.0) * G, "left"), still([0] * 7)[2], atol=1e-9)


def test_right_arm_on_its_side():
    # right arm stretched sideways, twisted so the buttons face forward: the IR end points to the subject's
    # right, so the unit's left (+X) points down: X reads -1 g. (The mirror of the left-arm case.)
    model = to_model(device_at_rest(0, -1.0) * G, "right", "along")
    assert np.allclose(model, still([0, 0, np.pi / 2, 0, 0, 0, 0], side="right")[0], atol=1e-9)


def test_reversed_mount_on_its_end():
    # hanging upper arm, unit strapped with the IR end towards the shoulder: the IR end points up, Y reads +1 g
    model = to_model(device_at_rest(1, 1.0) * G, "left", "reversed")
    assert np.allclose(model, still([0, np.pi / 2, 0, 0, 0, 0, 0])[0], atol=1e-9)


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("mount", ["along", "reversed"])
def test_maps_are_reflections_and_invert(side, mount):
    a = axis_map(side, mount)
    assert np.isclose(np.linalg.det(a), -1.0)  # left-handed device frame -> right-handed model frame
    v = np.array([[0.1, -0.2, 0.9]])
    assert np.allclose(to_device(to_model(v, side, mount), side, mount), v)

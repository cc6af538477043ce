"""Arm geometry and joint limits (thesis: "Pose definition"; SPEC §2).

Lengths in metres, angles in radians. The thesis gives no joint limits; the ones here are
anatomical guesses for a left arm in the model's own angles, documented in
``docs/model.md`` with their sign conventions. They bound the simulator's poses and are the
default bounds ``u_n, v_n`` of the domain term.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

Vec3 = tuple[float, float, float]

ANGLE_NAMES: tuple[str, ...] = ("a1", "a2", "a3", "a4", "a5", "a6", "a7")
SENSOR_NAMES: tuple[str, ...] = ("upper", "fore", "hand")
END_POINT_NAMES: tuple[str, ...] = ("elbow", "wrist", "tip")


@dataclass(frozen=True)
class JointLimits:
    """Lower and upper bound of each of the seven angles (radians).

    a1: direction of the upper arm's swing around the Y axis (0: down, -pi/2: forward,
    -pi: up, +pi/2: back); a2: angle between upper arm and the Y axis; a3: upper-arm twist;
    a4: elbow flexion (positive bends the forearm forward from the stretched arm);
    a5: forearm twist; a6: wrist flexion; a7: wrist deviation.
    """

    lower: tuple[float, ...] = (-2.8, 0.0, -1.4, 0.0, -1.4, -1.0, -0.5)
    upper: tuple[float, ...] = (0.8, 2.0, 1.4, 2.5, 1.4, 1.0, 0.5)

    def __post_init__(self) -> None:
        if len(self.lower) != 7 or len(self.upper) != 7:
            raise ValueError("joint limits need 7 lower and 7 upper bounds")
        for name, lo, hi in zip(ANGLE_NAMES, self.lower, self.upper):
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"joint limit of {name}: need finite lower < upper, got {lo}, {hi}")


DEFAULT_LIMITS = JointLimits()

#: The calibration pose (issue 13): upper arm and forearm hanging straight down, the held
#: remote pointing forward (+x), horizontal. A stream that starts with it gives an
#: estimator the arm's absolute heading, which accelerometers cannot see.
CALIBRATION_POSE: tuple[float, ...] = (0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ArmGeometry:
    """Limb lengths, sensor mounts and the held object (SPEC §2).

    Attributes:
        upper_arm: l1, shoulder to elbow.
        forearm: l2, elbow to wrist.
        mount_upper: (x1, y1, z1) of W1 in the upper-arm frame (printed: y1 = l1/2).
        mount_fore: (x2, y2, z2) of W2 in the forearm frame (printed: y2 = l2/2).
        mount_hand: (x3, y3, z3) of W3's translation, applied after W3's fixed Rz(pi/2);
            (-0.08, 0, 0) puts the hand-held WiiMote 8 cm past the wrist along the forearm.
        tilt_upper, tilt_fore, tilt_hand: a mount's rotation error (Rx Ry Rz angles, applied
            in the sensor's own frame); zero on a nominal arm.
        object_length: the held object; the tip is L3 + O3 (0, object_length, 0).
        side: "left" is the model's own space; "right" is its mirror in Y.
        limits: joint limits, bounding simulated poses.
    """

    upper_arm: float = 0.30
    forearm: float = 0.27
    mount_upper: Vec3 = (0.0, 0.15, 0.04)
    mount_fore: Vec3 = (0.0, 0.135, 0.04)
    mount_hand: Vec3 = (-0.08, 0.0, 0.0)
    tilt_upper: Vec3 = (0.0, 0.0, 0.0)
    tilt_fore: Vec3 = (0.0, 0.0, 0.0)
    tilt_hand: Vec3 = (0.0, 0.0, 0.0)
    object_length: float = 0.5
    side: Literal["left", "right"] = "left"
    limits: JointLimits = field(default_factory=JointLimits)

    def __post_init__(self) -> None:
        for name in ("upper_arm", "forearm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.05 <= value <= 1.0):
                raise ValueError(f"{name} must be between 0.05 and 1.0 m, got {value}")
        if not (math.isfinite(self.object_length) and 0.0 <= self.object_length <= 3.0):
            raise ValueError(f"object_length must be between 0 and 3 m, got {self.object_length}")
        if self.side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {self.side!r}")
        for name in ("mount_upper", "mount_fore", "mount_hand", "tilt_upper", "tilt_fore", "tilt_hand"):
            value = getattr(self, name)
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"{name} must be 3 finite numbers, got {value}")
            object.__setattr__(self, name, tuple(float(v) for v in value))

    @property
    def mounts(self) -> tuple[Vec3, Vec3, Vec3]:
        return (self.mount_upper, self.mount_fore, self.mount_hand)

    @property
    def tilts(self) -> tuple[Vec3, Vec3, Vec3]:
        return (self.tilt_upper, self.tilt_fore, self.tilt_hand)

    def nominal(self) -> "ArmGeometry":
        """The same arm without mount tilts: what an estimator assumes."""
        zero = (0.0, 0.0, 0.0)
        return replace(self, tilt_upper=zero, tilt_fore=zero, tilt_hand=zero)

    def scaled(self, upper_arm: float, forearm: float) -> "ArmGeometry":
        """Another arm size with the mounts kept at the same fraction of each bone."""
        mu, mf = self.mount_upper, self.mount_fore
        return replace(
            self,
            upper_arm=upper_arm,
            forearm=forearm,
            mount_upper=(mu[0], mu[1] * upper_arm / self.upper_arm, mu[2]),
            mount_fore=(mf[0], mf[1] * forearm / self.forearm, mf[2]),
        )


DEFAULT_GEOMETRY = ArmGeometry()

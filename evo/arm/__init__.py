"""The 7-angle arm model (thesis: "Pose definition"; SPEC §2–3)."""

from evo.arm.geometry import ANGLE_NAMES, END_POINT_NAMES, SENSOR_NAMES, ArmGeometry, JointLimits, DEFAULT_GEOMETRY, DEFAULT_LIMITS
from evo.arm.kinematics import forward_kinematics, end_points, sensor_jets
from evo.arm.sensor import G, GRAVITY, readings_from_motion, quantise, dequantise

__all__ = [
    "ANGLE_NAMES", "END_POINT_NAMES", "SENSOR_NAMES", "ArmGeometry", "JointLimits", "DEFAULT_GEOMETRY", "DEFAULT_LIMITS",
    "forward_kinematics", "end_points", "sensor_jets",
    "G", "GRAVITY", "readings_from_motion", "quantise", "dequantise",
]

"""What the estimator needs of a config and an arm, as plain numbers (SPEC §5).

Both implementations of the estimator (the plain-Python reference and the compiled
kernel) read the same :class:`Params`, so they cannot disagree on what a setting means.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.arm.kinematics import _RZ90
from evo.estimator.climber.config import ALL_TERMS, ClimberEstimatorConfig

#: A candidate must beat the current error by this relative margin to be taken. Moves of
#: exactly 2π (or any move the error cannot see) change the error by rounding only; this
#: makes such ties keep the current pose in both implementations alike.
TIE_RTOL = 1e-12
#: Readings shorter than this (m/s²) have no direction: free fall. The static term then
#: compares against the zero vector, a constant, instead of dividing by ~0.
MIN_READING = 1e-9

STATIC, DOMAIN, SMOOTH0, SMOOTH1, DYNAMIC, GYRO = range(6)
ALIGN_CURRENT, ALIGN_CENTRED = 0, 1


@dataclass(frozen=True, eq=False)
class Params:
    """Arrays of a config and an arm, shaped for the kernels.

    weight (6,), exponent (6,), components (6, 7) (sensor terms use the first 3),
    active (6,) bool (the thesis's five terms, then the gyro term), gyro_calibration (s), lower/upper (7,), lengths (l1, l2), mounts (3, 3) with the hand
    mount already turned by W3's Rz(pi/2), climber settings, alignment and mirror flags.
    """

    weight: np.ndarray
    exponent: np.ndarray
    components: np.ndarray
    active: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    l1: float
    l2: float
    mounts: np.ndarray
    first_step: float
    halvings: int
    passes: int
    start_pose: np.ndarray
    stateless: bool
    alignment: int
    mirror: bool
    gyro_calibration: float = 0.0


def make_params(config: ClimberEstimatorConfig, geometry: ArmGeometry) -> Params:
    n = len(ALL_TERMS)
    weight = np.zeros(n)
    exponent = np.ones(n)
    components = np.zeros((n, 7))
    active = np.zeros(n, dtype=np.bool_)
    for i, name in enumerate(ALL_TERMS):
        term = config.term(name)
        weight[i], exponent[i] = term.weight, term.exponent
        components[i, : len(term.components)] = term.components
        active[i] = term.active
    mounts = np.array(geometry.mounts, dtype=float)
    mounts[2] = _RZ90 @ mounts[2]
    c = config.climber
    return Params(
        weight=weight, exponent=exponent, components=components, active=active,
        lower=np.array(config.bounds.lower, float), upper=np.array(config.bounds.upper, float),
        l1=float(geometry.upper_arm), l2=float(geometry.forearm), mounts=mounts,
        first_step=float(c.first_step), halvings=int(c.halvings), passes=int(c.passes),
        start_pose=np.array(c.start_pose, float), stateless=bool(c.stateless),
        alignment=ALIGN_CENTRED if config.alignment == "centred" else ALIGN_CURRENT,
        mirror=geometry.side == "right", gyro_calibration=float(config.gyro_calibration),
    )

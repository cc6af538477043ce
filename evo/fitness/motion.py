"""Hermite motion generation (thesis: "Sample generation", "Acceleration calculations";
SPEC §4 with erratum E3).

A motion is a chain of movements: from the current pose s to a target e drawn inside the
joint limits, in a movement time T drawn from the regime's range, along
``a(t) = s + (e - s) h(t / T)`` with ``h(u) = 3u² - 2u³`` (E3). Velocity is zero at both
ends of each movement, so it is continuous across movements; angular velocity and
acceleration follow exactly from h' and h''.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evo.arm.geometry import JointLimits


def hermite(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """h(u) = 3u² - 2u³ and its first two derivatives with respect to u."""
    return u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u), 6.0 - 12.0 * u


@dataclass(frozen=True)
class MovementPlan:
    """Start times (K,), durations (K,), start poses (K, 7) and end poses (K, 7)."""

    starts: np.ndarray
    durations: np.ndarray
    poses_from: np.ndarray
    poses_to: np.ndarray

    def __post_init__(self) -> None:
        # Angle-first copies: gathering along a contiguous last axis is what keeps
        # evaluate_plan cheap.
        object.__setattr__(self, "_from_t", np.ascontiguousarray(self.poses_from.T))
        object.__setattr__(self, "_delta_t", np.ascontiguousarray((self.poses_to - self.poses_from).T))


def plan_movements(
    rng: np.random.Generator,
    limits: JointLimits,
    duration: float,
    t_range: tuple[float, float],
) -> MovementPlan:
    """Draw enough movements to cover ``duration`` seconds, all from ``rng``.

    The number of draws depends only on the arguments, so the stream is reproducible.
    """
    lo, hi = np.asarray(limits.lower), np.asarray(limits.upper)
    k = int(np.ceil(duration / t_range[0])) + 2
    first = rng.uniform(lo, hi)
    targets = rng.uniform(lo, hi, size=(k, 7))
    if t_range[0] == t_range[1]:
        durations = np.full(k, float(t_range[0]))
    else:
        durations = rng.uniform(t_range[0], t_range[1], size=k)
    poses_from = np.vstack([first, targets[:-1]])
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    return MovementPlan(starts=starts, durations=durations, poses_from=poses_from, poses_to=targets)


def evaluate_plan(plan: MovementPlan, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angles, angular velocities and angular accelerations at times ``t``, each (7, N)
    (angle-first: the layout the vectorised kinematics use)."""
    idx = np.searchsorted(plan.starts, t, side="right") - 1
    T = plan.durations[idx]
    u = np.clip((t - plan.starts[idx]) / T, 0.0, 1.0)
    h, h1, h2 = hermite(u)
    s = plan._from_t[:, idx]
    delta = plan._delta_t[:, idx]
    inv_t = 1.0 / T
    return s + delta * h, delta * (h1 * inv_t), delta * (h2 * inv_t * inv_t)


def with_calibration(plan: MovementPlan, pose: np.ndarray, hold: float) -> MovementPlan:
    """The plan held at ``pose`` for ``hold`` seconds, then its movements from ``pose`` on
    (the first movement starts from it instead of its drawn start; issue 13). The motion
    keeps its duration: movements past the end are simply not reached."""
    starts = np.concatenate([[0.0], plan.starts + hold])
    durations = np.concatenate([[hold], plan.durations])
    poses_from = np.vstack([pose, pose, plan.poses_from[1:]])
    poses_to = np.vstack([pose, plan.poses_to])
    return MovementPlan(starts=starts, durations=durations, poses_from=poses_from, poses_to=poses_to)

"""Heading-aligned end-point errors: the part of the error an accelerometer can observe
(SPEC §3, §6; issue 11).

Every reading is ``O_nᵀ (g + a_n)``. Turning the whole arm about the vertical through the
shoulder by a rotation ``Rz`` maps ``O_n → Rz O_n`` and ``a_n → Rz a_n`` and leaves
``g`` alone, so it leaves every reading unchanged: the arm's heading (its rotation about
the vertical) cannot be known from the readings alone. Per frame, the rotation about the
vertical through the shoulder (the origin) that best maps the estimated elbow, wrist and
tip onto the true ones is found in closed form (2-D Procrustes on the horizontal
components, equal weights):

    θ = atan2( Σ_k (e_k × t_k)_z , Σ_k (e_k · t_k)_xy )

and the aligned errors are the distances ``|R(θ) e_k − t_k|``. The heading error is |θ|
(degrees). The statistics are kept as sums, like :class:`evo.fitness.metrics.ErrorSums`,
so scenarios combine exactly. These quantities are separate from
:data:`evo.fitness.metrics.QUANTITIES`, whose order fixes the columns of a run's
``evaluations.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from evo.arm.geometry import ArmGeometry
from evo.arm.kinematics import end_points
from evo.fitness.metrics import STATISTICS

ALIGNED_QUANTITIES: tuple[str, ...] = (
    "aligned_elbow", "aligned_wrist", "aligned_tip", "aligned_positions", "heading",
)
ALIGNED_UNITS: dict[str, str] = {
    "aligned_elbow": "m", "aligned_wrist": "m", "aligned_tip": "m", "aligned_positions": "m", "heading": "deg",
}
#: The raw quantity each aligned one is the observable part of (for raw/aligned pairs in tables).
RAW_OF: dict[str, str] = {
    "aligned_elbow": "elbow", "aligned_wrist": "wrist", "aligned_tip": "tip", "aligned_positions": "positions",
}


def heading_angles(true_ends: np.ndarray, est_ends: np.ndarray) -> np.ndarray:
    """Per frame, the angle θ (rad, counter-clockwise seen from above) of the rotation about
    the vertical through the origin that best maps ``est_ends`` (N, K, 3) onto ``true_ends``.

    Minimises Σ_k |R(θ) e_k − t_k|²; only the horizontal components depend on θ. Frames
    where every estimated point is on the vertical get θ = 0 (atan2(0, 0)).
    """
    e, t = np.asarray(est_ends, float), np.asarray(true_ends, float)
    cross = (e[..., 0] * t[..., 1] - e[..., 1] * t[..., 0]).sum(-1)
    dot = (e[..., 0] * t[..., 0] + e[..., 1] * t[..., 1]).sum(-1)
    return np.arctan2(cross, dot)


def rotate_about_vertical(points: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Points (N, K, 3) turned by θ (N,) about the vertical through the origin (counter-clockwise)."""
    p = np.asarray(points, float)
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    out = p.copy()
    out[..., 0] = c * p[..., 0] - s * p[..., 1]
    out[..., 1] = s * p[..., 0] + c * p[..., 1]
    return out


def aligned_frame_errors(true_angles: np.ndarray, est_angles: np.ndarray,
                         geometry: ArmGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Heading-aligned end-point distances (N, 3) in m and the heading error (N,) in degrees."""
    t = end_points(true_angles, geometry)
    e = end_points(est_angles, geometry)
    theta = heading_angles(t, e)
    dist = np.linalg.norm(rotate_about_vertical(e, theta) - t, axis=2)
    return dist, np.degrees(np.abs(theta))


@dataclass(frozen=True)
class AlignedSums:
    """Sums of absolute and squared aligned errors over frames, one entry per aligned quantity."""

    abs_sum: np.ndarray
    sq_sum: np.ndarray
    frames: int

    @staticmethod
    def zero() -> "AlignedSums":
        n = len(ALIGNED_QUANTITIES)
        return AlignedSums(np.zeros(n), np.zeros(n), 0)

    @staticmethod
    def of(dist: np.ndarray, heading_deg: np.ndarray) -> "AlignedSums":
        sq = dist * dist
        abs_sum = np.concatenate([dist.sum(0), [dist.mean(1).sum(), heading_deg.sum()]])
        sq_sum = np.concatenate([sq.sum(0), [sq.mean(1).sum(), (heading_deg * heading_deg).sum()]])
        return AlignedSums(abs_sum=abs_sum, sq_sum=sq_sum, frames=len(dist))

    def __add__(self, other: "AlignedSums") -> "AlignedSums":
        return AlignedSums(self.abs_sum + other.abs_sum, self.sq_sum + other.sq_sum, self.frames + other.frames)

    def value(self, quantity: str, statistic: str) -> float:
        i = ALIGNED_QUANTITIES.index(quantity)
        sums = self.abs_sum if statistic == "mae" else self.sq_sum
        return float(sums[i] / self.frames)

    def as_dict(self) -> dict[str, float]:
        """Flat {"<quantity>_<statistic>": value}."""
        return {f"{q}_{s}": self.value(q, s) for q in ALIGNED_QUANTITIES for s in STATISTICS}

    def table(self) -> pd.DataFrame:
        """One row an aligned quantity: mae, mse and the unit."""
        rows = [{"quantity": q, "mae": self.value(q, "mae"), "mse": self.value(q, "mse"),
                 "unit": ALIGNED_UNITS[q]} for q in ALIGNED_QUANTITIES]
        return pd.DataFrame(rows).set_index("quantity")


def aligned_error_sums(true_angles: np.ndarray, est_angles: np.ndarray, geometry: ArmGeometry) -> AlignedSums:
    return AlignedSums.of(*aligned_frame_errors(true_angles, est_angles, geometry))


def constant_heading_mae(true_angles: np.ndarray, est_angles: np.ndarray, geometry: ArmGeometry) -> float:
    """Pooled end-point MAE after one rotation about the vertical for the whole stream
    (least squares over all frames): how much a constant heading offset explains."""
    t = end_points(true_angles, geometry)
    e = end_points(est_angles, geometry)
    theta = heading_angles(t.reshape(1, -1, 3), e.reshape(1, -1, 3))[0]
    dist = np.linalg.norm(rotate_about_vertical(e, np.full(len(e), theta)) - t, axis=2)
    return float(dist.mean())

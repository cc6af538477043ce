"""Error of an estimate against the truth (thesis: "Finding optimal algorithm settings",
"Post-processing"; SPEC §6).

Per frame: the absolute difference of each joint angle, wrapped to (-π, π], and the
distance between true and estimated end points (elbow, wrist and the tip of the held
object, one per bone). Statistics: mean absolute and mean squared error, per angle, per
bone and overall ("angles": all seven angles pooled; "positions": all three end points
pooled). Sums are kept rather than means so that scenarios combine exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from evo.arm.geometry import ANGLE_NAMES, END_POINT_NAMES, ArmGeometry
from evo.arm.kinematics import end_points

QUANTITIES: tuple[str, ...] = (*ANGLE_NAMES, *END_POINT_NAMES, "angles", "positions")
STATISTICS: tuple[str, ...] = ("mae", "mse")
UNITS = {**{a: "rad" for a in ANGLE_NAMES}, **{p: "m" for p in END_POINT_NAMES},
         "angles": "rad", "positions": "m"}


def wrap_angle(d: np.ndarray) -> np.ndarray:
    """Angle differences wrapped to (-π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(d, dtype=float), 2.0 * np.pi)


def frame_errors(true_angles: np.ndarray, est_angles: np.ndarray,
                 geometry: ArmGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Absolute angle errors (N, 7) in rad and end-point distances (N, 3) in m."""
    angle_err = np.abs(wrap_angle(est_angles - true_angles))
    dist = np.linalg.norm(end_points(est_angles, geometry) - end_points(true_angles, geometry), axis=2)
    return angle_err, dist


@dataclass(frozen=True)
class ErrorSums:
    """Sums of absolute and squared errors over frames, one entry per quantity."""

    abs_sum: np.ndarray
    sq_sum: np.ndarray
    frames: int

    @staticmethod
    def of(angle_err: np.ndarray, dist: np.ndarray) -> "ErrorSums":
        per = np.hstack([angle_err, dist])  # (N, 10)
        abs_sum = np.concatenate([per.sum(0), [angle_err.mean(1).sum(), dist.mean(1).sum()]])
        sq = per * per
        sq_sum = np.concatenate([sq.sum(0), [sq[:, :7].mean(1).sum(), sq[:, 7:].mean(1).sum()]])
        return ErrorSums(abs_sum=abs_sum, sq_sum=sq_sum, frames=len(per))

    def __add__(self, other: "ErrorSums") -> "ErrorSums":
        return ErrorSums(self.abs_sum + other.abs_sum, self.sq_sum + other.sq_sum, self.frames + other.frames)

    def value(self, quantity: str, statistic: str) -> float:
        i = QUANTITIES.index(quantity)
        sums = self.abs_sum if statistic == "mae" else self.sq_sum
        return float(sums[i] / self.frames)

    def as_dict(self) -> dict[str, float]:
        """Flat {"<quantity>_<statistic>": value}."""
        return {f"{q}_{s}": self.value(q, s) for q in QUANTITIES for s in STATISTICS}

    def table(self) -> pd.DataFrame:
        """One row a quantity: mae, mse and the unit."""
        rows = [{"quantity": q, "mae": self.value(q, "mae"), "mse": self.value(q, "mse"), "unit": UNITS[q]}
                for q in QUANTITIES]
        return pd.DataFrame(rows).set_index("quantity")


def error_sums(true_angles: np.ndarray, est_angles: np.ndarray, geometry: ArmGeometry) -> ErrorSums:
    return ErrorSums.of(*frame_errors(true_angles, est_angles, geometry))


def metrics_table(true_angles: np.ndarray, est_angles: np.ndarray, geometry: ArmGeometry) -> pd.DataFrame:
    """The full metrics table of one estimate."""
    return error_sums(true_angles, est_angles, geometry).table()

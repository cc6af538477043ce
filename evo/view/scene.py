"""What the view shows, as numbers: skeletons, sensor units, readings and residuals
(thesis: "Automatic testing"; SPEC §2–3). Pure functions of a stream and its estimates;
no drawing here.

- **Skeleton**: the model's own forward kinematics (:func:`evo.arm.kinematics.forward_kinematics`)
  of a pose: the chain shoulder (origin) → elbow → wrist → hand unit L3 → tip, the three
  sensor units L1..L3 and their axes (columns of O_n). A right arm comes out mirrored in Y,
  because ``forward_kinematics`` mirrors for ``geometry.side == "right"``.
- **Readings**: the observed readings, in g (the thesis's bars: 0 g is a bar of zero length).
- **Residuals**: observed minus the readings expected from the estimated pose, in g. The
  expected readings are the simulator's sensor model ``O_n^T (g + a_n)``
  (:func:`evo.arm.sensor.readings_from_motion`) with the frames O_n of the estimated pose of
  that frame and the accelerations a_n of the estimated motion.

**The estimated motion's accelerations (a choice).** An estimate is angles only, so a_n
comes from finite differences. We take the *backward* second difference of the sensor
positions L_n over the estimates of frames k−2, k−1, k with the real frame intervals,

    a_n = ((L_n(k) − L_n(k−1)) / dt0 − (L_n(k−1) − L_n(k−2)) / dt1) / (dt0/2 + dt1/2),

exactly the estimator's dynamic term with its default "current" alignment
(:mod:`evo.estimator.climber.reference`), and a_n = 0 on the first two frames. Why: (1) it is causal,
so a frame's residual is the same in a replay as in a live view, which only has frames up
to now; (2) it is what the estimator itself compares the reading with, so a small residual
means the estimator found what it looked for; (3) differencing positions, not angles, is
immune to an estimate jumping by 2π. The cost: it lags half a frame behind a central
difference, so fast motion shows a residual even for a perfect estimate (at 30 ms frames and
the fast regime, a few tenths of a g).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.arm.kinematics import forward_kinematics
from evo.arm.sensor import G, readings_from_motion
from evo.fitness.frames import Frames

#: Names of the skeleton's chain points, in drawing order.
CHAIN_NAMES: tuple[str, ...] = ("shoulder", "elbow", "wrist", "hand", "tip")


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Forward kinematics of a stream of poses.

    Attributes:
        chain: (N, 5, 3) shoulder, elbow, wrist, hand unit (L3), tip, in metres.
        sensors: (N, 3, 3) sensor unit positions L1..L3.
        axes: (N, 3, 3, 3) sensor frames; ``axes[k, n, :, j]`` is sensor n's axis j in world coordinates.
    """

    chain: np.ndarray
    sensors: np.ndarray
    axes: np.ndarray

    def __len__(self) -> int:
        return len(self.chain)


def skeleton(angles: np.ndarray, geometry: ArmGeometry) -> Skeleton:
    """The skeleton of each pose in ``angles`` (N, 7) on ``geometry`` (a right arm mirrored)."""
    pose = forward_kinematics(np.asarray(angles, dtype=float), geometry)
    n = len(pose.ends)
    chain = np.concatenate([np.zeros((n, 1, 3)), pose.ends[:, :2], pose.sensors[:, 2:3], pose.ends[:, 2:3]], axis=1)
    return Skeleton(chain=chain, sensors=pose.sensors, axes=pose.frames)


def backward_accelerations(t: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Backward second differences of positions (N, ...) at times t (N,); zero on the first two frames."""
    t = np.asarray(t, dtype=float)
    p = np.asarray(positions, dtype=float)
    acc = np.zeros_like(p)
    if len(t) < 3:
        return acc
    dt0 = (t[2:] - t[1:-1]).reshape((-1,) + (1,) * (p.ndim - 1))
    dt1 = (t[1:-1] - t[:-2]).reshape(dt0.shape)
    acc[2:] = ((p[2:] - p[1:-1]) / dt0 - (p[1:-1] - p[:-2]) / dt1) / (0.5 * dt0 + 0.5 * dt1)
    return acc


def expected_readings(t: np.ndarray, skel: Skeleton) -> np.ndarray:
    """Readings (N, 3, 3) in m/s² the sensors would show if the arm moved as ``skel``."""
    return readings_from_motion(skel.axes, backward_accelerations(t, skel.sensors))


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything the three-part view draws, for every frame of a stream.

    Attributes:
        t: frame times (N,), s.
        readings: observed readings (N, 3, 3) in g.
        geometry: the arm the skeletons are drawn on (the estimator's).
        truth: true angles (N, 7), or None (a live session or a log).
        truth_skeleton: the truth's skeleton, or None.
        estimates: estimated angles (N, 7) by name, in the order given.
        skeletons: each estimate's skeleton, by name.
        residuals: observed minus expected readings (N, 3, 3) in g, by estimate name.
        label: what the stream is (shown in the title).
        baselines: the estimates that are baselines (drawn black, as the compare report draws them).
    """

    t: np.ndarray
    readings: np.ndarray
    geometry: ArmGeometry
    truth: np.ndarray | None
    truth_skeleton: Skeleton | None
    estimates: dict[str, np.ndarray]
    skeletons: dict[str, Skeleton]
    residuals: dict[str, np.ndarray]
    label: str = ""
    baselines: frozenset[str] = frozenset()

    def __len__(self) -> int:
        return len(self.t)

    @property
    def has_truth(self) -> bool:
        return self.truth is not None

    def index_at(self, time: float) -> int:
        """The last frame at or before ``time`` (the first frame for times before the stream)."""
        return index_at(self.t, time)


def index_at(t: np.ndarray, time: float) -> int:
    """The last of frame times ``t`` at or before ``time`` (0 before the stream; 1e-12 s slack
    so that a frame's own time, recomputed as start + i/fps, finds that frame)."""
    return int(max(np.searchsorted(t, time + 1e-12, side="right") - 1, 0))


def build_scene(t: np.ndarray, observed: np.ndarray, geometry: ArmGeometry,
                estimates: Mapping[str, np.ndarray], truth: np.ndarray | None = None,
                label: str = "", baselines: frozenset[str] = frozenset()) -> Scene:
    """The scene of a stream: times (N,), observed readings (N, 3, 3) in m/s², estimates by name.

    Raises:
        ValueError: when the arrays do not have one row per frame.
    """
    t = np.asarray(t, dtype=float)
    observed = np.asarray(observed, dtype=float)
    n = len(t)
    if observed.shape != (n, 3, 3):
        raise ValueError(f"observed readings must have shape ({n}, 3, 3), got {observed.shape}")
    for name, est in {**estimates, **({} if truth is None else {"truth": truth})}.items():
        if np.shape(est) != (n, 7):
            raise ValueError(f"{name}: angles must have shape ({n}, 7), got {np.shape(est)}")
    geometry = geometry.nominal()
    skels = {k: skeleton(v, geometry) for k, v in estimates.items()}
    residuals = {k: (observed - expected_readings(t, s)) / G for k, s in skels.items()}
    return Scene(t=t, readings=observed / G, geometry=geometry,
                 truth=None if truth is None else np.asarray(truth, dtype=float),
                 truth_skeleton=None if truth is None else skeleton(truth, geometry),
                 estimates={k: np.asarray(v, dtype=float) for k, v in estimates.items()},
                 skeletons=skels, residuals=residuals, label=label, baselines=frozenset(baselines))


def scene_from_frames(frames: Frames, geometry: ArmGeometry, estimates: Mapping[str, np.ndarray],
                      label: str = "", baselines: frozenset[str] = frozenset()) -> Scene:
    """The scene of a stream of frames; the truth is drawn when the frames know it."""
    return build_scene(frames.t, frames.observed, geometry, estimates, truth=frames.angles, label=label,
                       baselines=baselines)

"""The ``kalman`` estimator: causal and streaming, behind the same calls as the climber's
:class:`evo.estimator.Estimator` (thesis: "Future work"; issue 11).

The start is not left to luck: with ``start = "static"`` the first frame's angles are the
climber's static solution (static term and joint limits, nothing else), rates and
accelerations zero. Feeding a stream one frame at a time gives exactly the angles of one
batch call: both run the same compiled loop on the same state.
"""

from __future__ import annotations

import numpy as np

from evo.arm.geometry import DEFAULT_GEOMETRY, ArmGeometry
from evo.arm.sensor import dequantise
from evo.estimator.config import ClimberConfig, EstimatorConfig, TermConfig
from evo.estimator.estimator import Estimator
from evo.estimator.family import stream_frame
from evo.estimator.kalman.config import KalmanConfig
from evo.estimator.kalman.filter import M_N, M_REPAIRS, SAT_DROP, SAT_KEEP, SAT_ONESIDED, run_filter
from evo.estimator.kalman.model import arm_numbers

CANDIDATE_HALVINGS = 10
_SAT = {"keep": SAT_KEEP, "drop": SAT_DROP, "onesided": SAT_ONESIDED}
#: Readings at or past these (m/s²) came from a WiiMote axis at 0 or 255 counts.
SAT_LOW = float(dequantise(0)) + 1e-9
SAT_HIGH = float(dequantise(255)) - 1e-9


def static_config(halvings: int = 16) -> EstimatorConfig:
    """The climber as a static solver: the static term within the joint limits."""
    ones3, ones7 = (1.0,) * 3, (1.0,) * 7
    return EstimatorConfig(
        static=TermConfig(1.0, 1.0, ones3), domain=TermConfig(1.0, 1.0, ones7),
        smooth0=TermConfig(0.0, 1.0, ones7), smooth1=TermConfig(0.0, 1.0, ones7),
        dynamic=TermConfig(0.0, 2.0, ones3), climber=ClimberConfig(halvings=halvings),
    )


class KalmanEstimator:
    """An iterated extended Kalman filter for one arm.

    Args:
        config: the filter's settings.
        geometry: the arm it assumes (nominal mounts; a right arm's readings are mirrored).
    """

    def __init__(self, config: KalmanConfig, geometry: ArmGeometry = DEFAULT_GEOMETRY) -> None:
        self.config = config
        self.geometry = geometry.nominal()
        self._nd = 3 if config.state == "accelerations" else 2
        self._arm = arm_numbers(self.geometry)
        self._q = np.array([*config.process, config.bias_walk], float)
        self._nb = 9 if config.bias else 0
        self._r = np.array(config.measurement, float)
        self._lower = np.array(self.geometry.limits.lower, float)
        self._upper = np.array(self.geometry.limits.upper, float)
        self._static = Estimator(static_config(), self.geometry) if config.start == "static" else None
        # its own stream, for `candidates`: 2π/1024 is fine enough, the update refines it
        self._candidates = Estimator(static_config(CANDIDATE_HALVINGS), self.geometry)
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next frame is a first frame."""
        n = 7 * self._nd + self._nb
        self._x = np.zeros(n)
        self._p = np.zeros((n, n))
        self._mem = np.zeros(3)
        self._last_t: float | None = None
        self._candidates.reset()

    @property
    def repairs(self) -> int:
        """How often the covariance had to be made positive definite again (or the state restarted)."""
        return int(self._mem[M_REPAIRS])

    def _start(self, t: float, readings: np.ndarray) -> None:
        c = self.config
        if self._static is not None:
            a = self._static.run(np.array([t]), readings.reshape(1, 3, 3))[0]
        else:
            a = 0.5 * (self._lower + self._upper)
        self._x[:7] = np.clip(a, self._lower, self._upper)
        devs = [c.init_angle, c.init_rate, c.init_accel][: self._nd]
        self._p[:, :] = np.diag([*np.repeat(np.square(devs), 7), *[c.bias_init ** 2] * self._nb])

    def _filter(self, t: np.ndarray, readings: np.ndarray) -> np.ndarray:
        if len(t) and self._mem[M_N] == 0:
            self._start(float(t[0]), readings[0])
        out = np.empty((len(t), 7))
        c = self.config
        if c.candidates:
            cand = self._candidates.step(float(t[0]), readings[0])[None, :] if len(t) == 1 else \
                self._candidates.run(t, readings)
        else:
            cand = np.zeros((len(t), 7))
        run_filter(t, readings, self._x, self._p, self._mem, self._q, self._r, self._nd, c.iterations,
                   _SAT[c.saturation], SAT_LOW, SAT_HIGH, c.clamp, self._lower, self._upper,
                   self.geometry.side == "right", self._arm, cand, c.candidates, c.candidate_prior, out)
        return out

    def step(self, t: float, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        """Estimate the pose at time t from this frame's readings (3, 3) in m/s² (gyro: not used yet)."""
        ts, r = stream_frame(t, readings, self._last_t)
        self._last_t = float(t)
        return self._filter(ts, r)[0]

    def run(self, t: np.ndarray, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        """Estimate a whole stream from its start: angles (N, 7) for times (N,) and readings (N, 3, 3)."""
        t = np.ascontiguousarray(t, dtype=float)
        readings = np.ascontiguousarray(readings, dtype=float)
        if readings.shape != (len(t), 3, 3):
            raise ValueError(f"readings must have shape ({len(t)}, 3, 3), got {readings.shape}")
        if not (np.all(np.isfinite(readings)) and np.all(np.isfinite(t))):
            raise ValueError("times and readings must be finite numbers")
        if len(t) > 1 and not np.all(np.diff(t) > 0):
            raise ValueError("frame times must increase")
        self.reset()
        out = self._filter(t, readings)
        self._last_t = float(t[-1]) if len(t) else None
        return out

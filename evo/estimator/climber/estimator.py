"""The pose estimator as users call it: batch over a stream, or streaming frame by frame
(thesis: "Algorithm implementation"; SPEC §5) (the gravity-only baseline's config is
here too; the baselines themselves are :mod:`evo.estimator.baselines`).

Both uses run the compiled kernel on the same stream memory, so feeding a stream one frame
at a time gives exactly the angles of one batch call, and never looks at a later reading.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from evo.arm.geometry import DEFAULT_GEOMETRY, ArmGeometry
from evo.estimator.climber import kernel, reference
from evo.estimator.family import gyro_rows, require_gyro, stream_frame
from evo.estimator.climber.config import ClimberConfig, ClimberEstimatorConfig, TermConfig
from evo.estimator.climber.model import make_params

def gravity_only() -> ClimberEstimatorConfig:
    """The static term alone, no constraints: the thesis's "free form" gravity baseline."""
    off7, off3 = (1.0,) * 7, (1.0,) * 3
    return ClimberEstimatorConfig(
        static=TermConfig(1.0, 1.0, off3), domain=TermConfig(0.0, 1.0, off7),
        smooth0=TermConfig(0.0, 1.0, off7), smooth1=TermConfig(0.0, 1.0, off7),
        dynamic=TermConfig(0.0, 2.0, off3), climber=ClimberConfig(),
    )


class Estimator:
    """A causal estimator for one arm.

    Args:
        config: the estimator's settings.
        geometry: the arm it assumes (mount tilts are ignored: an estimator knows only the
            nominal mounts). A right arm's readings are mirrored into the model's space.
        backend: "kernel" (compiled, the default) or "reference" (plain, for checking; batch only).
    """

    def __init__(self, config: ClimberEstimatorConfig, geometry: ArmGeometry = DEFAULT_GEOMETRY,
                 backend: Literal["kernel", "reference"] = "kernel") -> None:
        if backend not in ("kernel", "reference"):
            raise ValueError(f"backend must be 'kernel' or 'reference', got {backend!r}")
        self.config = config
        self.geometry = geometry.nominal()
        self.backend = backend
        self._params = make_params(config, self.geometry)
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next frame is a first frame."""
        self._memory = kernel.new_memory(self._params)
        self._last_t: float | None = None

    def step(self, t: float, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        """Estimate the pose at time t from this frame's readings (3, 3) in m/s² and, if the
        unit has a MotionPlus, its rates (3, 3) in rad/s (NaN: none this frame)."""
        if self.backend != "kernel":
            raise ValueError("streaming use needs the kernel backend")
        g = self._gyro(gyro, 1)
        ts, r = stream_frame(t, readings, self._last_t)
        self._last_t = float(t)
        return kernel.estimate(ts, r, self._params, self._memory, g)[0]

    def _gyro(self, gyro: np.ndarray | None, n: int) -> np.ndarray | None:
        if not self.config.uses_gyro:
            return None  # the kernel never reads it: the same work as without a MotionPlus
        require_gyro(gyro, "the climber config")
        return gyro_rows(gyro, n)

    def run(self, t: np.ndarray, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        """Estimate a whole stream from its start: angles (N, 7) for times (N,) and readings (N, 3, 3)."""
        t = np.asarray(t, dtype=float)
        readings = np.asarray(readings, dtype=float)
        g = self._gyro(gyro, len(t))
        if self.backend == "reference":
            return reference.estimate(t, readings, self.config, self.geometry, g)
        self.reset()
        out = kernel.estimate(t, readings, self._params, self._memory, g)
        self._last_t = float(t[-1]) if len(t) else None
        return out

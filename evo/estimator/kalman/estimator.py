"""The ``kalman`` estimator: causal and streaming, behind the same calls as the climber's
:class:`evo.estimator.Estimator` (thesis: "Future work"; issue 11).

The start is not left to luck: with ``start = "static"`` the first frame's angles are the
climber's static solution (static term and joint limits, nothing else), rates and
accelerations zero. Feeding a stream one frame at a time gives exactly the angles of one
batch call: both run the same compiled loop on the same state.

With gyros (issue 13, docs/model.md "Kalman with gyros"): ``gyro = true`` adds each frame's
nine MotionPlus rates to the measurement (a frame whose rates are NaN uses the readings
alone; a stream without gyro columns is refused in one line). ``start = "calibration"``
takes the stream's first ``calibration`` seconds as the arm at rest in
:data:`~evo.arm.geometry.CALIBRATION_POSE` (the simulator's ``+gyro`` sets begin so): those
frames give that pose, the mean of their gyro rates is each axis's zero offset (subtracted
from every later rate), and the filter starts from the pose, with deviation
``calibration_angle``, at the first frame after them. A rate at the MotionPlus's rail
(:data:`~evo.arm.gyro.FAST_RAIL`, about ±2259 deg/s: the true rate is at least that) is used
as no rate, that axis's row left out of the frame's update. Everything is causal: a frame's
estimate depends only on it and earlier frames.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from evo.arm.geometry import CALIBRATION_POSE, DEFAULT_GEOMETRY, ArmGeometry
from evo.arm.gyro import FAST_RAIL
from evo.arm.sensor import dequantise
from evo.estimator.climber.config import ClimberConfig, ClimberEstimatorConfig, TermConfig
from evo.estimator.climber.estimator import Estimator
from evo.estimator.family import gyro_rows, require_gyro, stream_frame
from evo.estimator.kalman import readout, selfcal
from evo.estimator.kalman.bank import SPAWN_SEED, far_twins, run_bank, twins
from evo.estimator.kalman.config import KalmanConfig
from evo.estimator.kalman.filter import M_N, M_REPAIRS, SAT_DROP, SAT_KEEP, SAT_ONESIDED, run_filter
from evo.estimator.kalman.model import arm_numbers
from evo.jit import kernel_array

CANDIDATE_HALVINGS = 10
_SAT = {"keep": SAT_KEEP, "drop": SAT_DROP, "onesided": SAT_ONESIDED}
#: Readings at or past these (m/s²) came from a WiiMote axis at 0 or 255 counts.
SAT_LOW = float(dequantise(0)) + 1e-9
SAT_HIGH = float(dequantise(255)) - 1e-9


def static_config(halvings: int = 16) -> ClimberEstimatorConfig:
    """The climber as a static solver: the static term within the joint limits."""
    ones3, ones7 = (1.0,) * 3, (1.0,) * 7
    return ClimberEstimatorConfig(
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
        self._q = np.array([*config.process, config.bias_walk, config.gyro_bias_walk], float)
        self._nb = 9 if config.bias else 0
        self._ngb = 9 if (config.gyro and config.gyro_bias) else 0
        self._r = np.array([*config.measurement, *config.gyro_measurement], float)
        self._pull = np.array(config.pull, float)
        self._lower = np.array(self.geometry.limits.lower, float)
        self._upper = np.array(self.geometry.limits.upper, float)
        self._static = Estimator(static_config(), self.geometry) if config.start == "static" else None
        # its own stream, for `candidates`: 2π/1024 is fine enough, the update refines it
        self._candidates = Estimator(static_config(CANDIDATE_HALVINGS), self.geometry)
        self._pose = np.clip(np.array(CALIBRATION_POSE, float), self._lower, self._upper)
        self._held_end = readout.held_end(self.geometry)
        #: Called after each frame of a bank with the angles of every filter it holds (H, 7)
        #: and the leader's row: a measurement hook (bench/studies/kalman_eval.py --bank-oracle).
        self.on_bank_frame: Callable[[np.ndarray, int], None] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next frame is a first frame."""
        n = 7 * self._nd + self._nb + self._ngb
        self._x = np.zeros(n)
        self._p = np.zeros((n, n))
        self._mem = np.zeros(3)
        self._last_t: float | None = None
        self._candidates.reset()
        # the calibration start's memory: its first time, and the gyro sums and counts so far
        self._t0: float | None = None
        self._gsum = np.zeros((3, 3))
        self._gcount = np.zeros((3, 3))
        self._goffset = np.zeros((3, 3))
        # the hypothesis bank (config.hypotheses > 1): [x, p, mem] per filter, their scores
        self._bank: list[list[np.ndarray]] = []
        self._scores: list[float] = []
        self._dropped_repairs = 0
        self._bank_frames = 0
        self._rng = np.random.default_rng(SPAWN_SEED)
        # the units' fits (config.fit_offsets, fit_axes): their sums and estimates, the last frame's time
        self._fit = selfcal.new_state()
        self._fit_t: float | None = None

    @property
    def fitting(self) -> bool:
        """Whether the filter fits the units while it runs (offsets or axes)."""
        return self.config.fit_offsets or self.config.fit_axes

    @property
    def fitted(self) -> dict[str, np.ndarray]:
        """What the fits hold now: "offsets" (3, 3) m/s² per unit and axis, "axes" (2, 3) where
        the upper-arm and forearm units see the elbow's axis (nominal: e_z)."""
        q = self._fit["q"]
        return {"offsets": self._fit["b"].copy(), "axes": np.array([q[u].T @ [0.0, 0.0, 1.0] for u in range(2)])}

    @property
    def repairs(self) -> int:
        """How often the covariance had to be made positive definite again (or the state
        restarted), summed over every filter of the bank, dropped ones included."""
        if self._bank:
            return self._dropped_repairs + int(sum(h[2][M_REPAIRS] for h in self._bank))
        return int(self._mem[M_REPAIRS])

    @property
    def hypotheses(self) -> int:
        """How many filters the bank holds now (1 without a bank)."""
        return max(len(self._bank), 1)

    def _start(self, t: float, readings: np.ndarray) -> None:
        c = self.config
        angle_dev = c.init_angle
        if c.start == "calibration":
            a, angle_dev = self._pose, c.calibration_angle
        elif self._static is not None:
            a = self._static.run(np.array([t]), readings.reshape(1, 3, 3))[0]
        else:
            a = 0.5 * (self._lower + self._upper)
        self._x[:7] = np.clip(a, self._lower, self._upper)
        self._p[:, :] = np.diag([*self._motion_variances(angle_dev), *[c.bias_init ** 2] * self._nb,
                                 *[c.gyro_bias_init ** 2] * self._ngb])

    def _motion_variances(self, angle_dev: float) -> np.ndarray:
        """The start variances of the motion states: angles, then rates (and accelerations)."""
        c = self.config
        return np.repeat(np.square([angle_dev, c.init_rate, c.init_accel][: self._nd]), 7)

    def _calibrate(self, t: np.ndarray, gyro: np.ndarray | None, out: np.ndarray) -> int:
        """The frames of the calibration pose at the start of t: their angles (the pose) into
        out, their gyro rates summed; returns how many there were. Frame by frame in both a
        batch and a stream, so both give the same bits."""
        if self.config.start != "calibration" or self._mem[M_N] > 0:
            return 0
        if self._t0 is None and len(t):
            self._t0 = float(t[0])
        k = 0
        while k < len(t) and t[k] < self._t0 + self.config.calibration:
            out[k] = self._pose
            if gyro is not None:
                seen = np.isfinite(gyro[k]) & (np.abs(gyro[k]) < FAST_RAIL)  # a railed rate is no zero
                self._gsum += np.where(seen, gyro[k], 0.0)
                self._gcount += seen
            k += 1
        if k < len(t):  # the calibration is over: each axis's mean rate is its zero offset
            self._goffset = np.where(self._gcount > 0, self._gsum / np.maximum(self._gcount, 1.0), 0.0)
        return k

    def _filter(self, t: np.ndarray, readings: np.ndarray, gyro: np.ndarray | None) -> np.ndarray:
        c = self.config
        if c.gyro:
            require_gyro(gyro, "this kalman config (gyro = true)")
        else:
            gyro = None
        out = np.empty((len(t), 7))
        k0 = self._calibrate(t, gyro, out)
        t, readings = t[k0:], readings[k0:]
        if len(t) and self._mem[M_N] == 0:
            self._start(float(t[0]), readings[0])
        if gyro is None:
            g, has = np.zeros((len(t), 3, 3)), False
        else:
            g, has = np.ascontiguousarray(gyro[k0:] - self._goffset), True
            railed = np.abs(gyro[k0:]) >= FAST_RAIL  # saturated: "at least this fast", not a rate
            if railed.any():
                g[railed] = np.nan
        if c.candidates and len(t):
            cand = self._candidates.step(float(t[0]), readings[0])[None, :] if len(t) == 1 else \
                self._candidates.run(t, readings)
        else:
            cand = np.zeros((len(t), 7))
        if c.hypotheses > 1 or self.fitting:
            self._run_bank(t, readings, g, has, cand, out[k0:])
        else:
            self._run_one(self._x, self._p, self._mem, t, readings, g, has, cand, out[k0:], np.empty(0))
        if c.hand_readout > 0 and len(t):
            filtered = out[k0:].copy()
            readout.hand_readout(filtered, self._lower, self._upper, self._held_end, c.hand_readout, out[k0:])
        return out

    def _run_one(self, x, p, mem, t, readings, g, has, cand, out, nis) -> None:
        c = self.config
        run_filter(t, readings, g, has, x, p, mem, self._q, self._r, self._nd, self._nb,
                   c.iterations, _SAT[c.saturation], SAT_LOW, SAT_HIGH, c.clamp, self._lower, self._upper,
                   self.geometry.side == "right", self._arm, cand, c.candidates, c.candidate_prior, out, nis,
                   self._pull)

    def _run_bank(self, t, readings, g, has, cand, out) -> None:
        """The hypothesis bank of :mod:`evo.estimator.kalman.bank`, frame by frame (so a
        stream fed in pieces gives the bits of one batch); with fits, each frame corrected by
        what the frames before it gave and then observed (:mod:`evo.estimator.kalman.selfcal`).
        One hypothesis and fits: the same loop with one filter and no spawns. The frames
        between two twin searches run in one compiled call (:func:`~evo.estimator.kalman.bank.run_bank`;
        with the :attr:`on_bank_frame` hook, one frame per call)."""
        c = self.config
        if not self._bank:
            self._bank, self._scores = [[self._x, self._p, self._mem]], [0.0]
        f = self._fit
        mirror = self.geometry.side == "right"
        offset_lam, axis_lam = c.offset_prior * selfcal.OFFSET_INFORMATION, c.axis_prior * selfcal.AXIS_INFORMATION
        fit_t = np.array([self._fit_t or 0.0, 0.0 if self._fit_t is None else 1.0])
        spawns = c.hypotheses > 1
        k = 0
        while k < len(t):
            n = len(t) - k
            if spawns:  # up to the next twin search
                n = min(n, c.spawn_every - self._bank_frames % c.spawn_every)
            if self.on_bank_frame is not None:
                n = 1
            xs = np.array([h[0] for h in self._bank])
            ps = np.array([h[1] for h in self._bank])
            mems = np.array([h[2] for h in self._bank])
            scores = np.array(self._scores, float)
            rows = slice(k, k + n)
            best = run_bank(t[rows], readings[rows], g[rows], has, xs, ps, mems, scores, c.forget, self._q, self._r,
                            self._nd, self._nb, c.iterations, _SAT[c.saturation], SAT_LOW, SAT_HIGH, c.clamp,
                            self._lower, self._upper, mirror, self._arm, cand[rows], c.candidates, c.candidate_prior,
                            self._pull, out[rows], self.fitting, c.fit_offsets, c.fit_axes, offset_lam, axis_lam,
                            c.axis_dynamics, c.offset_dynamics, f["a"], f["r"], f["b"], f["s"], f["p"], f["q"], fit_t)
            for i, (x, p, mem) in enumerate(self._bank):  # in place: the first filter's are self._x, ...
                x[:], p[:, :], mem[:] = xs[i], ps[i], mems[i]
            self._scores = [float(v) for v in scores]
            self._fit_t = float(fit_t[0]) if fit_t[1] > 0.0 else None
            if self.on_bank_frame is not None:
                self.on_bank_frame(np.array([h[0][:7] for h in self._bank]), best)
            self._bank_frames += n
            k += n
            if spawns and self._bank_frames % c.spawn_every == 0:
                self._spawn(best)

    def _spawn(self, best: int) -> None:
        """New filters on the leader's far static twins; then the worst dropped, never the leader."""
        c = self.config
        leader = self._bank[best]
        found = twins(leader[0][:7], self._arm, self._lower, self._upper, c.spawn_starts, self._rng)
        held = [h[0][:7] for h in self._bank]
        for pose in far_twins(found, held, self.geometry, c.spawn_distance):
            x, p, mem = leader[0].copy(), leader[1].copy(), leader[2].copy()
            x[:7] = pose
            x[7:7 * self._nd] = 0.0
            mem[M_REPAIRS] = 0
            m = 7 * self._nd
            p[:m, :] = 0.0
            p[:, :m] = 0.0
            p[:m, :m] = np.diag(self._motion_variances(c.init_angle))
            self._bank.append([x, p, mem])
            self._scores.append(self._scores[best])
        while len(self._bank) > c.hypotheses:
            order = sorted(range(len(self._bank)), key=lambda i: (-self._scores[i], -i))
            worst = next(i for i in order if i != best)
            self._dropped_repairs += int(self._bank[worst][2][M_REPAIRS])
            del self._bank[worst], self._scores[worst]
            if worst < best:
                best -= 1

    def step(self, t: float, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        """Estimate the pose at time t from this frame's readings (3, 3) in m/s² and, with a
        gyro config, its gyro rates (3, 3) in rad/s (NaN: none this frame)."""
        ts, r = stream_frame(t, readings, self._last_t)
        g = gyro_rows(gyro, 1)
        self._last_t = float(t)
        return self._filter(ts, r, g)[0]

    def run(self, t: np.ndarray, readings: np.ndarray, gyro: np.ndarray | None = None) -> np.ndarray:
        """Estimate a whole stream from its start: angles (N, 7) for times (N,), readings
        (N, 3, 3) and, with a gyro config, gyro rates (N, 3, 3) rad/s (NaN rows: gaps)."""
        t, readings = kernel_array(t), kernel_array(readings)
        if readings.shape != (len(t), 3, 3):
            raise ValueError(f"readings must have shape ({len(t)}, 3, 3), got {readings.shape}")
        if not (np.all(np.isfinite(readings)) and np.all(np.isfinite(t))):
            raise ValueError("times and readings must be finite numbers")
        if len(t) > 1 and not np.all(np.diff(t) > 0):
            raise ValueError("frame times must increase")
        if gyro is not None and np.shape(gyro) != (len(t), 3, 3):
            raise ValueError(f"gyro rates must have shape ({len(t)}, 3, 3), got {np.shape(gyro)}")
        g = gyro_rows(gyro, len(t))
        self.reset()
        out = self._filter(t, readings, g)
        self._last_t = float(t[-1]) if len(t) else None
        return out

"""The estimator as the thesis writes it, for reading and for checking the kernel
(thesis: "Algorithm implementation"; SPEC §5).

Every candidate pose goes through the arm model's own forward kinematics
(:func:`evo.arm.kinematics.forward_kinematics`, the SPEC's rotation matrices), and every
term is computed as printed. It is slow on purpose of clarity; the compiled kernel
(:mod:`evo.estimator.climber.kernel`) must give the same angles on every frame.

Per frame k, with previous estimates p0 = x(k-1), p1 = x(k-2) and readings o (m/s²):

    static:  sum_n w_n | o_n/|o_n| - O_n(x)^T z |
    domain:  sum_i w_i · constraint(x_i, lower_i, upper_i)
    smooth0: sum_i w_i | x_i - p0_i |
    smooth1: sum_i w_i | x_i - 2 p0_i + p1_i |
    dynamic: sum_n w_n | O_n(y)^T (acc_n + g) - o'_n |,
             acc_n = ((L_n(x) - L_n(p0))/dt0 - (L_n(p0) - L_n(p1))/dt1) / (dt0/2 + dt1/2)
             alignment "current": y = x, o' = o(k)   (as printed)
             alignment "centred": y = p0, o' = o(k-1) (where the difference is centred)
    gyro:    sum_n w_n sqrt(sum_j | O_n(x)^T e_j - Exp(-[w_n dt0]x) O_n(p0)^T e_j |²), j = x, y
             w_n = (g_n(k) + g_n(k-1))/2 - bias_n (the mean gyro rate over the interval; bias:
             the mean rate of the first ``gyro_calibration`` seconds), issue 13
    total:   sum_t W_t · e_t ** p_t

History: the first frame has none (only static and domain count); the second repeats the
first estimate as p1. A stateless climber starts each frame from the start pose and uses
no history. Climbing: from the start, for each step size (first_step, halved ``halvings``
times), up to ``passes`` passes over the seven angles, trying +step then -step and taking
the first that lowers the error by more than the tie margin; a level ends after a pass that
changed nothing. A right arm's readings are mirrored in Y on the way in (SPEC §2).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.arm.kinematics import forward_kinematics
from evo.arm.sensor import GRAVITY
from evo.estimator.climber.config import ClimberEstimatorConfig
from evo.estimator.climber.model import MIN_READING, TIE_RTOL

Z = np.array([0.0, 0.0, 1.0])
AXES_XY = (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))


def constraint(x: float, lo: float, hi: float) -> float:
    """Zero inside [lo, hi], the distance to the range outside it (thesis: "Domain constraints")."""
    if x < lo:
        return lo - x
    if x > hi:
        return x - hi
    return 0.0


def rotate(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """v turned by the rotation vector w (Rodrigues)."""
    ang = float(np.linalg.norm(w))
    if ang == 0.0:
        return v
    k = w / ang
    return v * np.cos(ang) + np.cross(k, v) * np.sin(ang) + k * (k @ v) * (1.0 - np.cos(ang))


class Frame:
    """What one frame's error depends on besides the candidate pose."""

    def __init__(self, obs: np.ndarray, obs_prev: np.ndarray | None, p0: np.ndarray,
                 p1: np.ndarray, dt0: float, dt1: float, history: bool, geometry: ArmGeometry,
                 rate: np.ndarray | None = None) -> None:
        self.obs, self.obs_prev, self.p0, self.p1 = obs, obs_prev, p0, p1
        self.dt0, self.dt1, self.history = dt0, dt1, history
        self.gyro_target = None
        if history and rate is not None:  # rate: (3, 3) mean rate over the interval, bias removed
            o0 = forward_kinematics(p0, geometry).frames[0]
            self.gyro_target = [[rotate(o0[n].T @ e, -rate[n] * dt0) for e in AXES_XY] for n in range(3)]
        lengths = np.linalg.norm(obs, axis=1)
        self.unit = [o / r if r >= MIN_READING else np.zeros(3) for o, r in zip(obs, lengths)]
        if history:
            self.pose0 = forward_kinematics(p0, geometry)
            self.l0 = self.pose0.sensors[0]
            self.l1 = forward_kinematics(p1, geometry).sensors[0]


def error(x: np.ndarray, f: Frame, config: ClimberEstimatorConfig, geometry: ArmGeometry) -> float:
    """The total error of candidate pose x."""
    pose = forward_kinematics(x, geometry)
    frames, positions = pose.frames[0], pose.sensors[0]
    parts: dict[str, float] = {}
    w = {name: config.term(name).components for name in ("static", "domain", "smooth0", "smooth1", "dynamic")}
    parts["static"] = sum(w["static"][n] * np.linalg.norm(f.unit[n] - frames[n].T @ Z) for n in range(3))
    parts["domain"] = sum(w["domain"][i] * constraint(x[i], config.bounds.lower[i], config.bounds.upper[i])
                          for i in range(7))
    if f.history:
        parts["smooth0"] = sum(w["smooth0"][i] * abs(x[i] - f.p0[i]) for i in range(7))
        parts["smooth1"] = sum(w["smooth1"][i] * abs(x[i] - 2.0 * f.p0[i] + f.p1[i]) for i in range(7))
        centred = config.alignment == "centred"
        e = 0.0
        for n in range(3):
            acc = ((positions[n] - f.l0[n]) / f.dt0 - (f.l0[n] - f.l1[n]) / f.dt1) / (0.5 * f.dt0 + 0.5 * f.dt1)
            frame = f.pose0.frames[0][n] if centred else frames[n]
            seen = f.obs_prev[n] if centred else f.obs[n]
            e += w["dynamic"][n] * np.linalg.norm(frame.T @ (acc + GRAVITY) - seen)
        parts["dynamic"] = e
    if f.gyro_target is not None and config.gyro.active:
        w = config.gyro.components
        parts["gyro"] = sum(w[n] * np.sqrt(sum(float(np.sum((frames[n].T @ e - tgt) ** 2))
                                               for e, tgt in zip(AXES_XY, f.gyro_target[n]))) for n in range(3))
    total = 0.0
    for name, e in parts.items():
        term = config.term(name)
        if term.active:
            total += term.weight * e ** term.exponent
    return float(total)


def climb(start: np.ndarray, f: Frame, config: ClimberEstimatorConfig, geometry: ArmGeometry) -> np.ndarray:
    """Coordinate hill climbing with halving steps from ``start`` (thesis: "Error minimising approach")."""
    c = config.climber
    x = start.copy()
    e = error(x, f, config, geometry)
    step = c.first_step
    for _level in range(c.halvings + 1):
        for _pass in range(c.passes):
            improved = False
            for i in range(7):
                for sign in (1.0, -1.0):
                    cand = x.copy()
                    cand[i] = x[i] + sign * step
                    ec = error(cand, f, config, geometry)
                    if ec < e - TIE_RTOL * e:
                        x, e, improved = cand, ec, True
                        break
            if not improved:
                break
        step = step * 0.5
    return x


def estimate(t: np.ndarray, readings: np.ndarray, config: ClimberEstimatorConfig,
             geometry: ArmGeometry, gyro: np.ndarray | None = None) -> np.ndarray:
    """Angles (N, 7) for frame times (N,), readings (N, 3, 3) in m/s² and gyro rates
    (N, 3, 3) in rad/s or None."""
    mirror = geometry.side == "right"
    geometry = replace(geometry.nominal(), side="left")
    start = np.array(config.climber.start_pose, dtype=float)
    stateless = config.climber.stateless
    out = np.empty((len(t), 7))
    p0 = p1 = start
    obs_prev = None
    g_prev = None
    bias_sum, bias_n = np.zeros((3, 3)), 0
    for k in range(len(t)):
        obs = np.array(readings[k], dtype=float)
        if mirror:
            obs[:, 1] *= -1.0
        g = None
        if gyro is not None and np.all(np.isfinite(gyro[k])):
            g = np.array(gyro[k], dtype=float)
            if mirror:  # a right arm's rates: the left arm's with x and z negated
                g[:, 0] *= -1.0
                g[:, 2] *= -1.0
            if t[k] - t[0] < config.gyro_calibration:
                bias_sum, bias_n = bias_sum + g, bias_n + 1
        rate = None
        if g is not None and g_prev is not None:
            rate = 0.5 * (g + g_prev) - (bias_sum / bias_n if bias_n else 0.0)
        history = k >= 1 and not stateless
        dt0 = float(t[k] - t[k - 1]) if k >= 1 else 0.0
        dt1 = float(t[k - 1] - t[k - 2]) if k >= 2 else dt0
        f = Frame(obs, obs_prev, p0, p1 if k >= 2 else p0, dt0, dt1, history, geometry, rate)
        x = climb(start if (stateless or k == 0) else p0, f, config, geometry)
        out[k] = x
        p1, p0, obs_prev, g_prev = p0, x, obs, g
    return out

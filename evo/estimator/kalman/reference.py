"""A plain (numpy) implementation of the kalman filter, for checking the compiled loop and
as the benchmark's reference (thesis: "Future work"; issue 11).

Same algorithm as :mod:`evo.estimator.kalman.filter`, written the obvious way: the
measurement through :func:`evo.arm.kinematics.sensor_readings` (the simulator's own code),
dense matrices, ``numpy.linalg``; the gyro rates (issue 13) through
:func:`evo.arm.kinematics.sensor_angular_velocity`, the calibration start's hold and zero
offsets with ``numpy.nanmean``. Without static candidates and reading-bias states (gyro-bias
states it has). Its angles equal
the kernel's to rounding on short streams; on long ones the filter's chaos (docs/model.md)
lets rounding differences grow, so compare the first frames.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from evo.arm.geometry import CALIBRATION_POSE, ArmGeometry
from evo.arm.kinematics import sensor_angular_velocity, sensor_readings
from evo.estimator.kalman.config import KalmanConfig
from evo.estimator.kalman.estimator import SAT_HIGH, SAT_LOW, KalmanEstimator


def _h(x: np.ndarray, nd: int, geometry: ArmGeometry, gyro: bool = False) -> np.ndarray:
    a, da = x[:7], x[7:14]
    dda = x[14:21] if nd == 3 else np.zeros(7)
    # a right arm's readings (and rates) were mirrored into the left arm's space
    left = replace(geometry.nominal(), side="left")
    h = sensor_readings(a, da, dda, left)[0].ravel()
    if not gyro:
        return h
    w = sensor_angular_velocity(a, da, left)[0].ravel()
    if len(x) > 7 * nd:  # gyro biases
        w = w + x[7 * nd:]
    return np.concatenate([h, w])


def _jacobian(x: np.ndarray, nd: int, geometry: ArmGeometry, gyro: bool = False) -> np.ndarray:
    cols = []
    for c in range(len(x)):
        step = 1e-6 if c < 7 else 1e-3 * (1.0 + abs(x[c]))
        e = np.zeros(len(x))
        e[c] = step
        cols.append((_h(x + e, nd, geometry, gyro) - _h(x - e, nd, geometry, gyro)) / (2 * step))
    return np.stack(cols, axis=1)


def _transition(dt: float, q: np.ndarray, nd: int) -> tuple[np.ndarray, np.ndarray]:
    if nd == 3:
        f1 = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]])
        q1 = np.array([[dt ** 5 / 20, dt ** 4 / 8, dt ** 3 / 6], [dt ** 4 / 8, dt ** 3 / 3, dt ** 2 / 2],
                       [dt ** 3 / 6, dt ** 2 / 2, dt]])
    else:
        f1 = np.array([[1, dt], [0, 1]])
        q1 = np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])
    # state by derivative (x[d*7 + j]): kron(block, I7) puts joint j's block on d*7 + j
    return np.kron(f1, np.eye(7)), np.kron(q1, np.diag(q[:7] ** 2))


def _transition_with_biases(dt: float, config: KalmanConfig, nd: int, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """The motion's transition and noise, then nb gyro biases walking with gyro_bias_walk."""
    f, qd = _transition(dt, np.array(config.process, float), nd)
    n = 7 * nd + nb
    fb, qb = np.eye(n), np.zeros((n, n))
    fb[: 7 * nd, : 7 * nd], qb[: 7 * nd, : 7 * nd] = f, qd
    qb[7 * nd:, 7 * nd:] = np.eye(nb) * config.gyro_bias_walk ** 2 * dt
    return fb, qb


def _make_pd(p: np.ndarray) -> tuple[np.ndarray, bool]:
    p = 0.5 * (p + p.T)
    try:
        np.linalg.cholesky(p)
        return p, False
    except np.linalg.LinAlgError:
        lam = 1e-12
        for _ in range(60):
            p = p + lam * np.eye(len(p))
            try:
                np.linalg.cholesky(p)
                return p, True
            except np.linalg.LinAlgError:
                lam *= 4.0
        return np.eye(len(p)), True


def estimate(t: np.ndarray, readings: np.ndarray, config: KalmanConfig, geometry: ArmGeometry,
             gyro: np.ndarray | None = None) -> np.ndarray:
    """Angles (N, 7) of the filter on a whole stream, plainly; ``gyro`` (N, 3, 3) rad/s for a
    gyro config (NaN: no rate)."""
    if config.candidates or config.bias:
        raise ValueError("the reference filter has no static candidates and no reading-bias states")
    if config.gyro and gyro is None:
        raise ValueError("a gyro config needs the gyro rates")
    k = KalmanEstimator(config, geometry)  # only for its start (the static solution) and limits
    nd = 3 if config.state == "accelerations" else 2
    r = np.array(config.measurement, float)
    rr = np.concatenate([np.repeat(r ** 2, 3), np.repeat(np.array(config.gyro_measurement, float) ** 2, 3)])
    lower, upper = k._lower, k._upper
    mirror = geometry.side == "right"
    out = np.empty((len(t), 7))
    first = 0
    offset = np.zeros((3, 3))
    if config.start == "calibration":  # held in the pose; the rates' mean is the zero offset
        first = int(np.sum(t < t[0] + config.calibration))
        out[:first] = np.clip(CALIBRATION_POSE, lower, upper)
        if config.gyro and first < len(t):
            with np.errstate(all="ignore"):
                offset = np.nan_to_num(np.nanmean(np.asarray(gyro[:first], float), axis=0), nan=0.0)
    if first == len(t):
        return out
    k._start(float(t[first]), np.asarray(readings[first], float))
    x, p = k._x.copy(), k._p.copy()
    nb = len(x) - 7 * nd
    for i in range(first, len(t)):
        zraw = np.asarray(readings[i], float).ravel()
        z = zraw.copy()
        if mirror:
            z[1::3] *= -1.0
        rates = config.gyro and bool(np.any(np.isfinite(gyro[i])))
        if rates:
            g = (np.asarray(gyro[i], float) - offset).ravel()
            if mirror:  # a right arm's rates un-mirrored: x and z negate
                g[0::3] *= -1.0
                g[2::3] *= -1.0
            z = np.concatenate([z, g])
        m = len(z)
        if i > first:
            f, qd = _transition_with_biases(t[i] - t[i - 1], config, nd, nb)
            x, p = f @ x, f @ p @ f.T + qd
        p, _ = _make_pd(p)
        xp, xi = x.copy(), x.copy()
        for _ in range(config.iterations):
            h, hj = _h(xi, nd, geometry, rates), _jacobian(xi, nd, geometry, rates)
            high, low = zraw >= SAT_HIGH, zraw <= SAT_LOW
            if mirror:
                high[1::3], low[1::3] = low[1::3].copy(), high[1::3].copy()
            use = np.ones(m, bool)
            sat = np.zeros(m, bool)
            if config.saturation == "drop":
                sat[:9] = high | low
            elif config.saturation == "onesided":
                sat[:9] = (high & (h[:9] >= z[:9])) | (low & (h[:9] <= z[:9]))
            use &= ~sat & np.isfinite(z)
            hj[~use] = 0.0
            s = hj @ p @ hj.T + np.diag(np.where(use, rr[:m], 1.0))
            kt = np.linalg.solve(s, hj @ p)  # S⁻¹ H P: the transposed gain
            y = np.where(use, z - h - hj @ (xp - xi), 0.0)
            xi = xp + kt.T @ y
        ikh = np.eye(len(x)) - kt.T @ hj
        p = ikh @ p @ ikh.T + kt.T @ np.diag(np.where(use, rr[:m], 0.0)) @ kt
        x = xi if np.all(np.isfinite(xi)) else xp
        for j in np.flatnonzero(np.array(config.pull) > 0) if i > first else ():
            # the pull: "a_j is the middle of its limits", variance 1 / (pull·dt)
            s_j = p[j, j] + 1.0 / (config.pull[j] * (t[i] - t[i - 1]))
            gain = p[:, j] / s_j
            x = x + gain * (0.5 * (lower[j] + upper[j]) - x[j])
            p = p - np.outer(gain, p[j, :])
        p, _ = _make_pd(p)
        if config.clamp:
            for j in range(7):
                d = [7 * k + j for k in range(1, nd)]  # joint j's rate (and acceleration)
                if x[j] < lower[j]:
                    x[j] = lower[j]
                    x[d] = np.maximum(x[d], 0.0)  # nothing further out of the limit
                elif x[j] > upper[j]:
                    x[j] = upper[j]
                    x[d] = np.minimum(x[d], 0.0)
        out[i] = x[:7]
    return out

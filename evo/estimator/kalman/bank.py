"""A bank of Kalman hypotheses on the poses the readings cannot tell apart (thesis:
"Future work"; issue 11; docs/model.md "Static twins and the hypothesis bank").

Gravity fixes each unit's frame only up to a turn about the vertical. For the upper arm that
turn is the whole arm's heading; the forearm's frame then follows from the elbow's one angle;
but the hand hangs from the forearm on a three-angle wrist, so its turn about the vertical is
a free parameter of the static readings (within the joint limits), and other branches exist
too. These *static twins* differ only in the dynamic part of the readings, which slow motion
keeps small. One filter follows one pose; the bank keeps the twins alive as filters of their
own and lets the prediction misfit, accumulated over frames, choose among them.

The bank keeps up to ``hypotheses`` filters. Every ``spawn_every`` frames it solves the
static readings of the leading filter's pose from ``spawn_starts`` random poses (one seeded
generator per stream: a stream's bits do not depend on how it is fed) and starts a new filter
on each twin that lies farther than ``spawn_distance`` (heading-aligned end-point distance,
m) from every filter it has; it then drops the worst until ``hypotheses`` are left (never the
leader). Each filter's score is its prediction misfit (``nis`` of
:func:`~evo.estimator.kalman.filter.run_filter`) discounted by ``forget`` per frame; the
estimate of a frame is the angles of the filter of least score. All causal.

The static solve is total (issue 26): a damped step it cannot solve for, or one that is not
finite, ends the solve where it is (the misfit then says whether that is a twin).

Speed (issue 27), every bit as before: the frames between two twin searches run in one
compiled call (:func:`run_bank`: each filter's step, the scores, the leader, the fits), the
search itself in Python; the static solve's Jacobian redoes per angle only the stages and
points that angle reaches (:func:`~evo.estimator.kalman.model.readings_moved`).
"""

from __future__ import annotations

import numpy as np

from evo.arm.geometry import ArmGeometry
from evo.arm.kinematics import end_points
from evo.estimator.kalman import selfcal
from evo.estimator.kalman.filter import frame_work, step
from evo.estimator.kalman.model import readings, readings_kept, readings_moved
from evo.jit import jit as _jit  # noqa: E402  (the cache decision is evo.jit's)

#: The generator seed of each stream's spawns (reset with the stream).
SPAWN_SEED = 20261214
#: A static solve that ends within this misfit (m/s², Euclidean over the nine readings) is a twin.
TWIN_MISFIT = 1e-3
_STEP = 1e-6


@_jit
def _static(a, arm, scratch, z, out):
    readings(a, z, z, arm, scratch, out)


@_jit
def static_solve(target, a, lower, upper, arm, iterations):
    """Damped Gauss–Newton, projected on the limits, of the static readings of angles ``a``
    (7,, changed in place) against ``target`` (3, 3) of a left arm; returns the final misfit
    (Euclidean norm over the nine readings, m/s²); a step that cannot be solved ends it."""
    scratch = np.zeros((3, 3, 3))
    z = np.zeros(7)
    h = np.zeros((3, 3))
    hp = np.zeros((3, 3))
    jac = np.zeros((9, 7))
    r = np.zeros(9)
    trial = np.zeros(7)
    damping = 1e-3
    _static(a, arm, scratch, z, h)
    cost = 0.0
    for i in range(9):
        r[i] = target[i // 3, i % 3] - h[i // 3, i % 3]
        cost += r[i] * r[i]
    th = np.zeros((7, 3))
    cs = np.zeros((7, 2))
    pre = np.zeros((3, 7, 4, 3))
    base = np.zeros(9)
    jtj = np.zeros((7, 7))
    jtr = np.zeros(7)
    m = np.zeros((7, 7))
    for _ in range(iterations):
        # the readings at a, kept: each column redoes only what its angle reaches (issue 27)
        readings_kept(a, z, z, arm, th, cs, pre, scratch, hp)
        for i in range(9):
            base[i] = hp[i // 3, i % 3]
        for c in range(7):
            keep = a[c]
            a[c] = keep + _STEP
            readings_moved(a, c, 0, th, cs, arm, pre, scratch, base, hp)
            a[c] = keep
            for i in range(9):
                jac[i, c] = (hp[i // 3, i % 3] - h[i // 3, i % 3]) / _STEP
        np.dot(jac.T, jac, jtj)  # into scratch: the very BLAS calls of jac.T @ jac and jac.T @ r
        np.dot(jac.T, r, jtr)
        improved = False
        for _try in range(8):
            m[:, :] = jtj
            for c in range(7):
                m[c, c] += damping * (1.0 + jtj[c, c])
            try:
                d = np.linalg.solve(m, jtr)
            except Exception:  # a non-finite Jacobian: no step from here
                break
            for c in range(7):
                trial[c] = min(max(a[c] + d[c], lower[c]), upper[c])
            _static(trial, arm, scratch, z, hp)
            new = 0.0
            for i in range(9):
                e = target[i // 3, i % 3] - hp[i // 3, i % 3]
                new += e * e
            if new < cost:
                a[:] = trial
                h[:, :] = hp
                cost = new
                for i in range(9):
                    r[i] = target[i // 3, i % 3] - h[i // 3, i % 3]
                damping = max(damping * 0.3, 1e-9)
                improved = True
                break
            damping *= 10.0
        if not improved or cost < 1e-20:
            break
    return np.sqrt(cost)


def compile_tail() -> None:
    """Compile (or load from numba's cache) kernels a first compile of :func:`run_bank` reaches
    late, with the types it calls them with: the twin search's :func:`static_solve` and the
    linear solves of the fits' ``selfcal.observe``. Another process can do this while one
    compiles the bank, which then finds them in the cache (``evo quickstart``'s first run,
    issue 25; a slow test in tests/test_cli.py checks the types)."""
    import numba

    a1, a2 = (numba.types.Array(numba.float64, d, "C") for d in (1, 2))
    static_solve.compile((a2, a1, a1, a1, a1, numba.int64))
    selfcal._solve.compile((a2, a1, a1))
    selfcal.solve_axes.compile((a2, numba.float64, a1))
    selfcal.to_z.compile((a1, a2))


def static_readings(angles: np.ndarray, arm: np.ndarray) -> np.ndarray:
    """``O_nᵀ g`` (3, 3) of a left arm at rest with these angles."""
    out = np.zeros((3, 3))
    _static(np.ascontiguousarray(angles, float), arm, np.zeros((3, 3, 3)), np.zeros(7), out)
    return out


def twins(angles: np.ndarray, arm: np.ndarray, lower: np.ndarray, upper: np.ndarray, starts: int,
          rng: np.random.Generator, iterations: int = 40) -> list[np.ndarray]:
    """Poses inside the limits with the static readings of ``angles``, solved from ``starts``
    random poses (drawn from ``rng``); the truth itself may be among them."""
    target = static_readings(angles, arm)
    found = []
    for x0 in lower + (upper - lower) * rng.random((starts, 7)):
        a = x0.copy()
        if static_solve(target, a, lower, upper, arm, iterations) < TWIN_MISFIT:
            found.append(a)
    return found


def far_twins(candidates: list[np.ndarray], held: list[np.ndarray], geometry: ArmGeometry,
              distance: float) -> list[np.ndarray]:
    """The candidates farther than ``distance`` (aligned end-point MAE, m) from every pose in
    ``held`` and from each other (earlier ones first)."""
    # here: evo.fitness imports the estimators
    from evo.fitness.aligned import heading_angles, rotate_about_vertical
    if not candidates:
        return []
    ends = end_points(np.array([*held, *candidates]), geometry)  # one kinematics call
    kept = list(range(len(held)))
    out = []
    for i, c in enumerate(candidates, start=len(held)):
        others = ends[kept]
        mine = np.repeat(ends[i][None], len(kept), 0)
        turned = rotate_about_vertical(mine, heading_angles(others, mine))
        if np.linalg.norm(turned - others, axis=2).mean(axis=1).min() > distance:
            out.append(c)
            kept.append(i)
    return out


@_jit
def run_bank(t, z_all, g_all, has_gyro, xs, ps, mems, scores, forget, q, r_dev, nd, nrb, iterations, sat_mode,
             sat_lo, sat_hi, clamp, lower, upper, mirror, arm, candidates, use_candidates, prior_weight, pull, out,
             fit, fit_offsets, fit_axes, offset_lam, axis_lam, axis_dynamics, offset_dynamics, fa, fr, fb, fs, fp, fq,
             fit_t):
    """Frames t (N,) of the bank, compiled (issue 27; the frames between two twin searches, or
    a stream with fits and one filter): per frame, with ``fit`` the readings (and gyro rates)
    corrected by the fits so far (:func:`~evo.estimator.kalman.selfcal.correct`); every filter
    i of xs (H, n), ps (H, n, n), mems (H, 3) one :func:`~evo.estimator.kalman.filter.step`,
    its score ``forget · scores[i] + nis``; the leader (least score, ties the older) written
    to out (N, 7); with ``fit`` the frame observed with the leader's dynamic part (the fits'
    sums fa, fr, fs and estimates fb, fp, fq; fit_t: the last observed frame's time and
    whether there is one). The arithmetic of the estimator's per-frame loop before, so the
    same bits. Returns the last frame's leader."""
    h, n = xs.shape
    fw = frame_work(n, has_gyro)
    # each filter's state copied into these and back: the steps then take the contiguous
    # arrays of the single filter's (one compiled step, and numba copies no operand of a product)
    x1, p1, mem1 = np.zeros(n), np.zeros((n, n)), np.zeros(3)
    zk = np.zeros((3, 3))
    gk = np.zeros((3, 3))
    dyn = np.zeros((3, 3))
    best = 0
    for k in range(t.shape[0]):
        z, gr = z_all[k], g_all[k]
        if fit:
            selfcal.correct(z_all[k], fb, fq, sat_lo, sat_hi, zk)
            z = zk
            if has_gyro:
                selfcal.turn_rates(g_all[k], fq, gk)
                gr = gk
        best, best_score = 0, np.inf
        for i in range(h):
            x1[:], p1[:, :], mem1[:] = xs[i], ps[i], mems[i]
            nis = step(t[k], z, gr, has_gyro, x1, p1, mem1, q, r_dev, nd, nrb, iterations, sat_mode, sat_lo,
                       sat_hi, clamp, lower, upper, mirror, arm, candidates[k], use_candidates, prior_weight, pull,
                       True, fw)
            xs[i], ps[i], mems[i] = x1, p1, mem1
            scores[i] = forget * scores[i] + nis
            if scores[i] < best_score:  # ties: the older filter
                best, best_score = i, scores[i]
        for j in range(7):
            out[k, j] = xs[best, j]
        if fit:
            dt = t[k] - fit_t[0] if fit_t[1] > 0.0 else 0.0
            fit_t[0], fit_t[1] = t[k], 1.0
            selfcal.dynamic_part(xs[best], nd, arm, mirror, dyn)
            selfcal.observe(z_all[k], dt, dyn, fit_offsets, fit_axes, offset_lam, axis_lam, axis_dynamics,
                            offset_dynamics, sat_lo, sat_hi, fa, fr, fb, fs, fp, fq)
    return best

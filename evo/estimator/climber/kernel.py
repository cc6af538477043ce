"""The estimator's compiled hot loop (numba), equal to :mod:`evo.estimator.climber.reference`
frame by frame (thesis: "Algorithm implementation"; SPEC §5).

It performs the reference's floating-point operations in the reference's order, so the
two agree to the bit; it is faster because a one-angle move only recomputes what that
angle changes. The chain is split where angles enter it:

    positions, from the hand inwards:  H  = J3 W3 m3 + B2        (a5..a7)
                                       F2 = J2 m2 + B1, H2 = J2 H + B1   (a4..a7)
                                       L  = J1 [m1, F2, H2]     (all)
    sensor-frame gravity, outside in:  G1 = J1^T z, G2 = J2^T G1, G3 = W3^T J3^T G2

and every term keeps its per-sensor or per-angle parts, summed in the reference's order.
A candidate is built in a second copy of the state; taking it swaps the copies, and
before the next candidate only what the last move wrote is copied back (a tail of the
state: the layout puts each sensor block after the ones before it in the chain).

State layout (one float64 row per copy): see the offsets below.

Total (issue 26): every estimate is the start or the last estimate plus whole steps, so it
is finite whatever the readings. The interval divisions use numpy's semantics
(:mod:`evo.jit`), where Python's raised ZeroDivisionError: a repeated time (dt = 0, which
``Estimator.step`` refuses but a batch may hold) or an interval so short that they
overflow make the dynamic term NaN or inf, no move then beats the start, and the frames
whose history spans that interval keep the last estimate (the reference does the same).

About 410 lines: the compiled hot loop must mirror the reference operation by operation,
and numba needs its helpers in one module to inline them.
"""

from __future__ import annotations

import math

import numpy as np

from evo.arm.sensor import G
from evo.estimator.climber.model import MIN_READING, TIE_RTOL, Params

# Offsets into a state row: per-angle scalars first, then one block per sensor, ordered
# so that what a move of angle i can change is the scalars of i plus one tail [BLOCK_LO, end).
X_, C_, S_, CT_, ST_ = 0, 7, 14, 21, 22
DOM_, SM0_, SM1_ = 23, 30, 37               # per-angle parts of domain, smooth0, smooth1
L1_, G1_, STAT1_, DYN1_ = 44, 47, 50, 51    # sensor 1: position, O^T z, static and dynamic parts
F2_, L2_, G2_, STAT2_, DYN2_ = 52, 55, 58, 61, 62
H_, H2_, L3_, G3_, STAT3_, DYN3_ = 63, 66, 69, 72, 75, 76
# The gyro term's fields (issue 13), after the thesis's: per sensor the world X and Y axes
# in the sensor frame (O_n^T e_x, O_n^T e_y) and the sensor's part. A move's tail copy
# [BLOCK_LO, end) covers them (for a hand move it also copies the arm's, unchanged).
FD1_, GYR1_, FD2_, GYR2_, FD3_, GYR3_ = 77, 83, 84, 90, 91, 97
NSTATE = 98
FD_OFF = (FD1_, FD2_, FD3_)
GYR_OFF = (GYR1_, GYR2_, GYR3_)
L_OFF = (L1_, L2_, L3_)
G_OFF = (G1_, G2_, G3_)
STAT_OFF = (STAT1_, STAT2_, STAT3_)
DYN_OFF = (DYN1_, DYN2_, DYN3_)
BLOCK_LO = (L1_, F2_, H_)                    # first field of each sensor's block

# Frame context: unit readings, readings, previous readings, L(p0), v0, cos/sin of p0, and
# the gyro's targets: O_n(p0)^T e_x, e_y turned back by the interval's rotation (6 a sensor).
U_, O_, OP_, L0_, V0_, PC_, PS_, PCT_, PST_, TG_ = 0, 9, 18, 27, 36, 45, 52, 59, 60, 61
NCTX = 79

from evo.jit import inline as _inline, jit as _jit, kernel_array  # noqa: E402  (one place decides about the cache)


@_inline
def _rx(c, s, v0, v1, v2):
    return v0, c * v1 + s * v2, -s * v1 + c * v2


@_inline
def _ry(c, s, v0, v1, v2):
    return c * v0 + s * v2, v1, -s * v0 + c * v2


@_inline
def _rz(c, s, v0, v1, v2):
    return c * v0 + s * v1, -s * v0 + c * v1, v2


@_inline
def _norm3(a0, a1, a2):
    return math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)


@_inline
def _put(st, o, v):
    st[o] = v[0]
    st[o + 1] = v[1]
    st[o + 2] = v[2]


@_inline
def _get(st, o):
    return st[o], st[o + 1], st[o + 2]


@_inline
def _hand(st, mounts, l2):
    v = _rx(st[C_ + 6], st[S_ + 6], mounts[2, 0], mounts[2, 1], mounts[2, 2])
    v = _rz(st[C_ + 5], st[S_ + 5], v[0], v[1], v[2])
    v = _ry(st[C_ + 4], st[S_ + 4], v[0], v[1], v[2])
    _put(st, H_, (v[0], v[1] + l2, v[2]))


@_inline
def _elbow(st, mounts, l1, fore):
    c, s = st[C_ + 3], st[S_ + 3]
    if fore:
        v = _rz(c, s, mounts[1, 0], mounts[1, 1], mounts[1, 2])
        _put(st, F2_, (v[0], v[1] + l1, v[2]))
    v = _rz(c, s, st[H_], st[H_ + 1], st[H_ + 2])
    _put(st, H2_, (v[0], v[1] + l1, v[2]))


@_inline
def _shoulder(st, n, v0, v1, v2):
    v = _ry(st[CT_], st[ST_], v0, v1, v2)
    v = _rx(st[C_ + 1], st[S_ + 1], v[0], v[1], v[2])
    _put(st, L_OFF[n], _ry(st[C_], st[S_], v[0], v[1], v[2]))


@_inline
def _to_sensor(n, v0, v1, v2, cs, c, s, ct, stw):
    """O_n^T (v0, v1, v2); cos and sin of the pose are cs[c:c+7], cs[s:s+7]."""
    v = _ry(cs[c], -cs[s], v0, v1, v2)
    v = _rx(cs[c + 1], -cs[s + 1], v[0], v[1], v[2])
    v = _ry(ct, -stw, v[0], v[1], v[2])
    if n == 0:
        return v
    v = _rz(cs[c + 3], -cs[s + 3], v[0], v[1], v[2])
    if n == 1:
        return v
    v = _ry(cs[c + 4], -cs[s + 4], v[0], v[1], v[2])
    v = _rz(cs[c + 5], -cs[s + 5], v[0], v[1], v[2])
    v = _rx(cs[c + 6], -cs[s + 6], v[0], v[1], v[2])
    return -v[1], v[0], v[2]


@_inline
def _gravity_dirs(st, first):
    """G_n = O_n^T z from sensor ``first`` on, reusing the prefix before it."""
    if first == 0:
        v = _ry(st[C_], -st[S_], 0.0, 0.0, 1.0)
        v = _rx(st[C_ + 1], -st[S_ + 1], v[0], v[1], v[2])
        _put(st, G1_, _ry(st[CT_], -st[ST_], v[0], v[1], v[2]))
    if first <= 1:
        _put(st, G2_, _rz(st[C_ + 3], -st[S_ + 3], st[G1_], st[G1_ + 1], st[G1_ + 2]))
    v = _ry(st[C_ + 4], -st[S_ + 4], st[G2_], st[G2_ + 1], st[G2_ + 2])
    v = _rz(st[C_ + 5], -st[S_ + 5], v[0], v[1], v[2])
    v = _rx(st[C_ + 6], -st[S_ + 6], v[0], v[1], v[2])
    _put(st, G3_, (-v[1], v[0], v[2]))


@_inline
def _frame_dirs(st, first):
    """D_n = (O_n^T e_x, O_n^T e_y) from sensor ``first`` on, as _gravity_dirs does for e_z."""
    for j in range(2):
        o = 3 * j
        if first == 0:
            v = _ry(st[C_], -st[S_], 1.0 - j, float(j), 0.0)
            v = _rx(st[C_ + 1], -st[S_ + 1], v[0], v[1], v[2])
            _put(st, FD1_ + o, _ry(st[CT_], -st[ST_], v[0], v[1], v[2]))
        if first <= 1:
            _put(st, FD2_ + o, _rz(st[C_ + 3], -st[S_ + 3], st[FD1_ + o], st[FD1_ + o + 1], st[FD1_ + o + 2]))
        v = _ry(st[C_ + 4], -st[S_ + 4], st[FD2_ + o], st[FD2_ + o + 1], st[FD2_ + o + 2])
        v = _rz(st[C_ + 5], -st[S_ + 5], v[0], v[1], v[2])
        v = _rx(st[C_ + 6], -st[S_ + 6], v[0], v[1], v[2])
        _put(st, FD3_ + o, (-v[1], v[0], v[2]))


@_inline
def _gyro_part(st, n, ctx, comp):
    """w_n · |D_n - target_n| (the two axes' differences together: a chordal distance)."""
    d = FD_OFF[n]
    q = TG_ + 6 * n
    acc = 0.0
    for j in range(6):
        e = st[d + j] - ctx[q + j]
        acc += e * e
    st[GYR_OFF[n]] = comp[5, n] * math.sqrt(acc)


@_inline
def _angle_parts(st, i, ctx_p0, ctx_p1, comp, lower, upper, use_hist):
    x = st[X_ + i]
    lo = lower[i]
    hi = upper[i]
    if x < lo:
        d = lo - x
    elif x > hi:
        d = x - hi
    else:
        d = 0.0
    st[DOM_ + i] = comp[1, i] * d
    if use_hist:
        st[SM0_ + i] = comp[2, i] * abs(x - ctx_p0[i])
        st[SM1_ + i] = comp[3, i] * abs(x - 2.0 * ctx_p0[i] + ctx_p1[i])


@_inline
def _sensor_parts(st, n, ctx, comp, active, use_hist, dt0, den, centred):
    if active[0]:
        g = G_OFF[n]
        u = U_ + 3 * n
        st[STAT_OFF[n]] = comp[0, n] * _norm3(ctx[u] - st[g], ctx[u + 1] - st[g + 1], ctx[u + 2] - st[g + 2])
    if use_hist and active[4]:
        lo = L_OFF[n]
        q = L0_ + 3 * n
        r = V0_ + 3 * n
        a0 = ((st[lo] - ctx[q]) / dt0 - ctx[r]) / den
        a1 = ((st[lo + 1] - ctx[q + 1]) / dt0 - ctx[r + 1]) / den
        a2 = ((st[lo + 2] - ctx[q + 2]) / dt0 - ctx[r + 2]) / den
        a2 = a2 + G
        if centred:
            v = _to_sensor(n, a0, a1, a2, ctx, PC_, PS_, ctx[PCT_], ctx[PST_])
            ob = OP_ + 3 * n
        else:
            v = _to_sensor(n, a0, a1, a2, st, C_, S_, st[CT_], st[ST_])
            ob = O_ + 3 * n
        st[DYN_OFF[n]] = comp[4, n] * _norm3(v[0] - ctx[ob], v[1] - ctx[ob + 1], v[2] - ctx[ob + 2])


@_inline
def power(e, p):
    """e ** p, with the exponents 1 and 2 done exactly (as the reference does)."""
    if p == 1.0:
        return e
    if p == 2.0:
        return e * e
    return e ** p


@_inline
def _total(st, weight, expo, active, use_hist, use_gyro):
    total = 0.0
    if active[0]:
        e = 0.0
        e += st[STAT1_]
        e += st[STAT2_]
        e += st[STAT3_]
        total += weight[0] * power(e, expo[0])
    if active[1]:
        e = 0.0
        for i in range(7):
            e += st[DOM_ + i]
        total += weight[1] * power(e, expo[1])
    if not use_hist:
        return total
    if active[2]:
        e = 0.0
        for i in range(7):
            e += st[SM0_ + i]
        total += weight[2] * power(e, expo[2])
    if active[3]:
        e = 0.0
        for i in range(7):
            e += st[SM1_ + i]
        total += weight[3] * power(e, expo[3])
    if active[4]:
        e = 0.0
        e += st[DYN1_]
        e += st[DYN2_]
        e += st[DYN3_]
        total += weight[4] * power(e, expo[4])
    if use_gyro:
        e = 0.0
        e += st[GYR1_]
        e += st[GYR2_]
        e += st[GYR3_]
        total += weight[5] * power(e, expo[5])
    return total


@_inline
def _update(st, i, ctx, p0, p1, comp, active, lower, upper, mounts, l1, l2, use_hist, dt0, den,
            centred, use_gyro):
    """Recompute everything angle i feeds, after st[X_+i] changed (i = -1: everything)."""
    if i < 0:
        for j in range(7):
            st[C_ + j] = math.cos(st[X_ + j])
            st[S_ + j] = math.sin(st[X_ + j])
    else:
        st[C_ + i] = math.cos(st[X_ + i])
        st[S_ + i] = math.sin(st[X_ + i])
    if i <= 0 or i == 2:
        tw = st[X_ + 2] - st[X_ + 0]
        st[CT_] = math.cos(tw)
        st[ST_] = math.sin(tw)
    if i < 0 or i >= 4:
        _hand(st, mounts, l2)
    if i < 0 or i >= 3:
        _elbow(st, mounts, l1, i <= 3)
    first = 0 if i <= 2 else (1 if i == 3 else 2)
    if first == 0:
        _shoulder(st, 0, mounts[0, 0], mounts[0, 1], mounts[0, 2])
    if first <= 1:
        _shoulder(st, 1, st[F2_], st[F2_ + 1], st[F2_ + 2])
    _shoulder(st, 2, st[H2_], st[H2_ + 1], st[H2_ + 2])
    if active[0]:
        _gravity_dirs(st, first)
    if use_gyro:
        _frame_dirs(st, first)
    for n in range(first, 3):
        _sensor_parts(st, n, ctx, comp, active, use_hist, dt0, den, centred)
        if use_gyro:
            _gyro_part(st, n, ctx, comp)
    if i < 0:
        for j in range(7):
            _angle_parts(st, j, p0, p1, comp, lower, upper, use_hist)
    else:
        _angle_parts(st, i, p0, p1, comp, lower, upper, use_hist)


@_inline
def _sync(dst, src, i):
    """Copy into dst what a move of angle i may have written: i's scalars and the tail of
    the state from the first sensor block i feeds."""
    dst[X_ + i] = src[X_ + i]
    dst[C_ + i] = src[C_ + i]
    dst[S_ + i] = src[S_ + i]
    dst[CT_] = src[CT_]
    dst[ST_] = src[ST_]
    dst[DOM_ + i] = src[DOM_ + i]
    dst[SM0_ + i] = src[SM0_ + i]
    dst[SM1_ + i] = src[SM1_ + i]
    lo = BLOCK_LO[0] if i <= 2 else (BLOCK_LO[1] if i == 3 else BLOCK_LO[2])
    for j in range(lo, NSTATE):
        dst[j] = src[j]


@_inline
def _gyro_targets(ctx, gcur, mem, dt0, w):
    """Per sensor: O_n(p0)^T e_x and e_y turned by Exp(-w dt0), w the interval's mean rate
    less the calibrated bias (O(k) = O(k-1) Exp([w dt]x), so O(k)^T e = Exp(-[w dt]x) O(k-1)^T e);
    ``w`` (3,) is scratch."""
    nb = mem[M_NBIAS]
    for n in range(3):
        for j in range(3):
            b = mem[M_BIAS + 3 * n + j] / nb if nb > 0.0 else 0.0
            w[j] = -(0.5 * (gcur[3 * n + j] + mem[M_GPREV + 3 * n + j]) - b) * dt0
        ang = _norm3(w[0], w[1], w[2])
        for j in range(2):
            v = _to_sensor(n, 1.0 - j, float(j), 0.0, ctx, PC_, PS_, ctx[PCT_], ctx[PST_])
            if ang > 0.0:
                k0, k1, k2 = w[0] / ang, w[1] / ang, w[2] / ang
                c, sn = math.cos(ang), math.sin(ang)
                kv = k0 * v[0] + k1 * v[1] + k2 * v[2]
                x0 = v[0] * c + (k1 * v[2] - k2 * v[1]) * sn + k0 * kv * (1.0 - c)
                x1 = v[1] * c + (k2 * v[0] - k0 * v[2]) * sn + k1 * kv * (1.0 - c)
                x2 = v[2] * c + (k0 * v[1] - k1 * v[0]) * sn + k2 * kv * (1.0 - c)
                v = (x0, x1, x2)
            _put(ctx, TG_ + 6 * n + 3 * j, v)


@_inline
def _positions(x, mounts, l1, l2, out, st):
    """Sensor positions of pose x into out (9,), through a scratch state row."""
    for j in range(7):
        st[X_ + j] = x[j]
        st[C_ + j] = math.cos(x[j])
        st[S_ + j] = math.sin(x[j])
    tw = x[2] - x[0]
    st[CT_] = math.cos(tw)
    st[ST_] = math.sin(tw)
    _hand(st, mounts, l2)
    _elbow(st, mounts, l1, True)
    _shoulder(st, 0, mounts[0, 0], mounts[0, 1], mounts[0, 2])
    _shoulder(st, 1, st[F2_], st[F2_ + 1], st[F2_ + 2])
    _shoulder(st, 2, st[H2_], st[H2_ + 1], st[H2_ + 2])
    for n in range(3):
        for j in range(3):
            out[3 * n + j] = st[L_OFF[n] + j]


@_jit
def run_frames(t, obs, weight, expo, comp, active, lower, upper, mounts, l1, l2, first_step,
               halvings, passes, start, stateless, centred, mirror, mem, out, gyro, has_gyro, gyro_cal):
    """Estimate frames t (N,), readings obs (N, 3, 3) into out (N, 7); gyro (N, 3, 3) rad/s
    when ``has_gyro`` (a NaN row: no gyro that frame).

    ``mem`` (float64, ``MEM_SIZE``) carries the stream between calls: frame count,
    last two times, last two estimates, the last gyro rates and the gyro-bias sums, so a
    stream fed one frame at a time gives the same angles as one batch call.
    """
    st = np.empty((2, NSTATE))
    ctx = np.zeros(NCTX)
    scratch = np.empty(NSTATE)
    l1buf = np.empty(9)
    p0 = mem[3:10]
    p1 = mem[10:17]
    xstart = np.empty(7)
    gcur = np.zeros(9)
    wscratch = np.empty(3)
    for k in range(t.shape[0]):
        kk = int(mem[0])
        if kk == 0:
            mem[M_T0] = t[k]
        gyro_ok = has_gyro
        if has_gyro:
            for r in range(9):
                v = gyro[k, r // 3, r % 3]
                if not math.isfinite(v):
                    gyro_ok = False
                # a right arm's rates are the left arm's with x and z negated
                gcur[r] = -v if (mirror and r % 3 != 1) else v
            if gyro_ok and t[k] - mem[M_T0] < gyro_cal:
                for r in range(9):
                    mem[M_BIAS + r] += gcur[r]
                mem[M_NBIAS] += 1.0
        for n in range(3):
            for j in range(3):
                v = obs[k, n, j]
                if mirror and j == 1:
                    v = -v
                ctx[O_ + 3 * n + j] = v
            r = _norm3(ctx[O_ + 3 * n], ctx[O_ + 3 * n + 1], ctx[O_ + 3 * n + 2])
            for j in range(3):
                ctx[U_ + 3 * n + j] = 0.0 if r < MIN_READING else ctx[O_ + 3 * n + j] / r
        use_hist = kk >= 1 and not stateless
        dt0 = t[k] - mem[1] if kk >= 1 else 0.0
        dt1 = mem[1] - mem[2] if kk >= 2 else dt0
        if kk == 1:
            for j in range(7):
                p1[j] = p0[j]
        den = 0.0
        if use_hist:
            _positions(p0, mounts, l1, l2, ctx[L0_:L0_ + 9], scratch)
            _positions(p1, mounts, l1, l2, l1buf, scratch)
            for j in range(9):
                ctx[V0_ + j] = (ctx[L0_ + j] - l1buf[j]) / dt1
            den = 0.5 * dt0 + 0.5 * dt1
            for j in range(7):
                ctx[PC_ + j] = math.cos(p0[j])
                ctx[PS_ + j] = math.sin(p0[j])
            ctx[PCT_] = math.cos(p0[2] - p0[0])
            ctx[PST_] = math.sin(p0[2] - p0[0])
        use_gyro = use_hist and active[5] and gyro_ok and mem[M_GOK] > 0.0
        if use_gyro:
            _gyro_targets(ctx, gcur, mem, dt0, wscratch)
        for j in range(7):
            xstart[j] = start[j] if (stateless or kk == 0) else p0[j]
        # climb
        cur = st[0]
        cand = st[1]
        for j in range(7):
            cur[X_ + j] = xstart[j]
        _update(cur, -1, ctx, p0, p1, comp, active, lower, upper, mounts, l1, l2, use_hist,
                dt0, den, centred, use_gyro)
        for j in range(NSTATE):
            cand[j] = cur[j]
        dirty = 0  # cand differs from cur at most in what a move of angle `dirty` writes
        e = _total(cur, weight, expo, active, use_hist, use_gyro)
        step = first_step
        for _level in range(halvings + 1):
            for _pass in range(passes):
                improved = False
                for i in range(7):
                    for sgn in (1.0, -1.0):
                        _sync(cand, cur, dirty)
                        cand[X_ + i] = cur[X_ + i] + sgn * step
                        _update(cand, i, ctx, p0, p1, comp, active, lower, upper, mounts, l1, l2,
                                use_hist, dt0, den, centred, use_gyro)
                        ec = _total(cand, weight, expo, active, use_hist, use_gyro)
                        dirty = i
                        if ec < e - TIE_RTOL * e:
                            cur, cand = cand, cur
                            e = ec
                            improved = True
                            break
                if not improved:
                    break
            step = step * 0.5
        for j in range(7):
            out[k, j] = cur[X_ + j]
        # roll the history
        for j in range(7):
            p1[j] = p0[j]
            p0[j] = cur[X_ + j]
        for j in range(9):
            ctx[OP_ + j] = ctx[O_ + j]
        for r in range(9):
            mem[M_GPREV + r] = gcur[r]
        mem[M_GOK] = 1.0 if gyro_ok else 0.0
        mem[2] = mem[1]
        mem[1] = t[k]
        mem[0] = kk + 1


#: Stream memory: frame count, last two times, p0 (7), p1 (7), then the gyro's: last rates
#: (9, un-mirrored), whether they were there, bias sums (9) and count, the stream's first time.
M_GPREV, M_GOK, M_BIAS, M_NBIAS, M_T0 = 17, 26, 27, 36, 37
MEM_SIZE = 38


def new_memory(p: Params) -> np.ndarray:
    """A fresh stream memory: no frames seen, history at the start pose."""
    mem = np.zeros(MEM_SIZE)
    mem[3:10] = p.start_pose
    mem[10:17] = p.start_pose
    return mem


def estimate(t: np.ndarray, readings: np.ndarray, p: Params, mem: np.ndarray | None = None,
             gyro: np.ndarray | None = None) -> np.ndarray:
    """Angles (N, 7) for times (N,) and readings (N, 3, 3); ``mem`` continues a stream;
    gyro (N, 3, 3) rad/s or None."""
    t, readings = kernel_array(t), kernel_array(readings)
    out = np.empty((len(t), 7))
    if mem is None:
        mem = new_memory(p)
    has_gyro = gyro is not None
    g = kernel_array(gyro) if has_gyro else _NO_GYRO
    run_frames(t, readings, p.weight, p.exponent, p.components, p.active, p.lower, p.upper,
               p.mounts, p.l1, p.l2, p.first_step, p.halvings, p.passes, p.start_pose,
               p.stateless, p.alignment == 1, p.mirror, mem, out, g, has_gyro, p.gyro_calibration)
    return out


_NO_GYRO = np.zeros((0, 3, 3))

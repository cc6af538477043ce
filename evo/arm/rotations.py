"""Elementary rotations in the thesis's printed convention (SPEC §2).

    Rx(a) = [[1,0,0],[0,c,s],[0,-s,c]]
    Ry(a) = [[c,0,s],[0,1,0],[-s,0,c]]
    Rz(a) = [[c,s,0],[-s,c,0],[0,0,1]]

Each mixes one pair (u, w) of a vector's components as (c u + s w, -s u + c w). The
functions here apply them elementwise to stacks of vectors (no per-frame Python), and
carry second-order time jets (value, first and second derivative) through them for the
simulator's analytic accelerations (thesis: "Acceleration calculations").
"""

from __future__ import annotations

import numpy as np

# The (u, w) component pair each axis mixes.
PAIRS: dict[str, tuple[int, int]] = {"x": (1, 2), "y": (0, 2), "z": (0, 1)}


def matrix(axis: str, angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices of shape ``angle.shape + (3, 3)`` in the printed convention."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    u, w = PAIRS[axis]
    k = 3 - u - w
    out[..., k, k] = 1.0
    out[..., u, u] = c
    out[..., u, w] = s
    out[..., w, u] = -s
    out[..., w, w] = c
    return out


def apply(axis: str, c: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R(axis, a) @ v`` for vectors on the last axis of ``v``; c, s broadcast against v[..., 0]."""
    u, w = PAIRS[axis]
    out = v.copy()
    out[..., u] = c * v[..., u] + s * v[..., w]
    out[..., w] = -s * v[..., u] + c * v[..., w]
    return out


def apply_transposed(axis: str, c: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R(axis, a).T @ v``: the inverse rotation."""
    return apply(axis, c, -s, v)


Jet = tuple[np.ndarray, np.ndarray, np.ndarray]


def apply_first(axis: str, c: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R(axis, a) @ v`` for vectors on the *first* axis of ``v`` (components-first layout,
    which keeps each component contiguous for long stacks)."""
    u, w = PAIRS[axis]
    out = v.copy()
    out[u] = c * v[u] + s * v[w]
    out[w] = -s * v[u] + c * v[w]
    return out


def apply_jet(axis: str, angle: Jet, v: Jet) -> Jet:
    """Time jet of ``R(axis, theta(t)) v(t)``, vectors on the first axis.

    With B the 2x2 block, B' v = J(B v) for J(p, q) = (q, -p), and B'' = -B, so
        (Bv)'  = th' J q0 + q1
        (Bv)'' = th'' J q0 - th'^2 q0 + 2 th' J q1 + q2,   qk = B v^(k).

    Args:
        axis: "x", "y" or "z".
        angle: (theta, theta', theta''), each broadcastable against ``v[k][0]``.
        v: (v, v', v''), arrays of shape (3, ...).
    """
    th, th1, th2 = angle
    c, s = np.cos(th), np.sin(th)
    u, w = PAIRS[axis]
    k = 3 - u - w
    v0, v1, v2 = v
    out0, out1, out2 = np.empty_like(v0), np.empty_like(v1), np.empty_like(v2)
    out0[k], out1[k], out2[k] = v0[k], v1[k], v2[k]
    q0u = c * v0[u] + s * v0[w]
    q0w = c * v0[w] - s * v0[u]
    q1u = c * v1[u] + s * v1[w]
    q1w = c * v1[w] - s * v1[u]
    out0[u], out0[w] = q0u, q0w
    out1[u] = th1 * q0w + q1u
    out1[w] = q1w - th1 * q0u
    th1sq = th1 * th1
    out2[u] = th2 * q0w - th1sq * q0u + 2.0 * th1 * q1w + (c * v2[u] + s * v2[w])
    out2[w] = -th2 * q0u - th1sq * q0w - 2.0 * th1 * q1u + (c * v2[w] - s * v2[u])
    return out0, out1, out2

"""One frame at a time (live streams): :func:`retarget.mapping.decompose` in scalar arithmetic.

A live stream decomposes one rotation per chain and frame, where numpy's per-call overhead would
dominate; :class:`FrameDecomposer` redoes the same steps on Python floats. Angles in rad, rotations
as 3 x 3 nested sequences or arrays, axes unit 3-vectors in the parent segment's frame.
"""

from __future__ import annotations

import math

import numpy as np

from retarget.errors import ProfileError
from retarget.mapping import ChainModel
from retarget.rotations import unit

__all__ = ["FrameDecomposer"]


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross3(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _quat(r) -> tuple[float, float, float, float]:
    """:func:`retarget.rotations.matrix_to_quat` of one row-major flat matrix (9,) (x, y, z, w; w >= 0)."""
    m00, m11, m22 = r[0], r[4], r[8]
    c0, c1, c2, c3 = 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22, 1 + m00 + m11 + m22
    best, big = 0, c0                                   # np.argmax: the first largest
    if c1 > big:
        best, big = 1, c1
    if c2 > big:
        best, big = 2, c2
    if c3 > big:
        best, big = 3, c3
    s = 2.0 * math.sqrt(big if big > 1e-300 else 1e-300)
    if best == 0:
        q0, q1, q2, q3 = s / 4, (r[1] + r[3]) / s, (r[2] + r[6]) / s, (r[7] - r[5]) / s
    elif best == 1:
        q0, q1, q2, q3 = (r[1] + r[3]) / s, s / 4, (r[5] + r[7]) / s, (r[2] - r[6]) / s
    elif best == 2:
        q0, q1, q2, q3 = (r[2] + r[6]) / s, (r[5] + r[7]) / s, s / 4, (r[3] - r[1]) / s
    else:
        q0, q1, q2, q3 = (r[7] - r[5]) / s, (r[2] - r[6]) / s, (r[3] - r[1]) / s, s / 4
    if q3 < 0:
        q0, q1, q2, q3 = -q0, -q1, -q2, -q3
    norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return (q0 / norm, q1 / norm, q2 / norm, q3 / norm)


def _angle_about(axis, a, b) -> float:
    return math.atan2(_dot(_cross3(a, b), axis), _dot(a, b) - _dot(a, axis) * _dot(b, axis))


def _wrap(angle: float, reference: float) -> float:
    return reference + (angle - reference + math.pi) % (2.0 * math.pi) - math.pi


class _Axis:
    """One joint axis with what the scalar steps need: the cross-product matrix K and K^2 (flat)."""

    def __init__(self, axis: np.ndarray):
        axis = np.asarray(axis, dtype=float)
        k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
        self.v = tuple(float(x) for x in axis)
        self.k = tuple(float(x) for x in k.ravel())
        self.k2 = tuple(float(x) for x in (k @ k).ravel())

    def matrix(self, angle: float) -> tuple[float, ...]:
        """:func:`retarget.rotations.axis_angle_matrix` (flat (9,)): I + sin K + (1 - cos) K^2."""
        s, c1 = math.sin(angle), 1.0 - math.cos(angle)
        k, k2 = self.k, self.k2          # K's diagonal is zero: 1 + s 0 = 1 and 0 + x = x exactly
        return (1.0 + c1 * k2[0], s * k[1] + c1 * k2[1], s * k[2] + c1 * k2[2],
                s * k[3] + c1 * k2[3], 1.0 + c1 * k2[4], s * k[5] + c1 * k2[5],
                s * k[6] + c1 * k2[6], s * k[7] + c1 * k2[7], 1.0 + c1 * k2[8])


class FrameDecomposer:
    """:func:`decompose` of one frame given the previous angles, in scalar arithmetic.

    A live stream decomposes one rotation per chain and frame, where numpy's per-call overhead
    would dominate; this redoes the same steps on Python floats. Equal to :func:`decompose` with
    ``previous`` to rounding (tests/test_mapping.py).
    """

    def __init__(self, chain: ChainModel):
        self.chain = chain
        self.k = len(chain.axes)
        self.axes = [_Axis(a) for a in chain.axes]
        self.neutral = [float(v) for v in chain.neutral]
        self.lo = [float(v) for v in chain.lower - chain.neutral]
        self.hi = [float(v) for v in chain.upper - chain.neutral]
        if self.k >= 2:
            if self.k == 2:
                euler = (self.axes[0].v, self.axes[1].v, tuple(float(v) for v in unit(np.asarray(
                    _cross3(self.axes[0].v, self.axes[1].v)))))
            else:
                euler = tuple(a.v for a in self.axes)
            self.euler = euler
            n1, n2, n3 = euler
            a_coef = _dot(n1, n3) - _dot(n1, n2) * _dot(n2, n3)
            b_coef = _dot(n1, _cross3(n2, n3))
            self.d_coef = _dot(n1, n2) * _dot(n2, n3)
            self.radius = math.hypot(a_coef, b_coef)
            if self.radius < 1e-9:
                raise ProfileError(f"chain {chain.name}: axes unsuitable for a three-angle decomposition")
            self.phi = math.atan2(b_coef, a_coef)
            # rotate_about(n2, b, n3) = n3 cos b + (n2 x n3) sin b + n2 (n3 . n2)(1 - cos b); same for n1
            self._n2n3 = (_cross3(n2, n3), _dot(n3, n2))
            self._n2n1 = (_cross3(n2, n1), _dot(n1, n2))

    def _davenport(self, r) -> list[list[float]]:
        n1, n2, n3 = self.euler
        rn3 = (r[0] * n3[0] + r[1] * n3[1] + r[2] * n3[2], r[3] * n3[0] + r[4] * n3[1] + r[5] * n3[2],
               r[6] * n3[0] + r[7] * n3[1] + r[8] * n3[2])
        c = _dot(n1, rn3)
        spread = math.acos(min(max((c - self.d_coef) / self.radius, -1.0), 1.0))
        s = (r[0] * n1[0] + r[3] * n1[1] + r[6] * n1[2], r[1] * n1[0] + r[4] * n1[1] + r[7] * n1[2],
             r[2] * n1[0] + r[5] * n1[1] + r[8] * n1[2])
        (x3, d3), (x1, d1) = self._n2n3, self._n2n1
        out = []
        for sign in (1.0, -1.0):
            b = self.phi + sign * spread
            cb, sb = math.cos(b), math.sin(b)
            e3, e1 = d3 * (1.0 - cb), d1 * (1.0 - cb)
            v = (n3[0] * cb + x3[0] * sb + n2[0] * e3, n3[1] * cb + x3[1] * sb + n2[1] * e3,
                 n3[2] * cb + x3[2] * sb + n2[2] * e3)
            t = (n1[0] * cb - x1[0] * sb + n2[0] * e1, n1[1] * cb - x1[1] * sb + n2[1] * e1,
                 n1[2] * cb - x1[2] * sb + n2[2] * e1)
            out.append([_angle_about(n1, v, rn3), b, _angle_about(n3, s, t)])
        return out

    def _refine(self, r, delta: list[float]) -> list[float]:
        ax0, ax1 = self.axes
        a0, a1 = ax0.v, ax1.v
        g11 = _dot(a1, a1) + 1e-12
        for _ in range(3):
            a00, a01, a02, a10, a11, a12, a20, a21, a22 = ax0.matrix(delta[0])
            m1 = b00, b01, b02, b10, b11, b12, b20, b21, b22 = ax1.matrix(delta[1])
            # current = m0 m1; err = current^T r
            c00, c01, c02 = (a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21,
                             a00 * b02 + a01 * b12 + a02 * b22)
            c10, c11, c12 = (a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21,
                             a10 * b02 + a11 * b12 + a12 * b22)
            c20, c21, c22 = (a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21,
                             a20 * b02 + a21 * b12 + a22 * b22)
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
            err = (c00 * r00 + c10 * r10 + c20 * r20, c00 * r01 + c10 * r11 + c20 * r21,
                   c00 * r02 + c10 * r12 + c20 * r22,
                   c01 * r00 + c11 * r10 + c21 * r20, c01 * r01 + c11 * r11 + c21 * r21,
                   c01 * r02 + c11 * r12 + c21 * r22,
                   c02 * r00 + c12 * r10 + c22 * r20, c02 * r01 + c12 * r11 + c22 * r21,
                   c02 * r02 + c12 * r12 + c22 * r22)
            q = _quat(err)
            sin_half = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
            scale = 2.0 * math.atan2(sin_half, q[3]) / sin_half if sin_half > 1e-12 else 2.0
            res = (q[0] * scale, q[1] * scale, q[2] * scale)
            j0 = (m1[0] * a0[0] + m1[3] * a0[1] + m1[6] * a0[2],
                  m1[1] * a0[0] + m1[4] * a0[1] + m1[7] * a0[2],
                  m1[2] * a0[0] + m1[5] * a0[1] + m1[8] * a0[2])
            g00, g01 = _dot(j0, j0) + 1e-12, _dot(j0, a1)
            r0, r1 = _dot(j0, res), _dot(a1, res)
            det = g00 * g11 - g01 * g01
            s0, s1 = (g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det
            delta = [delta[0] + s0, delta[1] + s1]
            if max(abs(s0), abs(s1)) < 1e-9:
                break
        return delta

    def solve(self, rotation, previous) -> list[float]:
        """Absolute angles (k,) of one chain rotation (3, 3) (array, nested or flat row-major
        list), nearest ``previous`` (k,) absolute angles (as :func:`decompose` with ``previous``)."""
        if isinstance(rotation, np.ndarray):
            rotation = rotation.ravel().tolist()
        r = rotation if len(rotation) == 9 else [*rotation[0], *rotation[1], *rotation[2]]
        k = self.k
        if k == 1:
            q = _quat(r)
            branches = [[2.0 * math.atan2(_dot(q, self.axes[0].v), q[3])]]
        elif k == 2:
            start = self._davenport(r)
            pick = abs(_wrap(start[1][2], 0.0)) < abs(_wrap(start[0][2], 0.0))
            delta = self._refine(r, start[1][:2] if pick else start[0][:2])
            branches = [[_wrap(d, 0.0) for d in delta]]
        else:
            branches = self._davenport(r)
        prev = [float(p) - n for p, n in zip(previous, self.neutral, strict=True)]
        lo, hi = self.lo, self.hi
        best, best_cost, best_violation = None, math.inf, math.inf
        two_pi = 2.0 * math.pi
        wrapped = [[_wrap(v, p) for v, p in zip(b, prev, strict=True)] for b in branches]
        # a candidate one turn away is at least pi further per joint than the unshifted ones
        # (wrapped within pi of the previous angles): it can only win on the limits, so it is
        # not tried when an unshifted candidate is inside them
        for shift in (0.0, two_pi, -two_pi):
            if shift and best_violation == 0.0:
                break
            for cand in wrapped:
                violation = distance = 0.0
                for v, p, l_, h in zip(cand, prev, lo, hi, strict=True):
                    v += shift
                    if v > h:
                        violation += v - h
                    elif v < l_:
                        violation += l_ - v
                    distance += abs(v - p)
                cost = 1e3 * violation + distance
                if cost < best_cost:
                    best, best_cost, best_violation = [v + shift for v in cand], cost, violation
        if best is None:                        # NaN rotation: as decompose, the first candidate
            best = wrapped[0]
        return [b + n for b, n in zip(best, self.neutral, strict=True)]

"""Unit dual quaternions σ = r + ε d, d = ½ t ⊗ r, stored (r, d) as two quaternions,
and Plücker lines (d, m) as pure dual quaternions (CONVENTIONS.md)."""
from __future__ import annotations

import sympy as sp

from .quaternion import qconj, qmul, pure


def dq_mul(a, b):
    """(ra + ε da)(rb + ε db) = ra rb + ε (ra db + da rb)."""
    ra, da = a
    rb, db = b
    d1, d2 = qmul(ra, db), qmul(da, rb)
    return (qmul(ra, rb), tuple(x + y for x, y in zip(d1, d2)))


def dq_conj(a):
    """Quaternion conjugate of both parts: σ* = r* + ε d*."""
    return (qconj(a[0]), qconj(a[1]))


def dq_from_rt(r, t):
    """σ with rotation r and translation t: d = ½ t ⊗ r."""
    half = sp.Rational(1, 2)
    return (tuple(r), tuple(half * x for x in qmul(pure(t), r)))


def dq_translation(a):
    """t = 2 d ⊗ r* (vector part)."""
    return tuple(2 * x for x in qmul(a[1], qconj(a[0]))[1:])


def dq_screw(d, m, c, s):
    """Rotation by θ about the line (d, m): σ = cos(θ/2) + sin(θ/2) (d + ε m)."""
    z = sp.Integer(0)
    return ((c, s * d[0], s * d[1], s * d[2]), (z, s * m[0], s * m[1], s * m[2]))


def dq_slide(d, half_q):
    """Translation by q along unit d: σ = 1 + ε (q/2) d."""
    z = sp.Integer(0)
    return ((sp.Integer(1), z, z, z), (z, half_q * d[0], half_q * d[1], half_q * d[2]))


def line(direction, point):
    """Plücker line (d, m = p × d) as a pure dual quaternion."""
    d = tuple(direction)
    p = tuple(point)
    m = (p[1] * d[2] - p[2] * d[1], p[2] * d[0] - p[0] * d[2], p[0] * d[1] - p[1] * d[0])
    return (pure(d), pure(m))


def transform_line(sigma, l):
    """l' = σ l σ* (seed eq. 5.27)."""
    return dq_mul(dq_mul(sigma, l), dq_conj(sigma))

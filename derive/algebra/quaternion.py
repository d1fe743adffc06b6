"""Hamilton quaternions (w, x, y, z) as tuples of sympy expressions (ij = k)."""
from __future__ import annotations

import sympy as sp


def qmul(a, b):
    """Hamilton product a ⊗ b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def qconj(a):
    return (a[0], -a[1], -a[2], -a[3])


def pure(v):
    return (sp.Integer(0), v[0], v[1], v[2])


def qrotate(r, v):
    """The vector part of r ⊗ (0, v) ⊗ r* (the sandwich; r unit)."""
    return qmul(qmul(r, pure(v)), qconj(r))[1:]


def axis_angle(d, c, s):
    """The unit quaternion (c, s d) with c = cos(θ/2), s = sin(θ/2)."""
    return (c, s * d[0], s * d[1], s * d[2])


def to_matrix(r):
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = r
    return sp.Matrix([
        [1 - 2 * (y ** 2 + z ** 2), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x ** 2 + z ** 2), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x ** 2 + y ** 2)],
    ])

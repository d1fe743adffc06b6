"""4x4 homogeneous transforms over sympy: twist exponential (Rodrigues), D-H links."""
from __future__ import annotations

import sympy as sp


def numeric_cos_sin(angle):
    """cos and sin of a constant angle: exact where sympy evaluates them (multiples
    of pi/12 …), otherwise the correctly rounded double as an exact decimal."""
    from ..robot import exact_number
    angle = sp.sympify(angle)
    if angle.free_symbols:
        return sp.cos(angle), sp.sin(angle)
    out = []
    for f in (sp.cos, sp.sin):
        v = f(angle)
        if v.has(sp.cos, sp.sin):
            v = exact_number(float(v))
        out.append(v)
    return tuple(out)


def skew(w):
    return sp.Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def rodrigues(w, c, s):
    """exp([w]θ) for unit w with c = cos θ, s = sin θ: I + s[w] + (1 - c)[w]²."""
    W = skew(w)
    return sp.eye(3) + s * W + (1 - c) * (W * W)


def twist_exp(axis, point, revolute, c=None, s=None, q=None):
    """exp(ξ θ) of a joint as a 4x4 (seed eq. 4.4): for a revolute joint
    [R, (I - R) p], for a prismatic one [I, d q]."""
    T = sp.eye(4)
    if revolute:
        R = rodrigues(axis, c, s)
        p = sp.Matrix(point)
        T[:3, :3] = R
        T[:3, 3] = (sp.eye(3) - R) * p
    else:
        T[:3, 3] = sp.Matrix(axis) * q
    return T.applyfunc(sp.expand)


def rot(axis_name, c, s):
    i = "xyz".index(axis_name)
    R = sp.eye(4)
    j, k = (i + 1) % 3, (i + 2) % 3
    R[j, j], R[j, k], R[k, j], R[k, k] = c, -s, s, c
    return R


def trans(x, y, z):
    T = sp.eye(4)
    T[0, 3], T[1, 3], T[2, 3] = x, y, z
    return T


def dh_matrix(convention, theta, d, a, alpha, ct=None, st=None):
    """A D-H link: standard Rz(θ) Tz(d) Tx(a) Rx(α), modified Rx(α) Tx(a) Rz(θ) Tz(d).
    ``ct, st`` override cos θ, sin θ (symbols in generated code)."""
    if ct is None:
        ct, st = numeric_cos_sin(theta)
    ca, sa = numeric_cos_sin(alpha)
    if convention == "standard":
        return rot("z", ct, st) * trans(0, 0, d) * trans(a, 0, 0) * rot("x", ca, sa)
    if convention == "modified":
        return rot("x", ca, sa) * trans(a, 0, 0) * rot("z", ct, st) * trans(0, 0, d)
    raise ValueError(f"unknown D-H convention {convention!r}")


def matrix_from_pose(position, quat):
    from .quaternion import to_matrix
    T = sp.eye(4)
    T[:3, :3] = to_matrix(quat).applyfunc(sp.expand)
    T[:3, 3] = sp.Matrix(position)
    return T

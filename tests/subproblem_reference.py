"""Independent numeric reference for subproblem 5 (NumPy only, no derive):
Newton's method on two equations in (θ1, θ3) from a grid of starting points,
nothing in common with derive's quartic.

SP5: (θ1, θ2, θ3) with ``p0 + R(k1, θ1) p1 = R(k2, θ2) (p2 + R(k3, θ3) p3)``.
With x = p0 + R(k1, θ1) p1 and y = p2 + R(k3, θ3) p3, a rotation about k2
maps y to x exactly when ``k2ᵀx = k2ᵀy`` and ``‖x‖² = ‖y‖²``: two equations
on the torus of (θ1, θ3), solved by Newton from every point of a G x G grid
(vectorised), the converged points deduplicated; θ2 then aligns the parts of
y and x across k2.
"""
from __future__ import annotations

import math

import numpy as np


def rot(k, t):
    k = np.asarray(k, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


def sp5(p0, p1, p2, p3, k1, k2, k3, grid=48, steps=40):
    """All (θ1, θ2, θ3) found, as a list of 3-tuples."""
    p0, p1, p2, p3, k1, k2, k3 = (np.asarray(v, dtype=float) for v in (p0, p1, p2, p3, k1, k2, k3))

    def circle(c0, k, p):
        return c0 + k * (k @ p), p - k * (k @ p), np.cross(k, p)

    (c1, a1, b1), (c3, a3, b3) = circle(p0, k1, p1), circle(p2, k3, p3)
    g = np.linspace(-math.pi, math.pi, grid, endpoint=False)
    t1, t3 = (m.ravel() for m in np.meshgrid(g, g))
    scale = max(np.linalg.norm(p0) + np.linalg.norm(p1), np.linalg.norm(p2) + np.linalg.norm(p3))

    def F(t1, t3):
        x = c1 + np.outer(np.cos(t1), a1) + np.outer(np.sin(t1), b1)
        y = c3 + np.outer(np.cos(t3), a3) + np.outer(np.sin(t3), b3)
        dx = -np.outer(np.sin(t1), a1) + np.outer(np.cos(t1), b1)
        dy = -np.outer(np.sin(t3), a3) + np.outer(np.cos(t3), b3)
        f = np.stack([(x - y) @ k2, np.einsum("ij,ij->i", x, x) - np.einsum("ij,ij->i", y, y)], -1)
        J = np.empty((len(t1), 2, 2))
        J[:, 0, 0], J[:, 0, 1] = dx @ k2, -(dy @ k2)
        J[:, 1, 0] = 2 * np.einsum("ij,ij->i", x, dx)
        J[:, 1, 1] = -2 * np.einsum("ij,ij->i", y, dy)
        return f, J

    for _ in range(steps):
        f, J = F(t1, t3)
        det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        ok = np.abs(det) > 1e-300
        d1 = np.where(ok, (J[:, 1, 1] * f[:, 0] - J[:, 0, 1] * f[:, 1]) / np.where(ok, det, 1), 0)
        d3 = np.where(ok, (J[:, 0, 0] * f[:, 1] - J[:, 1, 0] * f[:, 0]) / np.where(ok, det, 1), 0)
        t1, t3 = t1 - np.clip(d1, -0.5, 0.5), t3 - np.clip(d3, -0.5, 0.5)
    f, _ = F(t1, t3)
    good = (np.abs(f[:, 0]) <= 1e-12 * scale) & (np.abs(f[:, 1]) <= 1e-12 * scale * scale)
    out = []
    for a, c in zip(t1[good], t3[good]):
        x = p0 + rot(k1, a) @ p1
        y = p2 + rot(k3, c) @ p3
        xp, yp = x - k2 * (k2 @ x), y - k2 * (k2 @ y)
        b = math.atan2(k2 @ np.cross(yp, xp), yp @ xp)
        s = tuple(math.remainder(t, 2 * math.pi) for t in (a, b, c))
        if not any(max(abs(math.remainder(u - v, 2 * math.pi)) for u, v in zip(s, o)) < 1e-7 for o in out):
            out.append(s)
    return out


def sp6(h, k, p, d, grid=48, steps=40):
    """Subproblem 6 by Newton on the torus: (θ1, θ2) with
    ``h1ᵀR(k1, θ1)p1 + h2ᵀR(k2, θ2)p2 = d1`` and ``h3ᵀR(k3, θ1)p3 + h4ᵀR(k4, θ2)p4 = d2``,
    from every point of a G x G grid (vectorised), the converged points
    deduplicated.  All (θ1, θ2) found, as a list of 2-tuples."""
    h, k, p = ([np.asarray(v, dtype=float) for v in vs] for vs in (h, k, p))
    d = np.asarray(d, dtype=float)
    K = [np.array([[0, -x[2], x[1]], [x[2], 0, -x[0]], [-x[1], x[0], 0]]) for x in k]
    # hᵀ R(k, θ) p = hᵀ p + sin θ hᵀ K p + (1 − cos θ) hᵀ K² p
    c0 = [h[i] @ p[i] for i in range(4)]
    c1 = [h[i] @ K[i] @ p[i] for i in range(4)]
    c2 = [h[i] @ K[i] @ K[i] @ p[i] for i in range(4)]

    def term(i, t):
        return c0[i] + np.sin(t) * c1[i] + (1 - np.cos(t)) * c2[i], np.cos(t) * c1[i] + np.sin(t) * c2[i]

    g = np.linspace(-math.pi, math.pi, grid, endpoint=False)
    t1, t2 = (m.ravel() for m in np.meshgrid(g, g))
    scale = max(max(abs(x) for x in c0 + c1 + c2), float(np.max(np.abs(d))), 1e-300)

    def F(t1, t2):
        (a, da), (b, db) = term(0, t1), term(1, t2)
        (c, dc), (e, de) = term(2, t1), term(3, t2)
        return np.stack([a + b - d[0], c + e - d[1]], -1), (da, db, dc, de)

    for _ in range(steps):
        f, (j11, j12, j21, j22) = F(t1, t2)
        det = j11 * j22 - j12 * j21
        ok = np.abs(det) > 1e-300
        s = np.where(ok, det, 1.0)
        d1 = np.where(ok, (j22 * f[:, 0] - j12 * f[:, 1]) / s, 0.0)
        d2 = np.where(ok, (j11 * f[:, 1] - j21 * f[:, 0]) / s, 0.0)
        t1, t2 = t1 - np.clip(d1, -0.5, 0.5), t2 - np.clip(d2, -0.5, 0.5)
    f, _ = F(t1, t2)
    good = np.max(np.abs(f), axis=1) <= 1e-12 * scale
    out = []
    for a, b in zip(t1[good], t2[good]):
        s = (math.remainder(a, 2 * math.pi), math.remainder(b, 2 * math.pi))
        if not any(max(abs(math.remainder(u - v, 2 * math.pi)) for u, v in zip(s, o)) < 1e-7 for o in out):
            out.append(s)
    return out

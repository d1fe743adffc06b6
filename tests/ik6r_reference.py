"""Independent numeric reference for the IK of any 6R arm (NumPy only).

Written apart from ``derive``: it uses only tests/reference.py (the FK from
shared/CONVENTIONS.md) and solves ``FK(q) = T`` by many-start
Levenberg–Marquardt, batched over the starts, with an analytic space
Jacobian of the product of exponentials.  Converged starts (pose residual
<= ``tol``) are merged when every joint agrees within ``merge`` rad
(mod 2π).  With enough starts this lists every real solution of a generic
pose (a 6R arm has at most 16); it can miss a solution whose basin of
attraction is small, never invents one (each is checked by FK).
"""
from __future__ import annotations

import math

import numpy as np

import reference as ref


def _fk_and_jacobian(axes, points, M, q):
    """(T (B,4,4), J (B,6,6)) for joint vectors q (B,6): column i of J is
    (ω_i, ω_i × (t − p_i)), the angular velocity and the velocity of the
    tool origin t for a unit rate of joint i (axis ω_i through p_i, current)."""
    B = q.shape[0]
    R = np.broadcast_to(np.eye(3), (B, 3, 3)).copy()
    t = np.zeros((B, 3))
    ws, ps = [], []
    for k, p, th in zip(axes, points, q.T):
        ws.append(R @ k)
        ps.append(np.einsum("bij,j->bi", R, p) + t)
        Ri = ref.rodrigues(k, th)
        t = t + np.einsum("bij,bj->bi", R, p - np.einsum("bij,j->bi", Ri, p))  # exp(ξθ) = [Ri, (I − Ri) p]
        R = R @ Ri
    T = np.zeros((B, 4, 4))
    T[:, :3, :3] = R @ M[:3, :3]
    T[:, :3, 3] = np.einsum("bij,j->bi", R, M[:3, 3]) + t
    T[:, 3, 3] = 1.0
    pt = T[:, :3, 3]
    J = np.zeros((B, 6, 6))
    for i, (w, p) in enumerate(zip(ws, ps)):
        J[:, :3, i] = w                            # angular velocity
        J[:, 3:, i] = np.cross(w, pt - p)          # velocity of the tool origin
    return T, J


def _residual(T, target, L):
    """(B,6): the rotation error (vee of the skew part of R_target R(q)ᵀ, the
    rotation vector to first order) and the position error / L."""
    Re = target[:3, :3] @ np.transpose(T[:, :3, :3], (0, 2, 1))  # R_target R(q)ᵀ
    w = 0.5 * np.stack([Re[:, 2, 1] - Re[:, 1, 2], Re[:, 0, 2] - Re[:, 2, 0], Re[:, 1, 0] - Re[:, 0, 1]], -1)
    return np.concatenate([w, (target[:3, 3] - T[:, :3, 3]) / L], axis=1)


def pose_error(axes, points, M, q, target, L) -> np.ndarray:
    """max(max |ΔR|, max |Δp| / L) per row of q (B,6), by tests/reference.py's FK."""
    joints = [ref.Joint(f"j{i}", ref.REVOLUTE, np.asarray(k, float), np.asarray(p, float))
              for i, (k, p) in enumerate(zip(axes, points))]
    T = ref.fk_poe(joints, np.asarray(M, float), np.atleast_2d(q))
    return np.maximum(np.max(np.abs(T[:, :3, :3] - target[:3, :3]), axis=(1, 2)),
                      np.max(np.abs(T[:, :3, 3] - target[:3, 3]), axis=1) / L)


def solve_all(axes, points, M, target, *, starts=400, iters=60, seed=0, tol=1e-11, merge=1e-6):
    """Every real solution found for the 4x4 ``target``: an (m, 6) array of
    angles in [-π, π], sorted lexicographically.  ``axes``, ``points`` (6x3)
    and ``M`` (4x4) describe the arm as screw axes (CONVENTIONS.md)."""
    axes, points, M = (np.asarray(a, float) for a in (axes, points, M))
    target = np.asarray(target, float)
    L = max(1e-3, float(np.max(np.linalg.norm(np.vstack([points, M[:3, 3]]), axis=1))))
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, (starts, 6))
    lam = np.full(starts, 1e-2)
    T, J = _fk_and_jacobian(axes, points, M, q)
    r = _residual(T, target, L)
    cost = np.sum(r * r, axis=1)
    for _ in range(iters):
        Jn = J.copy()
        Jn[:, 3:, :] /= L
        A = np.transpose(Jn, (0, 2, 1)) @ Jn
        g = np.einsum("bji,bj->bi", Jn, r)
        dq = np.linalg.solve(A + lam[:, None, None] * np.eye(6), g[..., None])[..., 0]
        qn = q + dq
        Tn, Jnn = _fk_and_jacobian(axes, points, M, qn)
        rn = _residual(Tn, target, L)
        cn = np.sum(rn * rn, axis=1)
        ok = cn < cost
        q[ok], T[ok], J[ok], r[ok], cost[ok] = qn[ok], Tn[ok], Jnn[ok], rn[ok], cn[ok]
        lam = np.where(ok, np.maximum(lam / 5, 1e-12), np.minimum(lam * 5, 1e6))
    q = np.mod(q + math.pi, 2 * math.pi) - math.pi
    good = q[pose_error(axes, points, M, q, target, L) <= tol]
    out = []
    for x in good:
        if not any(np.max(np.abs(np.mod(x - y + math.pi, 2 * math.pi) - math.pi)) <= merge for y in out):
            out.append(x)
    out = np.array(out).reshape(-1, 6)
    return out[np.lexsort(out.T[::-1])] if len(out) else out


def contains(sols, q, tol=1e-6) -> bool:
    """Whether joint vector q is among the rows of sols (mod 2π, within tol)."""
    sols = np.asarray(sols).reshape(-1, 6)
    d = np.mod(sols - np.asarray(q) + math.pi, 2 * math.pi) - math.pi
    return bool(len(sols)) and bool(np.min(np.max(np.abs(d), axis=1)) <= tol)

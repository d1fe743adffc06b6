"""Independent numeric reference for the IK of any 6R arm (NumPy only).

Written apart from ``derive``: it uses only tests/reference.py (the FK from
shared/CONVENTIONS.md, for the final check) and its own product of
exponentials, and solves ``FK(q) = T`` by many-start Levenberg–Marquardt
(fixed iteration count), batched over every start of every pose at once
with the batch axis last (3 × 3 and 6 × 6 algebra written out entrywise on
arrays of all starts), with an analytic space Jacobian.  Converged starts
(pose residual <= ``tol`` by tests/reference.py's FK) are merged when every
joint agrees within ``merge`` rad (mod 2π).  With enough starts this lists
every real solution of a generic pose (a 6R arm has at most 16); it can miss
a solution whose basin of attraction is small, never invents one (each is
checked by FK).  ``solve_many(..., hits=True)`` also returns how many starts
reached each solution (the density check of
tests/test_reference_selfcheck.py: on TX60 and UR5 the sets equal the closed
forms', and the smallest basin is hit by many starts).
"""
from __future__ import annotations

import math

import numpy as np

import reference as ref

#: starts per pose and LM iterations (solve_many's defaults)
STARTS = 400
ITERS = 30
#: a start whose squared residual is at most DONE (|r| ~ 1e-15: round-off) is not iterated further
DONE = 1e-30


def _skew(k):
    return np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])


def _cross(a, b):
    """a × b for (b, 3) arrays."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], 1)


def _fk_and_jacobian(axes, points, M, q):
    """(R (b,3,3), t (b,3), J (b,6,6)) of the tool frame T = e1 … e6 M for joint vectors
    q (b, 6): column i of J is (ω_i, ω_i × (t − p_i)), the angular velocity and the
    velocity of the tool origin t for a unit rate of joint i (axis ω_i through p_i,
    current).  Products with the arm's constant 3 × 3 matrices are single matrix
    products over the flattened batch (R K, R K², R M)."""
    b = q.shape[0]
    R = np.broadcast_to(np.eye(3), (b, 3, 3))
    t = np.zeros((b, 3))
    ws, ps = [], []
    for k, p, th in zip(axes, points, q.T):
        K = _skew(k)
        Rf = R.reshape(-1, 3)
        w, Rp = (Rf @ k).reshape(b, 3), (Rf @ p).reshape(b, 3)
        ws.append(w)
        ps.append(Rp + t)
        # R exp(ξθ) = [R Ri, t + R (I − Ri) p] with Ri = I + sin θ K + (1 − cos θ) K² (Rodrigues)
        R = R + (Rf @ K).reshape(b, 3, 3) * np.sin(th)[:, None, None] \
            + (Rf @ (K @ K)).reshape(b, 3, 3) * (1.0 - np.cos(th))[:, None, None]
        t = t + Rp - (R.reshape(-1, 3) @ p).reshape(b, 3)
    Rf = R.reshape(-1, 3)
    t = t + (Rf @ M[:3, 3]).reshape(b, 3)
    R = (Rf @ M[:3, :3]).reshape(b, 3, 3)
    J = np.empty((b, 6, 6))
    for i, (w, p) in enumerate(zip(ws, ps)):
        J[:, :3, i] = w                       # angular velocity
        J[:, 3:, i] = _cross(w, t - p)        # velocity of the tool origin
    return R, t, J


def _residual(R, t, RT, tT, L):
    """(b, 6): the rotation error (vee of the skew part of R_target R(q)ᵀ, the rotation
    vector to first order: ½ Σ_j R e_j × R_target e_j) and the position error / L;
    RT (b,3,3), tT (b,3)."""
    w = 0.5 * (_cross(R[:, :, 0], RT[:, :, 0]) + _cross(R[:, :, 1], RT[:, :, 1]) + _cross(R[:, :, 2], RT[:, :, 2]))
    return np.concatenate([w, (tT - t) / L], axis=1)


def pose_error(axes, points, M, q, target, L) -> np.ndarray:
    """max(max |ΔR|, max |Δp| / L) per row of q (B,6), by tests/reference.py's FK;
    ``target``: one 4x4 or one per row (B,4,4)."""
    joints = [ref.Joint(f"j{i}", ref.REVOLUTE, np.asarray(k, float), np.asarray(p, float))
              for i, (k, p) in enumerate(zip(axes, points))]
    T = ref.fk_poe(joints, np.asarray(M, float), np.atleast_2d(q))
    return np.maximum(np.max(np.abs(T[:, :3, :3] - target[..., :3, :3]), axis=(1, 2)),
                      np.max(np.abs(T[:, :3, 3] - target[..., :3, 3]), axis=1) / L)


def _merge(q, merge):
    """Greedy classes of the rows of q (m, 6) within ``merge`` rad in every joint (mod 2π):
    (representatives (k, 6), the number of rows of each)."""
    reps, counts = [], []
    left = q
    while len(left):
        d = np.max(np.abs(np.mod(left - left[0] + math.pi, 2 * math.pi) - math.pi), axis=1)
        near = d <= merge
        reps.append(left[0])
        counts.append(int(near.sum()))
        left = left[~near]
    return np.array(reps).reshape(-1, 6), np.array(counts, dtype=int)


def solve_many(axes, points, M, targets, *, starts=STARTS, iters=ITERS, seed=0, tol=1e-11, merge=1e-6,
               chunk=8000, hits=False):
    """Every real solution found for each 4x4 of ``targets`` (n, 4, 4): a list of n (m, 6)
    arrays of angles in [-π, π], sorted lexicographically (with ``hits``, pairs (solutions,
    the number of starts that reached each)).  ``axes``, ``points`` (6x3) and ``M`` (4x4)
    describe the arm as screw axes (CONVENTIONS.md).  Pose i's starts are uniform in
    [-π, π]⁶ from ``default_rng((seed, i))``; the starts of all poses are iterated together,
    ``chunk`` at a time."""
    axes, points, M = (np.asarray(a, float) for a in (axes, points, M))
    targets = np.asarray(targets, float).reshape(-1, 4, 4)
    n = len(targets)
    L = max(1e-3, float(np.max(np.linalg.norm(np.vstack([points, M[:3, 3]]), axis=1))))
    q0 = np.concatenate([np.random.default_rng((seed, i)).uniform(-math.pi, math.pi, (starts, 6))
                         for i in range(n)])
    owner = np.repeat(np.arange(n), starts)
    qs = q0.copy()
    eye = np.eye(6)
    for a in range(0, len(q0), chunk):
        rows = np.arange(a, min(a + chunk, len(q0)))  # the starts of this chunk still iterated
        q = q0[rows]
        RT, tT = targets[owner[rows], :3, :3], targets[owner[rows], :3, 3]
        lam = np.full(len(q), 1e-2)
        R, t, J = _fk_and_jacobian(axes, points, M, q)
        r = _residual(R, t, RT, tT, L)
        cost = np.sum(r * r, axis=1)
        for _ in range(iters):
            Jn = J.copy()
            Jn[:, 3:] /= L
            JT = np.transpose(Jn, (0, 2, 1))
            qn = q + np.linalg.solve(JT @ Jn + lam[:, None, None] * eye, JT @ r[:, :, None])[..., 0]
            Rn, tn, Jnn = _fk_and_jacobian(axes, points, M, qn)
            rn = _residual(Rn, tn, RT, tT, L)
            cn = np.sum(rn * rn, axis=1)
            ok = cn < cost
            q[ok], J[ok], r[ok], cost[ok] = qn[ok], Jnn[ok], rn[ok], cn[ok]
            lam = np.where(ok, np.maximum(lam / 5, 1e-12), np.minimum(lam * 5, 1e6))
            done = cost <= DONE
            if done.any():  # converged to round-off: no further step moves it, leave it
                qs[rows[done]] = q[done]
                keep = ~done
                rows, q, RT, tT, lam, J, r, cost = (x[keep] for x in (rows, q, RT, tT, lam, J, r, cost))
                if not len(rows):
                    break
        qs[rows] = q
    qs = np.mod(qs + math.pi, 2 * math.pi) - math.pi
    good = pose_error(axes, points, M, qs, targets[owner], L) <= tol
    out = []
    for i in range(n):
        reps, counts = _merge(qs[(owner == i) & good], merge)
        order = np.lexsort(reps.T[::-1])
        out.append((reps[order], counts[order]) if hits else reps[order])
    return out


def solve_all(axes, points, M, target, *, starts=STARTS, iters=ITERS, seed=0, tol=1e-11, merge=1e-6):
    """Every real solution found for the 4x4 ``target``: an (m, 6) array of angles in
    [-π, π], sorted lexicographically (solve_many of one pose)."""
    return solve_many(axes, points, M, np.asarray(target, float)[None], starts=starts, iters=iters, seed=seed,
                      tol=tol, merge=merge)[0]


def contains(sols, q, tol=1e-6) -> bool:
    """Whether joint vector q is among the rows of sols (mod 2π, within tol)."""
    sols = np.asarray(sols).reshape(-1, 6)
    d = np.mod(sols - np.asarray(q) + math.pi, 2 * math.pi) - math.pi
    return bool(len(sols)) and bool(np.min(np.max(np.abs(d), axis=1)) <= tol)

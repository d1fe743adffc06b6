"""Run time of the general 6R IK (families/general_6r.py), NumPy only.

Self-contained (math and numpy, no derive import): ``derive`` solves with it
(plan.solve) and the generated NumPy module of a general_6r arm carries this
file's text verbatim after its straight-line fill program (emit_general.py),
so both run the same code.  ``C`` below is the constants mapping of one arm:
P0 (14 × 9 × 3, the pose-free left side), K, points (6 × 3), M (4 × 4),
scale, variable (3, 4 or 5), lift ("x" or "macaulay"), W (the Macaulay
projection or None); ``Qv`` (14 × 9) is the pose's right side, the fill
program's output.
"""
import math

import numpy as np

#: the monomials X of (c, s) pairs, in this order, for X12 and X45: (sin, cos) exponents of the
#: first and second joint
MONOS = ((1, 0, 1, 0), (1, 0, 0, 1), (0, 1, 1, 0), (0, 1, 0, 1), (1, 0, 0, 0), (0, 1, 0, 0),
         (0, 0, 1, 0), (0, 0, 0, 1), (0, 0, 0, 0))
#: eigenvalues with |Im x| <= REAL_TOL (1 + |x|) are taken as real
REAL_TOL = 1e-5
#: at most this many Newton steps on the true FK per candidate (fewer once a step is below 1e-13 rad)
NEWTON_STEPS = 8
_TWO_PI = 2.0 * math.pi


def wrap(theta):
    """θ mod 2π in [-π, π]."""
    return math.remainder(float(theta), _TWO_PI)


def rot(k, theta):
    """R(k, θ) for a unit axis k (Rodrigues)."""
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = float(k[0]), float(k[1]), float(k[2])
    v = 1.0 - c
    return np.array([[c + x * x * v, x * y * v - z * s, x * z * v + y * s],
                     [x * y * v + z * s, c + y * y * v, y * z * v - x * s],
                     [x * z * v - y * s, y * z * v + x * s, c + z * z * v]])


def split_pose(P0, Qv):
    """(P with its constant column from the pose (14 × 9 × 3), Q8 (14 × 8)) from the pose's Qv (14 × 9)."""
    P = P0.copy()
    P[:, 8, 0] -= Qv[:, 8]
    return P, Qv[:, :8]


def _half_angle_matrix() -> np.ndarray:
    """H (9 × 9): X45_m (1 + x4²)(1 + x5²) = Σ_n H[m, n] x4^a x5^b, n = 3a + b."""
    f = {(1, 0): (0.0, 2.0, 0.0), (0, 1): (1.0, 0.0, -1.0), (0, 0): (1.0, 0.0, 1.0)}  # s, c, 1 in x
    H = np.zeros((9, 9))
    for m, (sa, ca, sb, cb) in enumerate(MONOS):
        fa, fb = f[(sa, ca)], f[(sb, cb)]
        for a in range(3):
            for b in range(3):
                H[m, 3 * a + b] = fa[a] * fb[b]
    return H


H = _half_angle_matrix()


def _index(i_sin_cos) -> int:
    """0, 1, 2 for the factor 1, c, s of one joint in a MONOS key half (s, c)."""
    sn, cs = i_sin_cos
    return 2 if sn else 1 if cs else 0


#: MONOS index m -> (i_a, i_b) (0, 1, 2 for 1, c, s of each joint)
_PAIRS = tuple((_index(m[:2]), _index(m[2:])) for m in MONOS)


def arrange(P, var: int):
    """P (14 × 9 × 3, X45 monomials × (1, c3, s3)) rearranged with joint ``var``
    (3, 4 or 5) as the last index and the other two (in order) as the monomials."""
    T = np.zeros((14, 3, 3, 3))
    for m, (i4, i5) in enumerate(_PAIRS):
        T[:, :, i4, i5] = P[:, m, :]
    axes = {3: (1, 2, 0), 4: (0, 2, 1), 5: (0, 1, 2)}[var]
    T = np.transpose(T, (0,) + tuple(1 + a for a in axes))
    out = np.zeros((14, 9, 3))
    for m, (ia, ib) in enumerate(_PAIRS):
        out[:, m, :] = T[:, ia, ib, :]
    return out


def _lift(S9):
    """The 6 × 9 equations on x4^a x5^b (a, b <= 2) and the same times x4, as 12 × 12 on a <= 3."""
    M = np.zeros((12, 12))
    for a in range(3):
        for b in range(3):
            M[:6, 3 * a + b] = S9[:, 3 * a + b]
            M[6:, 3 * (a + 1) + b] = S9[:, 3 * a + b]
    return M


def _macaulay(S9):
    """The 6 × 9 equations on x_a^i x_b^j (i, j <= 2) times 1, x_a, x_b, x_a x_b: 24 × 16 on i, j <= 3."""
    M = np.zeros((24, 16))
    for r, (di, dj) in enumerate(((0, 0), (1, 0), (0, 1), (1, 1))):
        for a in range(3):
            for b in range(3):
                M[6 * r:6 * r + 6, 4 * (a + di) + b + dj] = S9[:, 3 * a + b]
    return M


#: the lifts of the 6 equations N P X45 = 0 to a square (or, projected, square) quadratic M(x) z = 0:
#: "x": times (1, x_a), 12 × 12 on x_a^i x_b^j (i <= 3, j <= 2); "macaulay": times (1, x_a, x_b, x_a x_b),
#: 24 × 16 on i, j <= 3, projected by the fixed 16 × 24 matrix Elimination.projection (for arms whose
#: 12 × 12 lift is singular for every x, as the Jaco-like arm with θ4 as the variable: rank 10)
LIFTS = {"x": (_lift, 12, (4, 3)), "macaulay": (_macaulay, 16, (4, 4))}


def projection(seed: int = 0) -> np.ndarray:
    """The 16 × 24 projection of the Macaulay lift (orthonormal rows, a fixed seed)."""
    return np.linalg.qr(np.random.default_rng(seed).normal(size=(24, 16)))[0].T


def _pencil(P, Q8, lift="x", W=None):
    """The four candidate (lead, mid, tail, δ, reversed, unprojected) of the quadratic
    M(x) z = 0 (LIFTS) after the null space of Q8."""
    U, _, _ = np.linalg.svd(Q8)
    N = U[:, 8:].T
    A, B, C = (N @ P[:, :, j] @ H for j in range(3))
    fn = LIFTS[lift][0]
    for delta in (0.0, 0.5 * math.pi):
        cd, sd = math.cos(delta), math.sin(delta)
        Bd, Cd = B * cd + C * sd, C * cd - B * sd
        big = (fn(A - Bd), fn(2 * Cd), fn(A + Bd))
        M2, M1, M0 = big if W is None else tuple(W @ m for m in big)
        yield M2, M1, M0, delta, False, big
        yield M0, M1, M2, delta, True, big[::-1]


def lead_condition(P, Q8, lift="x", W=None) -> float:
    """The smallest condition number of the four leading matrices."""
    return min(np.linalg.cond(lead) for lead, *_ in _pencil(P, Q8, lift, W))


def normal_rank_deficit(P, Q8, lift="x", x=0.6180339887) -> int:
    """Columns minus the rank (relative 1e-10) of the unprojected lift at one value x of the
    variable: 0 for a pencil whose determinant is not identically zero (in exact terms, at
    almost every x)."""
    *_, big = next(iter(_pencil(P, Q8, lift)))
    Mx = big[0] * x * x + big[1] * x + big[2]
    s = np.linalg.svd(Mx, compute_uv=False)
    return int(Mx.shape[1] - np.sum(s > 1e-10 * s[0]))


#: a real eigenvalue of the projected Macaulay pencil is kept where the 24 × 16 lift loses
#: column rank: smallest singular value <= RANK_TOL × largest (the projection adds eigenvalues)
RANK_TOL = 1e-6


def eigen_candidates(P, Q8, lift="x", W=None):
    """[(θv, θa, θb, imag)] from the companion eigenproblem (module doc, step 3),
    P arranged (:func:`arrange`) with the eigenvalue joint v last."""
    best = None
    for lead, mid, tail, delta, rev, big in _pencil(P, Q8, lift, W):
        cond = np.linalg.cond(lead)
        if best is None or cond < best[0]:
            best = (cond, delta, rev, lead, mid, tail, big)
    _, delta, rev, lead, mid, tail, big = best
    _, n, shape = LIFTS[lift]
    try:  # a leading matrix singular to round-off (a degenerate elimination): no candidates
        Li = np.linalg.solve(lead, np.hstack([tail, mid]))
    except np.linalg.LinAlgError:
        return []
    if not np.all(np.isfinite(Li)):
        return []
    comp = np.zeros((2 * n, 2 * n))
    comp[:n, n:] = np.eye(n)
    comp[n:, :n] = -Li[:, :n]
    comp[n:, n:] = -Li[:, n:]
    vals, vecs = np.linalg.eig(comp)
    out = []
    for x, vec in zip(vals, vecs.T):
        if abs(x.imag) > REAL_TOL * (1 + abs(x)):
            continue
        if W is not None:  # an eigenvalue of the projection only: the lift keeps full column rank
            xr = x.real
            s = np.linalg.svd(big[0] * xr * xr + big[1] * xr + big[2], compute_uv=False)
            if s[-1] > RANK_TOL * s[0]:
                continue
        z = vec[:n] if abs(x) <= 1 else vec[n:]  # [z; x z]: the better scaled half
        z = z * np.conj(z[np.argmax(np.abs(z))])
        z = (z / np.max(np.abs(z))).real.reshape(shape)
        th = 2 * math.atan2(x.real, 1.0) if not rev else 2 * math.atan2(1.0, x.real)
        th3 = wrap(th + delta)  # (reversed: the same monomials z, the variable 1/x)
        th4 = 2 * math.atan2(float(np.sum(z[1:, :] * z[:-1, :])), float(np.sum(z[:-1, :] ** 2)))
        th5 = 2 * math.atan2(float(np.sum(z[:, 1:] * z[:, :-1])), float(np.sum(z[:, :-1] ** 2)))
        out.append((th3, wrap(th4), wrap(th5), abs(x.imag)))
    return out


def x45(th4, th5) -> np.ndarray:
    s4, c4, s5, c5 = math.sin(th4), math.cos(th4), math.sin(th5), math.cos(th5)
    return np.array([s4 * s5, s4 * c5, c4 * s5, c4 * c5, s4, c4, s5, c5, 1.0])


def theta12(P, Q8, th3, th4, th5) -> tuple:
    """(θ1, θ2) from the least-squares X12 of ``Q8 X12 = P(θ3) X45``."""
    Pt = P[:, :, 0] + P[:, :, 1] * math.cos(th3) + P[:, :, 2] * math.sin(th3)
    X, *_ = np.linalg.lstsq(Q8, Pt @ x45(th4, th5), rcond=None)
    return math.atan2(X[4], X[5]), math.atan2(X[6], X[7])


def frames(K, P, q):
    """(R, t, axes, points): g = e1 … e6 (rotation, translation) and the current joint axes and points."""
    R, t = np.eye(3), np.zeros(3)
    ws, ps = [], []
    for k, pt, th in zip(K, P, q):
        ws.append(R @ k)
        ps.append(R @ pt + t)
        Ri = rot(k, float(th))
        t = t + R @ (pt - Ri @ pt)
        R = R @ Ri
    return R, t, ws, ps


def polish(K, Pp, M, q, T, steps=NEWTON_STEPS):
    """Newton steps (least squares on the 6 × 6 space Jacobian) on FK(q) = T."""
    Rt = T[:3, :3] @ M[:3, :3].T
    tt = T[:3, 3] - Rt @ M[:3, 3]
    q = np.array(q, float)
    for _ in range(steps):
        R, t, ws, ps = frames(K, Pp, q)
        E = Rt @ R.T
        er = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        # the frame g = T M⁻¹: rotation R, translation t; velocity of the point at the origin
        ep = tt - t
        Wm = np.array(ws)
        J = np.vstack([Wm.T, np.cross(Wm, t - np.array(ps)).T])
        dq, *_ = np.linalg.lstsq(J, np.concatenate([er, ep]), rcond=None)
        if not np.all(np.isfinite(dq)):
            break
        q = q + dq
        if np.max(np.abs(dq)) <= 1e-13:
            break
    return np.array([wrap(x) for x in q])


def pose_error(K, Pp, M, scale, q, T):
    """max(max |ΔR|, max |Δp| / scale) between FK(q) and T."""
    R, t, _, _ = frames(K, Pp, q)
    return max(float(np.max(np.abs(R @ M[:3, :3] - T[:3, :3]))),
               float(np.max(np.abs(R @ M[:3, 3] + t - T[:3, 3]))) / scale)


def det_measure(K, Pp, scale, q):
    """|det J| / scale³ of the 6 × 6 space Jacobian."""
    _, _, ws, ps = frames(K, Pp, q)
    Wm = np.array(ws)
    J = np.vstack([Wm.T, -np.cross(Wm, np.array(ps)).T])
    return abs(float(np.linalg.det(J))) / scale ** 3


def candidates(C, Qv, T, pose_tol):
    """The polished candidates (joint vectors) for the target T (4 × 4) with the pose's Qv:
    where some reproduces T to pose_tol, the others (eigenvalues of a spurious factor or of the
    Macaulay projection that survived the rank test) are dropped, not returned as least
    squares; an unreachable pose keeps them all."""
    K, Pp, M = C["K"], C["points"], C["M"]
    P, Q8 = split_pose(C["P0"], Qv)
    Rg = T[:3, :3] @ M[:3, :3].T
    var = C["variable"]
    found = []
    for tv, ta, tb, _ in eigen_candidates(arrange(P, var), Q8, C["lift"], C["W"]):
        th3, th4, th5 = {3: (tv, ta, tb), 4: (ta, tv, tb), 5: (ta, tb, tv)}[var]
        th1, th2 = theta12(P, Q8, th3, th4, th5)
        R5 = np.eye(3)
        for kk, th in zip(K[:5], (th1, th2, th3, th4, th5)):
            R5 = R5 @ rot(kk, th)
        R6 = R5.T @ Rg
        v = np.cross(K[5], [1.0, 0.0, 0.0])
        if np.linalg.norm(v) < 0.5:
            v = np.cross(K[5], [0.0, 1.0, 0.0])
        v /= np.linalg.norm(v)
        th6 = math.atan2(float(K[5] @ np.cross(v, R6 @ v)), float(v @ R6 @ v))
        q = polish(K, Pp, M, [th1, th2, th3, th4, th5, th6], T)
        found.append((pose_error(K, Pp, M, C["scale"], q, T), q))
    reached = any(err <= pose_tol for err, _ in found)
    return [q for err, q in found if err <= pose_tol or not reached]


def solve(C, Qv, T, pose_tol, singular_tol, duplicate_tol):
    """[(q, flag)]: flag "exact" (FK reproduces T to pose_tol, |det J| / L³ > singular_tol),
    "singular" (reproduces T at a smaller |det J|) or "least_squares"; duplicates (every joint
    within duplicate_tol, mod 2π) removed."""
    out = []
    for q in candidates(C, Qv, T, pose_tol):
        if pose_error(C["K"], C["points"], C["M"], C["scale"], q, T) > pose_tol:
            flag = "least_squares"
        elif det_measure(C["K"], C["points"], C["scale"], q) > singular_tol:
            flag = "exact"
        else:
            flag = "singular"
        if not any(np.max(np.abs(np.mod(q - q2 + math.pi, _TWO_PI) - math.pi)) <= duplicate_tol
                   for q2, _ in out):
            out.append((q, flag))
    return out

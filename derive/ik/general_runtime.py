"""Run time of the general 6R IK (families/general_6r.py), NumPy only.

Self-contained (math and numpy, no derive import): ``derive`` solves with it
(plan.solve) and the generated NumPy module of a general_6r arm (<name>.py,
templates/numpy/module.py.j2) carries this file's text verbatim with its
straight-line fill program (emit.general_runtime_source), so both run the same
code.  ``C`` below is the constants mapping of one arm:
P0 (14 × 9 × 3, the pose-free left side), K, points (6 × 3), M (4 × 4),
scale, variable (3, 4 or 5), alternates (the other usable variables, best
first), lift ("x" or "macaulay"), W (the Macaulay projection or None); ``Qv`` (14 × 9) is the pose's right side, the fill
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
#: at most this many Newton steps on the true FK per candidate (fewer once a step is below 1e-13 rad
#: or does not decrease the pose error: polish_batch)
NEWTON_STEPS = 8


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
    M = np.zeros(S9.shape[:-2] + (12, 12))
    for a in range(3):
        for b in range(3):
            M[..., :6, 3 * a + b] = S9[..., :, 3 * a + b]
            M[..., 6:, 3 * (a + 1) + b] = S9[..., :, 3 * a + b]
    return M


def _macaulay(S9):
    """The 6 × 9 equations on x_a^i x_b^j (i, j <= 2) times 1, x_a, x_b, x_a x_b: 24 × 16 on i, j <= 3."""
    M = np.zeros(S9.shape[:-2] + (24, 16))
    for r, (di, dj) in enumerate(((0, 0), (1, 0), (0, 1), (1, 1))):
        for a in range(3):
            for b in range(3):
                M[..., 6 * r:6 * r + 6, 4 * (a + di) + b + dj] = S9[..., :, 3 * a + b]
    return M


#: the lifts of the 6 equations N P X45 = 0 to a square (or, projected, square) quadratic M(x) z = 0:
#: "x": times (1, x_a), 12 × 12 on x_a^i x_b^j (i <= 3, j <= 2); "macaulay": times (1, x_a, x_b, x_a x_b),
#: 24 × 16 on i, j <= 3, projected by the fixed 16 × 24 matrix Elimination.W (for arms whose
#: 12 × 12 lift is singular for every x, as the Jaco-like arm with θ4 as the variable: rank 10)
LIFTS = {"x": (_lift, 12, (4, 3)), "macaulay": (_macaulay, 16, (4, 4))}


#: a real eigenvalue of the projected Macaulay pencil is kept where the 24 × 16 lift loses
#: column rank: smallest singular value <= RANK_TOL × largest (the projection adds eigenvalues)
RANK_TOL = 1e-6


#: candidates of one pose with every joint within MERGE_TOL rad (mod 2π) are one solution (a
#: double root, or a near-singular one, that two eigenvalues polished to nearly the same point)
MERGE_TOL = 1e-6
#: two real eigenvalues within CLUSTER_TOL (1 + |x|) of each other: the pose is solved with the
#: other eigenvalue variables too (candidates_batch)
CLUSTER_TOL = 1e-6
#: a candidate of an alternate variable and one of the variable within ALTERNATE_TOL rad
#: (every joint, mod 2π) are one solution (at a double root the passes polish to points up to
#: ~6e-5 rad apart); the one with the smaller error stays
ALTERNATE_TOL = 1e-4


def pencils(A, Q8, lift):
    """The four candidate quadratics of the poses (batch axis first): ``[(δ, reversed, (M2, M1,
    M0))]``, unprojected, in the order of their variable (x, or 1/x when reversed, of the angle
    θ − δ), from A (n, 14, 9, 3) arranged (:func:`arrange`) and Q8 (n, 14, 8): the 6 equations
    N A X = 0 (N: the left null space of Q8) lifted by LIFTS[lift]."""
    fn = LIFTS[lift][0]
    U = np.linalg.svd(Q8)[0]
    N = np.transpose(U[:, :, 8:], (0, 2, 1))
    Ab, Bb, Cb = (N @ A[..., j] @ H for j in range(3))
    out = []
    for delta in (0.0, 0.5 * math.pi):
        cd, sd = math.cos(delta), math.sin(delta)
        Bd, Cd = Bb * cd + Cb * sd, Cb * cd - Bb * sd
        big = (fn(Ab - Bd), fn(2 * Cd), fn(Ab + Bd))
        out += [(delta, False, big), (delta, True, big[::-1])]
    return out


# ---------------------------------------------------------------------------
# batched over poses (the generated module's ik and plan.solve)

def _arrange_index(var):
    """The permutation of the 14 · 9 · 3 entries of P that :func:`arrange` applies."""
    return arrange(np.arange(14 * 27, dtype=float).reshape(14, 9, 3), var).astype(int).ravel()


def _rot_batch(k, th):
    """R(k, θ) for a unit axis k and angles th (...): (..., 3, 3)."""
    c, s = np.cos(th)[..., None, None], np.sin(th)[..., None, None]
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return c * np.eye(3) + s * K + (1.0 - c) * np.outer(k, k)


def frames_batch(K, Pp, q):
    """:func:`frames` for joint vectors q (m, 6): R (m, 3, 3), t (m, 3), axes and points (m, 6, 3)."""
    m = q.shape[0]
    R = np.broadcast_to(np.eye(3), (m, 3, 3)).copy()
    t = np.zeros((m, 3))
    ws, ps = [], []
    for j in range(6):
        ws.append(R @ K[j])
        ps.append(R @ Pp[j] + t)
        Ri = _rot_batch(K[j], q[:, j])
        t = t + np.einsum("mij,mj->mi", R, Pp[j] - Ri @ Pp[j])
        R = R @ Ri
    return R, t, np.stack(ws, 1), np.stack(ps, 1)


def _pose_errors(K, Pp, M, scale, q, T):
    R, t, _, _ = frames_batch(K, Pp, q)
    eR = np.max(np.abs(R @ M[:3, :3] - T[:, :3, :3]), axis=(1, 2))
    et = np.max(np.abs(R @ M[:3, 3] + t - T[:, :3, 3]), axis=1) / scale
    return np.maximum(eR, et)


def _jacobian(ws, ps, c):
    """The 6 × 6 space Jacobians (m, 6, 6) at the points c (m, 3) from the joint axes ws
    and points ps (m, 6, 3) of frames_batch: rows ω, then the velocity of c (ω × (c − p))."""
    return np.concatenate([np.transpose(ws, (0, 2, 1)),
                           np.transpose(np.cross(ws, c[:, None, :] - ps), (0, 2, 1))], axis=1)


def det_measures(K, Pp, scale, q):
    """|det J| / scale³ of the 6 × 6 space Jacobian for joint vectors q (m, 6)."""
    _, _, ws, ps = frames_batch(K, Pp, q)
    J = _jacobian(ws, ps, np.zeros((len(ws), 3)))
    return np.abs(np.linalg.det(J)) / scale ** 3


def polish_batch(K, Pp, M, q, T, steps=NEWTON_STEPS, scale=1.0):
    """Up to ``steps`` Newton steps dq = pinv(J) e on the true FK for joint vectors q (m, 6) and
    targets T (m, 4, 4) (e: the rotation error and the position error, J: the space Jacobian
    at the tool origin), wrapped to [-π, π).  A row stops once its step is below 1e-13 rad or
    not finite, and a step that does not decrease |e|² (the position part in units of
    ``scale``) is undone and ends the row: at a singular configuration (|det J| = 0, as the
    Jaco-like arm at q = (0, π, 0, π, 0, 0)) the step along J's near-null direction is
    round-off divided by a tiny singular value and would carry an exact candidate away."""
    Rt = T[:, :3, :3] @ M[:3, :3].T
    tt = T[:, :3, 3] - Rt @ M[:3, 3]
    q = np.array(q, float)
    live = np.arange(len(q))  # the rows still moving
    prev_q, prev_e = q.copy(), np.full(len(q), np.inf)  # the q before the row's last step, |e|² there
    for k in range(steps + 1):
        R, t, ws, ps = frames_batch(K, Pp, q[live])
        E = Rt[live] @ np.transpose(R, (0, 2, 1))
        er = 0.5 * np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]], -1)
        e = np.concatenate([er, tt[live] - t], 1)
        e2 = np.sum(er * er, 1) + np.sum((e[:, 3:] / scale) ** 2, 1)
        worse = ~(e2 < prev_e[live])  # the last step did not help (or |e| is not finite): undo it
        q[live[worse]] = prev_q[live[worse]]
        keep = ~worse
        live, e, ws, ps, t, e2 = live[keep], e[keep], ws[keep], ps[keep], t[keep], e2[keep]
        if k == steps or not len(live):
            break
        J = _jacobian(ws, ps, t)
        dq = (np.linalg.pinv(J) @ e[..., None])[..., 0]
        fin = np.all(np.isfinite(dq), axis=1)
        live, dq, e2 = live[fin], dq[fin], e2[fin]
        prev_q[live], prev_e[live] = q[live], e2
        q[live] += dq
        live = live[np.max(np.abs(dq), axis=1) > 1e-13]
        if not len(live):
            break
    return np.remainder(q + math.pi, math.tau) - math.pi


def _clustered(x, ok):
    """(n,) bool: poses with two real eigenvalues (ok) within CLUSTER_TOL (1 + |x|) of each
    other (a double root, or two solutions that share the variable's angle)."""
    xs = np.where(ok, x, np.nan)
    d = np.abs(xs[:, :, None] - xs[:, None, :])
    d[:, np.arange(x.shape[1]), np.arange(x.shape[1])] = np.inf
    with np.errstate(invalid="ignore"):
        return np.any(d <= CLUSTER_TOL * (1 + np.abs(xs[:, :, None])), axis=(1, 2))


def _eigen_candidates(C, P, Q8, T, var):
    """The unpolished candidates of the poses with joint ``var`` as the eigenvalue variable:
    (q0 (n, c, 6), ok (n, c) bool: the eigenvalue is real (and, for the Macaulay lift, the
    lift loses rank there), x (n, c): the eigenvalue's real part)."""
    K, M, lift, W = C["K"], C["M"], C["lift"], C["W"]
    n = P.shape[0]
    _, size, shape = LIFTS[lift]
    A = P.reshape(n, -1)[:, _arrange_index(var)].reshape(n, 14, 9, 3)
    opts = pencils(A, Q8, lift)
    proj = (lambda X: X) if W is None else (lambda X: W @ X)
    conds = np.stack([np.linalg.cond(proj(o[2][0])) for o in opts], 1)
    conds = np.where(np.isfinite(conds), conds, np.inf)
    pick = np.argmin(conds, axis=1)
    sel = lambda i: np.stack([opts[pick[p]][2][i][p] for p in range(n)])  # noqa: E731
    big = [sel(i) for i in range(3)]
    delta = np.array([opts[i][0] for i in pick])
    rev = np.array([opts[i][1] for i in pick])
    lead, mid, tail = (proj(b) for b in big)
    bad = ~(conds[np.arange(n), pick] < 1e15)
    lead = np.where(bad[:, None, None], np.eye(size), lead)
    Li = np.linalg.solve(lead, np.concatenate([tail, mid], axis=2))
    comp = np.zeros((n, 2 * size, 2 * size))
    comp[:, :size, size:] = np.eye(size)
    comp[:, size:, :size] = -Li[:, :, :size]
    comp[:, size:, size:] = -Li[:, :, size:]
    vals, vecs = np.linalg.eig(comp)
    x = vals.real
    ok = (np.abs(vals.imag) <= REAL_TOL * (1 + np.abs(vals))) & ~bad[:, None]
    if W is not None:  # eigenvalues of the projection only: the lift keeps full column rank there
        pi, ci = np.nonzero(ok)
        xx = x[pi, ci][:, None, None]
        s = np.linalg.svd(big[0][pi] * xx * xx + big[1][pi] * xx + big[2][pi], compute_uv=False)
        ok[pi, ci] = s[:, -1] <= RANK_TOL * s[:, 0]
    vecs = np.transpose(vecs, (0, 2, 1))  # (n, c, 2 size)
    z = np.where((np.abs(vals) <= 1)[..., None], vecs[..., :size], vecs[..., size:])
    big_i = np.argmax(np.abs(z), axis=-1)
    z = z * np.conj(np.take_along_axis(z, big_i[..., None], -1))
    z = (z / np.max(np.abs(z), axis=-1, keepdims=True)).real.reshape(z.shape[:2] + shape)
    th = np.where(rev[:, None], 2 * np.arctan2(1.0, x), 2 * np.arctan2(x, 1.0)) + delta[:, None]
    tha = 2 * np.arctan2(np.sum(z[..., 1:, :] * z[..., :-1, :], (-2, -1)), np.sum(z[..., :-1, :] ** 2, (-2, -1)))
    thb = 2 * np.arctan2(np.sum(z[..., :, 1:] * z[..., :, :-1], (-2, -1)), np.sum(z[..., :, :-1] ** 2, (-2, -1)))
    th3, th4, th5 = {3: (th, tha, thb), 4: (tha, th, thb), 5: (tha, thb, th)}[var]
    # θ1, θ2: least squares Q8 X12 = P(θ3) X45
    Pt = (P[:, None, :, :, 0] + P[:, None, :, :, 1] * np.cos(th3)[..., None, None]
          + P[:, None, :, :, 2] * np.sin(th3)[..., None, None])
    s4, c4, s5, c5 = np.sin(th4), np.cos(th4), np.sin(th5), np.cos(th5)
    X45 = np.stack([s4 * s5, s4 * c5, c4 * s5, c4 * c5, s4, c4, s5, c5, np.ones_like(s4)], -1)
    X = (np.linalg.pinv(Q8)[:, None] @ (Pt @ X45[..., None]))[..., 0]
    th1, th2 = np.arctan2(X[..., 4], X[..., 5]), np.arctan2(X[..., 6], X[..., 7])
    # θ6: R(k6, θ6) = (R1 … R5)ᵀ R(g)
    R5 = np.broadcast_to(np.eye(3), th1.shape + (3, 3))
    for kk, a in zip(K[:5], (th1, th2, th3, th4, th5)):
        R5 = R5 @ _rot_batch(kk, a)
    Rg = T[:, :3, :3] @ M[:3, :3].T
    R6 = np.transpose(R5, (0, 1, 3, 2)) @ Rg[:, None]
    v = np.cross(K[5], [1.0, 0.0, 0.0])
    if np.linalg.norm(v) < 0.5:
        v = np.cross(K[5], [0.0, 1.0, 0.0])
    v /= np.linalg.norm(v)
    R6v = R6 @ v
    th6 = np.arctan2(np.cross(v, R6v) @ K[5], R6v @ v)
    return np.stack([th1, th2, th3, th4, th5, th6], -1), ok, x


def candidates_batch(C, Qv, T, pose_tol):
    """:func:`candidates` for Qv (n, 14, 9) and targets T (n, 4, 4): (q (n, c, 6), errors (n, c),
    kept (n, c) bool) over the 2 × (lift size) eigenvalues of each pose (and as many per
    alternate variable where those run, the same c for every pose), kept where the
    eigenvalue is real (and, for the Macaulay lift, the lift loses rank there) and the
    polished q reproduces T, or where none of the pose's does and q is the best of them.
    Where two real eigenvalues of a pose coincide (_clustered) the candidates of the
    other variables (C["alternates"]) are added: where two solutions share the variable's
    angle M(x) has a 2-dimensional null space and the eigenvector mixes them (the
    Jaco-like arm with θ3 = θ5 = π and θ4 as the variable)."""
    K, Pp, M, scale = C["K"], C["points"], C["M"], C["scale"]
    n = Qv.shape[0]
    P = np.broadcast_to(C["P0"], (n, 14, 9, 3)).copy()
    P[:, :, 8, 0] -= Qv[:, :, 8]
    Q8 = Qv[:, :, :8]
    q0, ok, x = _eigen_candidates(C, P, Q8, T, C["variable"])
    main = q0.shape[1]  # the variable's candidates; the alternates' follow
    again = np.flatnonzero(_clustered(x, ok))
    for var in C.get("alternates", ()) if len(again) else ():
        qa, oka, _ = _eigen_candidates(C, P[again], Q8[again], T[again], var)
        q0 = np.concatenate([q0, np.zeros((n,) + qa.shape[1:])], 1)
        ok = np.concatenate([ok, np.zeros((n, qa.shape[1]), dtype=bool)], 1)
        q0[again, -qa.shape[1]:], ok[again, -qa.shape[1]:] = qa, oka
    c = q0.shape[1]
    q = np.zeros((n * c, 6))
    err = np.full(n * c, np.inf)
    live = np.flatnonzero(ok.ravel() & np.all(np.isfinite(q0), -1).ravel())  # only these are polished
    if len(live):
        Tc = T[live // c]
        q[live] = polish_batch(K, Pp, M, q0.reshape(-1, 6)[live], Tc, scale=scale)
        err[live] = _pose_errors(K, Pp, M, scale, q[live], Tc)
    q, err = q.reshape(n, c, 6), np.where(np.isfinite(err), err, np.inf).reshape(n, c)
    reached = np.any(err <= pose_tol, axis=1)
    kept = np.where(reached[:, None], err <= pose_tol, np.isfinite(err))
    for i in range(n):  # a double root polished twice: the copy with the smaller error stays
        stay = []
        for j in (j for j in np.argsort(err[i]) if kept[i, j]):
            d = np.abs(np.remainder(q[i, stay] - q[i, j] + math.pi, math.tau) - math.pi)
            # the same solution from the variable and from an alternate: within ALTERNATE_TOL
            tol = np.where((np.array(stay, dtype=int) >= main) != (j >= main), ALTERNATE_TOL, MERGE_TOL)
            if stay and np.any(np.max(d, axis=1) <= tol):
                kept[i, j] = False
            else:
                stay.append(j)
    return q, err, kept


def solve_batch(C, Qv, T, pose_tol, singular_tol, duplicate_tol, slots):
    """:func:`solve` for Qv (n, 14, 9) and T (n, 4, 4): q (n, slots, 6) (NaN in empty slots),
    exact, least_squares, singular (n, slots) bool."""
    n = Qv.shape[0]
    q, err, kept = candidates_batch(C, Qv, T, pose_tol)
    det = det_measures(C["K"], C["points"], C["scale"], q.reshape(-1, 6)).reshape(kept.shape)
    out = np.full((n, slots, 6), math.nan)
    flags = {k: np.zeros((n, slots), dtype=bool) for k in ("exact", "least_squares", "singular")}
    for i in range(n):
        m = 0
        for j in np.flatnonzero(kept[i]):
            if m == slots:
                break
            d = np.abs(np.remainder(out[i, :m] - q[i, j] + math.pi, math.tau) - math.pi)
            if m and np.any(np.max(d, axis=1) <= duplicate_tol):
                continue
            out[i, m] = q[i, j]
            # as in the closed form: a solution FK confirms is exact, and singular too
            # where |det J| / L^3 <= singular_tol; one it does not is least-squares
            if err[i, j] > pose_tol:
                flags["least_squares"][i, m] = True
            else:
                flags["exact"][i, m] = True
                flags["singular"][i, m] = det[i, j] <= singular_tol
            m += 1
    return out, flags["exact"], flags["least_squares"], flags["singular"]


def untrusted(q, valid, exact, near, duplicate_tol, pairs=True):
    """(n,) bool: the poses whose closed-form solutions (a near-ideal arm's, polished on
    its true geometry: q (n, slots, 6), valid, exact, near (n, slots) bool, near: σ_min(J)
    at or below the fallback's threshold) cannot be trusted, which the general method
    solves instead (derive/ik/near.py FALLBACK_SIGMA_ANGLE, FALLBACK_SIGMA_DISTANCE): a
    near-singular solution, two exact solutions within duplicate_tol rad (every joint, mod
    2π), or an odd number of exact solutions, or none.  Without ``pairs`` (an exact-geometry
    three_parallel arm's SP6 program, near its bit for a real SP6 root with SP3 reachable
    that fails the FK check) only near: there odd counts and merged roots are the singular
    poses' (a stretched elbow's double root), no exact solution an unreachable pose's."""
    out = np.any(valid & near, -1)
    if not pairs:
        return out
    ex = valid & exact
    count = ex.sum(-1)
    out |= (count % 2 == 1) | (count == 0)
    s = q.shape[-2]
    for a in range(s):
        for b in range(a + 1, s):
            d = np.abs(np.remainder(q[:, a] - q[:, b] + math.pi, math.tau) - math.pi).max(-1)
            out |= ex[:, a] & ex[:, b] & (d <= duplicate_tol)
    return out


def sigma_min(K, Pp, M, scale, q):
    """The smallest singular value of the 6 × 6 Jacobian at joint vectors q (m, 6), its
    translation rows (the tool origin's velocity) in units of scale: the singular measure
    of a near-ideal arm's polish (derive/ik/near.py SINGULAR_TOL), for its fallback's flags."""
    R, t, ws, ps = frames_batch(K, Pp, q)
    c = R @ M[:3, 3] + t
    J = _jacobian(ws, ps, c)
    J[:, 3:] /= scale
    return np.linalg.svd(J, compute_uv=False)[:, -1]

"""General 6R IK: any six revolute axes, all real solutions (up to 16).

Conventions as in plan.py (shared/CONVENTIONS.md): ``T = e1 … e6 M`` with
``e_i = exp(ξ_i θ_i)`` a rotation ``R_i = R(k_i, θ_i)`` about the line
``(k_i, p_i)``, and ``g = T M⁻¹ = e1 … e6``.

The elimination (Raghavan–Roth 1993, in the matrix form of Manocha–Canny
1994), derived per arm with sympy from the arm's numeric geometry
(:func:`derive_elimination`):

1. ``e3 e4 e5 = e2⁻¹ e1⁻¹ g e6⁻¹``; e6 fixes the line of axis 6, so its
   direction ``k6`` and point ``p6`` give, in coordinates with the origin at
   ``p3`` and lengths in units of L (the arm's length scale),
   ``R3 v = R2ᵀ R1ᵀ l`` and ``R3 u = (p2 − p3) + R2ᵀ((p1 − p2) + R1ᵀ w)``
   with ``v = R4 R5 k6``, ``u = (p4 − p3) + R4((p5 − p4) + R5(p6 − p5))``,
   ``l = g k6`` and ``w = g p6 − p1``: only the line of axis 6 in the
   target enters (6 numbers, l and w).
2. The 14 equations of Raghavan–Roth from the pair (p, l) of each side:
   p, l, p·p, p·l, p × l, (p·p) l − 2 (p·l) p.  After ``s² = 1 − c²``
   every side is linear in each joint's (cos, sin): the left side is
   ``P(θ3) X45`` with ``X45 = (s4s5, s4c5, c4s5, c4c5, s4, c4, s5, c5, 1)``
   and entries ``a + b c3 + d s3`` (numbers of the arm), the right side
   ``Q(l, w) X12`` with X12 the same monomials of θ1, θ2 and Q's entries
   polynomials of degree <= 3 in (l, w) (coefficients of the arm).  Terms
   of higher degree cancel exactly; numerically they are below
   CANCEL_TOL and are dropped (checked at generation time).
3. At run time: Q's 14 × 8 block of the θ1, θ2 monomials is eliminated by
   its left null space N (6 × 14, from an SVD): ``N P(θ3) X45 = 0``.  The
   half-angle tangents x3, x4, x5, and the 6 equations multiplied by x4,
   give a 12 × 12 quadratic matrix polynomial ``M(x3)`` acting on the
   monomials ``x4^a x5^b`` (a <= 3, b <= 2); its determinant has degree 24,
   with the spurious factor (1 + x3²)⁴: 16 solutions over the complex
   numbers.  ``M(x3) z = 0`` is solved as a 24 × 24 companion eigenproblem
   on the better conditioned of four leading matrices (x3 or 1/x3, and θ3
   or θ3 − π/2 as the variable), so a vanishing leading matrix (a
   solution at θ3 = π) is no failure.
4. Each real eigenvalue gives θ3; its eigenvector gives x4, x5 (ratios of
   the monomials), the least-squares solution of ``Q X12 = P(θ3) X45`` gives
   (c1, s1, c2, s2), SP1 gives θ6 from ``R6 = (R1 … R5)ᵀ R(g)``, and
   NEWTON_STEPS Newton steps on the true FK polish the result.

Flags (plan.solve): exact where FK reproduces T to POSE_TOL and
``|det J| / L³ > SINGULAR_TOL``; singular where FK reproduces T at a
smaller ``|det J|``; least squares otherwise (the polished point nearest a
near-real eigenvalue: an unreachable pose or a complex pair).  Never NaN.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp

from ...robot import RobotError
from ..structure import Structure
from ..subproblems import EXACT, rot, wrap
from .base import POSE_TOL, SINGULAR_TOL, Step, _t

FAMILY_GENERAL = "general_6r"
MAX_SOLUTIONS = 16
#: relative size (to the largest coefficient of the same equation) below which a
#: coefficient that cancels in exact arithmetic is dropped; a larger one is an error
CANCEL_TOL = 1e-9
#: eigenvalues with |Im x| <= REAL_TOL (1 + |x|) are taken as real
REAL_TOL = 1e-5
#: at most this many Newton steps on the true FK per candidate (fewer once a step is below 1e-13 rad)
NEWTON_STEPS = 8
#: the monomials X of (c, s) pairs, in this order, for X12 and X45: (sin, cos) exponents of the
#: first and second joint
_MONOS = ((1, 0, 1, 0), (1, 0, 0, 1), (0, 1, 1, 0), (0, 1, 0, 1), (1, 0, 0, 0), (0, 1, 0, 0),
          (0, 0, 1, 0), (0, 0, 0, 1), (0, 0, 0, 0))
_ROW_NAMES = ("p_x", "p_y", "p_z", "l_x", "l_y", "l_z", "p·p", "p·l", "(p×l)_x", "(p×l)_y", "(p×l)_z",
              "((p·p)l−2(p·l)p)_x", "((p·p)l−2(p·l)p)_y", "((p·p)l−2(p·l)p)_z")


def general_reason(st: Structure):
    """None if the arm has six revolute joints (the general method applies to any), else why not."""
    if st.n != 6:
        return f"{st.n} joints (the general method solves 6-joint arms)"
    for i, rv in enumerate(st.revolute, 1):
        if not rv:
            return f"joint {i} is prismatic (the general method solves 6R arms)"
    return None


@dataclass(frozen=True, eq=False)
class Elimination:
    """The arm's elimination (module doc), as numbers.

    ``P[r, m, j]``: equation r, monomial m of X45, j = 0, 1, 2 for 1, c3, s3;
    ``Q[r, n, e]``: equation r, monomial n of X12, pose monomial e
    (``exponents[e]`` over (l_x, l_y, l_z, w_x, w_y, w_z), w in units of L);
    ``k``, ``p``: the axes and (scaled, origin p3) points used; ``dropped``:
    the largest relative coefficient dropped as cancelled; ``seconds``: the
    derivation time."""
    P: np.ndarray
    Q: np.ndarray
    exponents: np.ndarray
    k: np.ndarray
    p: np.ndarray
    scale: float
    dropped: float
    seconds: float
    #: the joint (3, 4 or 5) whose half-angle tangent is the eigenvalue (choose_variable)
    variable: int = 3
    #: median condition number of the leading matrix per variable (3, 4, 5) on sample poses
    conditions: tuple = ()
    #: the lift (LIFTS) chosen with the variable: "x" (12 × 12) or "macaulay" (24 × 16, projected)
    lift: str = "x"
    #: the 16 × 24 projection of the "macaulay" lift (None for "x")
    W: np.ndarray = None
    #: normal-rank deficit of the "x" lift per variable (3, 4, 5) on the sample poses (largest)
    deficits: tuple = ()


def _rodrigues(k, c, s):
    K = sp.Matrix([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    kk = sp.Matrix(k) * sp.Matrix(k).T
    return c * sp.eye(3) + s * K + (1 - c) * kk


def _fourteen(pv, lv):
    """The 14 Raghavan–Roth quantities of the pair (p, l) of polynomial 3-vectors
    (sympy Poly): p, l, p·p, p·l, p × l, (p·p) l − 2 (p·l) p, in this order."""
    dot = lambda a, b: a[0] * b[0] + a[1] * b[1] + a[2] * b[2]  # noqa: E731
    pp, pl = dot(pv, pv), dot(pv, lv)
    cr = [pv[1] * lv[2] - pv[2] * lv[1], pv[2] * lv[0] - pv[0] * lv[2], pv[0] * lv[1] - pv[1] * lv[0]]
    return list(pv) + list(lv) + [pp, pl] + cr + [pp * lv[i] - 2 * pl * pv[i] for i in range(3)]


def _reduce(terms: dict, pairs) -> dict:
    """Terms {exponent tuple: coefficient} with s_i² replaced by 1 − c_i² for each
    (c index, s index) in ``pairs`` until every s exponent is 0 or 1."""
    out = {}
    stack = list(terms.items())
    while stack:
        e, v = stack.pop()
        for ci, si in pairs:
            if e[si] >= 2:
                a = list(e)
                a[si] -= 2
                stack.append((tuple(a), v))
                a[ci] += 2
                stack.append((tuple(a), -v))
                break
        else:
            out[e] = out.get(e, 0.0) + v
    return out


def _split(poly, pairs):
    """{(joint monomial index in _MONOS, rest exponents): coefficient} of the Poly
    ``poly`` whose first four generators are (c_a, s_a, c_b, s_b), linear in each
    pair after reduction, and the largest dropped relative coefficient."""
    terms = _reduce({e: float(v) for e, v in poly.terms()}, pairs)
    big = max([abs(v) for v in terms.values()] + [1e-300])
    out, dropped = {}, 0.0
    for e, v in terms.items():
        key = (e[1], e[0], e[3], e[2])  # (s_a, c_a, s_b, c_b) exponents
        if key in _MONOS:
            m = _MONOS.index(key)
            out[(m, e[4:])] = out.get((m, e[4:]), 0.0) + v
        else:
            dropped = max(dropped, abs(v) / big)
    return out, dropped


def _rot_poly(k, c, s, gens):
    """R(k, θ) as a 3 × 3 list of Polys in ``gens`` with c = cos θ, s = sin θ generators."""
    R = _rodrigues([sp.Float(float(x), 17) for x in k], c, s)
    return [[sp.Poly(R[i, j], *gens, domain="RR") for j in range(3)] for i in range(3)]


def _mv(R, v):
    return [R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2] for i in range(3)]


def _tr(R):
    return [[R[j][i] for j in range(3)] for i in range(3)]


def _const(v, gens):
    return [sp.Poly(sp.Float(float(x), 17), *gens, domain="RR") for x in v]


def _vadd(a, b):
    return [x + y for x, y in zip(a, b)]


def _reduced(polys, pairs, gens):
    """The Polys with s² = 1 − c² applied (keeps the intermediate products small)."""
    out = []
    for pl in polys:
        t = _reduce({e: float(v) for e, v in pl.terms()}, pairs)
        out.append(sp.Poly.from_dict(t, *gens, domain="RR") if t else sp.Poly(0, *gens, domain="RR"))
    return out


def derive_elimination(k, p, scale: float, progress=None) -> Elimination:
    """The elimination of the arm with unit axes ``k`` and points ``p`` (6 × 3,
    base frame, q = 0) and length scale ``scale`` (m): sympy Polys over the
    arm's numeric geometry."""
    t0 = time.perf_counter()
    k = np.asarray(k, float)
    p = (np.asarray(p, float) - np.asarray(p, float)[2]) / scale  # origin p3, units of L
    say = progress or (lambda line: None)
    c1, s1, c2, s2, c4, s4, c5, s5 = sp.symbols("c1 s1 c2 s2 c4 s4 c5 s5", real=True)
    pose = sp.symbols("l_x l_y l_z w_x w_y w_z", real=True)
    pairs = ((0, 1), (2, 3))
    # right side: (p, l) of e2⁻¹ e1⁻¹ g on the line of axis 6, in θ1, θ2 and the pose (l, w)
    gr = (c1, s1, c2, s2) + pose
    R1t, R2t = _tr(_rot_poly(k[0], c1, s1, gr)), _tr(_rot_poly(k[1], c2, s2, gr))
    wv = [sp.Poly(x, *gr, domain="RR") for x in pose[3:]]
    lv = [sp.Poly(x, *gr, domain="RR") for x in pose[:3]]
    pr = _vadd(_const(p[1] - p[2], gr), _mv(R2t, _vadd(_const(p[0] - p[1], gr), _mv(R1t, wv))))
    lr = _mv(R2t, _mv(R1t, lv))
    pr, lr = _reduced(pr, pairs, gr), _reduced(lr, pairs, gr)
    say("  general_6r: right side (θ1, θ2, pose): 14 equations")
    rhs = _fourteen(pr, lr)
    # left side: (u, v) in θ4, θ5; R3 is applied to the vector rows below
    gl = (c4, s4, c5, s5)
    R4, R5 = _rot_poly(k[3], c4, s4, gl), _rot_poly(k[4], c5, s5, gl)
    u = _vadd(_const(p[3] - p[2], gl), _mv(R4, _vadd(_const(p[4] - p[3], gl),
                                                      _mv(R5, _const(p[5] - p[4], gl)))))
    v = _mv(R4, _mv(R5, _const(k[5], gl)))
    u, v = _reduced(u, pairs, gl), _reduced(v, pairs, gl)
    say("  general_6r: left side (θ3, θ4, θ5): 14 equations")
    lhs = _fourteen(u, v)
    exps = sorted({e for d in range(4) for e in _exponents(6, d)})
    eidx = {e: i for i, e in enumerate(exps)}
    Pm = np.zeros((14, 9, 3))
    Qm = np.zeros((14, 9, len(exps)))
    dropped = 0.0
    # R3 = a + b c3 + d s3 entrywise (Rodrigues): a = k kᵀ, b = I − k kᵀ, d = [k]
    k3 = k[2]
    R3c = (np.outer(k3, k3), np.eye(3) - np.outer(k3, k3),
           np.array([[0, -k3[2], k3[1]], [k3[2], 0, -k3[0]], [-k3[1], k3[0], 0]]))
    lsplit = []
    for r in range(14):
        say(f"  general_6r: equation {r + 1}/14 ({_ROW_NAMES[r]})")
        terms, d1 = _split(rhs[r], pairs)
        for (m, e), val in terms.items():
            Qm[r, m, eidx[e]] += val
        tl, d2 = _split(lhs[r], pairs)
        lsplit.append(tl)
        dropped = max(dropped, d1, d2)
    for r in range(14):
        if r in (6, 7):  # p·p, p·l: no θ3
            for (m, _), val in lsplit[r].items():
                Pm[r, m, 0] += val
            continue
        row = (r - 8) % 3 if r >= 8 else r % 3
        base = r - row
        for i in range(3):  # (R3 x)_row = Σ_i R3[row, i] x_i
            for (m, _), val in lsplit[base + i].items():
                for j in range(3):
                    Pm[r, m, j] += R3c[j][row, i] * val
    if dropped > CANCEL_TOL:
        raise RobotError("general_6r", "elimination",
                         f"terms that cancel in exact arithmetic are {dropped:.3g} relative (> {CANCEL_TOL:g})")
    return Elimination(P=Pm, Q=Qm, exponents=np.array(exps, dtype=int), k=k, p=p, scale=float(scale),
                       dropped=dropped, seconds=time.perf_counter() - t0)


def _exponents(n, d):
    """Every exponent tuple of n variables with total degree d."""
    if n == 1:
        return [(d,)]
    return [(i,) + rest for i in range(d, -1, -1) for rest in _exponents(n - 1, d - i)]


# ---------------------------------------------------------------------------
# run time (numeric)

def _half_angle_matrix() -> np.ndarray:
    """H (9 × 9): X45_m (1 + x4²)(1 + x5²) = Σ_n H[m, n] x4^a x5^b, n = 3a + b."""
    f = {(1, 0): (0.0, 2.0, 0.0), (0, 1): (1.0, 0.0, -1.0), (0, 0): (1.0, 0.0, 1.0)}  # s, c, 1 in x
    H = np.zeros((9, 9))
    for m, (sa, ca, sb, cb) in enumerate(_MONOS):
        fa, fb = f[(sa, ca)], f[(sb, cb)]
        for a in range(3):
            for b in range(3):
                H[m, 3 * a + b] = fa[a] * fb[b]
    return H


_H = _half_angle_matrix()


def matrices(el: Elimination, l, w):
    """(P with its constant column from the pose (14 × 9 × 3), Q8 (14 × 8)) for the target line (l, w)."""
    vals = np.concatenate([l, w])
    mono = np.prod(vals[None, :] ** el.exponents, axis=1)
    Qv = el.Q @ mono
    P = el.P.copy()
    P[:, 8, 0] -= Qv[:, 8]
    return P, Qv[:, :8]


def _index(i_sin_cos) -> int:
    """0, 1, 2 for the factor 1, c, s of one joint in a _MONOS key half (s, c)."""
    sn, cs = i_sin_cos
    return 2 if sn else 1 if cs else 0


#: _MONOS index m -> (i_a, i_b) (0, 1, 2 for 1, c, s of each joint)
_PAIRS = tuple((_index(m[:2]), _index(m[2:])) for m in _MONOS)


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
    A, B, C = (N @ P[:, :, j] @ _H for j in range(3))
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


# ---------------------------------------------------------------------------
# the family's interface (plan.py)

def plan_steps(st: Structure, src: str, progress=None) -> tuple:
    """(steps, elimination) of the general_6r plan of the arm with structure ``st``."""
    why = general_reason(st)
    if why is not None:
        raise RobotError(src, "joints", why)
    el = choose_variable(derive_elimination(st.axes, st.points, st.length_scale, progress), st)
    M = np.array(st.home)
    v = el.variable
    a, b = (j for j in (3, 4, 5) if j != v)
    n = LIFTS[el.lift][1]
    lift_text = (f"a 12 × 12 quadratic M(x{v}) z = 0 (the 6 equations and x{a} times them)" if el.lift == "x" else
                 f"a 24 × 16 quadratic (the 6 equations times 1, x{a}, x{b}, x{a} x{b}; the 12 × 12 lift is "
                 f"singular for every x{v}) projected to 16 × 16, eigenvalues kept where the 24 × 16 lift "
                 f"loses rank")
    steps = (
        Step("target", "setup", (), "g = T · M⁻¹;  l = R(g) k6,  w = (g p6 − p1) / L  (the line of axis 6)",
             {"M_inv": tuple(_t(r) for r in np.linalg.inv(M))}),
        Step(f"theta{v}", "eigen", (v,),
             f"N P X45 = 0 (N: left null space of Q(l, w)'s θ1, θ2 block), in half-angle tangents "
             f"{lift_text}: {2 * n} × {2 * n} companion eigenproblem, real eigenvalues",
             {"equations": 14.0, "pose_monomials": float(len(el.exponents))}, MAX_SOLUTIONS),
        Step(f"theta{a}{b}", "eigenvector", (a, b), f"x{a}, x{b} from ratios of z = (x{a}^i x{b}^j)", {}, 1),
        Step("theta12", "linear", (1, 2), "Q X12 = P(θ3) X45 (least squares, 14 × 8)", {}, 1),
        Step("theta6", "SP1", (6,), "R(k6, θ6) = (R1 … R5)ᵀ R(g)", {}, 1),
        Step("polish", "newton", (1, 2, 3, 4, 5, 6),
             f"{NEWTON_STEPS} Newton steps on FK(q) = T", {}, 1),
    )
    return steps, el


#: sample poses (random joint vectors, a fixed seed) on which choose_variable compares the variables
CHOICE_SAMPLES = 12


def choose_variable(el: Elimination, st: Structure) -> Elimination:
    """The elimination with the eigenvalue joint (3, 4 or 5) and the lift (LIFTS)
    chosen on CHOICE_SAMPLES poses (a fixed seed), a generation-time change of
    variable: the "x" lift of the variable with the smallest median condition
    number of its leading matrix if some variable's "x" lift is regular on every
    sample pose, else the projected "macaulay" lift, chosen the same way (the
    Jaco-like arm, axes 2 ∥ 3 and five pairs of intersecting axes: the 12 × 12
    lift has rank 10 for every x and every variable)."""
    K, Pp, M = (np.array(x) for x in (st.axes, st.points, st.home))
    rng = np.random.default_rng(0)
    samples = []
    for q in rng.uniform(-math.pi, math.pi, (CHOICE_SAMPLES, 6)):
        R, t, _, _ = _jacobian(K, Pp, q)
        samples.append(matrices(el, R @ K[5], (R @ Pp[5] + t - Pp[0]) / el.scale))
    deficit = {v: max(normal_rank_deficit(arrange(P, v), Q8) for P, Q8 in samples) for v in (3, 4, 5)}
    lift, W = ("x", None) if min(deficit.values()) == 0 else ("macaulay", projection())
    med = {v: float(np.median([lead_condition(arrange(P, v), Q8, lift, W) for P, Q8 in samples]))
           for v in (3, 4, 5)}
    ok = [v for v in med if lift != "x" or deficit[v] == 0]
    return replace(el, variable=min(ok, key=med.get), conditions=tuple(med[v] for v in (3, 4, 5)),
                   lift=lift, W=W, deficits=tuple(deficit[v] for v in (3, 4, 5)))


def _jacobian(K, P, q):
    """(T, J): FK and the 6 × 6 space Jacobian (ω; velocity of the tool origin)."""
    R, t = np.eye(3), np.zeros(3)
    ws, ps = [], []
    for k, pt, th in zip(K, P, q):
        ws.append(R @ k)
        ps.append(R @ pt + t)
        Ri = rot(k, float(th))
        t = t + R @ (pt - Ri @ pt)
        R = R @ Ri
    return R, t, ws, ps


def _polish(plan, q, T, steps=NEWTON_STEPS):
    K, P, M = plan.arrays
    Rt = T[:3, :3] @ M[:3, :3].T
    tt = T[:3, 3] - Rt @ M[:3, 3]
    q = np.array(q, float)
    for _ in range(steps):
        R, t, ws, ps = _jacobian(K, P, q)
        E = Rt @ R.T
        er = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        # the frame g = T M⁻¹: rotation R, translation t; velocity of the point at the origin
        ep = tt - t
        W = np.array(ws)
        J = np.vstack([W.T, np.cross(W, t - np.array(ps)).T])
        dq, *_ = np.linalg.lstsq(J, np.concatenate([er, ep]), rcond=None)
        if not np.all(np.isfinite(dq)):
            break
        q = q + dq
        if np.max(np.abs(dq)) <= 1e-13:
            break
    return np.array([wrap(x) for x in q])


def candidates(plan, T):
    el = plan.general
    K, Pp, M = plan.arrays
    g = T @ np.array(plan.step("target").data["M_inv"])
    Rg, tg = g[:3, :3], g[:3, 3]
    p1, p6 = Pp[0], Pp[5]
    l = Rg @ K[5]
    w = (Rg @ p6 + tg - p1) / el.scale
    P, Q8 = matrices(el, l, w)
    found = []
    for tv, ta, tb, _ in eigen_candidates(arrange(P, el.variable), Q8, el.lift, el.W):
        th3, th4, th5 = {3: (tv, ta, tb), 4: (ta, tv, tb), 5: (ta, tb, tv)}[el.variable]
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
        q = _polish(plan, [th1, th2, th3, th4, th5, th6], T)
        R, t, _, _ = _jacobian(K, Pp, q)
        err = max(float(np.max(np.abs(R @ M[:3, :3] - T[:3, :3]))),
                  float(np.max(np.abs(R @ M[:3, 3] + t - T[:3, 3]))) / plan.length_scale)
        found.append((err, q))
    # where some candidate reproduces the pose, the others (eigenvalues of a spurious factor or of the
    # Macaulay projection that survived the rank test, polished nowhere) are dropped, not returned as
    # least squares; an unreachable pose keeps them all (least squares)
    reached = any(err <= POSE_TOL for err, _ in found)
    for err, q in found:
        if err <= POSE_TOL or not reached:
            yield q, {EXACT}


def singularity(plan, q) -> tuple:
    """(arm, arm): ``|det J| / L³`` of the 6 × 6 space Jacobian, twice (no separate wrist measure)."""
    K, P, _ = plan.arrays
    R, t, ws, ps = _jacobian(K, P, q)
    W = np.array(ws)
    J = np.vstack([W.T, -np.cross(W, np.array(ps)).T])
    d = abs(float(np.linalg.det(J))) / plan.length_scale ** 3
    return d, d


def flags_text() -> str:
    return (f"flags: exact = FK reproduces T and |det J|/L³ > {SINGULAR_TOL:g} (6x6 space Jacobian); "
            "singular = FK reproduces T at a smaller |det J|; least_squares = FK does not reproduce T "
            "after the Newton steps (an unreachable pose, or a near-real complex eigenvalue pair).")


def explain(plan) -> str:
    el = plan.general
    st = plan.structure
    lines = [f"IK plan for {plan.robot} ({plan.source})",
             f"family: {FAMILY_GENERAL} (no closed-form family applies or it was forced): Raghavan–Roth "
             f"elimination derived for this arm in {el.seconds:.2f} s (14 equations, pose monomials "
             f"{len(el.exponents)}, largest cancelled coefficient {el.dropped:.2g} relative), up to "
             f"{MAX_SOLUTIONS} solutions; eigenvalue variable tan(θ{el.variable}/2) (median condition "
             f"number of the leading matrix for θ3, θ4, θ5: "
             f"{', '.join(f'{c:.3g}' for c in el.conditions)}; lift {el.lift}, normal-rank deficit of "
             f"the 12 × 12 lift for θ3, θ4, θ5: {', '.join(str(d) for d in el.deficits)})",
             st.describe(), "steps:"]
    for n, s in enumerate(plan.steps, 1):
        lines.append(f"  {n}. {s.name} [{s.subproblem}] solves "
                     f"{', '.join(f'θ{j}' for j in s.joints) or '-'} (x{s.branches}): {s.equation}")
    lines.append(flags_text())
    return "\n".join(lines)

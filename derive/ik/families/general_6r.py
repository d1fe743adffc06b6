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
   solution at θ3 = π) is no failure.  The eigenvalue joint (θ3, θ4 or θ5:
   the same equations rearranged) and the lift are chosen at generation
   time (:func:`choose_variable`): where the 12 × 12 lift is singular for
   every value of the variable (normal rank 10 on the Jaco-like arm, UR5,
   TX60, PUMA 560), the 6 equations times 1, x_a, x_b, x_a x_b (24 × 16 on
   x_a^i x_b^j, i, j <= 3) are projected by a fixed 16 × 24 matrix to a
   32 × 32 companion problem whose real eigenvalues are kept where the
   24 × 16 matrix loses rank (the projection adds eigenvalues of its own).
   The run time is general_runtime.py (batched over poses), shared with the
   generated NumPy module.
4. Each real eigenvalue gives the variable's joint; its eigenvector gives the other two
   (ratios of the monomials), the least-squares solution of ``Q X12 = P(θ3) X45`` gives
   (c1, s1, c2, s2), SP1 gives θ6 from ``R6 = (R1 … R5)ᵀ R(g)``, and
   NEWTON_STEPS Newton steps on the true FK polish the result (a step that does
   not decrease the pose error is undone: at a singular configuration it would
   carry an exact candidate away).  Where two real eigenvalues coincide (two
   solutions sharing the variable's angle mix in one eigenvector) the pose is
   solved with the alternate variables too (``Elimination.alternates``).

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
from .. import general_runtime as rt
from ..general_runtime import LIFTS, MONOS as _MONOS, NEWTON_STEPS, arrange
from ..subproblems import EXACT
from .base import POSE_TOL, SINGULAR_TOL, Step, _t

FAMILY_GENERAL = "general_6r"
MAX_SOLUTIONS = 16
#: the IK formulation name of the general method in the generated NumPy module (IK_FORMS):
#: its one fill program, pose (quaternion) -> the elimination's right side
GENERAL_FORM = "general"
#: relative size (to the largest coefficient of the same equation) below which a
#: coefficient that cancels in exact arithmetic is dropped; a larger one is an error
CANCEL_TOL = 1e-9
#: a coefficient of Q at or below ZERO_TOL times the largest of its equation is set to 0
#: (round-off of terms that cancel; the generated fill program then has no term for it)
ZERO_TOL = 1e-15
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
    #: the other variables the lift allows, best first: a pose whose real eigenvalues cluster is
    #: solved with these too (general_runtime.candidates_batch)
    alternates: tuple = ()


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
    for r in range(14):
        Qm[r][np.abs(Qm[r]) <= ZERO_TOL * np.max(np.abs(Qm[r]))] = 0.0
    return Elimination(P=Pm, Q=Qm, exponents=np.array(exps, dtype=int), k=k, p=p, scale=float(scale),
                       dropped=dropped, seconds=time.perf_counter() - t0)


def _exponents(n, d):
    """Every exponent tuple of n variables with total degree d."""
    if n == 1:
        return [(d,)]
    return [(i,) + rest for i in range(d, -1, -1) for rest in _exponents(n - 1, d - i)]


# ---------------------------------------------------------------------------
# run time (numeric)

# ---------------------------------------------------------------------------
# run time: general_runtime.py (shared with the generated NumPy module)

def pose_values(el: Elimination, l, w) -> np.ndarray:
    """Qv (14 × 9): the right side's coefficients for the target line (l, w) (w in units of L)."""
    vals = np.concatenate([l, w])
    return el.Q @ np.prod(vals[None, :] ** el.exponents, axis=1)


def matrices(el: Elimination, l, w):
    """(P with its constant column from the pose (14 × 9 × 3), Q8 (14 × 8)) for the target line (l, w)."""
    return rt.split_pose(el.P, pose_values(el, l, w))


def projection(seed: int = 0) -> np.ndarray:
    """The 16 × 24 projection of the Macaulay lift (orthonormal rows, a fixed seed)."""
    return np.linalg.qr(np.random.default_rng(seed).normal(size=(24, 16)))[0].T


def lead_condition(P, Q8, lift="x", W=None) -> float:
    """The smallest condition number of the four leading matrices (one pose: P (14, 9, 3) arranged)."""
    proj = (lambda X: X) if W is None else (lambda X: W @ X)
    return min(float(np.linalg.cond(proj(big[0][0]))) for _, _, big in rt.pencils(P[None], Q8[None], lift))


def normal_rank_deficit(P, Q8, lift="x", x=0.6180339887) -> int:
    """Columns minus the rank (relative 1e-10) of the unprojected lift at one value x of the
    variable (one pose): 0 for a pencil whose determinant is not identically zero (in exact
    terms, at almost every x)."""
    big = rt.pencils(P[None], Q8[None], lift)[0][2]
    Mx = big[0][0] * x * x + big[1][0] * x + big[2][0]
    s = np.linalg.svd(Mx, compute_uv=False)
    return int(Mx.shape[1] - np.sum(s > 1e-10 * s[0]))


def constants(plan) -> dict:
    """The arm's constants of general_runtime (its module doc)."""
    el = plan.general
    K, Pp, M = plan.arrays
    return dict(P0=el.P, K=K, points=Pp, M=M, scale=el.scale, variable=el.variable, alternates=el.alternates,
                lift=el.lift, W=el.W)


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
    lift has rank 10 for every x and every variable); the other variables that lift
    allows are the alternates, a run-time change of variable at poses whose real
    eigenvalues cluster."""
    K, Pp, M = (np.array(x) for x in (st.axes, st.points, st.home))
    rng = np.random.default_rng(0)
    samples = []
    for q in rng.uniform(-math.pi, math.pi, (CHOICE_SAMPLES, 6)):
        R, t = (a[0] for a in rt.frames_batch(K, Pp, q[None])[:2])
        samples.append(matrices(el, R @ K[5], (R @ Pp[5] + t - Pp[0]) / el.scale))
    deficit = {v: max(normal_rank_deficit(arrange(P, v), Q8) for P, Q8 in samples) for v in (3, 4, 5)}
    lift, W = ("x", None) if min(deficit.values()) == 0 else ("macaulay", projection())
    med = {v: float(np.median([lead_condition(arrange(P, v), Q8, lift, W) for P, Q8 in samples]))
           for v in (3, 4, 5)}
    ok = sorted((v for v in med if lift != "x" or deficit[v] == 0), key=med.get)
    return replace(el, variable=ok[0], conditions=tuple(med[v] for v in (3, 4, 5)),
                   lift=lift, W=W, deficits=tuple(deficit[v] for v in (3, 4, 5)), alternates=tuple(ok[1:]))


def candidates(plan, T):
    K, Pp, M = plan.arrays
    Rg = T[:3, :3] @ M[:3, :3].T
    tg = T[:3, 3] - Rg @ M[:3, 3]
    Qv = pose_values(plan.general, Rg @ K[5], (Rg @ Pp[5] + tg - Pp[0]) / plan.general.scale)
    q, _, kept = rt.candidates_batch(constants(plan), Qv[None], np.asarray(T, float)[None], POSE_TOL)
    for x in q[0][kept[0]]:
        yield x, {EXACT}


def singularity(plan, q) -> tuple:
    """(arm, arm): ``|det J| / L³`` of the 6 × 6 space Jacobian, twice (no separate wrist measure)."""
    K, P, _ = plan.arrays
    d = float(rt.det_measures(K, P, plan.length_scale, np.asarray(q, float)[None])[0])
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

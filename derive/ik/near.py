"""Near-ideal arms: calibrated geometry solved through the nearest ideal arm.

A calibrated arm is never exactly of a closed-form family: a UR10e's axes 2,
3 are 0.006 rad off parallel, a wrist has a 0.4 mm offset.  With the exact
tolerances of :mod:`structure` (1e-9) such an arm has no family.  Here the
relations are read again with looser tolerances (:data:`ANGLE_TOL` rad and
:data:`DISTANCE_TOL_REL` × L, settable per robot through
``Robot.near_tolerances``, on the command line ``--near-angle-tol`` and
``--near-distance-tol``); where a family applies within them the arm is
*idealised*: the nearest arm of the family, obtained by

- parallel axes: the later axes take the first one's direction (sign kept),
  each turning about its own point;
- intersecting axes (a spherical wrist, axes 1, 2, axes 5, 6): the later
  lines are moved parallel to themselves through the point of the first line
  nearest the second (the first line stays, and the second where it meets it);

the tool frame M unchanged.  The IK of the ideal arm is derived as usual
(closed form, every branch) except that no branch is dropped: where a
subproblem of the ideal arm has no real root (a pose just beyond its reach
that the true arm reaches), both branches start from the two sides of the
fold (``derive_ik(..., keep_branches=True)``, symbolic_subproblems.
keeps_branches; ``plan.solve`` likewise, subproblems.keeping_branches), so
that the polish can reach both of the true arm's solutions; a pair started at
one point can converge to one solution (not merged yet).  Then every solution is polished by
:data:`NEWTON_STEPS` damped Newton steps on the *true* geometry (FK of the
true arm and its 6x6 geometric Jacobian): one straight-line program,
:func:`polish_program`, attached to the IK program as its ``per_solution``
program, which the printers emit as one function (``<name>_polish`` in C,
``_polish`` / ``_polish_1`` in NumPy) called once per solution.  Its flags
replace the closed form's: exact only when FK of the true arm reproduces the
pose to :data:`EXACT_TOL` (m and rad), singular by the Jacobian's smallest
singular value (:data:`SINGULAR_TOL`).  :func:`polish_numeric` is the same polish in NumPy, for
``plan.solve``.  ``--explain`` reports the idealisation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp

from ..robot import Robot, RobotError, exact_number
from .lattice import Max

#: Default looser tolerances: directions within this angle (rad) are parallel ...
ANGLE_TOL = 1e-3
#: ... and lines within this distance (× the arm's length scale) intersect.
DISTANCE_TOL_REL = 1e-3
#: Newton steps on the true geometry per solution (fixed: straight-line code).
#: 8, not 6: the 2 more steps bring back the generating q of 40 of the 102
#: random joint vectors of the UR5 of tests/test_ik_near.py that 6 missed
#: (21 of 51 for its TX60), at 920 mul per solution.  10, not 8: 14 of the 60
#: that 8 missed in benchmarks/family_roundtrip.py's 10⁴ (seed 1) for that
#: UR5, 4 of 13 for the TX60, again at 920 mul per solution (12 steps: 2 more
#: for the UR5, none for the TX60).  The misses left are not the steps'
#: (BENCHMARKS.md): where the ideal arm is near its wrist singularity the true
#: arm has up to 10 solutions (the ideal arm's 8 slots cannot hold them), two
#: branches converge to one solution and leave another without a start, or two
#: solutions of the true arm lie within ~1e-3 rad (a fold) and Newton
#: converges linearly.
NEWTON_STEPS = 10
#: Damping of the Newton steps (dimensionless: J is scaled by 1/L in its
#: translation rows): (JᵀJ + λ I) Δq = Jᵀ e never divides by zero.
DAMPING = 1e-14
#: A polished solution is exact when FK of the true arm reproduces the pose to
#: this: |Δp| in m and the rotation angle in rad (|ΔR|_F <= √2 EXACT_TOL).
#: Tighter than the 1e-9 of the closed forms: a solution Newton has converged
#: on is at round-off (1e-15); one between 1e-10 and 1e-9 is still converging
#: (linearly, next to a fold of the true arm) and is flagged least squares.
EXACT_TOL = 1e-10
#: ... and singular when the smallest singular value of J (the last Newton
#: step's, translation rows scaled by 1/L), estimated by inverse iteration, is
#: at most this: an exact solution within about 1e-5 rad of a fold of the true
#: arm, where Newton converges linearly (the pose is reproduced to 1e-10 there).
SINGULAR_TOL = 1e-5
#: The per-pose fallback to the general 6R method (pipeline: generated where the
#: general method's generation-time round trip passes for the true arm): a pose
#: whose polished solutions are untrusted gets the general method's solution
#: set.  Untrusted (general_runtime.untrusted, NumPy and C): two exact solutions
#: within FALLBACK_DUPLICATE_TOL rad (every joint, mod 2π: two branches polished
#: onto one solution), an odd number of exact solutions or none (the true arm's
#: real solutions come in pairs: one is missing), or a polished solution (exact
#: or not) with σ_min(J) (translation rows / L) at or below
#: Idealisation.fallback_sigma: FALLBACK_SIGMA_ANGLE × the largest angle the
#: idealisation turns an axis by (rad) or FALLBACK_SIGMA_DISTANCE × the largest
#: distance it moves one by (/ L), the larger (the polish's flag bit 8, by four
#: steps of inverse iteration).  Measured on 7 × 10⁴ random joint vectors per
#: arm (benchmarks/family_roundtrip.py's sample and six of default_rng(10..15)),
#: the polished closed form without the fallback: of the misses the first two
#: rules do not catch, the polished solutions' smallest σ_min(J) is at most 0.85
#: × the tilt for the calibrated UR5 of tests/test_ik_near.py (axis 3 tilted
#: 0.006 rad, axis 6 moved 0.4 mm) and at most 5.8 × the offset / L for its
#: TX60 (axis 6 moved 0.4 mm; at a θ5 ≈ π pose with 10 real solutions the two
#: missing ones have σ_min 3e-4, the 8 found 1.7e-3 and more): about twice
#: those, for a margin.
FALLBACK_SIGMA_ANGLE = 2.0
FALLBACK_SIGMA_DISTANCE = 12.0
FALLBACK_DUPLICATE_TOL = 1e-6
#: the bit of the polish's flags that says σ_min(J) <= the fallback's threshold
#: (read by the fallback's test, never returned)
NEAR_SINGULAR = 8


@dataclass(frozen=True)
class Idealisation:
    family: str
    robot: Robot        # the ideal arm
    changes: tuple      # (text, size, kind) per change: kind "angle" (size in rad) or "distance" (size / L)
    angle_tol: float
    distance_tol: float  # m
    true: Robot = None  # the arm as given (the polish runs on it)

    def size(self, kind: str) -> float:
        """The largest change of ``kind``: "angle" (rad) or "distance" (in units of
        the arm's length scale); 0 without one."""
        return max((size for _, size, k in self.changes if k == kind), default=0.0)

    @property
    def fallback_sigma(self) -> float:
        """σ_min(J) at or below which a polished solution makes its pose untrusted
        (FALLBACK_SIGMA_ANGLE, FALLBACK_SIGMA_DISTANCE)."""
        return max(FALLBACK_SIGMA_ANGLE * self.size("angle"), FALLBACK_SIGMA_DISTANCE * self.size("distance"))

    def explain(self) -> str:
        lines = [f"near-ideal arm: no family within the exact tolerances; family {self.family} within "
                 f"angle {self.angle_tol:g} rad and distance {self.distance_tol:.3g} m: solved in closed "
                 f"form for the ideal arm below, each solution polished by {NEWTON_STEPS} damped Newton "
                 f"steps on the true geometry (FK and 6x6 Jacobian; one straight-line function, polish, "
                 f"called once per solution; the start kept where the steps do not lower the residual), "
                 f"flagged exact only when FK of the true arm reproduces the pose to {EXACT_TOL:g} m and "
                 f"{EXACT_TOL:g} rad, singular when σ_min of the Jacobian (translation / L, by inverse "
                 f"iteration) is <= {SINGULAR_TOL:g} (checked in the generated code)"]
        lines += [f"  idealised: {text}" for text, *_ in self.changes]
        return "\n".join(lines)


def tolerances(robot: Robot):
    """(angle rad, distance m) of the near-ideal families for ``robot``."""
    a, d = getattr(robot, "near_tolerances", None) or (ANGLE_TOL, DISTANCE_TOL_REL)
    return float(a), float(d) * robot.length_scale()


def _vec(v):
    return tuple(exact_number(float(x)) for x in v)


def _with(robot, axes=None, points=None):
    joints = list(robot.joints)
    for i, a in (axes or {}).items():
        joints[i] = replace(joints[i], axis=a)
    for i, p in (points or {}).items():
        joints[i] = replace(joints[i], point=_vec(p))
    return replace(robot, joints=tuple(joints), dh=None, snaps=())


def _parallel(robot, first, others, axes, changes, atol):
    """Axes ``others`` take the direction of ``first`` (0-based)."""
    k0 = np.array(axes[first])
    out = {}
    for i in others:
        ki = np.array(axes[i])
        s = 1.0 if k0 @ ki >= 0 else -1.0
        ang = math.atan2(np.linalg.norm(np.cross(k0, ki)), abs(k0 @ ki))
        if ang > atol:
            return None
        if ang > 0:
            out[i] = tuple(s * c for c in robot.joints[first].axis)
            changes.append((f"axis {i + 1} direction made parallel to axis {first + 1} (turned by "
                            f"{ang:.3g} rad about its point)", ang, "angle"))
    return out


def _meet(idx, axes, points, changes, dtol, L):
    """Lines ``idx`` (0-based) moved through one common point: the point of
    the first line nearest the second, so that the first line stays, and so
    does the second where it meets the first (a wrist whose axes 4, 5 meet and
    whose axis 6 is off: only axis 6 moves, and the ideal arm is the design)."""
    k0, k1 = np.array(axes[idx[0]]), np.array(axes[idx[1]])
    p0, p1 = np.array(points[idx[0]]), np.array(points[idx[1]])
    n = np.cross(k0, k1)
    if n @ n <= ANGLE_TOL ** 2:
        return None  # (nearly) parallel: no common point to speak of
    c = p0 + k0 * float(np.cross(p1 - p0, k1) @ n / (n @ n))
    res = max(float(np.linalg.norm((np.eye(3) - np.outer(k, k)) @ (c - p)))
              for k, p in ((np.array(axes[i]), np.array(points[i])) for i in idx))
    if res > dtol:
        return None
    out = {}
    for i in idx:
        k, p = np.array(axes[i]), np.array(points[i])
        d = float(np.linalg.norm((np.eye(3) - np.outer(k, k)) @ (c - p)))
        if d > 0:
            out[i] = tuple(c)
            changes.append((f"axis {i + 1} moved by {d:.3g} m to pass through "
                            f"({', '.join(f'{x:.6g}' for x in c)})", d / L, "distance"))
    return out


def _candidates(robot, atol, dtol):
    """(family, ideal robot, changes) for each pattern that holds within the tolerances."""
    from .families.base import FAMILY_INTERSECTING, FAMILY_PARALLEL, FAMILY_THREE_PARALLEL
    axes, points, _ = robot.numeric_values()
    L = robot.length_scale()
    for family in (FAMILY_INTERSECTING, FAMILY_PARALLEL, FAMILY_THREE_PARALLEL):
        changes = []
        new_axes, new_points = {}, {}
        if family == FAMILY_THREE_PARALLEL:
            a = _parallel(robot, 1, (2, 3), axes, changes, atol)
            m = _meet((4, 5), axes, points, changes, dtol, L)
        else:
            m = _meet((3, 4, 5), axes, points, changes, dtol, L)
            if family == FAMILY_INTERSECTING:
                a = {}
                m2 = _meet((0, 1), axes, points, changes, dtol, L)
                if m2 is None or m is None:
                    continue
                m.update(m2)
            else:
                a = _parallel(robot, 1, (2,), axes, changes, atol)
        if a is None or m is None or not changes:
            continue
        new_axes.update(a)
        new_points.update(m)
        yield family, _with(robot, new_axes, new_points), tuple(changes)


def idealisation(robot: Robot, plan_exact):
    """The nearest ideal arm of a family within the near tolerances, as an
    :class:`Idealisation` with its plan, or None.  ``plan_exact(robot,
    family)`` plans with the exact tolerances (raises RobotError)."""
    if robot.n != 6 or not all(j.revolute for j in robot.joints) or robot.parameters:
        return None
    atol, dtol = tolerances(robot)
    for family, ideal, changes in _candidates(robot, atol, dtol):
        try:
            pl = plan_exact(ideal, family)
        except RobotError:
            continue
        from ..loaders import with_dh
        return Idealisation(family, with_dh(ideal), changes, atol, dtol, robot), pl
    return None


# ---------------------------------------------------------------------------
# the polish: one function per solution (generated), and its NumPy twin

def _rot(b, k, c, s):
    """R(k, θ) from (c, s) = (cos θ, sin θ), k exact unit: I + s K + (1 − c) K²."""
    kx, ky, kz = k
    v = b.s(1 - c)
    K = ((0, -kz, ky), (kz, 0, -kx), (-ky, kx, 0))
    K2 = [[sum(K[i][m] * K[m][j] for m in range(3)) for j in range(3)] for i in range(3)]
    return [[b.s((1 if i == j else 0) + s * K[i][j] + v * K2[i][j]) for j in range(3)] for i in range(3)]


def _mm(b, A, B):
    return [[b.s(sum(A[i][m] * B[m][j] for m in range(3))) for j in range(3)] for i in range(3)]


def _mv(b, A, v):
    return [b.s(sum(A[i][m] * v[m] for m in range(3))) for i in range(3)]


def _fk(b, k, p, MR, Mt, q, jacobian=True):
    """FK of the true arm at q (expressions): R, t, and per joint the current
    direction and point (for the Jacobian; empty without ``jacobian``)."""
    R = [[sp.Integer(int(i == j)) for j in range(3)] for i in range(3)]
    t = [sp.Integer(0)] * 3
    cols = []
    for kj, pj, qj in zip(k, p, q):
        r = [b.s(x + y) for x, y in zip(_mv(b, R, pj), t)]
        if jacobian:
            cols.append((_mv(b, R, kj), r))
        E = _rot(b, kj, b.s(sp.cos(qj)), b.s(sp.sin(qj)))
        # exp(ξ q) = (E, (I − E) p): t ← R (I − E) p + t = r − (R E) p
        R = _mm(b, R, E)
        REp = _mv(b, R, pj)
        t = [b.s(r[i] - REp[i]) for i in range(3)]
    pos = [b.s(x + y) for x, y in zip(_mv(b, R, Mt), t)]
    Rt = _mm(b, R, MR)
    return Rt, pos, cols


def _ldl(b, A):
    """(L, 1/D) of A = L D Lᵀ, A symmetric positive definite (6x6), without
    pivoting (A = JᵀJ + DAMPING I: every pivot >= DAMPING)."""
    n = len(A)
    L = [[None] * n for _ in range(n)]
    D, Dinv = [None] * n, [None] * n
    for j in range(n):
        D[j] = b.s(A[j][j] - sum(L[j][m] ** 2 * D[m] for m in range(j)))
        Dinv[j] = b.s(1 / D[j])
        for i in range(j + 1, n):
            L[i][j] = b.s((A[i][j] - sum(L[i][m] * L[j][m] * D[m] for m in range(j))) * Dinv[j])
    return L, Dinv


def _ldl_solve(b, L, Dinv, y):
    """x with L D Lᵀ x = y."""
    n = len(y)
    z = []
    for i in range(n):
        z.append(b.s(y[i] - sum(L[i][m] * z[m] for m in range(i))))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = b.s(z[i] * Dinv[i] - sum(L[m][i] * x[m] for m in range(i + 1, n)))
    return x


def _residual(b, Rd, pd, R, pos, Linv):
    """(the error twist [Δp / L, ω] with ω from the skew part of Rd Rᵀ,
    |Δp|² in m², |Rd − R|²_F)."""
    S = _mm(b, Rd, [[R[j][i] for j in range(3)] for i in range(3)])  # Rd Rᵀ
    om = [b.s((S[2][1] - S[1][2]) / 2), b.s((S[0][2] - S[2][0]) / 2), b.s((S[1][0] - S[0][1]) / 2)]
    dp = [b.s(pd[i] - pos[i]) for i in range(3)]
    dR = [b.s(Rd[i][j] - R[i][j]) for i in range(3) for j in range(3)]
    return ([b.s(d * Linv) for d in dp] + om, b.s(sum(d * d for d in dp)), b.s(sum(d * d for d in dR)))


def _true_geometry(robot: Robot):
    """(axes, points, R_M, t_M, L) of ``robot`` as floats."""
    from ..algebra.quaternion import to_matrix
    r = robot.numeric()
    k = [tuple(j.axis) for j in r.joints]
    p = [tuple(j.point) for j in r.joints]
    MR = [[to_matrix(r.home_orientation)[i, j] for j in range(3)] for i in range(3)]
    return k, p, MR, list(r.home_position), robot.length_scale()


def target_frame(b, pose):
    """(R_d, p_d) of a pose (x, y, z, qw, qx, qy, qz), the quaternion normalised."""
    px, py, pz, qw, qx, qy, qz = pose
    n2 = b.s(qw * qw + qx * qx + qy * qy + qz * qz)
    s2 = b.s(2 / n2)
    Rd = [[b.s(1 - s2 * (qy * qy + qz * qz)), b.s(s2 * (qx * qy - qw * qz)), b.s(s2 * (qx * qz + qw * qy))],
          [b.s(s2 * (qx * qy + qw * qz)), b.s(1 - s2 * (qx * qx + qz * qz)), b.s(s2 * (qy * qz - qw * qx))],
          [b.s(s2 * (qx * qz - qw * qy)), b.s(s2 * (qy * qz + qw * qx)), b.s(1 - s2 * (qx * qx + qy * qy))]]
    return Rd, [px, py, pz]


def _within(dp2, dR2):
    """|Δp| <= EXACT_TOL m and |ΔR|_F <= √2 EXACT_TOL (the rotation angle to EXACT_TOL rad)."""
    tol2 = sp.Float(EXACT_TOL ** 2, 17)
    return sp.And(sp.LessThan(dp2, tol2), sp.LessThan(dR2, 2 * tol2))


def reproduces(b, robot: Robot, target, q):
    """1 when FK of ``robot``'s true geometry at ``q`` (6 angle expressions)
    reproduces ``target`` (:func:`target_frame` of the pose) to the polish's exactness test (:data:`EXACT_TOL`), else
    0: the residual check of a closed form whose exactness is not guaranteed by
    construction (the same FK and residual as :func:`polish_program`)."""
    k, p, MR, Mt, L = _true_geometry(robot)
    Rd, pd = target
    R, pos, _ = _fk(b, k, p, MR, Mt, q, jacobian=False)
    _, dp2, dR2 = _residual(b, Rd, pd, R, pos, sp.Float(1 / L, 17))
    return b.s(sp.Piecewise((1, _within(dp2, dR2)), (0, True)))


_PROGRAMS = {}


def polish_program(robot: Robot, fallback_sigma: float = None):
    """The per-solution polish of ``robot`` (the true arm) as a program:
    inputs ``pose`` (x, y, z, qw, qx, qy, qz) and ``q`` (6, a solution of the
    ideal arm); output ``out`` (7): the polished angles in (−π, π] and the
    flags (1 exact or 2 least squares, + 4 singular).  Straight-line:
    :data:`NEWTON_STEPS` damped Newton steps (FK of the true arm, its 6x6
    Jacobian with the translation rows scaled by 1/L, (JᵀJ + λI) Δq = Jᵀe by
    LDLᵀ), then FK once more.  The start is kept when the steps did not
    lower |Δp|²/L² + |ΔR|²_F/2 or moved a joint by more than π (a
    least-squares pose near a singularity).  Exact when |Δp| <= EXACT_TOL m
    and |ΔR|_F <= √2 EXACT_TOL (the rotation angle to EXACT_TOL rad);
    singular when σ_min(J) of the last step, by two steps of inverse
    iteration on its LDLᵀ, is at most SINGULAR_TOL; + NEAR_SINGULAR (8) when
    σ_min(J) by four steps of it (|x3| / |x4|: at most 2.2 times σ_min² + λ on
    the 2 × 10⁴ polished solutions with σ_min < 0.02 of BENCHMARKS.md's two
    calibrated arms; two steps: up to 11 times) is at most ``fallback_sigma``
    (the fallback's test; none without it)."""
    from ..program import Builder, Names, Output, Program, cse
    k, p, MR, Mt, L = _true_geometry(robot)
    key = (robot.name, tuple(k), tuple(p), tuple(map(tuple, MR)), tuple(Mt), NEWTON_STEPS, fallback_sigma)
    if key in _PROGRAMS:
        return _PROGRAMS[key]
    Linv = sp.Float(1 / L, 17)
    pose = [sp.Symbol(n, real=True) for n in ("px", "py", "pz", "qw", "qx", "qy", "qz")]
    q0 = [sp.Symbol(f"pq{j}", real=True) for j in range(6)]
    b = Builder(prefix="nw", rewrite=lambda e: e)  # (CSE below; expanding costs time and ops)
    Rd, pd = target_frame(b, pose)
    q = list(q0)
    L2inv = Linv * Linv
    start = None
    for _ in range(NEWTON_STEPS):
        R, pos, cols = _fk(b, k, p, MR, Mt, q)
        e, dp2, dR2 = _residual(b, Rd, pd, R, pos, Linv)
        if start is None:
            start = (dp2, dR2)
        Jc = []  # columns: [ω × (pos − r)] / L, ω
        for w, rr in cols:
            d = [b.s(pos[m] - rr[m]) for m in range(3)]
            lin = [b.s((w[1] * d[2] - w[2] * d[1]) * Linv), b.s((w[2] * d[0] - w[0] * d[2]) * Linv),
                   b.s((w[0] * d[1] - w[1] * d[0]) * Linv)]
            Jc.append(lin + list(w))
        A = [[b.s(sum(Jc[a][m] * Jc[c][m] for m in range(6)) + (DAMPING if a == c else 0))
              for c in range(6)] for a in range(6)]
        y = [b.s(sum(Jc[a][m] * e[m] for m in range(6))) for a in range(6)]
        Lf, Dinv = _ldl(b, A)
        dq = _ldl_solve(b, Lf, Dinv, y)
        q = [b.s(q[j] + dq[j]) for j in range(6)]
    # the smallest eigenvalue of the last A = JᵀJ + λI by two steps of inverse
    # iteration from (1, …, 1): |x1| / |x2| >= σ_min(J)² + λ
    x1 = _ldl_solve(b, Lf, Dinv, [sp.Integer(1)] * 6)
    x2 = _ldl_solve(b, Lf, Dinv, x1)
    n1, n2 = b.s(sum(x * x for x in x1)), b.s(sum(x * x for x in x2))
    if fallback_sigma is not None:
        x3 = _ldl_solve(b, Lf, Dinv, x2)
        x4 = _ldl_solve(b, Lf, Dinv, x3)
        n3, n4 = b.s(sum(x * x for x in x3)), b.s(sum(x * x for x in x4))
    R, pos, _ = _fk(b, k, p, MR, Mt, q)
    _, dp2, dR2 = _residual(b, Rd, pd, R, pos, Linv)
    moved = Max(*[sp.Abs(b.s(q[j] - q0[j])) for j in range(6)])
    better = b.s(sp.Piecewise((1, sp.And(sp.LessThan(dp2 * L2inv + dR2 / 2, start[0] * L2inv + start[1] / 2),
                                         sp.LessThan(moved, sp.pi))), (0, True)))
    keep = sp.Eq(better, 1)
    q = [b.s(sp.Piecewise((qj, keep), (q0j, True))) for qj, q0j in zip(q, q0)]
    dp2 = b.s(sp.Piecewise((dp2, keep), (start[0], True)))
    dR2 = b.s(sp.Piecewise((dR2, keep), (start[1], True)))
    exact = sp.Piecewise((1, _within(dp2, dR2)), (2, True))
    lam = sp.Float((SINGULAR_TOL ** 2 + DAMPING) ** 2, 17)
    singular = sp.Piecewise((4, sp.LessThan(n1, lam * n2)), (0, True))  # |x1|/|x2| <= σ² + λ
    if fallback_sigma is not None:
        lam_fb = sp.Float((fallback_sigma ** 2 + DAMPING) ** 2, 17)
        singular = singular + sp.Piecewise((NEAR_SINGULAR, sp.LessThan(n3, lam_fb * n4)), (0, True))
    two_pi = 2 * sp.pi  # |q − q0| <= π with q0 in [−π, π]: one step of 2π wraps into (−π, π]
    q = [sp.Piecewise((qj - two_pi, qj > sp.pi), (qj + two_pi, qj <= -sp.pi), (qj, True)) for qj in q]
    prog = Program(name="polish", inputs=[("pose", pose), ("q", q0)], statements=b.stmts,
                   outputs=[Output("out", q + [exact + singular])],
                   doc=f"one IK solution of the ideal arm polished by {NEWTON_STEPS} Newton steps on the "
                       "true geometry: out = (q, flags)")
    steps = [("Newton polish on the true geometry (per solution)", b.stmts)]
    prog = cse(prog, Names("t"))
    prog.steps = steps
    _PROGRAMS[key] = prog
    return prog


def polish(prog, robot: Robot, form: str, n_joints: int = 6, fallback_sigma: float = None):
    """``prog`` (the IK program of the ideal arm) with the per-solution polish
    of ``robot``'s true geometry attached (``Program.per_solution``): the
    printers emit it as one function that the IK calls once per valid
    solution; its flags replace the closed form's."""
    from dataclasses import replace as dc_replace
    from ..program import Output, prune
    per = polish_program(robot, fallback_sigma)
    # the closed form's flags are replaced by the polish's: not computed
    outputs = [Output(o.name, [sp.Integer(0)] * len(o.exprs)) if o.name == "fl" else o for o in prog.outputs]
    out = dc_replace(prune(dc_replace(prog, outputs=outputs)), per_solution=per,
                     doc=prog.doc + f"; each solution then polished by {NEWTON_STEPS} Newton steps on the "
                     "true geometry (near-ideal arm)")
    out.steps = list(getattr(prog, "steps", [])) + list(per.steps)
    return out


def _fk_numeric(K, P, M, q):
    R, t = np.eye(3), np.zeros(3)
    cols = []
    from .subproblems import rot
    for k, p, th in zip(K, P, q):
        cols.append((R @ k, R @ p + t))
        E = rot(k, float(th))
        R = R @ E
        t = cols[-1][1] - R @ p
    return R @ M[:3, :3], R @ M[:3, 3] + t, cols


def _residual_numeric(Rd, pd, R, pos, L):
    S = Rd @ R.T
    om = 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])
    dp = pd - pos
    return np.r_[dp / L, om], float(dp @ dp), float(np.sum((Rd - R) ** 2))


def polish_numeric(robot: Robot, q, T):
    """The NumPy twin of :func:`polish_program` (same steps, damping, selection
    and tests) for one solution ``q`` of the ideal arm and the 4x4 target
    ``T``: (q in (−π, π], exact, singular)."""
    K, P, M = robot.numeric_values()
    L = robot.length_scale()
    Rd, pd = np.asarray(T[:3, :3], float), np.asarray(T[:3, 3], float)
    q0 = np.asarray(q, dtype=float)
    q = q0.copy()
    start = None
    for _ in range(NEWTON_STEPS):
        R, pos, cols = _fk_numeric(K, P, M, q)
        e, dp2, dR2 = _residual_numeric(Rd, pd, R, pos, L)
        if start is None:
            start = (dp2, dR2)
        J = np.array([np.r_[np.cross(w, pos - r) / L, w] for w, r in cols]).T
        A = J.T @ J + DAMPING * np.eye(6)
        D = np.empty(6)
        Lm = np.eye(6)
        for j in range(6):  # LDLᵀ without pivoting, as generated
            D[j] = A[j, j] - np.sum(Lm[j, :j] ** 2 * D[:j])
            for i in range(j + 1, 6):
                Lm[i, j] = (A[i, j] - np.sum(Lm[i, :j] * Lm[j, :j] * D[:j])) / D[j]
        solve = lambda y: np.linalg.solve(Lm.T, np.linalg.solve(Lm, y) / D)  # noqa: E731
        q = q + solve(J.T @ e)
    x1 = solve(np.ones(6))
    x2 = solve(x1)
    R, pos, _ = _fk_numeric(K, P, M, q)
    _, dp2, dR2 = _residual_numeric(Rd, pd, R, pos, L)
    if not (dp2 / L ** 2 + dR2 / 2 <= start[0] / L ** 2 + start[1] / 2
            and np.max(np.abs(q - q0)) <= math.pi):
        q, (dp2, dR2) = q0, start
    q = np.where(q > math.pi, q - 2 * math.pi, np.where(q <= -math.pi, q + 2 * math.pi, q))
    exact = dp2 <= EXACT_TOL ** 2 and dR2 <= 2 * EXACT_TOL ** 2
    return q, bool(exact), bool(x1 @ x1 <= (SINGULAR_TOL ** 2 + DAMPING) ** 2 * (x2 @ x2))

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
- intersecting axes (a spherical wrist, axes 1, 2, axes 5, 6): each line is
  moved parallel to itself through the point nearest to all of them;

the tool frame M unchanged.  The IK of the ideal arm is derived as usual
(closed form, every branch), then every solution is polished by
:data:`NEWTON_STEPS` damped Newton steps on the *true* geometry (FK of the
true arm and its 6x6 geometric Jacobian, written out straight-line into the
same program) and flagged exact only when FK of the true arm reproduces the
pose to POSE_TOL (rotation entries; translation / L), checked in the
generated code.  ``--explain`` reports the idealisation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp

from ..robot import Robot, RobotError, exact_number
from .structure import closest_point

#: Default looser tolerances: directions within this angle (rad) are parallel ...
ANGLE_TOL = 1e-3
#: ... and lines within this distance (× the arm's length scale) intersect.
DISTANCE_TOL_REL = 1e-3
#: Newton steps on the true geometry per solution (fixed: straight-line code).
NEWTON_STEPS = 4
#: Damping of the Newton steps (dimensionless: J is scaled by 1/L in its
#: translation rows): (JᵀJ + λ I) Δq = Jᵀ e never divides by zero.
DAMPING = 1e-14


@dataclass(frozen=True)
class Idealisation:
    family: str
    robot: Robot        # the ideal arm
    changes: tuple      # (text, size) per change
    angle_tol: float
    distance_tol: float  # m

    def explain(self) -> str:
        lines = [f"near-ideal arm: no family within the exact tolerances; family {self.family} within "
                 f"angle {self.angle_tol:g} rad and distance {self.distance_tol:.3g} m: solved in closed "
                 f"form for the ideal arm below, each solution polished by {NEWTON_STEPS} Newton steps on "
                 "the true geometry (FK and 6x6 Jacobian, generated straight-line), flagged exact only when "
                 "FK of the true arm reproduces the pose (checked in the generated code)"]
        lines += [f"  idealised: {text}" for text, _ in self.changes]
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
                            f"{ang:.3g} rad about its point)", ang))
    return out


def _meet(idx, axes, points, changes, dtol):
    """Lines ``idx`` (0-based) moved through their nearest common point."""
    c, res = closest_point([np.array(axes[i]) for i in idx], [np.array(points[i]) for i in idx])
    if c is None or res > dtol:
        return None
    out = {}
    for i in idx:
        k, p = np.array(axes[i]), np.array(points[i])
        d = float(np.linalg.norm((np.eye(3) - np.outer(k, k)) @ (c - p)))
        if d > 0:
            out[i] = tuple(c)
            changes.append((f"axis {i + 1} moved by {d:.3g} m to pass through "
                            f"({', '.join(f'{x:.6g}' for x in c)})", d))
    return out


def _candidates(robot, atol, dtol):
    """(family, ideal robot, changes) for each pattern that holds within the tolerances."""
    from .families.base import FAMILY_INTERSECTING, FAMILY_PARALLEL, FAMILY_THREE_PARALLEL
    axes, points, _ = robot.numeric_values()
    for family in (FAMILY_INTERSECTING, FAMILY_PARALLEL, FAMILY_THREE_PARALLEL):
        changes = []
        new_axes, new_points = {}, {}
        if family == FAMILY_THREE_PARALLEL:
            a = _parallel(robot, 1, (2, 3), axes, changes, atol)
            m = _meet((4, 5), axes, points, changes, dtol)
        else:
            m = _meet((3, 4, 5), axes, points, changes, dtol)
            if family == FAMILY_INTERSECTING:
                a = {}
                m2 = _meet((0, 1), axes, points, changes, dtol)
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
        return Idealisation(family, with_dh(ideal), changes, atol, dtol), pl
    return None


# ---------------------------------------------------------------------------
# the polish, generated into the IK program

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


def _fk(b, k, p, MR, Mt, q):
    """FK of the true arm at q (expressions): R, t, and per joint the current
    direction and point (for the Jacobian)."""
    R = [[sp.Integer(int(i == j)) for j in range(3)] for i in range(3)]
    t = [sp.Integer(0)] * 3
    cols = []
    for kj, pj, qj in zip(k, p, q):
        w = _mv(b, R, kj)
        r = [b.s(x + y) for x, y in zip(_mv(b, R, pj), t)]
        cols.append((w, r))
        E = _rot(b, kj, b.s(sp.cos(qj)), b.s(sp.sin(qj)))
        # exp(ξ q) = (E, (I − E) p): t ← R (I − E) p + t = r − (R E) p
        R = _mm(b, R, E)
        REp = _mv(b, R, pj)
        t = [b.s(r[i] - REp[i]) for i in range(3)]
    pos = [b.s(x + y) for x, y in zip(_mv(b, R, Mt), t)]
    Rt = _mm(b, R, MR)
    return Rt, pos, cols


def _solve_spd(b, A, y):
    """x with A x = y, A symmetric positive definite (6x6), by LDLᵀ, no pivoting."""
    n = len(y)
    L = [[None] * n for _ in range(n)]
    D, Dinv = [None] * n, [None] * n
    for j in range(n):
        D[j] = b.s(A[j][j] - sum(L[j][m] ** 2 * D[m] for m in range(j)))
        Dinv[j] = b.s(1 / D[j])
        for i in range(j + 1, n):
            L[i][j] = b.s((A[i][j] - sum(L[i][m] * L[j][m] * D[m] for m in range(j))) * Dinv[j])
    z = []
    for i in range(n):
        z.append(b.s(y[i] - sum(L[i][m] * z[m] for m in range(i))))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = b.s(z[i] * Dinv[i] - sum(L[m][i] * x[m] for m in range(i + 1, n)))
    return x


def _residual(b, Rd, pd, R, pos, Linv):
    """(error twist scaled: [Δp / L, ω], and the largest |ΔR entry| / |Δp|/L)."""
    S = _mm(b, Rd, [[R[j][i] for j in range(3)] for i in range(3)])  # Rd Rᵀ
    om = [b.s((S[2][1] - S[1][2]) / 2), b.s((S[0][2] - S[2][0]) / 2), b.s((S[1][0] - S[0][1]) / 2)]
    dp = [b.s(pd[i] - pos[i]) for i in range(3)]
    err = sp.Max(*[sp.Abs(Rd[i][j] - R[i][j]) for i in range(3) for j in range(3)],
                 *[sp.Abs(d) * Linv for d in dp])
    return [b.s(d * Linv) for d in dp] + om, b.s(err)


def polish(prog, robot: Robot, form: str, n_joints: int = 6):
    """``prog`` (the IK program of the ideal arm) with every solution polished
    on ``robot``'s true geometry and its exact bit set by FK of the true arm."""
    from ..program import Builder, Output, Program, prune
    from .families.base import POSE_TOL
    r = robot.numeric()
    k = [tuple(j.axis) for j in r.joints]
    p = [tuple(j.point) for j in r.joints]
    from ..algebra.quaternion import to_matrix
    MR = [[to_matrix(r.home_orientation)[i, j] for j in range(3)] for i in range(3)]
    Mt = list(r.home_position)
    L = robot.length_scale()
    Linv = sp.Float(1 / L, 17)
    outs = {o.name: o.exprs for o in prog.outputs}
    qs, fl = outs["qs"], outs["fl"]
    b = Builder(prefix="nw")
    pose = prog.inputs[0][1]
    px, py, pz, qw, qx, qy, qz = pose
    n2 = b.s(qw * qw + qx * qx + qy * qy + qz * qz)
    s2 = b.s(2 / n2)
    Rd = [[b.s(1 - s2 * (qy * qy + qz * qz)), b.s(s2 * (qx * qy - qw * qz)), b.s(s2 * (qx * qz + qw * qy))],
          [b.s(s2 * (qx * qy + qw * qz)), b.s(1 - s2 * (qx * qx + qz * qz)), b.s(s2 * (qy * qz - qw * qx))],
          [b.s(s2 * (qx * qz - qw * qy)), b.s(s2 * (qy * qz + qw * qx)), b.s(1 - s2 * (qx * qx + qy * qy))]]
    pd = [px, py, pz]
    new_q, new_fl = [], []
    tol = sp.Float(POSE_TOL, 17)
    two_pi = 2 * sp.pi
    for i in range(len(fl)):
        q = [b.s(e) for e in qs[i * n_joints:(i + 1) * n_joints]]
        for _ in range(NEWTON_STEPS):
            R, pos, cols = _fk(b, k, p, MR, Mt, q)
            e, _err = _residual(b, Rd, pd, R, pos, Linv)
            Jc = []  # columns: [ω × (pos − r)] / L, ω
            for w, rr in cols:
                d = [b.s(pos[m] - rr[m]) for m in range(3)]
                lin = [b.s((w[1] * d[2] - w[2] * d[1]) * Linv), b.s((w[2] * d[0] - w[0] * d[2]) * Linv),
                       b.s((w[0] * d[1] - w[1] * d[0]) * Linv)]
                Jc.append(lin + list(w))
            A = [[b.s(sum(Jc[a][m] * Jc[c][m] for m in range(6)) + (DAMPING if a == c else 0))
                  for c in range(6)] for a in range(6)]
            y = [b.s(sum(Jc[a][m] * e[m] for m in range(6))) for a in range(6)]
            dq = _solve_spd(b, A, y)
            q = [b.s(q[j] + dq[j]) for j in range(6)]
        R, pos, _ = _fk(b, k, p, MR, Mt, q)
        _, err = _residual(b, Rd, pd, R, pos, Linv)
        # wrap into (−π, π]
        q = [b.s(sp.Piecewise((qj - two_pi, qj > sp.pi), (qj + two_pi, qj <= -sp.pi), (qj, True)))
             for qj in q]
        new_q += q
        sing = b.s(sp.Piecewise((sp.Integer(4), fl[i] >= 4), (sp.Integer(0), True)))
        new_fl.append(sp.Piecewise((1 + sing, err <= tol), (2 + sing, True)))
    outputs = [Output("qs", new_q), Output("fl", new_fl)] + [o for o in prog.outputs
                                                             if o.name not in ("qs", "fl")]
    out = Program(name=prog.name, inputs=prog.inputs, statements=list(prog.statements) + b.stmts,
                  outputs=outputs, doc=prog.doc + f"; polished by {NEWTON_STEPS} Newton steps on the "
                  "true geometry (near-ideal arm)")
    out = prune(out)  # the last FK's error twist is not used, only its residual
    if hasattr(prog, "steps"):
        out.steps = list(prog.steps) + [("Newton polish on the true geometry", b.stmts)]
    return out

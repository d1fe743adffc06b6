"""Closed-form IK of 6R spherical-wrist arms, derived into a program.

The plan (``plan.py``) names the family and the subproblems; this module writes
them out symbolically, specialised to the robot's axes, as one straight-line
program that computes every branch (up to 8) at once, each angle carried as its
(cos, sin) pair until the final atan2.  Degenerate cases are guarded by
selections (``cond ? a : b``), never by a division that can fail:

- SP3/SP4 (θ3, and θ1 of the parallel family): ``A cos θ + B sin θ = E`` with
  E clamped to [-ρ, ρ]; beyond CLAMP_TOL the branch is least-squares; at a
  double root (``ρ² − E² <= CLAMP_TOL ρ²``) the "−" branch is dropped (it is
  the same solution);
- SP2 (θ1, θ2 of the intersecting family; θ4, θ5): ``γ² < 0`` is clamped
  (least-squares beyond CLAMP_TOL), ``γ² <= CLAMP_TOL`` drops the "−" branch;
- SP1: when the point is on the axis (wrist centre on axis 1: shoulder
  singularity; θ5 = 0 for θ4: wrist singularity) the angle is free: the
  representative θ = 0 is returned, flagged singular (for the wrist, θ4 = 0
  and θ6 takes the sum θ4 + θ6).

With axes 4 ∥ 6 at q = 0 and 5 ⟂ 4, the second wrist solution is the flip
(θ4 + π, −θ5, θ6 + π) and costs no trig call.

Flags per solution: bit 0 exact, bit 1 least-squares, bit 2 singular.
"""
from __future__ import annotations

import sympy as sp

from ..fk import _meet
from ..program import Builder, Names, Output, Program, cse
from ..robot import Robot, RobotError
from .plan import FAMILY_FIRST_THREE_PARALLEL, FAMILY_INTERSECTING, FAMILY_THREE_PARALLEL, PARALLEL_56_FAMILIES, \
    plan as make_plan

#: Discriminants below -CLAMP_TOL (relative) are least-squares (clamped beyond round-off).
CLAMP_TOL = 1e-10
#: Discriminants below +NEAR_TOL (relative; the two roots within ~1e-6 rad) flag
#: the solution singular (stretched or folded elbow, wrist at the shoulder offset).
NEAR_TOL = 1e-12
#: Discriminants below +DUP_TOL (the roots within ~1e-9 rad) drop the "−" root: one solution.
DUP_TOL = 1e-18
#: SP1 (and the SP4 of θ1 in the parallel family) with the point within
#: ~1e-9 L of the axis flags the solution singular: |x⊥|²|z⊥|² <= SING_TOL · L⁴.
#: The angle is still computed from the pair (its components carry absolute
#: errors ~1e-16 L, so it stays accurate); only when the pair vanishes to
#: FREE_TOL (|x⊥||z⊥| <= 1e-30 L²) is the free angle set to the representative 0.
SING_TOL = 1e-36
FREE_TOL = 1e-60
#: The wrist (axes 4 ∥ 6 at q = 0, 5 ⟂ 4) is singular when sin θ5 <= WRIST_SING_TOL;
#: below WRIST_FREE_TOL θ4 is set to 0 and θ6 takes the sum.
WRIST_SING_TOL = 1e-9
WRIST_FREE_TOL = 1e-13
#: Three-parallel family: the θ6 pair |x⊥|²|z⊥|² below this (θ5 within ~1e-11 of
#: axis 6 ∥ 2, 3, 4) sets φ from the position and θ6 takes the rest.
WRIST3_FREE_TOL = 1e-44
#: First-three-parallel family: with θ6 free, a θ4 branch whose θ6 equation is
#: off by more than this (dimensionless: a difference of unit-vector components)
#: is least squares.
FREE3_RESIDUAL_TOL = 1e-10
#: C and NumPy reject poses whose quaternion norm² is off 1 by more than this.
QUAT_NORM2_TOL = 2e-6
#: Positions with |x| + |y| + |z| >= POSITION_LIMIT · L (L = robot.length_scale(),
#: from the robot file's values) are rejected like NaN/inf: far beyond any reach
#: (every pose there is least-squares), and it keeps every intermediate of the
#: program finite (the SP1 tests form fourth powers of coordinates, which
#: overflow from about 1e77 m).
POSITION_LIMIT = 1e6
#: POSITION_LIMIT as written in comments and messages
POSITION_LIMIT_TEXT = "1e6"


def position_limit(robot: Robot) -> float:
    """The rejected-position bound of the generated IK: POSITION_LIMIT · L, in metres."""
    return POSITION_LIMIT * robot.length_scale()

MAX_SOLUTIONS = 8
IK_FORMS = ("dh", "poe", "quaternion", "dualquat")
#: <name>_ik and ik(form=None) use the formulation with the fewest operations:
#: the quaternion forms pay a square root and a division per joint angle to get
#: its half angle from the (cos, sin) pair the subproblems produce.
DEFAULT_IK_FORM = "poe"


def available_ik_forms(robot: Robot, symbolic: bool = False):
    """The IK formulations that apply: ``dh`` needs a D-H table whose wrist is in
    the Euler form (given, or derived from the axes; a derived one is numeric,
    so not with ``symbolic``)."""
    def dh_ok():
        pl = make_plan(robot)
        arm = robot if pl.idealisation is None else pl.idealisation.robot
        if pl.reversed:  # the reversed chain's D-H table, derived from its axes
            from .reverse import with_reversed_dh
            arm, pl = with_reversed_dh(arm), pl.inner
        if arm.dh is None or (symbolic and arm.dh.derived) or pl.family == FAMILY_FIRST_THREE_PARALLEL:
            return False  # (no D-H form of the first-three-parallel family yet)
        try:
            DHWrist(arm, three_parallel=pl.family == FAMILY_THREE_PARALLEL)
        except RobotError:
            return False
        return True
    return tuple(f for f in IK_FORMS if f != "dh" or dh_ok())


def explain_generated() -> str:
    """The tolerances and choices of the generated IK code (for --explain)."""
    return ("generated IK code: every branch computed at once, angles carried as (cos, sin) pairs; "
            f"discriminants below -{CLAMP_TOL:g} (relative) are least-squares, below {NEAR_TOL:g} flag "
            f"the solution singular, below {DUP_TOL:g} drop the repeated root; SP1 is singular (θ = 0 "
            f"returned) when |x⊥||z⊥| <= {FREE_TOL ** 0.5:g} L², flagged singular below "
            f"{SING_TOL ** 0.5:g} L²; the wrist is singular when sin θ5 <= {WRIST_SING_TOL:g} "
            f"(θ4 = 0 below {WRIST_FREE_TOL:g}); poses with |q|² off 1 by more than "
            f"{QUAT_NORM2_TOL:g}, non-finite, or with |x| + |y| + |z| >= {POSITION_LIMIT_TEXT} L are "
            "rejected; wrist singularity: θ4 = 0 and θ6 takes "
            "the sum; with axes 4 ∥ 6 and 5 ⟂ 4 the second wrist solution is the flip "
            "(θ4 + π, −θ5, θ6 + π); three-parallel family: θ5's discriminant from |k2 × R_w k6|² "
            "(no cancellation) where k5 ⟂ k2 and k5 ⟂ k6, the angle sum φ = θ2 + θ3 + θ4 from two SP1 "
            "pairs summed (never vanishing), and where the θ6 pair |x⊥|²|z⊥|² is below "
            f"{WRIST3_FREE_TOL:g} (axis 6 ∥ 2, 3, 4) φ is chosen so that the point of axis 4 lies at the "
            "distance from axis 2 nearest the middle of its reachable annulus, θ6 taking the rest; "
            "dh: (φ, θ5, θ6) read off the D-H rotation Rz(φ) Rx(α4) Rz(θ5) Rx(α5) Rz(θ6) like a "
            "spherical wrist; first-three-parallel family: θ6 free where ρ² of its SP4 "
            "(|R_gᵀ k1 × k6|² |k6 × k5|²) <= "
            f"{WRIST3_FREE_TOL ** 0.5:g} (φ from the position as in the UR family; the branch is "
            f"least squares if its θ6 equation is off by more than {FREE3_RESIDUAL_TOL:g}); "
            "reversed_<family>: the family's code for the reversed chain on T⁻¹ = (−Rᵀ p, q*), the "
            "angles read backwards")


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def scale(k, a):
    return tuple(k * x for x in a)


def ind(cond):
    """1.0 where cond holds, else 0.0."""
    return sp.Piecewise((sp.Integer(1), cond), (sp.Integer(0), True))


class MatrixAlgebra:
    """``poe`` (seed 4.4.2): rotations as 3x3 matrices. The target's rotation
    R is built from the pose quaternion once; R(k, θ) v is the Rodrigues
    formula written out from (cos θ, sin θ)."""

    def __init__(self, b: Builder, pose):
        self.b = b
        px, py, pz, qw, qx, qy, qz = pose
        self.p = (px, py, pz)
        self.R, self.n2 = _quat_to_matrix(b, qw, qx, qy, qz)

    def target_rotate(self, v):
        """R_target v for a constant v."""
        return self.b.vec(_matvec(self.R, v))

    def wrist_centre(self, v, lines):
        return self.b.vec(add(self.p, self.target_rotate(v)))

    def rotate(self, k, c, s, v):
        """R(k, θ) v = (k·v) k + c (v − (k·v) k) + s (k × v)."""
        kv = dot(k, v)
        par = scale(kv, k)
        return self.b.vec(add(add(par, scale(c, sub(v, par))), scale(s, cross(k, v))))

    def rotate_point(self, k, point, c, s, v):
        """exp(ξθ) v for the joint through ``point``: point + R (v − point)."""
        return self.b.vec(add(point, self.rotate(k, c, s, sub(v, point))))

    def undo(self, joints, v):
        """(R1 R2 … Rm)ᵀ v for joints [(k, c, s)], applied one by one."""
        for k, c, s in joints:
            v = self.rotate(k, c, -s, v)
        return v


def _half(b, c, s):
    """(cos θ/2, sin θ/2) of a unit (cos θ, sin θ), one of its two signs:
    h = sqrt((1 + |c|)/2) >= 1/√2 is the larger of the two, the other is
    s / (2 h)."""
    big = sp.GreaterThan(c, 0)
    h = b.s(sp.sqrt((1 + sp.Abs(c)) / 2))
    other = b.s(s / (2 * h))
    return (b.s(sp.Piecewise((h, big), (other, True))), b.s(sp.Piecewise((other, big), (h, True))))


class QuaternionAlgebra(MatrixAlgebra):
    """``quaternion`` (seed 5.7.2): rotations as unit quaternions
    (cos θ/2, sin θ/2 k), points rotated by the sandwich q ⊗ p ⊗ q*; the
    target rotation is the pose quaternion itself (no matrix is formed)."""

    def __init__(self, b: Builder, pose):
        from ..algebra import quaternion as qa
        self.b, self.qa = b, qa
        px, py, pz, qw, qx, qy, qz = pose
        self.p = (px, py, pz)
        self.n2 = b.s(qw * qw + qx * qx + qy * qy + qz * qz)
        self.inv_n2 = b.s(1 / sp.Max(self.n2, sp.Rational(1, 2)))
        self.q = (qw, qx, qy, qz)

    def target_rotate(self, v):
        """q ⊗ v ⊗ q* / |q|² (the pose quaternion may be off unit by 1e-6)."""
        return self.b.vec(tuple(self.inv_n2 * x for x in self.qa.qrotate(self.q, v)))

    def quat(self, k, c, s):
        ch, sh = _half(self.b, c, s)
        return (ch, sh * k[0], sh * k[1], sh * k[2])

    def rotate(self, k, c, s, v):
        return self.b.vec(self.qa.qrotate(self.quat(k, c, s), v))

    def undo(self, joints, v):
        """(q1 ⊗ … ⊗ qm)* ⊗ v ⊗ (q1 ⊗ … ⊗ qm): the composed quaternion once."""
        qa = self.qa
        q = None
        for k, c, s in joints:
            qi = self.quat(k, c, s)
            q = qi if q is None else self.b.vec(qa.qmul(q, qi))
        return self.b.vec(qa.qrotate(qa.qconj(q), v))


class DualQuaternionAlgebra(QuaternionAlgebra):
    """``dualquat`` (seed 5.8.2): rigid motions as unit dual quaternions.  The
    wrist centre of the target is the intersection of the wrist axes 4 and 5
    moved as Plücker lines by σ_T σ_M⁻¹ (seed appendix C.3); a point moved by a
    joint is σ ⊗ (1 + ε p) ⊗ σ̄ with σ the joint's screw (moment p_i × k_i)."""

    def wrist_centre(self, v, lines):
        from ..algebra import dualquat as dq
        b = self.b
        z = sp.Integer(0)
        # σ = σ_T σ_M⁻¹ as (rotation q, translation): σ_T = (q, ½ p q); lines are
        # given in the frame of the tool (already multiplied by M⁻¹)
        sigma = dq.dq_from_rt(self.q, self.p)
        moved = []
        for d, m in lines:
            lr, ld = dq.dq_mul(dq.dq_mul(sigma, ((z, *d), (z, *m))), dq.dq_conj(sigma))
            # σ l σ* scales by |q|² (direction) and |q|² (moment): divide once
            moved.append((b.vec(tuple(self.inv_n2 * x for x in lr[1:])),
                          b.vec(tuple(self.inv_n2 * x for x in ld[1:]))))
        (d1, m1), (d2, m2) = moved
        # intersection: the foot of line 1 (d1 × m1) plus t d1 with t from line 2
        foot = b.vec(cross(d1, m1))
        n = b.vec(cross(d1, d2))
        nn = b.s(dot(n, n))
        t = b.s(dot(n, sub(m2, cross(foot, d2))) / nn)
        return b.vec(add(foot, scale(t, d1)))

    def rotate_point(self, k, point, c, s, v):
        from ..algebra import dualquat as dq
        ch, sh = _half(self.b, c, s)
        m = cross(point, k)
        sigma = dq.dq_screw(k, m, ch, sh)
        t = dq.dq_translation(sigma)
        return self.b.vec(add(self.qa.qrotate(sigma[0], v), t))


class DHWrist:
    """``dh``: the classic D-H solution of a spherical wrist (Siciliano &
    Sciavicco): R36 = (R_base R01 R12 R23)ᵀ R R_toolᵀ from the link matrices,
    then Euler angles read off its entries.  Needs a standard D-H table with
    |α4| = |α5| = π/2 and a4 = a5 = d5 = 0 (a spherical wrist in D-H form)."""

    def __init__(self, robot: Robot, three_parallel: bool = False):
        from ..algebra.se3 import dh_matrix, numeric_cos_sin
        src = robot.origin or robot.name
        tab = robot.numeric().dh
        if tab is None:
            raise RobotError(src, "dh", "the dh IK formulation needs a robot given by a D-H table")
        if tab.convention != "standard":
            raise RobotError(src, "dh.convention", "the dh IK formulation is written for the standard convention")
        rows = tab.rows
        for i in (3, 4):
            if sp.Abs(sp.sin(rows[i].alpha)) != 1 or rows[i].a != 0:
                raise RobotError(src, f"dh joint {i + 1}", "the dh IK formulation needs a spherical wrist "
                                 "(|alpha4| = |alpha5| = pi/2, a4 = a5 = 0)")
        if three_parallel:  # joints 2, 3, 4 parallel in D-H form: the rotation is Rz(θ2 + θ3 + θ4)
            for i in (1, 2):
                if rows[i].alpha != 0:
                    raise RobotError(src, f"dh joint {i + 1}", "the dh IK formulation of the three-parallel "
                                     "family needs alpha2 = alpha3 = 0")
        elif rows[4].d != 0:
            raise RobotError(src, "dh joint 5", "the dh IK formulation needs d5 = 0")
        self.rows = rows
        self.dh_matrix, self.numeric_cos_sin = dh_matrix, numeric_cos_sin
        self.base = sp.eye(3) if tab.base is None else sp.Matrix(tab.base)[:3, :3]
        self.tool = sp.eye(3) if tab.tool is None else sp.Matrix(tab.tool)[:3, :3]
        # W' = Rz(θ4) Rx(α4) Rz(θ5) Rx(α5) Rz(θ6): the entry pattern and its signs
        c = sp.symbols("c4 s4 c5 s5 c6 s6", real=True)
        W = sp.eye(3)
        for i, (ci, si) in zip((3, 4, 5), ((c[0], c[1]), (c[2], c[3]), (c[4], c[5]))):
            A = dh_matrix("standard", 0, 0, 0, rows[i].alpha if i < 5 else 0, ci, si)[:3, :3]
            W = W * A
        W = W.applyfunc(sp.expand)
        want = {(0, 2): c[0] * c[3], (1, 2): c[1] * c[3], (2, 0): c[3] * c[4], (2, 1): c[3] * c[5],
                (2, 2): c[2]}
        self.kappa = {}
        for (i, j), mono in want.items():
            ratio = sp.simplify(W[i, j] / mono)
            if ratio not in (1, -1):
                raise RobotError(src, "dh joints 4-6", "wrist entries do not have the Euler pattern")
            self.kappa[(i, j)] = int(ratio)
        self.W = W
        self.c = c
        self.alpha6 = rows[5].alpha

    def joint_cs(self, i, c, s):
        """(cos θ, sin θ) of the D-H angle θ = sign q + offset from those of q."""
        row = self.rows[i]
        co, so = self.numeric_cos_sin(row.offset)
        ss = row.sign * s
        return c * co - ss * so, ss * co + c * so

    def q_from_theta(self, i, theta):
        row = self.rows[i]
        return row.sign * (theta - row.offset)


def _dh_wrist(b, wr: DHWrist, R, arm_cs):
    """The two wrist solutions (θ4, θ5 >= 0, θ6) and its flip, from R36."""
    R03 = wr.base
    for i, (c, s) in enumerate(arm_cs):
        ct, st = wr.joint_cs(i, c, s)
        row = wr.rows[i]
        R03 = (R03 * wr.dh_matrix("standard", 0, row.d, row.a, row.alpha, ct, st)[:3, :3]).applyfunc(b.s)
    ca6, sa6 = wr.numeric_cos_sin(wr.alpha6)
    Rx6t = sp.Matrix([[1, 0, 0], [0, ca6, sa6], [0, -sa6, ca6]])
    tail = (sp.Matrix(3, 3, lambda i, j: R[i][j]) * wr.tool.T * Rx6t).applyfunc(b.s)
    W = (R03.T * tail).applyfunc(b.s)
    k = wr.kappa
    s5 = b.s(sp.sqrt(W[0, 2] ** 2 + W[1, 2] ** 2))
    c5 = b.s(k[(2, 2)] * W[2, 2])
    sing = b.s(ind(sp.LessThan(s5, WRIST_SING_TOL)))
    # (cos, sin) of θ4 (the pair normalised by s5) and θ5; θ4 = 0 where s5 vanishes
    free = sp.LessThan(s5, WRIST_FREE_TOL)
    inv = b.s(1 / sp.Max(s5, WRIST_FREE_TOL))
    c4 = b.s(sp.Piecewise((1, free), (k[(0, 2)] * W[0, 2] * inv, True)))
    s4 = b.s(sp.Piecewise((0, free), (k[(1, 2)] * W[1, 2] * inv, True)))
    n5 = b.s(1 / sp.sqrt(c5 * c5 + s5 * s5))
    c5n, s5n = b.s(c5 * n5), b.s(s5 * n5)
    t4, t5 = _angle(b, c4, s4), _angle(b, c5n, s5n)
    # θ6 from what θ4, θ5 leave: Rz(θ6) = (Rz(θ4) Rx(α4) Rz(θ5) Rx(α5))ᵀ W'; reading θ6
    # off W' on its own (the textbook way) loses it near s5 = 0, where only θ4 + θ6 is defined
    cc = wr.c
    Mid = wr.W.subs({cc[4]: 1, cc[5]: 0})  # Rz(θ4) Rx(α4) Rz(θ5) Rx(α5)
    Mid = Mid.subs({cc[0]: c4, cc[1]: s4, cc[2]: c5n, cc[3]: s5n})
    N = (Mid.T * W).applyfunc(b.s)
    t6 = _angle(b, N[0, 0], N[1, 0])
    q4 = b.s(wr.q_from_theta(3, t4))
    q5 = b.s(wr.q_from_theta(4, t5))
    q6 = b.s(wr.q_from_theta(5, t6))
    # the flip: (θ4 + π, −θ5, θ6 + π) in D-H angles
    f4 = b.s(wr.q_from_theta(3, _wrap_pi(b, t4)))
    f5 = b.s(wr.q_from_theta(4, -t5))
    f6 = b.s(wr.q_from_theta(5, _wrap_pi(b, t6)))
    return [((q4, q5, q6), [sing], 0), ((f4, f5, f6), [sing], 1)], sing, b.s(ind(free))


ALGEBRAS = {"dh": MatrixAlgebra, "poe": MatrixAlgebra, "quaternion": QuaternionAlgebra, "dualquat": DualQuaternionAlgebra}


def _sp4_const(b, A, B, E, rho2, tag, disc=None):
    """A cos θ + B sin θ = E with constant A, B (ρ² = A² + B² > 0): both roots
    as (c, s) pairs, least-squares and double-root indicators.  ``disc``, if
    given, is ρ² − E² computed by the caller without cancellation."""
    rho = sp.sqrt(rho2)
    Ec = b.s(sp.Max(sp.Min(E, rho), -rho))
    disc = b.s(rho2 - Ec * Ec) if disc is None else b.s(disc)
    root = b.s(sp.sqrt(sp.Max(disc, 0)))
    ls = b.s(ind(sp.StrictGreaterThan(sp.Abs(E), rho * (1 + CLAMP_TOL))))
    near = b.s(ind(sp.LessThan(disc, NEAR_TOL * rho2)))
    dup = b.s(ind(sp.LessThan(disc, DUP_TOL * rho2)))
    inv = 1 / rho2
    roots = []
    for sg in (1, -1):
        c = b.s((A * Ec - sg * B * root) * inv)
        s = b.s((B * Ec + sg * A * root) * inv)
        roots.append((c, s))
    return roots, ls, near, dup


def _sp4_var(b, A, B, E, tag, L2):
    """A cos θ + B sin θ = E with A, B varying: guarded against ρ² = 0
    (then θ is free: θ = 0, singular)."""
    rho2 = b.s(A * A + B * B)
    free_cond = sp.LessThan(rho2, FREE_TOL ** 0.5 * L2)
    free = b.s(ind(sp.LessThan(rho2, SING_TOL ** 0.5 * L2)))  # the singular flag
    rho2g = b.s(sp.Max(rho2, FREE_TOL ** 0.5 * L2))
    rho = b.s(sp.sqrt(rho2g))
    Ec = b.s(sp.Max(sp.Min(E, rho), -rho))
    disc = b.s(rho2g - Ec * Ec)
    root = b.s(sp.sqrt(sp.Max(disc, 0)))
    ls = b.s(ind(sp.And(sp.StrictGreaterThan(sp.Abs(E), rho * (1 + CLAMP_TOL)),
                        sp.StrictGreaterThan(rho2, FREE_TOL ** 0.5 * L2))))
    near = b.s(ind(sp.LessThan(disc, NEAR_TOL * rho2g)))
    dup = b.s(ind(sp.LessThan(disc, DUP_TOL * rho2g)))
    inv = b.s(1 / rho2g)
    roots = []
    for sg in (1, -1):
        c = b.s(sp.Piecewise((1, free_cond), ((A * Ec - sg * B * root) * inv, True)))
        s = b.s(sp.Piecewise((0, free_cond), ((B * Ec + sg * A * root) * inv, True)))
        roots.append((c, s))
    return roots, ls, near, dup, free


def _sp1(b, k, x, z, L4, normalise=True):
    """R(k, θ) x = z in the least-squares sense: (cos θ, sin θ) from
    c' = x⊥·z⊥, s' = k·(x × z), normalised by sqrt(c'² + s'²) (= |x⊥||z⊥|; the
    pair itself is normalised, not the norms' product, which loses digits near
    singular poses); θ = 0 (singular) when x⊥ or z⊥ vanishes.  Without
    ``normalise`` the raw pair is returned (enough for an angle)."""
    kx, kz = dot(k, x), dot(k, z)
    cp = b.s(dot(x, z) - kx * kz)
    spp = b.s(dot(k, cross(x, z)))
    return _pair(b, cp, spp, L4, normalise)


def _pair(b, cp, spp, L4, normalise=True):
    """(cos θ, sin θ) from the unnormalised pair (c', s') of an SP1 (see
    :func:`_sp1`): θ = 0 (singular) when the pair vanishes."""
    n2 = b.s(cp * cp + spp * spp)
    cond = sp.LessThan(n2, FREE_TOL * L4)
    sing = b.s(ind(sp.LessThan(n2, SING_TOL * L4)))
    if not normalise:
        return (b.s(sp.Piecewise((1, cond), (cp, True))), b.s(sp.Piecewise((0, cond), (spp, True))), sing)
    inv = b.s(1 / sp.sqrt(sp.Max(n2, FREE_TOL * L4)))  # finite either way: no branch
    c = b.s(sp.Piecewise((1, cond), (cp * inv, True)))
    s = b.s(sp.Piecewise((0, cond), (spp * inv, True)))
    return c, s, sing


def _sp2(b, k1, k2, x, y, xx, tol_scale, xx_is_yy=False):
    """R(k1, θ1) R(k2, θ2) x = y: z = R2 x = R1ᵀ y = α k1 + β k2 ± γ (k1 × k2)
    with k1·z = k1·y, k2·z = k2·x, |z|² = xx.  Returns the two z, LS and
    double-root indicators.  With ``xx_is_yy`` (|z|² = |y|²) and k1 ⟂ k2,
    γ² = |y − (k1·y) k1|² − β² is formed from the components of y across k1,
    without the cancellation of |y|² − (k1·y)² near axis 1."""
    kap = dot(k1, k2)
    n = cross(k1, k2)
    nn = sp.nsimplify(dot(n, n))
    a1, a2 = dot(k1, y), dot(k2, x)
    den = kap * kap - 1
    alpha = b.s((kap * a2 - a1) / den)
    beta = b.s((kap * a1 - a2) / den)
    if xx_is_yy and kap == 0:
        yp = sub(y, scale(a1, k1))
        g2 = b.s((dot(yp, yp) - beta * beta) / nn)
    else:
        g2 = b.s((xx - alpha * alpha - beta * beta - 2 * kap * alpha * beta) / nn)
    gam = b.s(sp.sqrt(sp.Max(g2, 0)))
    ls = b.s(ind(sp.StrictLessThan(g2, -CLAMP_TOL * tol_scale)))
    near = b.s(ind(sp.LessThan(g2, NEAR_TOL * tol_scale)))
    dup = b.s(ind(sp.LessThan(g2, DUP_TOL * tol_scale)))
    zs = []
    for sg in (1, -1):
        zs.append(b.vec(add(add(scale(alpha, k1), scale(beta, k2)), scale(sg * gam, n))))
    return zs, ls, near, dup


def _angle(b, c, s):
    """θ = atan2(s, c) in [-π, π] with one atan call, which is cheaper than
    atan2: a = atan(s / c) where |s| <= |c| (plus ±π when c < 0), else
    ±π/2 − atan(c / s); the quotient is at most 1 in magnitude and independent of
    the pair's scale.  The selections are between computed values, so C
    compilers emit them without branches.  (c, s) = (0, 0) is excluded by the
    callers (singular cases give (1, 0))."""
    swap = sp.StrictGreaterThan(sp.Abs(s), sp.Abs(c))
    num = b.s(sp.Piecewise((c, swap), (s, True)))
    den = b.s(sp.Piecewise((s, swap), (c, True)))
    a = b.s(sp.atan(num / den))
    half_pi = b.s(CopySign(sp.pi / 2, s))
    pi_s = b.s(CopySign(sp.pi, s))
    off = b.s(sp.Piecewise((half_pi, swap), (sp.Piecewise((0, sp.GreaterThan(c, 0)), (pi_s, True)), True)))
    sa = b.s(sp.Piecewise((-a, swap), (a, True)))
    return b.s(off + sa)


class CopySign(sp.Function):
    """copysign(x, y): |x| with the sign of y (C99 copysign, np.copysign)."""
    nargs = 2


def _euler_wrist(b, rot, k, y6, yv, v6):
    """A wrist with axes 4 ∥ 6 at q = 0 and 5 ⟂ 4 (e = k4, f = k5, g = e × f,
    k6 = σ e): R4 R5 k6 = y6 gives σ y6 = cos θ5 e − sin θ5 cos θ4 g + sin θ5 sin θ4 f,
    so sin θ5 = |(g·y6, f·y6)| >= 0 without cancellation (the SP2 form loses half
    the digits as θ5 -> 0) and (cos θ4, sin θ4) is that pair normalised; θ6 by SP1
    from the rest.  Below WRIST_FREE_TOL, θ4 = 0 and θ6 takes the sum."""
    e, f = k[3], k[4]
    g = cross(e, f)
    sg = 1 if all(x == y for x, y in zip(k[5], e)) else -1
    c5r = b.s(sg * dot(e, y6))
    a = b.s(-sg * dot(g, y6))
    bb = b.s(sg * dot(f, y6))
    s5r = b.s(sp.sqrt(a * a + bb * bb))
    n5 = b.s(1 / sp.sqrt(c5r * c5r + s5r * s5r))
    c5, s5 = b.s(c5r * n5), b.s(s5r * n5)
    free = sp.LessThan(s5r, WRIST_FREE_TOL)
    inv = b.s(1 / sp.Max(s5r, WRIST_FREE_TOL))
    c4 = b.s(sp.Piecewise((1, free), (a * inv, True)))
    s4 = b.s(sp.Piecewise((0, free), (bb * inv, True)))
    sing = b.s(ind(sp.LessThan(s5r, WRIST_SING_TOL)))
    dup = b.s(ind(free))
    t = rot.undo([(k[3], c4, s4), (k[4], c5, s5)], yv)
    c6, s6, _ = _sp1(b, k[5], v6, t, 1, normalise=False)
    t4, t5, t6 = _angle(b, c4, s4), _angle(b, c5, s5), _angle(b, c6, s6)
    return [((t4, t5, t6), [sing], 0)], sing, dup


def _wrap_pi(b, theta):
    """θ + π wrapped to (-π, π]."""
    return b.s(sp.Piecewise((theta - sp.pi, sp.StrictGreaterThan(theta, 0)), (theta + sp.pi, True)))


def _quat_to_matrix(b, w, x, y, z):
    n2 = b.s(w * w + x * x + y * y + z * z)
    s = b.s(2 / sp.Max(n2, sp.Rational(1, 2)))  # |q|² is near 1 for every accepted pose
    xx, yy, zz = b.s(s * x * x), b.s(s * y * y), b.s(s * z * z)
    xy, xz, yz = b.s(s * x * y), b.s(s * x * z), b.s(s * y * z)
    wx, wy, wz = b.s(s * w * x), b.s(s * w * y), b.s(s * w * z)
    R = ((1 - yy - zz, xy - wz, xz + wy),
         (xy + wz, 1 - xx - zz, yz - wx),
         (xz - wy, yz + wx, 1 - xx - yy))
    return R, n2


def _matvec(R, v):
    return tuple(sum(R[i][j] * v[j] for j in range(3)) for i in range(3))


def _unit_exact(v):
    n = sp.sqrt(sp.nsimplify(dot(v, v)))
    return tuple(sp.radsimp(x / n) for x in v)


def derive_ik(robot: Robot, form: str = "poe", symbolic: bool = False) -> Program:
    """The IK program: input pose (x, y, z, qw, qx, qy, qz); outputs q (8 x 6,
    row major), flags (8), valid (8), bad (1: the pose was rejected).  A
    ``reversed_<family>`` plan is derived for the reversed chain (reverse.py)
    on the target T⁻¹ = (−Rᵀ p, q*), its angles read backwards."""
    pl = make_plan(robot)
    if pl.idealisation is not None:  # near-ideal: the ideal arm's IK, polished on this one
        if symbolic:
            raise RobotError(robot.origin or robot.name, "axes", "a near-ideal arm has no symbolic IK")
        from .near import polish
        return polish(derive_ik(pl.idealisation.robot, form), robot, form)
    b = Builder()
    pose = [sp.Symbol(n, real=True) for n in ("px", "py", "pz", "qw", "qx", "qy", "qz")]
    px, py, pz, qw, qx, qy, qz = pose
    if pl.reversed:
        from ..algebra.quaternion import qrotate
        from .reverse import reversed_robot, with_reversed_dh
        inner = with_reversed_dh(robot) if form == "dh" else reversed_robot(robot)
        b.section(r"the reversed chain's target $T^{-1} = (-R^T p, q^*)$ (joint $i'$ is joint $7 - i$)")
        conj = (qw, -qx, -qy, -qz)
        inv_n2 = b.s(1 / sp.Max(qw * qw + qx * qx + qy * qy + qz * qz, sp.Rational(1, 2)))
        pr = b.vec(tuple(-inv_n2 * x for x in qrotate(conj, (px, py, pz))))
        qout, flags, valids, n2 = _derive_body(b, inner, pl.inner, form, list(pr) + list(conj), symbolic)
        qout = [x for i in range(0, len(qout), 6) for x in reversed(qout[i:i + 6])]
    else:
        qout, flags, valids, n2 = _derive_body(b, robot, pl, form, pose, symbolic)
    bad = sp.Piecewise((0, sp.And(sp.LessThan(sp.Abs(n2 - 1), QUAT_NORM2_TOL),
                                  sp.StrictLessThan(sp.Abs(px) + sp.Abs(py) + sp.Abs(pz),
                                                    sp.Float(position_limit(robot), 17)))),
                       (1, True))
    return _program(b, form, pl, pose, qout, flags, valids, bad)


def _derive_body(b, robot: Robot, pl, form: str, pose, symbolic: bool):
    """Every branch of a direct family's plan ``pl`` of ``robot`` for the target
    ``pose`` (7 expressions): (q expressions, flags, valid indicators, |q|²)."""
    r = robot if symbolic else robot.numeric()
    k = [tuple(j.axis) for j in r.joints]
    p = [tuple(j.point) for j in r.joints]
    L = sp.nsimplify(robot.length_scale())
    L2, L4 = L * L, L ** 4
    if pl.family not in PARALLEL_56_FAMILIES:
        pw = _meet(r, 3, 4, robot.length_scale())
        if pw is None:
            raise RobotError(robot.origin or robot.name, "axes 4, 5", "do not meet")
    from ..algebra.quaternion import to_matrix
    MR = to_matrix(r.home_orientation).applyfunc(sp.nsimplify)
    Mt = tuple(r.home_position)
    MRt = MR.T
    rot = ALGEBRAS[form](b, pose)
    dhw = (DHWrist(robot, three_parallel=pl.family == FAMILY_THREE_PARALLEL)
           if form == "dh" and pl.family != FAMILY_FIRST_THREE_PARALLEL else None)
    b.section(r"target: rotation of the pose and the wrist centre $w = T M^{-1} p_w$")
    n2 = rot.n2
    if pl.family == FAMILY_THREE_PARALLEL:
        qout, flags, valids = _three_parallel(b, rot, dhw, robot, r, k, p, MRt, Mt, L4)
        return qout, flags, valids, n2
    if pl.family == FAMILY_FIRST_THREE_PARALLEL:
        if form == "dh":
            raise RobotError(robot.origin or robot.name, "dh", f"no dh IK formulation for family {pl.family}")
        qout, flags, valids = _first_three_parallel(b, rot, robot, r, k, p, MRt, Mt, L4)
        return qout, flags, valids, n2
    # wrist centre of the target: w = T M⁻¹ p_w
    v = tuple(sp.expand(x) for x in MRt * sp.Matrix(sub(pw, Mt)))
    # the wrist axes 4 and 5 in the tool frame (for the dual-quaternion form)
    tool_lines = []
    for jj in (3, 4):
        d = tuple(sp.expand(x) for x in MRt * sp.Matrix(k[jj]))
        pt = tuple(sp.expand(x) for x in MRt * sp.Matrix(sub(pw, Mt)))
        tool_lines.append((d, cross(pt, d)))
    wt = rot.wrist_centre(v, tool_lines)
    # constant directions through the wrist, in the tool frame: R_w k6 = R123ᵀ R M_Rᵀ k6
    k6 = k[5]
    v6 = _unit_exact(cross(k6, k[4]))
    g6 = rot.target_rotate(tuple(MRt * sp.Matrix(k6)))
    gv = rot.target_rotate(tuple(MRt * sp.Matrix(v6)))

    arms = []  # (c1, s1, c2, s2, c3, s3, ls, sing, valid)
    if pl.family == FAMILY_INTERSECTING:
        o = _meet(r, 0, 1, robot.length_scale())
        u = sub(pw, p[2])
        a = sub(p[2], o)
        k3 = k[2]
        A = sp.nsimplify(dot(a, sub(u, scale(dot(k3, u), k3))))
        B = sp.nsimplify(dot(a, cross(k3, u)))
        C = sp.nsimplify(dot(a, k3) * dot(k3, u))
        y = b.vec(sub(wt, o))
        d2 = b.s(dot(y, y))
        E = b.s((d2 - dot(u, u) - dot(a, a)) / 2 - C)
        rho2 = sp.nsimplify(A * A + B * B)
        if rho2 == 0:
            raise RobotError(robot.origin or robot.name, "axes 1, 2, 3",
                             "θ3 does not change the distance of the wrist centre from axes 1, 2")
        b.section(r"SP3 for $\theta_3$: $\|R(k_3,\theta_3)(p_w - p_3) + p_3 - o\| = \|w - o\|$, "
                  r"as $A \cos\theta_3 + B \sin\theta_3 = E$")
        roots3, ls3, near3, dup3 = _sp4_const(b, A, B, E, rho2, "3")
        parallel23 = dot(cross(k[1], k3), cross(k[1], k3)) == 0
        for i3, (c3, s3) in enumerate(roots3):
            b.section(rf"SP2 for $\theta_1, \theta_2$ (root {i3 + 1} of $\theta_3$): "
                      r"$R(k_1,\theta_1) R(k_2,\theta_2) x = w - o$, then SP1 for each")
            x = b.vec(sub(rot.rotate_point(k3, p[2], c3, s3, pw), o))
            # with axes 2 ∥ 3, k2·x is the same for both θ3 roots, and |x| = |y| where
            # they are exact: using |y|² makes z, hence θ1, common to both roots
            xx = d2 if parallel23 else b.s(dot(x, x))
            zs, ls12, near12, dup12 = _sp2(b, k[0], k[1], x, y, xx, L2, xx_is_yy=parallel23)
            for i12, z in enumerate(zs):
                c2, s2, sing2 = _sp1(b, k[1], x, z, L4)
                c1, s1, sing1 = _sp1(b, k[0], z, y, L4)
                valid = (1 - dup3 if i3 else 1) * (1 - dup12 if i12 else 1)
                arms.append(((c1, s1), (c2, s2), (c3, s3), [ls3, ls12], [near3, near12, sing1, sing2], valid))
    else:
        k1, k2, k3 = k[0], k[1], k[2]
        kap = sp.nsimplify(dot(k1, k2))
        y = b.vec(sub(wt, p[0]))
        dconst = sp.nsimplify(dot(k2, sub(pw, p[0])))
        A = b.s(dot(sub(k2, scale(kap, k1)), y))
        Bv = b.s(dot(cross(k1, k2), y))
        E = b.s(dconst - kap * dot(k1, y))
        b.section(r"SP4 for $\theta_1$: $k_2^T R(k_1, -\theta_1)(w - p_1) = k_2^T (p_w - p_1)$")
        roots1, ls1, near1, dup1, free1 = _sp4_var(b, A, Bv, E, "1", L2)
        # distances from axis 2, in the plane perpendicular to 2 ∥ 3
        P = lambda vv: sub(vv, scale(dot(k2, vv), k2))
        u = P(sub(pw, p[2]))
        a = P(sub(p[2], p[1]))
        A3 = sp.nsimplify(dot(a, sub(u, scale(dot(k3, u), k3))))
        B3 = sp.nsimplify(dot(a, cross(k3, u)))
        C3 = sp.nsimplify(dot(a, k3) * dot(k3, u))
        rho2 = sp.nsimplify(A3 * A3 + B3 * B3)
        if rho2 == 0:
            raise RobotError(robot.origin or robot.name, "axes 2, 3",
                             "θ3 does not change the distance of the wrist centre from axis 2")
        for i1, (c1, s1) in enumerate(roots1):
            b.section(rf"SP3 for $\theta_3$ and SP1 for $\theta_2$ (root {i1 + 1} of $\theta_1$)")
            # a = p1 + R(k1, -θ1)(w - p1) - p2
            w1 = b.vec(sub(rot.rotate_point(k1, p[0], c1, -s1, wt), p[1]))
            w1p = P(w1)
            d2 = b.s(dot(w1p, w1p))
            E3 = b.s((d2 - dot(u, u) - dot(a, a)) / 2 - C3)
            roots3, ls3, near3, dup3 = _sp4_const(b, A3, B3, E3, rho2, f"3_{i1}")
            for i3, (c3, s3) in enumerate(roots3):
                xfull = b.vec(sub(rot.rotate_point(k3, p[2], c3, s3, pw), p[1]))
                c2, s2, sing2 = _sp1(b, k2, xfull, w1, L4)
                valid = (1 - dup1 if i1 else 1) * (1 - dup3 if i3 else 1)
                arms.append(((c1, s1), (c2, s2), (c3, s3), [ls1, ls3], [near1, free1, near3, sing2], valid))

    flip = (all(x == y for x, y in zip(k[3], k[5])) or all(x == -y for x, y in zip(k[3], k[5]))) \
        and dot(k[3], k[4]) == 0
    qout, flags, valids = [], [], []
    for n_arm, ((c1, s1), (c2, s2), (c3, s3), ls_arm, sing_arm, valid) in enumerate(arms, 1):
        b.section(rf"wrist for arm solution {n_arm}: " +
                  (r"Euler angles from $R_{36}$" if form == "dh" else
                   r"SP2 for $\theta_4, \theta_5$: $R_4 R_5 k_6 = R_w k_6$; SP1 for $\theta_6$"))
        arm = [(k[0], c1, s1), (k[1], c2, s2), (k[2], c3, s3)]
        if form != "dh":
            y6 = rot.undo(arm, g6)
            yv = rot.undo(arm, gv)
        th = [_angle(b, c1, s1), _angle(b, c2, s2), _angle(b, c3, s3)]
        if form == "dh":
            wrist, near45, dup45 = _dh_wrist(b, dhw, rot.R, [(c1, s1), (c2, s2), (c3, s3)])
            ls45 = 0
            zs = []
        elif flip:
            wrist, near45, dup45 = _euler_wrist(b, rot, k, y6, yv, v6)
            ls45, zs = 0, []
        else:
            zs, ls45, near45, dup45 = _sp2(b, k[3], k[4], k6, y6, 1, 1, xx_is_yy=True)
            wrist = []
        for i45, z in enumerate(zs if not flip else zs[:1]):
            c5, s5, sing5 = _sp1(b, k[4], k6, z, 1)
            c4, s4, sing4 = _sp1(b, k[3], z, y6, 1)
            t = rot.undo([(k[3], c4, s4), (k[4], c5, s5)], yv)
            c6, s6, sing6 = _sp1(b, k[5], v6, t, 1, normalise=False)
            t4, t5, t6 = _angle(b, c4, s4), _angle(b, c5, s5), _angle(b, c6, s6)
            wrist.append(((t4, t5, t6), [sing4, sing5, sing6], i45))
        if flip and form != "dh":
            (t4, t5, t6), sw, _ = wrist[0]
            wrist.append(((_wrap_pi(b, t4), b.s(-t5), _wrap_pi(b, t6)), sw, 1))
        for (t4, t5, t6), sw, i45 in wrist:
            ls = b.s(sp.Max(*ls_arm, ls45))
            sing = b.s(sp.Max(*sing_arm, *sw, near45))
            qout += [th[0], th[1], th[2], t4, t5, t6]
            flags.append(1 + ls + 4 * sing)
            # the flip of the wrist-singular representative repeats it: dup45 drops it
            valids.append(valid * (1 - dup45 if i45 else 1))
    return qout, flags, valids, n2


def _program(b, form, pl, pose, qout, flags, valids, bad):
    outs = [Output(n, [sp.sympify(e) for e in es])
            for n, es in (("qs", qout), ("fl", flags), ("ok", valids), ("bad", [bad]))]
    prog = Program(name=f"ik_{form}", inputs=[("pose", pose)], statements=b.stmts, outputs=outs,
                   doc=f"inverse kinematics, {form} formulation, family {pl.family}: every branch")
    steps = b.steps()
    out = cse(prog, Names("t"))
    out.steps = steps  # the statements as derived (before CSE), step by step
    return out



def _three_parallel(b, rot, dhw, robot, r, k, p, MRt, Mt, L4):
    """Family three_parallel_two_intersecting (plan.py): every branch, θ1 (2)
    × θ5 (2) × θ3 (2).  Returns (q expressions, flags, valid indicators)."""
    src = robot.origin or robot.name
    Ls = robot.length_scale()
    p56 = _meet(r, 4, 5, Ls)
    if p56 is None:
        raise RobotError(src, "axes 5, 6", "do not meet")
    k1, k2, k3, k4, k5, k6 = k
    p1, p2, p3 = p[0], p[1], p[2]
    p4 = add(p[3], scale(sp.nsimplify(dot(k4, sub(p56, p[3]))), k4))  # foot of p_56 on axis 4
    sig3 = 1 if float(dot(k2, k3)) > 0 else -1
    sig4 = 1 if float(dot(k2, k4)) > 0 else -1
    v6 = _unit_exact(cross(k6, k5))
    u6 = tuple(sp.radsimp(x) for x in cross(k6, v6))
    b.section(r"target: rotation of the pose and $w = T M^{-1} p_{56}$, where axes 5 and 6 meet")
    v = tuple(sp.expand(x) for x in MRt * sp.Matrix(sub(p56, Mt)))
    tool_lines = []
    for jj in (4, 5):
        d = tuple(sp.expand(x) for x in MRt * sp.Matrix(k[jj]))
        tool_lines.append((d, cross(v, d)))
    wt = rot.wrist_centre(v, tool_lines)
    g6 = rot.target_rotate(tuple(MRt * sp.Matrix(k6)))
    gv = rot.target_rotate(tuple(MRt * sp.Matrix(v6)))
    kap = sp.nsimplify(dot(k1, k2))
    y = b.vec(sub(wt, p1))
    dconst = sp.nsimplify(dot(k2, sub(p56, p1)))
    A = b.s(dot(sub(k2, scale(kap, k1)), y))
    Bv = b.s(dot(cross(k1, k2), y))
    E = b.s(dconst - kap * dot(k1, y))
    b.section(r"SP4 for $\theta_1$: $k_2^T R(k_1, -\theta_1)(w - p_1) = k_2^T (p_{56} - p_1)$")
    L2 = sp.nsimplify(Ls) ** 2
    roots1, ls1, near1, dup1, free1 = _sp4_var(b, A, Bv, E, "1", L2)
    # θ5: k2ᵀ R(k5, θ5) k6 = A5 cos θ5 + B5 sin θ5 + m5 = k2ᵀ R_w k6
    m5 = sp.nsimplify(dot(k5, k6) * dot(k2, k5))
    A5 = sp.nsimplify(dot(k2, sub(k6, scale(dot(k5, k6), k5))))
    B5 = sp.nsimplify(dot(k2, cross(k5, k6)))
    rho5 = sp.nsimplify(A5 * A5 + B5 * B5)
    if rho5 == 0:
        raise RobotError(src, "axes 5, 6", "θ5 does not change the k2 component of axis 6")
    # in the plane: distances from axis 2
    P = lambda vv: sub(vv, scale(dot(k2, vv), k2))
    u = P(sub(p4, p3))
    a = P(sub(p3, p2))
    A3 = sp.nsimplify(dot(a, sub(u, scale(dot(k3, u), k3))))
    B3 = sp.nsimplify(dot(a, cross(k3, u)))
    C3 = sp.nsimplify(dot(a, k3) * dot(k3, u))
    rho3 = sp.nsimplify(A3 * A3 + B3 * B3)
    if rho3 == 0:
        raise RobotError(src, "axes 2, 3", "θ3 does not change the distance of axis 4 from axis 2")
    off = sub(p56, p4)
    roff = sp.sqrt(sp.nsimplify(dot(off, off)))
    dmid = sp.Max(sp.sqrt(sp.nsimplify(dot(u, u))), sp.sqrt(sp.nsimplify(dot(a, a))))
    qout, flags, valids = [], [], []
    for i1, (c1, s1) in enumerate(roots1):
        b.section(rf"wrist for root {i1 + 1} of $\theta_1$: $\theta_5$, $\theta_6$ and "
                  r"$\varphi = \theta_2 + \theta_3 + \theta_4$")
        apt = rot.rotate_point(k1, p1, c1, -s1, wt)  # e1⁻¹ w
        # for a wrist-singular branch (axis 6 ∥ 2, 3, 4, only φ + σ6 θ6 fixed): φ* puts the
        # point e2 e3 p4 = e1⁻¹w − R(k2, φ*) off at the distance d* from axis 2 nearest the
        # middle of the reachable annulus (SP4; it depends on θ1 only)
        hh = P(sub(apt, p2))
        nh2 = b.s(dot(hh, hh))
        nh = b.s(sp.sqrt(nh2))
        dstar = b.s(sp.Min(sp.Max(dmid, sp.Abs(nh - roff)), nh + roff))
        rootsf, _, _, _, _ = _sp4_var(b, b.s(dot(hh, off)), b.s(dot(hh, cross(k2, off))),
                                      b.s((nh2 + roff * roff - dstar * dstar) / 2), f"f_{i1}", L2)
        cpf, spf = rootsf[0]
        if dhw is None:
            wrists = _tp_wrist_subproblems(b, rot, k, c1, s1, g6, gv, (m5, A5, B5, rho5), v6, u6, cpf, spf)
        else:
            wrists = _tp_wrist_dh(b, rot, dhw, k, c1, s1, cpf, spf)
        for i5, (c5, s5, c6, s6, cph, sph, ls5, sing5, dup5) in enumerate(wrists):
            b.section(rf"SP3 for $\theta_3$ and SP1 for $\theta_2$ in the plane of axes 2, 3, 4 "
                      rf"(roots {i1 + 1}, {i5 + 1}): the point $e_2 e_3 p_4$")
            a4 = b.vec(sub(apt, rot.rotate(k2, cph, sph, off)))
            w1 = b.vec(sub(a4, p2))
            w1p = P(w1)
            d2 = b.s(dot(w1p, w1p))
            E3 = b.s((d2 - dot(u, u) - dot(a, a)) / 2 - C3)
            roots3, ls3, near3, dup3 = _sp4_const(b, A3, B3, E3, rho3, f"3_{i1}_{i5}")
            t1, t5, t6 = _angle(b, c1, s1), _angle(b, c5, s5), _angle(b, c6, s6)
            for i3, (c3, s3) in enumerate(roots3):
                xfull = b.vec(sub(rot.rotate_point(k3, p3, c3, s3, p4), p2))
                c2, s2, sing2 = _sp1(b, k2, xfull, w1, L4)
                # θ4 = σ4 (φ − θ2 − σ3 θ3) on the (cos, sin) pairs
                ca, sa = b.s(cph * c2 + sph * s2), b.s(sph * c2 - cph * s2)
                c4 = b.s(ca * c3 + sig3 * sa * s3)
                s4 = b.s(sig4 * (sa * c3 - sig3 * ca * s3))
                t2, t3, t4 = _angle(b, c2, s2), _angle(b, c3, s3), _angle(b, c4, s4)
                qout += [t1, t2, t3, t4, t5, t6]
                ls = b.s(sp.Max(ls1, ls5, ls3))
                sing = b.s(sp.Max(near1, free1, *sing5, near3, sing2))
                flags.append(1 + ls + 4 * sing)
                valids.append((1 - dup1 if i1 else 1) * (1 - dup5) * (1 - dup3 if i3 else 1))
    return qout, flags, valids


def _tp_override(b, rot, k, c5, s5, c6, s6, cph, sph, free6, cpf, spf):
    """Where ``free6`` (axis 6 ∥ 2, 3, 4): φ = φ* and θ6 = σ6 (Φ − φ*) with the
    total Φ = φ + σ6 θ6 of the computed pairs, σ6 = k2·R5 k6 (±1 there)."""
    k2, k5, k6 = k[1], k[4], k[5]
    x1 = rot.rotate(k5, c5, s5, k6)
    sig6 = b.s(dot(k2, x1))
    cT, sT = b.s(cph * c6 - sph * sig6 * s6), b.s(sph * c6 + cph * sig6 * s6)
    c6 = b.s(sp.Piecewise((cT * cpf + sT * spf, free6), (c6, True)))
    s6 = b.s(sp.Piecewise((sig6 * (sT * cpf - cT * spf), free6), (s6, True)))
    cph = b.s(sp.Piecewise((cpf, free6), (cph, True)))
    sph = b.s(sp.Piecewise((spf, free6), (sph, True)))
    return c6, s6, cph, sph


def _tp_wrist_subproblems(b, rot, k, c1, s1, g6, gv, consts, v6, u6, cpf, spf):
    """Three-parallel family, one θ1 root: the two (θ5, θ6, φ) branches by SP4
    (θ5) and SP1 pairs (θ6, φ), as (c5, s5, c6, s6, cφ, sφ, ls, [singular
    indicators], dup) in PoE angles."""
    k1, k2, k5, k6 = k[0], k[1], k[4], k[5]
    m5, A5, B5, rho5 = consts
    z6 = rot.undo([(k1, c1, s1)], g6)  # R_w k6
    zv = rot.undo([(k1, c1, s1)], gv)  # R_w v6
    zu = b.vec(cross(z6, zv))  # R_w u6
    disc5 = None
    if abs(float(m5)) <= 1e-12 and abs(float(rho5) - 1) <= 1e-12:
        # a UR wrist (k5 ⟂ k2, k6 ⟂ k5 to round-off): cos(θ5 − φ5) = f / N, f = k2·R_w k6,
        # N = |k2| |R_w k6|, and ρ² − E² = |k2 × R_w k6|² / N² (Lagrange's identity, for any
        # norms) from the components: full precision as axis 6 turns parallel to 2, 3, 4
        kz = b.vec(cross(k2, z6))  # named: an expanded |k2 × z|² would cancel again
        inv = b.s(1 / sp.sqrt(sp.nsimplify(dot(k2, k2)) * dot(z6, z6)))
        E5 = b.s(dot(k2, z6) * inv)
        disc5 = dot(kz, kz) * inv * inv
        A5, B5, rho5 = A5 / sp.sqrt(rho5), B5 / sp.sqrt(rho5), sp.Integer(1)
    else:
        E5 = b.s(dot(k2, z6) - m5)
    roots5, ls5, near5, dup5 = _sp4_const(b, A5, B5, E5, rho5, "5", disc=disc5)
    if disc5 is not None:
        # the two roots ±ε lead to different φ (and points of axis 4): one is dropped only
        # where both become the wrist-singular representative (θ6 pair below WRIST3_FREE_TOL)
        dup5 = b.s(ind(sp.LessThan(b.s(disc5), WRIST3_FREE_TOL ** 0.5)))
    xv, xu = b.s(dot(k2, zv)), b.s(dot(k2, zu))  # R_wᵀ k2 in the frame (v6, u6)
    out = []
    for i5, (c5, s5) in enumerate(roots5):
        r5v = rot.rotate(k5, c5, s5, v6)
        r5u = rot.rotate(k5, c5, s5, u6)
        zv5, zu5 = b.s(dot(k2, r5v)), b.s(dot(k2, r5u))  # R5ᵀ k2 in the frame (v6, u6)
        c6p, s6p = xv * zv5 + xu * zu5, xv * zu5 - xu * zv5
        c6, s6, sing6 = _pair(b, c6p, s6p, 1)
        free6 = sp.LessThan(b.s(c6p * c6p + s6p * s6p), WRIST3_FREE_TOL)
        # R(k2, φ) x = z for x = R5 R6 c, z = R_w c, c = k6 and v6: the sum of both
        # pairs never vanishes (|pair| >= 1 where the pose is reachable)
        x1 = rot.rotate(k5, c5, s5, k6)
        x2 = b.vec(add(scale(c6, r5v), scale(s6, r5u)))
        cpp, spp = 0, 0
        for xx, zz in ((x1, z6), (x2, zv)):
            cpp += dot(xx, zz) - dot(k2, xx) * dot(k2, zz)
            spp += dot(k2, cross(xx, zz))
        cph, sph, singph = _pair(b, cpp, spp, 1)
        c6, s6, cph, sph = _tp_override(b, rot, k, c5, s5, c6, s6, cph, sph, free6, cpf, spf)
        out.append((c5, s5, c6, s6, cph, sph, ls5, [near5, sing6, singph], dup5 if i5 else 0))
    return out


def _tp_wrist_dh(b, rot, wr, k, c1, s1, cpf, spf):
    """``dh`` for the three-parallel family: with α2 = α3 = 0 the D-H rotation
    W = (R_base R01)ᵀ R R_toolᵀ Rx(α6)ᵀ is Rz(φ_DH) Rx(α4) Rz(θ5) Rx(α5) Rz(θ6),
    the Euler pattern of a spherical wrist with θ4 replaced by the angle sum
    φ_DH = θ2 + θ3 + θ4: read off as there (θ5 >= 0 and its flip), then in PoE
    angles; wrist-singular branches (sin θ5 below ~1e-11) as in the poe form."""
    row = wr.rows[0]
    ct, st = wr.joint_cs(0, c1, s1)
    R01 = (wr.base * wr.dh_matrix("standard", 0, row.d, row.a, row.alpha, ct, st)[:3, :3]).applyfunc(b.s)
    ca6, sa6 = wr.numeric_cos_sin(wr.alpha6)
    Rx6t = sp.Matrix([[1, 0, 0], [0, ca6, sa6], [0, -sa6, ca6]])
    R = rot.R
    tail = (sp.Matrix(3, 3, lambda i, j: R[i][j]) * wr.tool.T * Rx6t).applyfunc(b.s)
    W = (R01.T * tail).applyfunc(b.s)
    kk = wr.kappa
    s5r = b.s(sp.sqrt(W[0, 2] ** 2 + W[1, 2] ** 2))
    c5r = b.s(kk[(2, 2)] * W[2, 2])
    free = sp.LessThan(s5r, WRIST_FREE_TOL)
    inv = b.s(1 / sp.Max(s5r, WRIST_FREE_TOL))
    c4 = b.s(sp.Piecewise((1, free), (kk[(0, 2)] * W[0, 2] * inv, True)))
    s4 = b.s(sp.Piecewise((0, free), (kk[(1, 2)] * W[1, 2] * inv, True)))
    n5 = b.s(1 / sp.sqrt(c5r * c5r + s5r * s5r))
    c5, s5 = b.s(c5r * n5), b.s(s5r * n5)
    cc = wr.c
    Mid = wr.W.subs({cc[4]: 1, cc[5]: 0}).subs({cc[0]: c4, cc[1]: s4, cc[2]: c5, cc[3]: s5})
    N = (Mid.T * W).applyfunc(b.s)
    c6, s6 = N[0, 0], N[1, 0]
    # the same singular indicators as the poe form: θ5 "near" (sin² θ5 <= NEAR_TOL), the
    # flip a duplicate and φ from the position where sin⁴ θ5 <= WRIST3_FREE_TOL
    sing = b.s(ind(sp.LessThan(s5r * s5r, NEAR_TOL)))
    dup = b.s(ind(sp.LessThan(s5r * s5r, WRIST3_FREE_TOL ** 0.5)))
    free6 = sp.LessThan(s5r ** 4, WRIST3_FREE_TOL)
    phi_off = sum((wr.rows[i].offset for i in (1, 2, 3)), sp.Integer(0))
    out = []
    for flip in (0, 1):
        f4 = (-c4, -s4) if flip else (c4, s4)  # (φ_DH + π, −θ5, θ6 + π)
        f5 = (c5, -s5) if flip else (c5, s5)
        f6 = (-c6, -s6) if flip else (c6, s6)
        q5 = _dh_to_q(b, wr, 4, *f5)
        q6 = _dh_to_q(b, wr, 5, *f6)
        ph = _dh_to_q(b, wr, 1, *f4, offset=phi_off)
        c6q, s6q, cph, sph = _tp_override(b, rot, k, q5[0], q5[1], q6[0], q6[1], ph[0], ph[1], free6,
                                          cpf, spf)
        out.append((q5[0], q5[1], c6q, s6q, cph, sph, 0, [sing], dup if flip else 0))
    return out


def _dh_to_q(b, wr, i, c, s, offset=None):
    """(cos q, sin q) with q = sign (θ − offset) of D-H row i, from (cos θ, sin θ)."""
    row = wr.rows[i]
    co, so = wr.numeric_cos_sin(row.offset if offset is None else offset)
    return b.s(c * co + s * so), b.s(row.sign * (s * co - c * so))


def _first_three_parallel(b, rot, robot, r, k, p, MRt, Mt, L4):
    """Family first_three_parallel_two_intersecting (plan.py): every branch,
    θ4 (2) × θ6 (2) × θ2 (2).  Rotations about 1 ∥ 2 ∥ 3 keep the k1
    component of points and directions; R_gᵀ k1 = M_R R_Tᵀ k1 is formed from
    three rotated constants.  Returns (q expressions, flags, valid indicators)."""
    src = robot.origin or robot.name
    Ls = robot.length_scale()
    p56 = _meet(r, 4, 5, Ls)
    if p56 is None:
        raise RobotError(src, "axes 5, 6", "do not meet")
    k1, k2, k3, k4, k5, k6 = k
    p1, p2, p3 = p[0], p[1], p[2]
    p4 = add(p[3], scale(sp.nsimplify(dot(k4, sub(p56, p[3]))), k4))  # foot of p_56 on axis 4
    sig2 = 1 if float(dot(k1, k2)) > 0 else -1
    sig3 = 1 if float(dot(k1, k3)) > 0 else -1
    v6 = _unit_exact(cross(k6, k5))
    u6 = tuple(sp.radsimp(x) for x in cross(k6, v6))
    b.section(r"target: rotation of the pose and $w = T M^{-1} p_{56}$, where axes 5 and 6 meet")
    v = tuple(sp.expand(x) for x in MRt * sp.Matrix(sub(p56, Mt)))
    tool_lines = []
    for jj in (4, 5):
        d = tuple(sp.expand(x) for x in MRt * sp.Matrix(k[jj]))
        tool_lines.append((d, cross(v, d)))
    wt = rot.wrist_centre(v, tool_lines)
    g6 = rot.target_rotate(tuple(MRt * sp.Matrix(k6)))
    gv = rot.target_rotate(tuple(MRt * sp.Matrix(v6)))
    # h = R_gᵀ k1: its components k1ᵀ R_g e_i
    eye = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    hg = b.vec(tuple(dot(k1, rot.target_rotate(tuple(MRt * sp.Matrix(e)))) for e in eye))
    P = lambda vv: sub(vv, scale(dot(k1, vv), k1))  # noqa: E731
    # θ4: k1ᵀ R(k4, θ4)(p_56 − p4) = k1ᵀ (w − p4)
    v4 = sub(p56, p4)
    A4 = sp.nsimplify(dot(k1, sub(v4, scale(dot(k4, v4), k4))))
    B4 = sp.nsimplify(dot(k1, cross(k4, v4)))
    C4 = sp.nsimplify(dot(k1, k4) * dot(k4, v4))
    rho4 = sp.nsimplify(A4 * A4 + B4 * B4)
    if rho4 == 0:
        raise RobotError(src, "axes 4, 5, 6", "θ4 does not change the k1 component of p_56")
    b.section(r"SP4 for $\theta_4$: $k_1^T R(k_4, \theta_4)(p_{56} - p_4) = k_1^T (w - p_4)$")
    E4 = b.s(dot(k1, sub(wt, p4)) - C4)
    roots4, ls4, near4, dup4 = _sp4_const(b, A4, B4, E4, rho4, "4")
    # in the plane: distances from axis 1 (the point e2 p3)
    u = P(sub(p3, p2))
    a = P(sub(p2, p1))
    A2 = sp.nsimplify(dot(a, sub(u, scale(dot(k2, u), k2))))
    B2 = sp.nsimplify(dot(a, cross(k2, u)))
    C2 = sp.nsimplify(dot(a, k2) * dot(k2, u))
    rho2 = sp.nsimplify(A2 * A2 + B2 * B2)
    if rho2 == 0:
        raise RobotError(src, "axes 1, 2", "θ2 does not change the distance of axis 3 from axis 1")
    dmid = sp.Max(sp.sqrt(sp.nsimplify(dot(u, u))), sp.sqrt(sp.nsimplify(dot(a, a))))
    # θ6: hᵀ R(−k6, θ6) k5 = k1ᵀ R4 k5 = A6 cos θ6 + B6 sin θ6 + C6
    m6 = scale(-1, k6)
    k5p = sub(k5, scale(dot(m6, k5), m6))
    qout, flags, valids = [], [], []
    for i4, (c4, s4) in enumerate(roots4):
        b.section(rf"SP4 for $\theta_6$, SP1 for $\theta_5$ and $\varphi = \theta_1 + \theta_2 + \theta_3$ "
                  rf"(root {i4 + 1} of $\theta_4$)")
        A6 = b.s(dot(hg, k5p))
        B6 = b.s(dot(hg, cross(m6, k5)))
        E6 = b.s(dot(k1, rot.rotate(k4, c4, s4, k5)) - dot(hg, m6) * dot(m6, k5))
        roots6, ls6, near6, dup6, free6i = _sp4_var(b, A6, B6, E6, f"6_{i4}", 1)
        # θ6 free (axis 6 ∥ 1, 2, 3 in the target, to ~1e-11 as in the UR family): then the
        # equation must hold for every θ6 (E6 = 0), else this θ4 branch is least squares
        free6 = sp.LessThan(b.s(A6 * A6 + B6 * B6), WRIST3_FREE_TOL ** 0.5)
        ls6 = b.s(sp.Max(ls6, ind(sp.And(free6, sp.StrictGreaterThan(sp.Abs(E6), FREE3_RESIDUAL_TOL)))))
        a1 = rot.rotate(k4, c4, -s4, k1)  # R4ᵀ k1
        off = b.vec(add(rot.rotate(k4, c4, s4, v4), sub(p4, p3)))  # R4 (p_56 − p4) + p4 − p3
        # φ* for the free θ6 (axis 6 ∥ 1, 2, 3 in the target): e1 e2 p3 = w − R(k1, φ*) off at
        # the distance d* from axis 1 nearest the middle of the reachable annulus
        hh = P(sub(wt, p1))
        po = P(off)
        nh2, r2 = b.s(dot(hh, hh)), b.s(dot(po, po))
        nh, roff = b.s(sp.sqrt(nh2)), b.s(sp.sqrt(r2))
        dstar = b.s(sp.Min(sp.Max(dmid, sp.Abs(nh - roff)), nh + roff))
        rootsf, _, _, _, _ = _sp4_var(b, b.s(dot(hh, po)), b.s(dot(hh, cross(k1, po))),
                                      b.s((nh2 + r2 - dstar * dstar) / 2), f"f_{i4}", L4 ** sp.Rational(1, 2))
        cpf, spf = rootsf[0]
        for i6, (c6, s6) in enumerate(roots6):
            bb = rot.rotate(k6, c6, s6, hg)  # R6 R_gᵀ k1
            c5, s5, sing5 = _sp1(b, k5, bb, a1, 1)
            x1 = rot.rotate(k4, c4, s4, rot.rotate(k5, c5, s5, k6))  # R4 R5 k6
            x2 = rot.rotate(k4, c4, s4, rot.rotate(k5, c5, s5, add(scale(c6, v6), scale(s6, u6))))
            cpp, spp = 0, 0
            for xx, zz in ((x1, g6), (x2, gv)):
                cpp += dot(xx, zz) - dot(k1, xx) * dot(k1, zz)
                spp += dot(k1, cross(xx, zz))
            cph, sph, singph = _pair(b, cpp, spp, 1)
            # where θ6 is free: φ = φ*, θ6 = σ6 (Φ − φ*), Φ = φ + σ6 θ6, σ6 = k1·R4 R5 k6
            sig6 = b.s(dot(k1, x1))
            cT, sT = b.s(cph * c6 - sph * sig6 * s6), b.s(sph * c6 + cph * sig6 * s6)
            c6 = b.s(sp.Piecewise((cT * cpf + sT * spf, free6), (c6, True)))
            s6 = b.s(sp.Piecewise((sig6 * (sT * cpf - cT * spf), free6), (s6, True)))
            cph = b.s(sp.Piecewise((cpf, free6), (cph, True)))
            sph = b.s(sp.Piecewise((spf, free6), (sph, True)))
            b.section(rf"SP3 for $\theta_2$ and SP1 for $\theta_1$ in the plane of axes 1, 2, 3 "
                      rf"(roots {i4 + 1}, {i6 + 1}): the point $e_1 e_2 p_3$")
            b3 = b.vec(sub(wt, rot.rotate(k1, cph, sph, off)))
            w1 = b.vec(sub(b3, p1))
            w1p = P(w1)
            d2 = b.s(dot(w1p, w1p))
            E2 = b.s((d2 - dot(u, u) - dot(a, a)) / 2 - C2)
            roots2, ls2, near2, dup2 = _sp4_const(b, A2, B2, E2, rho2, f"2_{i4}_{i6}")
            t4, t5, t6 = _angle(b, c4, s4), _angle(b, c5, s5), _angle(b, c6, s6)
            for i2, (c2, s2) in enumerate(roots2):
                xfull = b.vec(sub(rot.rotate_point(k2, p2, c2, s2, p3), p1))
                c1, s1, sing1 = _sp1(b, k1, xfull, w1, L4)
                # θ3 = σ3 (φ − θ1 − σ2 θ2) on the (cos, sin) pairs
                ca, sa = b.s(cph * c1 + sph * s1), b.s(sph * c1 - cph * s1)
                c3 = b.s(ca * c2 + sig2 * sa * s2)
                s3 = b.s(sig3 * (sa * c2 - sig2 * ca * s2))
                t1, t2, t3 = _angle(b, c1, s1), _angle(b, c2, s2), _angle(b, c3, s3)
                qout += [t1, t2, t3, t4, t5, t6]
                flags.append(1 + b.s(sp.Max(ls4, ls6, ls2)) + 4 * b.s(sp.Max(near4, near6, free6i, sing5,
                                                                             singph, near2, sing1)))
                # a clamped (least-squares) double root is one solution too, whatever the
                # round-off of ρ² − E² (which differs between the formulations)
                d4, d6 = b.s(sp.Max(dup4, ls4)), b.s(sp.Max(dup6, ls6, ind(free6)))
                d2 = b.s(sp.Max(dup2, ls2))
                valids.append((1 - d4 if i4 else 1) * (1 - d6 if i6 else 1) * (1 - d2 if i2 else 1))
    return qout, flags, valids

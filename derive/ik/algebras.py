"""The IK formulations' algebras: how the target rotation and the wrist centre
are formed and how a constant direction is rotated back through the arm
(MatrixAlgebra for poe and dh, QuaternionAlgebra, DualQuaternionAlgebra), and
the D-H form of the wrist (DHWrist, _dh_wrist)."""
from __future__ import annotations

import sympy as sp

from ..program import Builder
from ..robot import REVOLUTE, Robot, RobotError
from .symbolic_subproblems import _angle, _matvec, _quat_to_matrix, _wrap_pi, add, cross, dot, ind, scale, sub
from .tolerances import WRIST_FREE_TOL, WRIST_SING_TOL
from .lattice import Max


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
        self.inv_n2 = b.s(1 / Max(self.n2, sp.Rational(1, 2)))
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


class DHRotations:
    """The rotations of a standard D-H table, for the ``dh`` IK formulations:
    the link rotation Rz(θ) Rx(α) of each row, the base and tool rotations, and
    the D-H angle θ = sign q + offset of a joint from its PoE angle q and back.
    The joint axes are k_i = sign_i z_{i-1} (loaders/dh.py)."""

    def __init__(self, robot: Robot):
        from ..algebra.se3 import dh_matrix, numeric_cos_sin
        src = robot.origin or robot.name
        tab = robot.numeric().dh
        if tab is None:
            raise RobotError(src, "dh", "the dh IK formulation needs a robot given by a D-H table")
        if tab.convention != "standard":
            raise RobotError(src, "dh.convention", "the dh IK formulation is written for the standard convention")
        self.src = src
        self.rows = tab.rows
        self.dh_matrix, self.numeric_cos_sin = dh_matrix, numeric_cos_sin
        self.base = sp.eye(3) if tab.base is None else sp.Matrix(tab.base)[:3, :3]
        self.tool = sp.eye(3) if tab.tool is None else sp.Matrix(tab.tool)[:3, :3]
        self.alpha6 = self.rows[5].alpha

    def joint_cs(self, i, c, s):
        """(cos θ, sin θ) of the D-H angle θ = sign q + offset from those of q."""
        row = self.rows[i]
        co, so = self.numeric_cos_sin(row.offset)
        ss = row.sign * s
        return c * co - ss * so, ss * co + c * so

    def q_from_theta(self, i, theta):
        row = self.rows[i]
        return row.sign * (theta - row.offset)

    def rz_rx(self, alpha, c, s):
        """Rz(θ) Rx(α) from (cos θ, sin θ)."""
        return self.dh_matrix("standard", 0, 0, 0, alpha, c, s)[:3, :3]

    def tail(self, b, R):
        """R R_toolᵀ Rx(α6)ᵀ for the target rotation R (3x3 nested): the D-H
        rotation of the table's rows 1-6 up to Rz(θ6), with R_base in front."""
        ca6, sa6 = self.numeric_cos_sin(self.alpha6)
        Rx6t = sp.Matrix([[1, 0, 0], [0, ca6, sa6], [0, -sa6, ca6]])
        return (sp.Matrix(3, 3, lambda i, j: R[i][j]) * self.tool.T * Rx6t).applyfunc(b.s)


class DHWrist(DHRotations):
    """``dh``: the classic D-H solution of a spherical wrist (Siciliano &
    Sciavicco): R36 = (R_base R01 R12 R23)ᵀ R R_toolᵀ from the link matrices,
    then Euler angles read off its entries.  Needs a standard D-H table with
    |α4| = |α5| = π/2 and a4 = a5 = 0 (a spherical wrist in D-H form); for the
    three-parallel family (``three_parallel``: φ_DH in place of θ4) α2, α3 = 0
    or π, a4 and a5 any."""

    def __init__(self, robot: Robot, three_parallel: bool = False):
        super().__init__(robot)
        src, rows = self.src, self.rows
        for i in (3, 4):  # (the three-parallel family reads only the rotation: any a4, a5)
            if sp.Abs(sp.sin(rows[i].alpha)) != 1 or (rows[i].a != 0 and not three_parallel):
                raise RobotError(src, f"dh joint {i + 1}", "the dh IK formulation needs a spherical wrist "
                                 "(|alpha4| = |alpha5| = pi/2, a4 = a5 = 0)")
        #: α of the first wrist factor Rz(θ4) Rx(α4) (three-parallel: Rz(φ_DH) Rx(α2 + α3 + α4))
        alpha4 = rows[3].alpha
        if three_parallel:
            # joints 2, 3, 4 parallel in D-H form (α2, α3 = 0 or π): Rz(θ2) Rx(α2) Rz(θ3) Rx(α3) Rz(θ4)
            # = Rz(φ_DH) Rx(α2 + α3), φ_DH = θ2 + ε2 θ3 + ε2 ε3 θ4, ε = cos α (Rx(π) Rz(θ) = Rz(−θ) Rx(π))
            for i in (1, 2):
                if sp.sin(rows[i].alpha) != 0:
                    raise RobotError(src, f"dh joint {i + 1}", "the dh IK formulation of the three-parallel "
                                     "family needs alpha2, alpha3 = 0 or pi")
            e2, e3 = (int(sp.cos(rows[i].alpha)) for i in (1, 2))
            alpha4 = rows[1].alpha + rows[2].alpha + alpha4 if (e2, e3) != (1, 1) else alpha4
            #: φ_DH − the D-H angle sum's offsets: φ_DH = sign2 φ + phi_offset
            self.phi_offset = sum((rows[1].offset, e2 * rows[2].offset, e2 * e3 * rows[3].offset),
                                  sp.Integer(0))
        elif rows[4].d != 0:
            raise RobotError(src, "dh joint 5", "the dh IK formulation needs d5 = 0")
        # W' = Rz(θ4) Rx(α4) Rz(θ5) Rx(α5) Rz(θ6): the entry pattern and its signs
        c = sp.symbols("c4 s4 c5 s5 c6 s6", real=True)
        W = sp.eye(3)
        for i, (ci, si) in zip((3, 4, 5), ((c[0], c[1]), (c[2], c[3]), (c[4], c[5]))):
            W = W * self.rz_rx(alpha4 if i == 3 else rows[i].alpha if i < 5 else 0, ci, si)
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


class DHParallel(DHRotations):
    """``dh`` for the families with three consecutive parallel axes j, j+1, j+2
    (``first`` = j − 1: 0 for axes 1, 2, 3, 1 for axes 2, 3, 4): their rows have
    α = 0 or π, so Rz(θj) Rx(αj) Rz(θj+1) Rx(αj+1) Rz(θj+2) = Rz(φ_DH) Rx(αj + αj+1)
    with φ_DH = θj + εj θj+1 + εj εj+1 θj+2, ε = cos α (Rx(π) Rz(θ) = Rz(−θ) Rx(π)),
    and φ_DH = sign_j φ + (oj + εj oj+1 + εj εj+1 oj+2) for the PoE angle sum
    φ = qj + σ qj+1 + σ' qj+2 about k_j (σ = k_j·k_j+1, σ' = k_j·k_j+2).  No
    other condition on the table: the rotation does not depend on a and d."""

    def __init__(self, robot: Robot, first: int):
        super().__init__(robot)
        rows = self.rows
        for i, row in enumerate(rows):
            if row.type != REVOLUTE:
                raise RobotError(self.src, f"dh joint {i + 1}", "the dh IK formulation needs revolute joints")
        for i in (first, first + 1):
            if sp.sin(rows[i].alpha) != 0:
                raise RobotError(self.src, f"dh joint {i + 1}", f"the dh IK formulation needs alpha{i + 1} = 0 "
                                 f"or pi (axes {first + 1}, {first + 2}, {first + 3} parallel in D-H form)")
        self.first = first
        self.eps = [int(sp.cos(rows[i].alpha)) for i in (first, first + 1)]
        e1, e2 = self.eps
        #: α of the folded rotation Rz(φ_DH) Rx(α_fold) of the three parallel rows
        self.alpha_fold = rows[first].alpha + rows[first + 1].alpha + rows[first + 2].alpha
        self.phi_offset = rows[first].offset + e1 * rows[first + 1].offset + e1 * e2 * rows[first + 2].offset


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
    inv = b.s(1 / Max(s5, WRIST_FREE_TOL))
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

"""The closed-form IK of a plan as sympy formulas to typeset and to evaluate.

For every step of an IK plan (derive/ik/plan.py) the quantities its
subproblem takes, written in the target's entries and the angles found
before, and the angle formula itself:

- the target ``T`` enters as the symbols ``r_ij`` (its rotation) and ``t_x,
  t_y, t_z``; the set-up defines ``R(g_1) = R_T R_M^T`` (entries ``g_ij``) and
  ``w = g_1 p`` for the point ``p`` of the family (wrist centre or ``p_56``);
- an angle found is available to the later steps as ``c_i = cos θ_i``,
  ``s_i = sin θ_i`` (the angle sum φ as ``c_φ, s_φ``);
- SP1 ``R(k, θ) x = z``: ``θ = atan2(kᵀ(x × z), xᵀz − (kᵀx)(kᵀz))``;
  SP3/SP4 ``A cos θ + B sin θ = E``: ``θ = atan2(B, A) ± atan2(√(A² + B² − E²), E)``;
  SP2 the point ``z = α k_a + β k_b ± γ (k_a × k_b)`` and two SP1.

Each :class:`Def` binds a symbol to an expression in the symbols defined
before it, each :class:`Angle` an angle in them and the step's branch sign
(``FormulaStep.sign``, +1 or −1, printed ±); the document prints exactly these
objects and tests evaluate them.
Families: both spherical-wrist ones, the two three-parallel ones, their
reversed chains (the inner family's formulas on the reversed arm for the
target ``T⁻¹``), and near-ideal arms (the ideal arm's formulas; the solutions
are then polished, :mod:`derive.ik.near`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..ik.families.base import (FAMILY_FIRST_THREE_PARALLEL, FAMILY_INTERSECTING, FAMILY_PARALLEL,
                                FAMILY_THREE_PARALLEL)


@dataclass
class Def:
    symbol: sp.Symbol
    expr: object


@dataclass
class Angle:
    joint: object  # 1-based joint number of the chain the formulas are for, or "phi"
    expr: object  # the angle, in the symbols defined before and the step's sign
    parts: tuple = None  # (base, dev) of expr = base + sign · dev, printed θ = base ± dev


@dataclass
class FormulaStep:
    name: str  # the plan step's name
    defs: list = field(default_factory=list)  # [Def | (tex heading, [Def])]
    angles: list = field(default_factory=list)  # [Angle]
    text: str = ""  # LaTeX sentence before the formulas
    sign: sp.Symbol = None  # the step's branch sign (+1 or -1 per branch), or None


@dataclass
class Formulas:
    steps: list
    names: dict  # Symbol -> LaTeX
    pose: tuple  # (3x3 rotation symbols, 3 translation symbols) of the target T
    #: for a reversed plan: the chain's joint j is the arm's joint 7 - j; the formulas
    #: are in the reversed chain's numbers (printed θ'_j) for the target T⁻¹
    reversed: bool = False
    angle_symbols: dict = field(default_factory=dict)  # joint or "phi" -> (θ, c, s) symbols

    def arm_joint(self, j):
        return 7 - j if self.reversed else j


def dot(a, b):
    return sp.expand(sum(x * y for x, y in zip(a, b)))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def add(a, b):
    return tuple(sp.expand(x + y) for x, y in zip(a, b))


def sub(a, b):
    return tuple(sp.expand(x - y) for x, y in zip(a, b))


def scale(s, v):
    return tuple(sp.expand(s * x) for x in v)


def rot(k, c, s, v):
    """R(k, θ) v = (kᵀv) k + c (v − (kᵀv) k) + s (k × v), with (c, s) = (cos θ, sin θ)."""
    kv = dot(k, v)
    kxv = cross(k, v)
    return tuple(sp.expand(kv * ki + c * (vi - kv * ki) + s * xi) for ki, vi, xi in zip(k, v, kxv))


def matvec(M, v):
    return tuple(sp.expand(sum(M[i][j] * v[j] for j in range(3))) for i in range(3))


def matTvec(M, v):
    return tuple(sp.expand(sum(M[j][i] * v[j] for j in range(3))) for i in range(3))


def _trivial(e):
    e = sp.sympify(e)
    return e.is_Number or e.is_Symbol or (e.is_Mul and len(e.args) == 2 and e.args[0] == -1
                                           and e.args[1].is_Symbol)


class _Builder:
    def __init__(self, prime=False):
        self.names = {}
        self.steps = []
        self.cur = None
        self.count = 0
        self.prime = prime
        self.cs = {}

    def step(self, name, text=""):
        self.cur = FormulaStep(name, text=text)
        self.steps.append(self.cur)

    def sym(self, tex):
        self.count += 1
        s = sp.Symbol(f"v{self.count}", real=True)
        self.names[s] = tex
        return s

    def scalar(self, tex, e, keep=False):
        """``tex = e`` as a definition (its symbol), or ``e`` itself when it is short."""
        e = sp.expand(e)
        if _trivial(e) and not keep:
            return e
        s = self.sym(tex)
        self.cur.defs.append(Def(s, e))
        return s

    def vector(self, tex, v):
        """A vector: each component that is not short gets the symbol ``(tex)_x`` …"""
        base = tex if len(tex) == 1 else "(" + tex + ")"
        return tuple(self.scalar(f"{base}_{{{c}}}", e) for c, e in zip("xyz", v))

    def angle(self, joint, expr, parts=None):
        self.cur.angles.append(Angle(joint, expr, parts))
        return self.angle_cs(joint)

    def sign(self):
        s = sp.Symbol(f"pm{len(self.steps)}", real=True)
        self.names[s] = r"\pm"
        self.cur.sign = s
        return s

    def theta(self, joint):
        self.angle_cs(joint)
        return self.cs[joint][0]

    def angle_cs(self, joint):
        """(c, s) = (cos θ, sin θ) of ``joint`` as symbols."""
        if joint not in self.cs:
            idx = r"\varphi" if joint == "phi" else (f"{joint}'" if self.prime else str(joint))
            th = sp.Symbol(f"theta_{joint}", real=True)
            c = sp.Symbol(f"c_{joint}", real=True)
            s = sp.Symbol(f"s_{joint}", real=True)
            self.names[th] = r"\varphi" if joint == "phi" else rf"\theta_{{{idx}}}"
            self.names[c], self.names[s] = f"c_{{{idx}}}", f"s_{{{idx}}}"
            self.cs[joint] = (th, c, s)
        return self.cs[joint][1:]

    # the subproblems -------------------------------------------------------

    def note(self, text):
        self.cur.text = (self.cur.text + " " + text).strip()

    def sp1(self, joint, k, x, z, xname="x", zname="z"):
        """R(k, θ) x = z."""
        self.note(rf"SP1 with $k = {_vtex(k)}$, $\theta = \operatorname{{atan2}}\bigl(k^T (x \times z),\ "
                  r"x^T z - (k^T x)(k^T z)\bigr)$:")
        X = self.vector(xname, x)
        Z = self.vector(zname, z)
        Y = dot(k, cross(X, Z))
        C = sp.expand(dot(X, Z) - dot(k, X) * dot(k, Z))
        return self.angle(joint, sp.atan2(Y, C))

    def _two(self, joint, A, B, E):
        self.note(r"$A \cos\theta + B \sin\theta = E$, $\Delta = A^2 + B^2 - E^2$:")
        A = self.scalar("A", A)
        B = self.scalar("B", B)
        E = self.scalar("E", E, keep=True)
        D = self.scalar(r"\Delta", A ** 2 + B ** 2 - E ** 2, keep=True)
        base, dev = sp.atan2(B, A), sp.atan2(sp.sqrt(D), E)
        return self.angle(joint, base + self.sign() * dev, (base, dev))

    def sp3(self, joint, k, u, v, delta2):
        """‖R(k, θ) u − v‖² = δ² as A cos θ + B sin θ = E."""
        kpu = sub(u, scale(dot(k, u), k))
        kpv = sub(v, scale(dot(k, v), k))
        A = dot(kpu, kpv)
        B = dot(v, cross(k, u))
        C = sp.expand(dot(k, u) * dot(k, v))
        d2 = self.scalar(r"\delta^2", delta2, keep=True)
        return self._two(joint, A, B, (dot(u, u) + dot(v, v) - d2) / 2 - C)

    def sp4(self, joint, h, k, p, d):
        """hᵀ R(k, θ) p = d as A cos θ + B sin θ = E."""
        kp = dot(k, p)
        A = sp.expand(dot(h, p) - dot(h, k) * kp)
        B = dot(h, cross(k, p))
        return self._two(joint, A, B, d - dot(h, k) * kp)

    def sp2(self, ja, jb, ka, kb, x, y):
        """R(k_a, θ_a) R(k_b, θ_b) x = y: returns the (c, s) of θ_a and θ_b."""
        self.note(rf"SP2 with $k_a = {_vtex(ka)}$, $k_b = {_vtex(kb)}$: $z = \alpha k_a + \beta k_b \pm \gamma\, "
                  r"(k_a \times k_b)$, $\theta_b = \operatorname{SP1}(k_b, x, z)$, "
                  r"$\theta_a = \operatorname{SP1}(k_a, z, y)$:")
        X = self.vector("x", x)
        Y = self.vector("y", y)
        kap = dot(ka, kb)
        n = cross(ka, kb)
        al = self.scalar(r"\alpha", (kap * dot(kb, X) - dot(ka, Y)) / (kap ** 2 - 1))
        be = self.scalar(r"\beta", (kap * dot(ka, Y) - dot(kb, X)) / (kap ** 2 - 1))
        g2 = self.scalar(r"\gamma^2", (dot(X, X) - al ** 2 - be ** 2 - 2 * kap * al * be) / dot(n, n), keep=True)
        gam = self.scalar(r"\gamma", sp.sqrt(g2), keep=True)
        pm = self.sign()  # the branch: z = α k_a + β k_b ± γ (k_a × k_b)
        Z = self.vector("z", tuple(a_ + pm * gam * ni for a_, ni in zip(add(scale(al, ka), scale(be, kb)), n)))
        # θ_b = SP1(k_b, x, z), θ_a = SP1(k_a, z, y), both with the ± of z
        yb = dot(kb, cross(X, Z))
        xb = sp.expand(dot(X, Z) - dot(kb, X) * dot(kb, Z))
        ya = dot(ka, cross(Z, Y))
        xa = sp.expand(dot(Z, Y) - dot(ka, Z) * dot(ka, Y))
        return self.angle(ja, sp.atan2(ya, xa)), self.angle(jb, sp.atan2(yb, xb))

    def chain(self, tex, v, rots):
        """v rotated by each (k, c, s) in turn, every intermediate named ``tex^{(i)}``."""
        for i, (k, c, s) in enumerate(rots):
            v = rot(k, c, s, v)
            if i < len(rots) - 1:
                v = self.vector(f"{tex}^{{({i + 1})}}", v)
        return v


def _vtex(v):
    from .latex_ik import fmt_number
    return "(" + ", ".join(sp.latex(x) if sp.sympify(x).free_symbols else fmt_number(x) for x in v) + ")"


def _exact(robot):
    from ..algebra.quaternion import to_matrix
    from ..fk import _meet
    k = [tuple(sp.sympify(x) for x in j.axis) for j in robot.joints]
    p = [tuple(sp.sympify(x) for x in j.point) for j in robot.joints]
    MR = to_matrix(robot.home_orientation).applyfunc(lambda e: sp.nsimplify(sp.expand(e)))
    Mt = tuple(sp.sympify(x) for x in robot.home_position)
    L = robot.length_scale()
    return k, p, MR, Mt, lambda i, j: _meet(robot, i, j, L)


def formulas(plan, robot) -> Formulas:
    """The :class:`Formulas` of ``plan`` (``derive.ik.plan.plan(robot)``) for
    ``robot`` (symbolic or numeric, as the document)."""
    if plan.idealisation is not None:
        robot = plan.idealisation.robot
    reversed_ = plan.inner is not None
    family = plan.inner.family if reversed_ else plan.family
    if reversed_:
        from ..ik.reverse import reversed_robot
        robot = reversed_robot(robot)
    b = _Builder(prime=reversed_)
    rs = [[sp.Symbol(f"r{i}{j}", real=True) for j in (1, 2, 3)] for i in (1, 2, 3)]
    ts = tuple(sp.Symbol(f"t_{c}", real=True) for c in "xyz")
    for i in range(3):
        for j in range(3):
            b.names[rs[i][j]] = f"r_{{{i + 1}{j + 1}}}"
    for c, s in zip("xyz", ts):
        b.names[s] = f"t_{{{c}}}"
    k, p, MR, Mt, meet = _exact(robot)
    b.step("target", r"$R(g_1) = R_T R_M^T = (g_{ij})$ and $w = R(g_1)\,p + t - R(g_1)\,t_M$ for the point "
           r"$p$ of the set-up:" if not reversed_ else
           r"The reversed chain's target $T' = T^{-1}$, $R(g_1) = R'_T R_M^T$, $w = g_1 p$:")
    R, t = rs, ts
    if reversed_:
        # the reversed chain's target T' = T⁻¹: R' = R_Tᵀ, t' = −R_Tᵀ t
        R = [[b.scalar(f"r'_{{{i + 1}{j + 1}}}", rs[j][i]) for j in range(3)] for i in range(3)]
        t = b.vector("t'", tuple(-x for x in matTvec(rs, ts)))
    # R(g1) = R_T R_Mᵀ
    G = [[b.scalar(f"g_{{{i + 1}{j + 1}}}", sum(R[i][m] * MR[j, m] for m in range(3))) for j in range(3)]
         for i in range(3)]
    if family in (FAMILY_THREE_PARALLEL, FAMILY_FIRST_THREE_PARALLEL):
        pc = meet(4, 5)
    else:
        pc = meet(3, 4)
    pc = tuple(sp.sympify(x) for x in pc)
    # w = g1 pc = R_T R_Mᵀ (pc − t_M) + t
    v = tuple(sp.expand(x) for x in MR.T * sp.Matrix(sub(pc, Mt)))
    w = b.vector("w", add(matvec(R, v), t))
    if family in (FAMILY_INTERSECTING, FAMILY_PARALLEL):
        _spherical(b, family, k, p, G, w, pc, meet)
    elif family == FAMILY_THREE_PARALLEL:
        _three_parallel(b, k, p, G, w, pc)
    else:
        _first_three_parallel(b, k, p, G, w, pc)
    return Formulas(steps=b.steps, names=b.names, pose=(rs, ts), reversed=reversed_, angle_symbols=b.cs)


def _undo(b, tex, v, rots_cs_k):
    """v rotated back by the joints (k, c, s) in order (R(k, −θ))."""
    return b.chain(tex, v, [(k, c, -s) for k, c, s in rots_cs_k])


def _wrist(b, k, G, arm):
    """Spherical wrist: SP2 θ4, θ5 from R(k4, θ4) R(k5, θ5) k6 = R_w k6, then SP1 θ6."""
    k4, k5, k6 = k[3], k[4], k[5]
    (c1, s1), (c2, s2), (c3, s3) = arm
    b.step("theta4_theta5")
    b.note(r"$y = R_w k_6 = (R_1 R_2 R_3)^T R(g_1) k_6$, rotated back joint by joint ($y^{(i)}$);")
    y = _undo(b, "y", matvec(G, k6), [(k[0], c1, s1), (k[1], c2, s2), (k[2], c3, s3)])
    (c4, s4), (c5, s5) = b.sp2(4, 5, k4, k5, k6, y)
    b.step("theta6")
    v6 = cross(k6, k5)
    if all(x == 0 for x in v6):
        v6 = cross(k6, k4)
    b.note(rf"$x = v = {_vtex(v6)}$, $z = (R_1 \cdots R_5)^T R(g_1)\, v$ joint by joint ($z^{{(i)}}$);")
    z = _undo(b, "z", matvec(G, v6), [(k[0], c1, s1), (k[1], c2, s2), (k[2], c3, s3), (k4, c4, s4),
                                      (k5, c5, s5)])
    b.sp1(6, k6, v6, z)


def _spherical(b, family, k, p, G, w, pw, meet):
    k1, k2, k3 = k[0], k[1], k[2]
    p1, p2, p3 = p[0], p[1], p[2]
    if family == FAMILY_INTERSECTING:
        pb = tuple(sp.sympify(x) for x in meet(0, 1))
        b.step("theta3", r"$u = p_w - p_3$, $v = p_b - p_3$, $\delta^2 = \|w - p_b\|^2$;")
        tt = sub(w, pb)
        c3, s3 = b.sp3(3, k3, sub(pw, p3), sub(pb, p3), dot(tt, tt))
        b.step("theta1_theta2", r"$x = u$, $y = w - p_b$;")
        u = add(sub(p3, pb), rot(k3, c3, s3, sub(pw, p3)))
        (c1, s1), (c2, s2) = b.sp2(1, 2, k1, k2, u, tt)
    else:
        b.step("theta1", r"$h = k_2$, $k = -k_1$, $p = w - p_1$, $d = k_2^T (p_w - p_1)$;")
        c1, s1 = b.sp4(1, k2, scale(-1, k1), sub(w, p1), dot(k2, sub(pw, p1)))
        b.step("theta3", r"$a = p_1 + R(k_1, -\theta_1)(w - p_1)$, $\delta^2 = \|P(a - p_2)\|^2$;")
        P = lambda v: sub(v, scale(dot(k2, v), k2))  # noqa: E731
        a = b.vector("a", add(p1, rot(k1, c1, -s1, sub(w, p1))))
        ap = P(sub(a, p2))
        c3, s3 = b.sp3(3, k3, P(sub(pw, p3)), P(sub(p2, p3)), dot(ap, ap))
        b.step("theta2", r"$x = b - p_2$, $z = a - p_2$, $b = p_3 + R(k_3, \theta_3)(p_w - p_3)$;")
        bb = add(p3, rot(k3, c3, s3, sub(pw, p3)))
        c2, s2 = b.sp1(2, k2, sub(bb, p2), sub(a, p2))
    _wrist(b, k, G, ((c1, s1), (c2, s2), (c3, s3)))


def _parallel_start(k, p, p56, first):
    """(p4 the foot of p_56 on axis 4, σ of the two parallel axes after ``first``
    (0-based) relative to it) for the three-parallel families."""
    p4 = add(p[3], scale(dot(k[3], sub(p56, p[3])), k[3]))
    return p4, [1 if float(dot(k[first], k[j])) > 0 else -1 for j in (first + 1, first + 2)]


def _three_parallel(b, k, p, G, w, p56):
    k1, k2, k3, k4, k5, k6 = k
    p1, p2, p3 = p[0], p[1], p[2]
    p4, (s3g, s4g) = _parallel_start(k, p, p56, 1)
    b.step("theta1", r"$h = k_2$, $k = -k_1$, $p = w - p_1$, $d = k_2^T (p_{56} - p_1)$;")
    c1, s1 = b.sp4(1, k2, scale(-1, k1), sub(w, p1), dot(k2, sub(p56, p1)))
    b.step("theta5", r"$h = k_2$, $k = k_5$, $p = k_6$, $d = k_2^T y$, $y = R(k_1, -\theta_1) R(g_1) k_6$;")
    zw = _undo(b, "y", matvec(G, k6), [(k1, c1, s1)])  # R_w k6
    c5, s5 = b.sp4(5, k2, k5, k6, dot(k2, zw))
    b.step("theta6", r"$x = R(g_1)^T R(k_1, \theta_1) k_2$, $z = R(k_5, -\theta_5) k_2$;")
    x = matTvec(G, rot(k1, c1, s1, k2))  # R_wᵀ k2 = R_gᵀ R1 k2
    c6, s6 = b.sp1(6, k6, x, rot(k5, c5, -s5, k2))
    e = cross(k2, k1)
    b.step("phi", rf"$x = e = k_2 \times k_1 = {_vtex(e)}$, $z = R(k_1, -\theta_1)\allowbreak R(g_1)\allowbreak R(k_6, -\theta_6)"
           r"\allowbreak R(k_5, -\theta_5)\, e$ ($z^{(i)}$ from the right);")
    z = b.vector("z^{(2)}", _undo(b, "z", e, [(k5, c5, s5), (k6, c6, s6)]))
    z = b.vector("z^{(3)}", matvec(G, z))
    cp, sp_ = b.sp1("phi", k2, e, rot(k1, c1, -s1, z))
    b.step("theta3", r"$a_4 = p_1 + R(k_1, -\theta_1)(w - p_1) - R(k_2, \varphi)(p_{56} - p_4)$, "
           r"$u = P(p_4 - p_3)$, $v = P(p_2 - p_3)$, $\delta^2 = \|P(a_4 - p_2)\|^2$;")
    a4 = b.vector("a_4", sub(add(p1, rot(k1, c1, -s1, sub(w, p1))), rot(k2, cp, sp_, sub(p56, p4))))
    _plane(b, k2, k3, (p2, p3, p4), a4, "a_4", (2, 3, 4), s3g, s4g)


def _plane(b, kp, ke, pts, target, tname, joints, sig_e, sig_l):
    """The three-parallel families' plane: SP3 for the elbow joint ``je`` (axis
    ``ke``), SP1 for ``ja`` about the parallel direction ``kp`` taking the point
    ``pf`` to ``target``, the last joint ``jl`` from the angle sum
    (θ_l = σ_l (φ − θ_a − σ_e θ_e)); ``pts`` = (p_a, p_e, p_f)."""
    pa, pe, pf = pts
    ja, je, jl = joints
    P = lambda v: sub(v, scale(dot(kp, v), kp))  # noqa: E731
    tp = P(sub(target, pa))
    ce, se = b.sp3(je, ke, P(sub(pf, pe)), P(sub(pa, pe)), dot(tp, tp))
    # p_f is the point of axis jl (p_4, p_3)
    b.step(f"theta{ja}", rf"$x = b - p_{ja}$, $z = {tname} - p_{ja}$, $b = p_{je} + R(k_{je}, \theta_{je})"
           rf"(p_{jl} - p_{je})$;")
    bb = add(pe, rot(ke, ce, se, sub(pf, pe)))
    b.sp1(ja, kp, sub(bb, pa), sub(target, pa))
    b.step(f"theta{jl}", r"The angle sum gives the last angle:")
    b.angle(jl, sig_l * (b.theta("phi") - b.theta(ja) - sig_e * b.theta(je)))


def _first_three_parallel(b, k, p, G, w, p56):
    k1, k2, k3, k4, k5, k6 = k
    p1, p2, p3 = p[0], p[1], p[2]
    p4, (s2g, s3g) = _parallel_start(k, p, p56, 0)
    b.step("theta4", r"$h = k_1$, $k = k_4$, $p = p_{56} - p_4$, $d = k_1^T (w - p_4)$;")
    c4, s4 = b.sp4(4, k1, k4, sub(p56, p4), dot(k1, sub(w, p4)))
    b.step("theta6", r"$h = R(g_1)^T k_1$, $k = -k_6$, $p = k_5$, $d = (R(k_4, -\theta_4) k_1)^T k_5$;")
    h = b.vector("h", matTvec(G, k1))  # R_gᵀ k1
    a = rot(k4, c4, -s4, k1)  # R4ᵀ k1
    c6, s6 = b.sp4(6, h, scale(-1, k6), k5, dot(a, k5))
    b.step("theta5", r"$x = R(k_6, \theta_6)\, h$, $z = R(k_4, -\theta_4) k_1$;")
    c5, s5 = b.sp1(5, k5, rot(k6, c6, s6, h), a)
    e = cross(k1, k4)
    b.step("phi", rf"$x = e = k_1 \times k_4 = {_vtex(e)}$, $z = R(g_1)\allowbreak R(k_6, -\theta_6)\allowbreak R(k_5, -\theta_5)"
           r"\allowbreak R(k_4, -\theta_4)\, e$ ($z^{(i)}$ from the right);")
    z = b.vector("z^{(3)}", _undo(b, "z", e, [(k4, c4, s4), (k5, c5, s5), (k6, c6, s6)]))
    cp, sp_ = b.sp1("phi", k1, e, matvec(G, z))
    b.step("theta2", r"$b_3 = w - R(k_1, \varphi)(R(k_4, \theta_4)(p_{56} - p_4) + p_4 - p_3)$, "
           r"$u = P(p_3 - p_2)$, $v = P(p_1 - p_2)$, $\delta^2 = \|P(b_3 - p_1)\|^2$;")
    off = add(rot(k4, c4, s4, sub(p56, p4)), sub(p4, p3))
    b3 = b.vector("b_3", sub(w, rot(k1, cp, sp_, off)))
    _plane(b, k1, k2, (p1, p2, p3), b3, "b_3", (1, 2, 3), s2g, s3g)

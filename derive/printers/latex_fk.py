"""The forward kinematics as equations to read: each formulation's chain, its
factors and the pose in closed form, built from the symbolic FK algebra
(:mod:`derive.algebra`), not from the CSE'd program.

Every expression is a sympy object over the display symbols of :class:`Angles`
(``c_i = cos θ_i``, ``s_i = sin θ_i``, ``ĉ_i = cos(θ_i/2)``, ``ŝ_i = sin(θ_i/2)``,
angle sums ``c_{23} = cos(θ_2 + θ_3)`` …) and the robot's parameters, so a test
can evaluate exactly what is typeset (:meth:`Angles.values`).

Reading aids, each a rewrite that keeps the value:

- ``s_i² → 1 − c_i²`` (a normal form: products such as ``c_i² + s_i²`` collapse);
- ``c_i c_j − s_i s_j → c_{ij}`` and the like, for any two angles (or sums) present;
- common factors pulled out (``sympy.factor``, kept only when it is not longer);
- in half angles, the position (even in every ``(ĉ_i, ŝ_i)``) is rewritten in
  full angles by ``ĉ² = (1 + c)/2``, ``ŝ² = (1 − c)/2``, ``ĉ ŝ = s/2``.

Chains of five or more joints are split after joint 3 into two named partial
products (the arm ``1…3`` and the wrist ``4…n`` with the home pose), each
defined once; the pose is their product.
"""
from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass, field

import sympy as sp

from ..algebra import dualquat as dq
from ..algebra import quaternion as qa
from ..algebra.se3 import dh_matrix, numeric_cos_sin, rodrigues

#: chains with at least this many joints are split into arm (1..SPLIT) and wrist
SPLIT_FROM = 5
SPLIT = 3
#: sums longer than this are not given to sympy.factor (slow there, and a long
#: sum rarely factors; common factors of all terms are still pulled out)
FACTOR_TERMS = 24


class Angles:
    """Display symbols for the joint angles' cosines and sines, full and half,
    and for the sums of angles the rewriting introduces."""

    def __init__(self, robot):
        self.n = robot.n
        self.revolute = [j.revolute for j in robot.joints]
        self.q = [sp.Symbol(f"qvar{i + 1}", real=True) for i in range(self.n)]
        self.tex = {}
        self.keys = {}  # (key, half) -> (c, s); key = ((i, sign), ...) 0-based
        for i in range(self.n):
            self.tex[self.q[i]] = (rf"\theta_{{{i + 1}}}" if self.revolute[i] else rf"d_{{{i + 1}}}")
            if self.revolute[i]:
                self.pair(((i, 1),), False)
                self.pair(((i, 1),), True)

    def pair(self, key, half):
        if (key, half) not in self.keys:
            tag = "".join(("" if k == 0 or sg > 0 else "m") + str(i + 1) for k, (i, sg) in enumerate(key))
            sub = "".join(("" if k == 0 else ("+" if sg > 0 else "-")) + str(i + 1)
                          for k, (i, sg) in enumerate(key))
            if len(key) > 1 and all(sg > 0 for _, sg in key) and all(i < 9 for i, _ in key):
                sub = "".join(str(i + 1) for i, _ in key)
            pre = "h" if half else ""
            c = sp.Symbol(f"cos{pre}{tag}", real=True)
            s = sp.Symbol(f"sin{pre}{tag}", real=True)
            hat = (lambda x: rf"\hat{{{x}}}") if half else (lambda x: x)
            self.tex[c] = rf"{hat('c')}_{{{sub}}}"
            self.tex[s] = rf"{hat('s')}_{{{sub}}}"
            self.keys[(key, half)] = (c, s)
        return self.keys[(key, half)]

    def full(self, i):
        return self.pair(((i, 1),), False)

    def half(self, i):
        return self.pair(((i, 1),), True)

    def angle(self, key, half):
        a = sum(sg * self.q[i] for i, sg in key)
        return a / 2 if half else a

    def values(self, q):
        """{symbol: float} for joint values ``q`` (every symbol made so far)."""
        import math
        out = {self.q[i]: float(q[i]) for i in range(self.n)}
        for (key, half), (c, s) in self.keys.items():
            a = sum(sg * float(q[i]) for i, sg in key) / (2 if half else 1)
            out[c], out[s] = math.cos(a), math.sin(a)
        return out

    def definitions(self, half):
        """The symbols in use as (latex symbol, latex definition) for the legend."""
        out = []
        for (key, h), (c, s) in self.keys.items():
            if h != half:
                continue
            ang = " + ".join(rf"\theta_{{{i + 1}}}" for i, _ in key) if all(sg > 0 for _, sg in key) else \
                "".join(("" if k == 0 else (" + " if sg > 0 else " - ")) + rf"\theta_{{{i + 1}}}"
                        for k, (i, sg) in enumerate(key))
            if half:
                ang = rf"\tfrac{{{ang}}}{{2}}" if len(key) == 1 else rf"\tfrac{{1}}{{2}}({ang})"
            out.append((self.tex[c], rf"\cos {ang}" if len(key) == 1 and not half else rf"\cos({ang})"
                        if len(key) > 1 else rf"\cos {ang}"))
            out.append((self.tex[s], rf"\sin {ang}" if len(key) == 1 and not half else rf"\sin({ang})"
                        if len(key) > 1 else rf"\sin {ang}"))
        return out

    # -- rewriting ------------------------------------------------------------------

    def _pairs(self, half):
        return [(k, cs) for (k, h), cs in self.keys.items() if h == half]

    def reduce_squares(self, e, half):
        """s² -> 1 - c² for every (c, s) pair of the given kind."""
        e = sp.expand(e)
        subs = {}
        for _, (c, s) in self._pairs(half):
            subs[s] = (c, s)
        gens = [s for s in subs if e.has(s)]
        if not gens:
            return e
        terms = sp.Add.make_args(e)
        out = []
        for t in terms:
            f = sp.Integer(1)
            for fac in sp.Mul.make_args(t):
                base, ex = fac.as_base_exp()
                if base in subs and ex.is_Integer and ex >= 2:
                    c, s = subs[base]
                    f *= (1 - c ** 2) ** (int(ex) // 2) * s ** (int(ex) % 2)
                else:
                    f *= fac
            out.append(f)
        return sp.expand(sp.Add(*out))

    def rewrite_sums(self, e, half):
        """c_a c_b ∓ s_a s_b -> cos(a ± b), c_a s_b ± s_a c_b -> sin(a ± b)."""
        from ..fk import _rewrite_pair
        e = sp.expand(e)
        changed = True
        while changed:
            changed = False
            present = [(k, cs) for k, cs in self._pairs(half) if e.has(cs[0]) or e.has(cs[1])]
            for (ka, (ca, sa)), (kb, (cb, sb)) in itertools.combinations(present, 2):
                if {i for i, _ in ka} & {i for i, _ in kb}:
                    continue
                if sp.Poly(e, ca, sa, cb, sb).total_degree() > 8:
                    continue

                def make(sign, ka=ka, kb=kb):
                    key = tuple(sorted(ka + tuple((i, sign * sg) for i, sg in kb)))
                    if key[0][1] < 0:  # first angle with +: cos(-x) = cos x, sin(-x) = -sin x
                        raise _Negative
                    return self.pair(key, half)
                try:
                    new = _rewrite_pair(e, ca, sa, cb, sb, make)
                except _Negative:
                    new = None
                if new is not None:
                    e = self.reduce_squares(new, half)
                    changed = True
                    break
        return e

    def tidy(self, e, half=False):
        e = self.reduce_squares(e, half)
        e = self.rewrite_sums(e, half)
        return shortest(e)

    def half_to_full(self, e):
        """A polynomial even in every (ĉ_i, ŝ_i) in full angles; None if it is not."""
        e = sp.expand(e)
        hs = {}
        for i in range(self.n):
            if self.revolute[i]:
                hs[i] = self.half(i)
        gens = [g for i in hs for g in hs[i]]
        if not gens:
            return e
        poly = sp.Poly(e, *gens)
        out = []
        for monom, coeff in poly.terms():
            t = coeff
            for k, i in enumerate(hs):
                a, b = monom[2 * k], monom[2 * k + 1]
                if (a + b) % 2:
                    return None
                c, s = self.full(i)
                if a % 2:
                    t *= s / 2
                    a, b = a - 1, b - 1
                t *= ((1 + c) / 2) ** (a // 2) * ((1 - c) / 2) ** (b // 2)
            out.append(t)
        return sp.expand(sp.Add(*out))


class _Negative(Exception):
    pass


def shortest(e):
    """``e`` with its common factors pulled out, if that is not longer."""
    e = sp.expand(e)
    cands = [e]
    if len(sp.Add.make_args(e)) <= FACTOR_TERMS:
        try:
            cands.append(sp.factor(e))
        except (sp.PolynomialError, ValueError, TypeError):
            pass
    cands.append(sp.factor_terms(e))
    best = min(cands, key=lambda x: (sp.count_ops(x), len(str(x))))
    return _coeff_inside(best)


def _coeff_inside(e):
    """1/20000 (8500 c_1 + …) -> (0.425 c_1 + …): a fractional numeric factor goes
    back into the sum it was pulled from (lengths read as the robot file has them)."""
    if not e.is_Mul:
        return e
    c, rest = e.as_coeff_Mul()
    if not (c.is_Rational and not c.is_Integer):
        return e
    facs = list(sp.Mul.make_args(rest))
    adds = [f for f in facs if f.is_Add]
    if not adds:
        return e
    f = adds[0]
    facs.remove(f)
    return sp.Mul(*facs, sp.expand(c * f))


# ---------------------------------------------------------------------------
# the equations of one formulation

@dataclass
class Equation:
    """``lhs = rhs`` with ``lhs`` LaTeX and ``rhs`` a sympy expression (or a
    matrix / tuple of them); ``symbol`` names it when later equations use it."""
    lhs: str
    rhs: object
    syms: tuple = ()  # the symbols naming the components of rhs (named parts)


@dataclass
class FKEquations:
    form: str
    half: bool  # factors in half angles
    chain: str  # LaTeX of the chain product
    factor_note: str  # LaTeX: how one factor is written
    factors: list  # [Equation] one per joint (and M)
    parts: list  # [Equation] named partial products (definitions, in order)
    pose: list  # [Equation] x, y, z and the rotation (quaternion or matrix entries)
    rotation_note: str = ""
    angles: Angles = None
    definitions: list = field(default_factory=list)  # [(symbol, expr)] for evaluation, in order
    position: tuple = ()  # (x, y, z) expressions
    quaternion: tuple = ()  # (w, x, y, z) expressions or ()
    matrix: tuple = ()  # 3x3 nested tuples of expressions or ()


def moment(p, d):
    return tuple(sp.simplify(x) for x in sp.Matrix(p).cross(sp.Matrix(d)))


def _groups(n):
    if n >= SPLIT_FROM:
        return [list(range(SPLIT)), list(range(SPLIT, n))]
    return [list(range(n))]


def _rng(g):
    return f"{g[0] + 1}" if len(g) == 1 else f"{g[0] + 1}{g[-1] + 1}" if g[-1] < 9 else \
        f"{g[0] + 1}\\ldots {g[-1] + 1}"


def _qsyms(tag):
    return tuple(sp.Symbol(f"{tag}_{c}", real=True) for c in "wxyz")


def _msyms(tag):
    return tuple(tuple(sp.Symbol(f"{tag}_{i}{j}", real=True) for j in (1, 2, 3)) for i in (1, 2, 3))


def _names(tex, syms, base):
    for s, c in zip(syms, "wxyz"):
        tex[s] = rf"{base}_{{{c}}}"


def _mnames(tex, syms, base):
    for i, row in enumerate(syms, 1):
        for j, s in enumerate(row, 1):
            tex[s] = rf"{base}_{{{i}{j}}}"


@functools.lru_cache(maxsize=32)
def fk_equations(robot, form: str) -> FKEquations:
    """The equations of formulation ``form`` for ``robot`` (symbolic or numeric
    as given: pass ``robot.numeric()`` for numbers)."""
    A = Angles(robot)
    if form in ("poe", "dh"):
        return _matrix_form(robot, A, form)
    if form == "quaternion":
        return _quaternion_form(robot, A)
    if form == "dualquat":
        return _dualquat_form(robot, A)
    raise ValueError(f"unknown formulation {form!r}")


def _joint_matrix(robot, A, i):
    """exp(ξ̂_i θ_i) = [R_i, (I − R_i) p_i; 0 1] (revolute), [I, d_i θ_i; 0 1] (prismatic)."""
    j = robot.joints[i]
    T = sp.eye(4)
    if j.revolute:
        R = rodrigues(j.axis, *A.full(i)).applyfunc(sp.expand)
        T[:3, :3] = R
        T[:3, 3] = ((sp.eye(3) - R) * sp.Matrix(j.point)).applyfunc(sp.expand)
    else:
        T[:3, 3] = sp.Matrix(j.axis) * A.q[i]
    return T


def _home_matrix(robot):
    T = sp.eye(4)
    T[:3, :3] = qa.to_matrix(robot.home_orientation).applyfunc(sp.expand)
    T[:3, 3] = sp.Matrix(robot.home_position)
    return T


def _dh_link(robot, A, i):
    row = robot.dh.rows[i]
    from ..loaders.dh import dh_variable_values
    theta, d = dh_variable_values(row, A.q[i])
    if row.type == "revolute":
        c, s = A.full(i)
        co, so = numeric_cos_sin(row.offset)
        ss = row.sign * s
        ct, st = c * co - ss * so, ss * co + c * so
        return dh_matrix(robot.dh.convention, theta, d, row.a, row.alpha, ct, st).applyfunc(sp.expand)
    return dh_matrix(robot.dh.convention, theta, d, row.a, row.alpha).applyfunc(sp.expand)


def _tidy_matrix(A, T, half=False):
    return T.applyfunc(lambda e: A.tidy(e, half))


def _matrix_form(robot, A, form):
    n = robot.n
    groups = _groups(n)
    if form == "dh":
        tab = robot.dh
        mats = [_dh_link(robot, A, i) for i in range(n)]
        base = sp.eye(4) if tab.base is None else sp.Matrix(tab.base)
        tool = sp.eye(4) if tab.tool is None else sp.Matrix(tab.tool)
        conv = (r"R_z(\vartheta_i)\,T_z(d_i)\,T_x(a_i)\,R_x(\alpha_i)" if tab.convention == "standard"
                else r"R_x(\alpha_{i-1})\,T_x(a_{i-1})\,R_z(\vartheta_i)\,T_z(d_i)")
        chain = (("T_B\\," if tab.base is not None else "") + "A_1(\\theta_1) A_2(\\theta_2) \\cdots "
                 f"A_{{{n}}}(\\theta_{{{n}}})" + ("\\,T_E" if tab.tool is not None else ""))
        note = (rf"$A_i = {conv}$ ({tab.convention} D-H), with $\vartheta_i$ the D-H angle of joint $i$ "
                r"($\vartheta_i = \pm\theta_i + $ offset, table above) and $c_i = \cos\theta_i$, "
                r"$s_i = \sin\theta_i$.")
        names = [rf"A_{{{i + 1}}}" for i in range(n)]
    else:
        mats = [_joint_matrix(robot, A, i) for i in range(n)]
        base, tool = sp.eye(4), _home_matrix(robot)
        chain = " ".join(rf"e^{{\hat\xi_{{{i + 1}}}\theta_{{{i + 1}}}}}" for i in range(n)) + r"\, M"
        note = (r"$e^{\hat\xi_i\theta_i} = \left[\begin{smallmatrix} R_i & (I - R_i)\,p_i \\ 0 & 1"
                r"\end{smallmatrix}\right]$ "
                r"with Rodrigues' $R_i = I + s_i [d_i]_\times + (1 - c_i)[d_i]_\times^2$, "
                r"$c_i = \cos\theta_i$, $s_i = \sin\theta_i$; prismatic: "
                r"$\left[\begin{smallmatrix} I & d_i\,\theta_i \\ 0 & 1\end{smallmatrix}\right]$; below, "
                r"each factor as its rotation $R$ and translation $t$.")
        names = [rf"e^{{\hat\xi_{{{i + 1}}}\theta_{{{i + 1}}}}}" for i in range(n)]
    factors = []
    for i, T in enumerate(mats):
        factors.append(Equation(names[i], (_tidy_matrix(A, T[:3, :3]), _tidy_matrix(A, T[:3, 3]))))
    if form == "poe" and (robot.home_orientation != (1, 0, 0, 0) or any(x != 0 for x in robot.home_position)):
        factors.append(Equation("M", (tool[:3, :3], tool[:3, 3])))
    parts, defs = [], []
    tex = A.tex
    prods = []
    for k, g in enumerate(groups):
        T = (base if k == 0 else sp.eye(4))
        for i in g:
            T = (T * mats[i]).applyfunc(sp.expand)
        if k == len(groups) - 1:
            T = (T * tool).applyfunc(sp.expand)
        prods.append(T)
    # the position: the last column of the product, nested from the tool end
    t = sp.Matrix([0, 0, 0, 1])
    for T in reversed(prods):
        t = (T * t).applyfunc(sp.expand)
    pos = tuple(A.tidy(t[i]) for i in range(3))
    if len(groups) == 1:
        full = prods[0]
        Rm = _tidy_matrix(A, full[:3, :3])
        matrix = tuple(tuple(Rm[i, j] for j in range(3)) for i in range(3))
        rot_eqs = [Equation("R", Rm)]
        rnote = ""
    else:
        syms = []
        for k, (g, T) in enumerate(zip(groups, prods)):
            tag = "Ra" if k == 0 else "Rb"
            ms = _msyms(tag)
            _mnames(tex, ms, "a" if k == 0 else "b")
            Rt = _tidy_matrix(A, T[:3, :3])
            lhs = (rf"R_{{{_rng(g)}}}" + (r"\,R_M" if k == len(groups) - 1 and form == "poe" else "")
                   if form == "poe" else rf"R_{{{_rng(g)}}}")
            parts.append(Equation(lhs, Rt, tuple(x for row in ms for x in row)))
            for i in range(3):
                for j in range(3):
                    defs.append((ms[i][j], Rt[i, j]))
            syms.append(ms)
        a, b = syms
        matrix = tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))
        rot_eqs = [Equation(r"R = (r_{ij})", None)]
        rnote = r"R = (a_{ij})(b_{ij}), \quad r_{ij} = a_{i1} b_{1j} + a_{i2} b_{2j} + a_{i3} b_{3j}"
    pose = [Equation("x", pos[0]), Equation("y", pos[1]), Equation("z", pos[2])]
    out = FKEquations(form=form, half=False, chain=rf"T(\theta) = {chain}", factor_note=note,
                      factors=factors, parts=parts, pose=pose + rot_eqs, angles=A, definitions=defs,
                      position=pos, matrix=matrix,
                      rotation_note=rnote)
    return out


def _q_factor(robot, A, i):
    j = robot.joints[i]
    z, one = sp.Integer(0), sp.Integer(1)
    if not j.revolute:
        return (one, z, z, z)
    return qa.axis_angle(j.axis, *A.half(i))


def _qprod(A, qs, half=True):
    acc = None
    for q in qs:
        acc = q if acc is None else tuple(sp.expand(x) for x in qa.qmul(acc, q))
    return tuple(A.tidy(x, half) for x in acc)


def _push(robot, A, move):
    """The tool origin carried from the tool end to the base, x <- move(i, x) for
    i = n … 1 starting at the home position, each step rewritten in full angles
    (the sandwich is even in (ĉ_i, ŝ_i)), then tidied."""
    x = tuple(robot.home_position)
    for i in reversed(range(robot.n)):
        x = tuple(sp.expand(e) for e in move(i, x))
        full = [A.half_to_full(e) for e in x]
        if all(f is not None for f in full):
            x = tuple(A.reduce_squares(f, False) for f in full)
    return tuple(A.tidy(e) for e in x)


def _position_from_half(A, t):
    out = []
    for x in t:
        f = A.half_to_full(x)
        out.append(A.tidy(f) if f is not None else A.tidy(x, True))
    return tuple(out)


def _quaternion_form(robot, A):
    n = robot.n
    groups = _groups(n)
    qM = tuple(robot.home_orientation)
    factors = []
    for i in range(n):
        factors.append(Equation(rf"q_{{{i + 1}}}", _q_factor(robot, A, i)))
    if qM != (1, 0, 0, 0):
        factors.append(Equation("q_M", qM))
    def move(i, x):  # q_i ⊗ (x − p_i) ⊗ q_i* + p_i
        j = robot.joints[i]
        if not j.revolute:
            return tuple(a + A.q[i] * d for a, d in zip(x, j.axis))
        r = _q_factor(robot, A, i)
        v = qa.qrotate(r, tuple(a - b for a, b in zip(x, j.point)))
        return tuple(a + b for a, b in zip(v, j.point))
    pos = _push(robot, A, move)
    parts, defs, quat, qnote = _quat_parts(robot, A, groups, qM)
    chain = (r"q = " + r" \otimes ".join(f"q_{{{i + 1}}}" for i in range(n))
             + (r" \otimes q_M" if qM != (1, 0, 0, 0) else ""))
    note = (r"$q_i = \hat c_i + \hat s_i\, d_i$ (a unit quaternion, $\hat c_i = \cos\tfrac{\theta_i}{2}$, "
            r"$\hat s_i = \sin\tfrac{\theta_i}{2}$); the position is the home position $p_M$ carried "
            r"from the tool end, $x_{n+1} = p_M$, $x_i = p_i + q_i \otimes (x_{i+1} - p_i) \otimes q_i^*$, "
            r"$t = x_1$ (each step written in full angles by $\hat c_i^2 = \tfrac{1 + c_i}{2}$, $\hat s_i^2 = \tfrac{1 - c_i}{2}$, "
            r"$\hat c_i \hat s_i = \tfrac{s_i}{2}$).")
    pose = [Equation("x", pos[0]), Equation("y", pos[1]), Equation("z", pos[2])]
    pose += [Equation(f"q_{c}", e) for c, e in zip("wxyz", quat)]
    return FKEquations(form="quaternion", half=True, chain=chain, factor_note=note, factors=factors,
                       parts=parts, pose=pose, angles=A, definitions=defs, position=pos, quaternion=quat,
                       rotation_note=qnote)


def _quat_parts(robot, A, groups, qM):
    n = robot.n
    parts, defs = [], []
    if len(groups) == 1:
        q = _qprod(A, [_q_factor(robot, A, i) for i in range(n)] + [qM])
        return parts, defs, q, ""
    syms = []
    for k, g in enumerate(groups):
        qs = [_q_factor(robot, A, i) for i in g] + ([qM] if k == len(groups) - 1 else [])
        q = _qprod(A, qs)
        tag = "qa" if k == 0 else "qb"
        s = _qsyms(tag)
        _names(A.tex, s, "a" if k == 0 else "b")
        lhs = rf"q_{{{_rng(g)}}}" + (r" \otimes q_M" if k == len(groups) - 1 and qM != (1, 0, 0, 0) else "")
        parts.append(Equation(lhs, q, s))
        defs += list(zip(s, q))
        syms.append(s)
    quat = tuple(qa.qmul(*syms))
    return parts, defs, quat, r"q = a \otimes b"


def _dualquat_form(robot, A):
    n = robot.n
    groups = _groups(n)
    qM = tuple(robot.home_orientation)
    def sigma(i):
        j = robot.joints[i]
        if not j.revolute:
            return dq.dq_slide(j.axis, A.q[i] / 2)
        c, s = A.half(i)
        return dq.dq_screw(j.axis, moment(j.point, j.axis), c, s)

    sM = dq.dq_from_rt(qM, robot.home_position)
    factors = []
    for i in range(n):
        r, d = sigma(i)
        factors.append(Equation(rf"\hat q_{{{i + 1}}}", (r, d)))
    has_M = qM != (1, 0, 0, 0) or any(x != 0 for x in robot.home_position)
    if has_M:
        factors.append(Equation(r"\hat q_M", (tuple(sM[0]), tuple(sp.expand(x) for x in sM[1]))))
    def move(i, x):  # the translation of σ_i ⊙ (1 + ε x/2 …): t_i + r_i ⊗ x ⊗ r_i*
        r, d = sigma(i)
        ti = dq.dq_translation((r, d))
        return tuple(a + b for a, b in zip(ti, qa.qrotate(r, x)))
    pos = _push(robot, A, move)
    parts, defs = [], []
    if len(groups) == 1:
        acc = sigma(0)
        for s in [sigma(i) for i in range(1, n)] + ([sM] if has_M else []):
            acc = tuple(tuple(sp.expand(x) for x in part) for part in dq.dq_mul(acc, s))
        quat = tuple(A.tidy(x, True) for x in acc[0])
        qnote = ""
    else:
        syms = []
        for k, g in enumerate(groups):
            ss = [sigma(i) for i in g] + ([sM] if k == len(groups) - 1 and has_M else [])
            p = ss[0]
            for s in ss[1:]:
                p = tuple(tuple(sp.expand(x) for x in part) for part in dq.dq_mul(p, s))
            r = tuple(A.tidy(x, True) for x in p[0])
            d = tuple(A.tidy(x, True) for x in p[1])
            base = "a" if k == 0 else "b"
            rs, ds = _qsyms(f"dqr{base}"), _qsyms(f"dqd{base}")
            _names(A.tex, rs, base)
            _names(A.tex, ds, base + "^0")
            lhs = rf"\hat q_{{{_rng(g)}}}" + (r" \odot \hat q_M" if k == len(groups) - 1 and has_M else "")
            parts.append(Equation(lhs + rf" = {base} + \varepsilon\, {base}^0", r, rs))
            parts.append(Equation("", d, ds))
            defs += list(zip(rs, r)) + list(zip(ds, d))
            syms.append((rs, ds))
        (ra, da), (rb, db) = syms
        quat = tuple(qa.qmul(ra, rb))
        qnote = r"\hat q = \hat a \odot \hat b = a \otimes b + \varepsilon\,(a \otimes b^0 + a^0 \otimes b)"
    chain = (r"\hat q = " + r" \odot ".join(rf"\hat q_{{{i + 1}}}" for i in range(n))
             + (r" \odot \hat q_M" if has_M else ""))
    note = (r"$\hat q_i = q_i + \varepsilon\, q_i^0$ with $q_i = \hat c_i + \hat s_i\, d_i$ and "
            r"$q_i^0 = \hat s_i\, m_i$ (seed eqs.~5.39--5.40; prismatic: $1 + \varepsilon\,\tfrac{\theta_i}{2} d_i$); "
            r"$\hat q_M = q_M + \tfrac{\varepsilon}{2}\, p_M \otimes q_M$; "
            r"the position is $t = 2\, q^0 \otimes q^*$, evaluated from the tool end as "
            r"$x_{n+1} = p_M$, $x_i = t_i + q_i \otimes x_{i+1} \otimes q_i^*$ with $t_i = 2\, q_i^0 \otimes q_i^*$, "
            r"$t = x_1$ (in full angles).")
    pose = [Equation("x", pos[0]), Equation("y", pos[1]), Equation("z", pos[2])]
    pose += [Equation(f"q_{c}", e) for c, e in zip("wxyz", quat)]
    return FKEquations(form="dualquat", half=True, chain=chain, factor_note=note, factors=factors,
                       parts=parts, pose=pose, angles=A, definitions=defs, position=pos, quaternion=quat,
                       rotation_note=qnote)


def evaluate(eqs: FKEquations, q, params=None):
    """The typeset pose at joint values ``q`` (floats): ``(position (3,), rotation)``
    with the rotation a quaternion (w, x, y, z) or a 3x3 matrix, from the very
    expressions the document prints (named parts evaluated in order)."""
    vals = {k: sp.Float(v, 30) for k, v in eqs.angles.values(q).items()}
    for k, v in (params or {}).items():
        vals[k] = sp.Float(float(v), 30)

    def ev(e):
        return float(sp.sympify(e).xreplace(vals))

    for s, e in eqs.definitions:
        vals[s] = sp.Float(ev(e), 30)
    pos = [ev(e) for e in eqs.position]
    if eqs.quaternion:
        return pos, [ev(e) for e in eqs.quaternion]
    return pos, [[ev(e) for e in row] for row in eqs.matrix]

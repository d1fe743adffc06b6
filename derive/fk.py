"""Forward kinematics in the seed's four formulations, derived into programs.

Every screw formulation multiplies the same factor chain, each in its own algebra:

    T(q) = T(o1) · R1(q1) · T(o2 − o1) · R2(q2) · … · Rn(qn) · T(m − on) · M_R

where R_i rotates about axis i moved to pass through the origin (o_i is a point
on axis i) and T(·) are constant translations.  This is the product of
exponentials exp(ξ1 q1)…exp(ξn qn) M of the seed's eq. 4.5 with each
exp(ξ q) = T(o) R T(−o) written out; the points o_i are chosen where
consecutive axes meet (so the translation between them vanishes) or as the foot
of the perpendicular from the previous point.

- ``poe``: 4x4 homogeneous matrices (seed 4.4.1);
- ``quaternion``: unit quaternion rotation plus translation vector (seed 5.7.1);
- ``dualquat``: unit dual quaternions (seed 5.8.1), translation t = 2 d ⊗ r*;
- ``dh``: the product of D-H link matrices (when the robot is given by D-H).

Specialisation: with numeric lengths every zero and one folds away; rotations
about parallel consecutive axes are multiplied first (the association of the
rotation product is chosen for the fewest multiplications).  With
``angle_sums``, products ``c_i c_j ∓ s_i s_j`` of two joints' cosines and sines
are rewritten as the cosine or sine of the sum or difference of their angles:
fewer multiplications for two more trig calls per new angle.

For ``dh``, ``poe`` and ``quaternion`` both association orders of the chain
(from the base, from the tool) are derived and the one with fewer
multiplications is kept.  ``dualquat`` is nested from the tool end, where the
unit-norm identity r r* = 1 of each joint's rotation turns the translation
t = 2 d r* of the product into t_a + r_a t_b r_a*.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import sympy as sp

from .algebra import dualquat as dq
from .algebra import quaternion as qa
from .algebra.se3 import dh_matrix, numeric_cos_sin, rodrigues
from .loaders.dh import dh_variable_values
from .program import Assign, Builder, Names, Output, Program, branch, cse, expand
from .robot import Robot

FORMS = ("dh", "poe", "quaternion", "dualquat")
DEFAULT_FORM = "dualquat"
MATRIX_FORMS = ("dh", "poe")

#: Two axes meet when their distance is below this fraction of the arm's size.
MEET_TOL = 1e-9


def available_forms(robot: Robot, symbolic: bool = False):
    """Formulations that apply: ``dh`` needs a D-H table (given, or derived from
    the axes; a derived one is numeric, so not with ``symbolic``)."""
    def dh_ok():
        return robot.dh is not None and not (symbolic and robot.dh.derived)
    return tuple(f for f in FORMS if f != "dh" or dh_ok())


# ---------------------------------------------------------------------------
# joint variables and their sines and cosines

class Trig:
    """Statements for cos/sin of joint angles (half angles for quaternions),
    created on first use, and for sums and differences of two of them."""

    def __init__(self, qs, half: bool, angle_sums: bool = False):
        self.qs = qs
        self.half = half
        self.angle_sums = angle_sums
        self.cs = {}  # key -> (c, s) symbols, key = ((i, +1), (j, ±1)) or ((i, 1),)
        self.order = []
        self.fulls = {}

    def _angle(self, key):
        return sum(sign * self.qs[i] for i, sign in key)

    def pair(self, key):
        if key not in self.cs:
            tag = "".join(f"{'' if k == 0 or sign > 0 else 'm'}{i + 1}" for k, (i, sign) in enumerate(key))
            pre = "h" if self.half else ""
            c = sp.Symbol(f"c{pre}{tag}", real=True)
            s = sp.Symbol(f"s{pre}{tag}", real=True)
            self.cs[key] = (c, s)
            self.order.append(key)
        return self.cs[key]

    def joint(self, i):
        return self.pair(((i, 1),))

    def full(self, i):
        """cos q_i, sin q_i: from the half angles as (c - s)(c + s) and 2 c s when
        this Trig works in half angles, else the trig calls themselves."""
        if not self.half:
            return self.joint(i)
        if i not in self.fulls:
            self.joint(i)
            self.fulls[i] = (sp.Symbol(f"c{i + 1}", real=True), sp.Symbol(f"s{i + 1}", real=True))
        return self.fulls[i]

    def definitions(self):
        """Assignments for every pair used: the angle (halved) then cos and sin."""
        out = []
        half_syms = {}
        for key in self.order:
            c, s = self.cs[key]
            if self.half:
                parts = []
                for i, sign in key:
                    if i not in half_syms:
                        h = sp.Symbol(f"hq{i + 1}", real=True)
                        half_syms[i] = h
                        out.append(Assign(h, sp.Rational(1, 2) * self.qs[i]))
                    parts.append(sign * half_syms[i])
                arg = sp.Add(*parts)
            else:
                arg = self._angle(key)
            out.append(Assign(c, sp.cos(arg)))
            out.append(Assign(s, sp.sin(arg)))
        for i, (C, S) in self.fulls.items():
            c, s = self.cs[((i, 1),)]
            cs = sp.Symbol(f"cs{i + 1}", real=True)
            out.append(Assign(C, sp.Mul(c - s, c + s, evaluate=False)))
            out.append(Assign(cs, c * s))
            out.append(Assign(S, 2 * cs))
        return out

    def rewrite_sums(self, e):
        """c_i c_j - s_i s_j -> cos(a_i + a_j) and the like, wherever the pattern
        appears in the expanded expression (only with ``angle_sums``: each new
        angle costs a sin and a cos call to save multiplications)."""
        e = expand(e)
        if not self.angle_sums:
            return e
        changed = True
        while changed:
            changed = False
            singles = [k for k in list(self.cs) if len(k) == 1]
            syms = set(e.free_symbols) if isinstance(e, sp.Basic) else set()
            present = [k for k in singles if self.cs[k][0] in syms or self.cs[k][1] in syms]
            for ka, kb in itertools.combinations(present, 2):
                ca, sa = self.cs[ka]
                cb, sb = self.cs[kb]
                new = _rewrite_pair(e, ca, sa, cb, sb,
                                    lambda sign: self.pair(((ka[0][0], 1), (kb[0][0], sign))))
                if new is not None:
                    e = new
                    changed = True
                    break
        return e


def _rewrite_pair(e, ca, sa, cb, sb, make):
    poly = sp.Poly(e, ca, sa, cb, sb)
    terms = dict(poly.terms())
    rest = []
    A = terms.pop((1, 0, 1, 0), 0)  # ca cb
    B = terms.pop((0, 1, 0, 1), 0)  # sa sb
    C = terms.pop((1, 0, 0, 1), 0)  # ca sb
    D = terms.pop((0, 1, 1, 0), 0)  # sa cb
    out = 0
    hit = False
    if A != 0 and sp.expand(A + B) == 0:  # A (ca cb - sa sb) = A cos(a + b)
        out += A * make(1)[0]
        hit = True
    elif A != 0 and sp.expand(A - B) == 0:  # A cos(a - b)
        out += A * make(-1)[0]
        hit = True
    else:
        out += A * ca * cb + B * sa * sb
    if C != 0 and sp.expand(C - D) == 0:  # C (ca sb + sa cb) = C sin(a + b)
        out += C * make(1)[1]
        hit = True
    elif C != 0 and sp.expand(C + D) == 0:  # D (sa cb - ca sb) = D sin(a - b)
        out += D * make(-1)[1]
        hit = True
    else:
        out += C * ca * sb + D * sa * cb
    if not hit:
        return None
    for monom, coeff in terms.items():
        rest.append(coeff * ca ** monom[0] * sa ** monom[1] * cb ** monom[2] * sb ** monom[3])
    return sp.expand(out + sp.Add(*rest))


# ---------------------------------------------------------------------------
# the factor chain

@dataclass
class Factor:
    kind: str  # "trans" (constant vector), "rot" (joint about axis through 0), "slide", "rotc" (constant rotation quaternion)
    value: tuple = ()
    joint: int = -1


def _meet(robot, i, j, scale):
    """The intersection point of axes i and j (exact), or None."""
    ji, jj = robot.joints[i], robot.joints[j]
    if not (ji.revolute and jj.revolute):
        return None
    d1, p1 = sp.Matrix(ji.axis), sp.Matrix(ji.point)
    d2, p2 = sp.Matrix(jj.axis), sp.Matrix(jj.point)
    n = d1.cross(d2)
    if all(sp.sympify(x).free_symbols == set() for x in list(n)):
        nn = float(n.dot(n))
        if nn < 1e-18:
            return None  # parallel
        gap = (p2 - p1).dot(n)
        if gap.free_symbols:  # symbolic lengths: the axes meet only if they do for all values
            if sp.simplify(gap) != 0:
                return None
        elif abs(float(gap)) / nn ** 0.5 > MEET_TOL * scale:
            return None
    else:
        if sp.simplify((p2 - p1).dot(n)) != 0 or n == sp.zeros(3, 1):
            return None
    # p1 + a d1 = p2 + b d2 : least squares on the exact system
    a = sp.Symbol("a_"), sp.Symbol("b_")
    sol = sp.solve(list(p1 + a[0] * d1 - p2 - a[1] * d2), a, dict=True)
    if not sol:
        # numeric near-intersection: midpoint of closest points
        A = sp.Matrix.hstack(d1, -d2)
        ab = (A.T * A).inv() * A.T * (p2 - p1)
        return tuple(sp.nsimplify(x) for x in (p1 + ab[0] * d1))
    return tuple(sp.simplify(x) for x in (p1 + sol[0][a[0]] * d1))


def _foot(axis, point, target):
    """The point of the line (axis, point) closest to target."""
    d, p, t = sp.Matrix(axis), sp.Matrix(point), sp.Matrix(target)
    return tuple(sp.simplify(x) for x in (p + d * d.dot(t - p)))


def chain(robot: Robot):
    """The factor list of the module docstring, and the chosen origins o_i."""
    n = robot.n
    scale = robot.length_scale()
    origins = [None] * n
    # groups of consecutive revolute joints whose axes pass through one point
    i = 0
    while i < n:
        if robot.joints[i].revolute:
            j = i
            common = None
            while j + 1 < n:
                m = _meet(robot, j, j + 1, scale)
                if m is None:
                    break
                if common is not None:
                    # the new axis must pass through the group's common point
                    d = sp.Matrix(robot.joints[j + 1].axis)
                    v = sp.Matrix(common) - sp.Matrix(robot.joints[j + 1].point)
                    if sp.simplify(v.cross(d).norm()) != 0:
                        break
                else:
                    common = m
                j += 1
            if common is not None:
                for k in range(i, j + 1):
                    origins[k] = common
                i = j + 1
                continue
        i += 1
    prev = (sp.Integer(0),) * 3
    for k, jt in enumerate(robot.joints):
        if jt.revolute:
            if origins[k] is None:
                origins[k] = _foot(jt.axis, jt.point, prev)
            prev = origins[k]
    factors = []
    cur = (sp.Integer(0),) * 3
    for k, jt in enumerate(robot.joints):
        if jt.revolute:
            delta = tuple(sp.simplify(a - b) for a, b in zip(origins[k], cur))
            if any(x != 0 for x in delta):
                factors.append(Factor("trans", delta))
            factors.append(Factor("rot", tuple(jt.axis), k))
            cur = origins[k]
        else:
            factors.append(Factor("slide", tuple(jt.axis), k))
    delta = tuple(sp.simplify(a - b) for a, b in zip(robot.home_position, cur))
    if any(x != 0 for x in delta):
        factors.append(Factor("trans", delta))
    if tuple(robot.home_orientation) != (1, 0, 0, 0):
        factors.append(Factor("rotc", tuple(robot.home_orientation)))
    return factors, origins


# ---------------------------------------------------------------------------
# staged evaluation

def _builder(trig: Trig) -> Builder:
    """The FK builder: each value expanded, and rewritten by angle sums when asked."""
    return Builder("u", rewrite=trig.rewrite_sums)


def _fold(items, combine, right_to_left: bool):
    if right_to_left:
        acc = items[-1]
        for it in reversed(items[:-1]):
            acc = combine(it, acc)
    else:
        acc = items[0]
        for it in items[1:]:
            acc = combine(acc, it)
    return acc


# -- quaternion: (r, t) pairs --------------------------------------------------

def _quaternion_factor(f, trig):
    z, one = sp.Integer(0), sp.Integer(1)
    ident = (one, z, z, z)
    if f.kind == "trans":
        return (ident, f.value)
    if f.kind == "slide":
        q = trig.qs[f.joint]
        return (ident, tuple(q * d for d in f.value))
    if f.kind == "rotc":
        return (f.value, (z, z, z))
    c, s = trig.joint(f.joint)
    return (qa.axis_angle(f.value, c, s), (z, z, z))


def _quaternion_combine(b):
    def combine(x, y):
        (ra, ta), (rb, tb) = x, y
        if _is_identity(ra):
            r = rb
        elif _is_identity(rb):
            r = ra
        else:
            r = b.vec(qa.qmul(ra, rb))
        if all(v == 0 for v in tb):
            t = ta
        else:
            rot = tb if _is_identity(ra) else qa.qrotate(ra, tb)
            t = b.vec(tuple(u + v for u, v in zip(ta, rot)))
        return (r, t)
    return combine


def _is_identity(r):
    return tuple(r) == (1, 0, 0, 0)


# -- dual quaternions -------------------------------------------------------------

def _dualquat_factor(f, trig):
    z, one = sp.Integer(0), sp.Integer(1)
    if f.kind == "trans":
        return dq.dq_from_rt((one, z, z, z), f.value)
    if f.kind == "slide":
        return dq.dq_slide(f.value, sp.Rational(1, 2) * trig.qs[f.joint])
    if f.kind == "rotc":
        return (tuple(f.value), (z, z, z, z))
    c, s = trig.joint(f.joint)
    # the screw (seed eq. 5.39-5.40) of an axis through the origin: moment 0
    return dq.dq_screw(f.value, (z, z, z), c, s)


# which component of a ⊗ b each pair (a_i, b_j) feeds (Hamilton table)
_QMUL_SLOT = [[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]]


def _pattern_mul(pa, pb):
    out = [False] * 4
    for i in range(4):
        for j in range(4):
            if pa[i] and pb[j]:
                out[_QMUL_SLOT[i][j]] = True
    return tuple(out)


def _pair_cost(pa, pb):
    return sum(1 for i in range(4) for j in range(4) if pa[i] and pb[j])


def _rotation_product(quats, b):
    """Product of quaternions with the association that needs the fewest
    multiplications (dynamic programming over sparsity patterns, as for a matrix
    chain): rotations about one axis combine before they meet dense ones."""
    items = [tuple(q) for q in quats if not _is_identity(q)]
    if not items:
        return (sp.Integer(1),) + (sp.Integer(0),) * 3
    n = len(items)
    pat = {(k, k): tuple(x != 0 for x in items[k]) for k in range(n)}
    cost = {(k, k): 0 for k in range(n)}
    split = {}
    for length in range(2, n + 1):
        for i0 in range(n - length + 1):
            j0 = i0 + length - 1
            best = None
            for k in range(i0, j0):
                c = cost[(i0, k)] + cost[(k + 1, j0)] + _pair_cost(pat[(i0, k)], pat[(k + 1, j0)])
                if best is None or c < best[0]:
                    best = (c, k)
            cost[(i0, j0)], split[(i0, j0)] = best
            k = best[1]
            pat[(i0, j0)] = _pattern_mul(pat[(i0, k)], pat[(k + 1, j0)])

    def build(i0, j0):
        if i0 == j0:
            return items[i0]
        k = split[(i0, j0)]
        return b.vec(tuple(sp.expand(x) for x in qa.qmul(build(i0, k), build(k + 1, j0))))

    return build(0, n - 1)


def _rotate(axis, c, s, v):
    """Rodrigues: R v = c v + s (d × v) + (1 - c)(d · v) d, expanded."""
    d = axis
    cross = (d[1] * v[2] - d[2] * v[1], d[2] * v[0] - d[0] * v[2], d[0] * v[1] - d[1] * v[0])
    dot = d[0] * v[0] + d[1] * v[1] + d[2] * v[2]
    return tuple(sp.expand(c * v[k] + s * cross[k] + (1 - c) * dot * d[k]) for k in range(3))


def _push_point(factors, trig, b):
    """The tool position: the origin pushed through the chain from the tool end,
    p <- a + p for a translation, p <- R_i p for a joint (q_i p q_i* written with
    cos q_i = (c - s)(c + s), sin q_i = 2 c s of the half angles)."""
    z = sp.Integer(0)
    p = (z, z, z)
    for f in reversed(factors):
        if f.kind == "trans":
            p = b.vec(tuple(x + a for x, a in zip(p, f.value)))
        elif f.kind == "slide":
            q = trig.qs[f.joint]
            p = b.vec(tuple(x + q * a for x, a in zip(p, f.value)))
        elif f.kind == "rotc":
            R = qa.to_matrix(f.value).applyfunc(sp.expand)
            p = b.vec(tuple(sp.expand(sum(R[i, j] * p[j] for j in range(3))) for i in range(3)))
        elif any(x != 0 for x in p):
            C, S = trig.full(f.joint)
            p = b.vec(_rotate(f.value, C, S, p))
    return list(p)


def _dualquat_combine(b):
    def combine(x, y):
        r, d = dq.dq_mul(x, y)
        return (b.vec(r), b.vec(d))
    return combine


# -- 4x4 matrices --------------------------------------------------------------------

def _matrix_factor(f, trig):
    T = sp.eye(4)
    if f.kind == "trans":
        T[:3, 3] = sp.Matrix(f.value)
    elif f.kind == "slide":
        T[:3, 3] = sp.Matrix(f.value) * trig.qs[f.joint]
    elif f.kind == "rotc":
        T[:3, :3] = qa.to_matrix(f.value).applyfunc(sp.expand)
    else:
        c, s = trig.joint(f.joint)
        T[:3, :3] = rodrigues(f.value, c, s).applyfunc(sp.expand)
    return T


def _matrix_combine(b):
    def combine(x, y):
        P = x * y
        return P.applyfunc(lambda e: b.value(expand(e)))
    return combine


# ---------------------------------------------------------------------------
# outputs

def _canonical_quat(b, r, names):
    """qw >= 0: a branch that negates all four components when qw < 0."""
    out = [names() for _ in range(4)]
    r = [b.value(x) for x in r]
    flip = branch(out, [(sp.StrictLessThan(r[0], 0), [Assign(o, -x) for o, x in zip(out, r)]),
                        (None, [Assign(o, x) for o, x in zip(out, r)])])
    return flip, out


def _matrix_to_quat(b, R, names):
    """Shepperd's method: branch on the largest of the trace and the diagonal, then
    make qw >= 0.  Returns the two branches and the quaternion symbols."""
    R = [[b.value(R[i, j]) for j in range(3)] for i in range(3)]
    tr = R[0][0] + R[1][1] + R[2][2]
    raw = [names() for _ in range(4)]
    half, quarter = sp.Rational(1, 2), sp.Rational(1, 4)
    cases = []
    s0 = names()
    def never(radicand):
        # 4 q_i² as a constant <= 0: that component is never the largest (an arm
        # whose rotations keep it 0), so the case is dropped
        return radicand.is_number and bool(radicand <= 0)

    cases.append((sp.false if never(tr + 1) else sp.StrictGreaterThan(tr, 0), [
        Assign(s0, half / sp.sqrt(tr + 1)),
        Assign(raw[0], quarter / s0),
        Assign(raw[1], (R[2][1] - R[1][2]) * s0),
        Assign(raw[2], (R[0][2] - R[2][0]) * s0),
        Assign(raw[3], (R[1][0] - R[0][1]) * s0)]))
    conds = [sp.And(sp.StrictGreaterThan(R[0][0], R[1][1]), sp.StrictGreaterThan(R[0][0], R[2][2])),
             sp.StrictGreaterThan(R[1][1], R[2][2]), None]
    for i, cond in enumerate(conds):
        j, k = (i + 1) % 3, (i + 2) % 3
        si = names()  # 1 / (4 q_i)
        comps = [None] * 4
        comps[0] = (R[k][j] - R[j][k]) * si
        comps[1 + i] = quarter / si
        comps[1 + j] = (R[j][i] + R[i][j]) * si
        comps[1 + k] = (R[k][i] + R[i][k]) * si
        radicand = 1 + R[i][i] - R[j][j] - R[k][k]
        if never(radicand):
            continue
        body = [Assign(si, half / sp.sqrt(radicand))]
        body += [Assign(o, x) for o, x in zip(raw, comps)]
        cases.append((cond, body))
    flip, out = _canonical_quat(b, raw, names)
    return branch(raw, cases) + flip, out


def derive_fk(robot: Robot, form: str, symbolic: bool = False, direction: str = None,
              angle_sums: bool = False) -> Program:
    """FK of ``robot`` in formulation ``form`` as a CSE'd program with input q
    and output pose (x, y, z, qw, qx, qy, qz), qw >= 0."""
    if form not in FORMS:
        raise ValueError(f"unknown formulation {form!r} (one of {', '.join(FORMS)})")
    if form == "dh" and robot.dh is None:
        raise ValueError(f"{robot.name}: the dh formulation needs a robot given by a D-H table")
    r = robot if symbolic else robot.numeric()
    qs = [sp.Symbol(f"q{i + 1}", real=True) for i in range(r.n)]
    if direction is None:
        best = None
        for d in ("left", "right"):
            p = derive_fk(robot, form, symbolic, d, angle_sums)
            from .opcount import count_program
            c = count_program(p)
            key = (c.mul + c.div, c.add, c.trig)
            if best is None or key < best[0]:
                best = (key, p)
        return best[1]
    rtl = direction == "right"
    half = form in ("quaternion", "dualquat")
    trig = Trig(qs, half=half, angle_sums=angle_sums)
    b = _builder(trig)
    names = Names("w")
    tail = []
    if form == "dh":
        pos, R = _dh_chain(r, qs, trig, b, rtl)
        branches, quat = _matrix_to_quat(b, R, names)
        tail += branches
    else:
        factors, _ = chain(r)
        if form == "poe":
            T = _fold([_matrix_factor(f, trig) for f in factors], _matrix_combine(b), rtl)
            pos = [T[i, 3] for i in range(3)]
            branches, quat = _matrix_to_quat(b, T[:3, :3], names)
            tail += branches
        elif form == "quaternion":
            rq, t = _fold([_quaternion_factor(f, trig) for f in factors], _quaternion_combine(b), rtl)
            pos = list(t)
            flip, quat = _canonical_quat(b, rq, names)
            tail += flip
        elif rtl:
            # the product of the joints' dual quaternions, nested from the tool end:
            # t(σa σb) = 2 (ra db + da rb)(ra rb)* = ta + ra tb ra*, since rb rb* = 1
            rr = _rotation_product([_dualquat_factor(f, trig)[0] for f in factors], b)
            pos = _push_point(factors, trig, b)
            flip, quat = _canonical_quat(b, rr, names)
            tail += flip
        else:
            # the plain product σ1 σ2 … σn M, then t = 2 d r*
            rr, dd = _fold([_dualquat_factor(f, trig) for f in factors], _dualquat_combine(b), False)
            pos = [b.value(x) for x in dq.dq_translation((rr, dd))]
            flip, quat = _canonical_quat(b, rr, names)
            tail += flip
    stmts = trig.definitions() + b.stmts + tail
    program = Program(name=f"fk_{form}", inputs=[("q", qs)], statements=stmts,
                      outputs=[Output("pose", [*pos, *quat])],
                      doc=f"forward kinematics, {form} formulation")
    return cse(program, Names("t"))


def _dh_chain(r, qs, trig, b, rtl):
    tab = r.dh
    mats = []
    if tab.base is not None:
        mats.append(sp.Matrix(tab.base))
    for i, row in enumerate(tab.rows):
        theta, d = dh_variable_values(row, qs[i])
        if row.type == "revolute":
            c, s = trig.joint(i)
            if row.sign == -1 or row.offset != 0:
                # cos(sign q + offset) expanded with constant cos/sin of the offset
                co, so = numeric_cos_sin(row.offset)
                ss = row.sign * s
                ct, st = c * co - ss * so, ss * co + c * so
            else:
                ct, st = c, s
            mats.append(dh_matrix(tab.convention, theta, d, row.a, row.alpha, ct, st).applyfunc(sp.expand))
        else:
            mats.append(dh_matrix(tab.convention, theta, d, row.a, row.alpha).applyfunc(sp.expand))
    if tab.tool is not None:
        mats.append(sp.Matrix(tab.tool))
    T = _fold(mats, _matrix_combine(b), rtl)
    return [T[i, 3] for i in range(3)], T[:3, :3]

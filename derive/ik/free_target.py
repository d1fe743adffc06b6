"""The target of the 6R chain that remains of a 7-joint arm with a free joint
(free.py): the free joint's angle θ as an input, its half angle's cosine and
sine as statements, and the pose the chain must reach, as expressions of the
pose and of those two.  Shared by the closed-form IK programs (derive_ik.py)
and the general method's fill program (programs/general_6r.py)."""
from __future__ import annotations

import sympy as sp

from ..algebra.quaternion import qconj, qmul, qrotate
from ..program import Assign
from ..robot import Robot
from .lattice import Max


def _compose(a, b):
    """Rigid transforms as (quaternion, translation): a · b (a's quaternion unit)."""
    (qa, ta), (qb, tb) = a, b
    return qmul(qa, qb), tuple(x + y for x, y in zip(ta, qrotate(qa, tb)))


def free_target(b, robot: Robot, i: int, pose, symbols):
    """The free joint ``i`` of a 7-joint ``robot`` as statements of ``b``: its
    angle's symbol θ (returned), the half angle's cosine and sine ``symbols`` =
    (ĉ, ŝ), and the 6R chain's target (7 expressions, returned): at the tool
    end ``T' = T M⁻¹ e^{−ξθ} M`` (the chain of joints 1–6 with home M), at the
    base ``T' = e^{−ξθ} T`` (joints 2–7), inside the chain the pose itself."""
    theta = sp.Symbol(f"theta{i + 1}", real=True)
    ch, sh = symbols
    b.stmts += [Assign(ch, sp.cos(theta / 2)), Assign(sh, sp.sin(theta / 2))]
    T = (tuple(pose[3:]), tuple(pose[:3]))
    r = robot.numeric()
    k, pf = tuple(r.joints[i].axis), tuple(r.joints[i].point)
    q_minus = (ch, -sh * k[0], -sh * k[1], -sh * k[2])
    e_minus = (q_minus, tuple(a - c for a, c in zip(pf, qrotate(q_minus, pf))))  # e^{−ξθ}
    b.section(r"the free joint's half angle $\hat c, \hat s$ and the 6R chain's target")
    if i == robot.n - 1:
        qM, tM = tuple(r.home_orientation), tuple(r.home_position)
        Minv = (qconj(qM), tuple(-x for x in qrotate(qconj(qM), tM)))
        H = _compose(_compose(Minv, e_minus), (qM, tM))  # constant but for ĉ, ŝ
        n2 = sum(x * x for x in T[0])
        inv_n2 = b.s(1 / Max(n2, sp.Rational(1, 2)))
        qT = b.vec(sp.expand(x) for x in _compose((T[0], (0, 0, 0)), (H[0], (0, 0, 0)))[0])
        tT = b.vec(sp.expand(a + inv_n2 * c) for a, c in zip(T[1], qrotate(T[0], H[1])))
        return theta, list(tT) + list(qT)
    if i == 0:
        qT, tT = _compose(e_minus, T)
        return theta, list(b.vec(sp.expand(x) for x in tT)) + list(b.vec(sp.expand(x) for x in qT))
    return theta, list(pose)

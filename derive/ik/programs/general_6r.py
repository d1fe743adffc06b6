"""The generated part of the general 6R IK (families/general_6r.py): the
straight-line program that fills the pose's right side Qv (14 × 9) of the
elimination from the pose, specialised to the arm and CSE'd (op-counted like
the closed-form families).  The eigenproblem, back-substitution and Newton
polish run in general_runtime.py, which the generated NumPy module carries."""
from __future__ import annotations

import sympy as sp

from ...program import Builder, Names, Output, Program, cse


def _f(x: float):
    return sp.Float(float(x), 17)


def general_fill(pl, free=None) -> Program:
    """Program ``ik_general_fill``: pose (x, y, z, qw, qx, qy, qz) -> ``qv`` (14 × 9, row major:
    equation, X12 monomial) and ``T`` (the target's rotation, normalised by |q|², row major, and
    position: 12).  ``free`` = (7-joint robot, index of its free joint at an end of the chain):
    ``pl`` is the plan of the 6R chain of the other joints, the program's second input ``free``
    (the free joint's angle) and its target the chain's (free_target.py)."""
    el = pl.general
    K, Pp, M = pl.arrays
    b = Builder()
    pose = [sp.Symbol(n, real=True) for n in ("px", "py", "pz", "qw", "qx", "qy", "qz")]
    inputs = [("pose", pose)]
    target = pose
    if free is not None:
        from ..free import FREE_SYMBOLS
        from ..free_target import free_target
        robot, i = free
        theta, target = free_target(b, robot, i, pose, FREE_SYMBOLS)
        inputs.append(("free", [theta]))
    px, py, pz, w, x, y, z = target
    b.section(r"target rotation $R$ from the quaternion (divided by $|q|^2$), $g = T M^{-1}$")
    inv = b.s(1 / (w * w + x * x + y * y + z * z))
    R = [[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
         [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
         [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]]
    R = [[b.s(inv * e) for e in row] for row in R]
    t = (px, py, pz)
    MR, Mt = M[:3, :3], M[:3, 3]
    Rg = [[b.s(sum(R[i][k] * _f(MR[j, k]) for k in range(3))) for j in range(3)] for i in range(3)]
    tg = [b.s(t[i] - sum(Rg[i][j] * _f(Mt[j]) for j in range(3))) for i in range(3)]
    b.section(r"the line of axis 6 in the target: $l = R_g k_6$, $w = (R_g p_6 + t_g - p_1) / L$")
    lv = [b.s(sum(Rg[i][j] * _f(K[5][j]) for j in range(3))) for i in range(3)]
    inv_L = _f(1.0 / el.scale)
    wv = [b.s(inv_L * (sum(Rg[i][j] * _f(Pp[5][j]) for j in range(3)) + tg[i] - _f(Pp[0][i]))) for i in range(3)]
    vals = lv + wv
    b.section(r"the monomials of $(l, w)$ of degree $\le 3$ and $Q_v = Q(l, w)$")
    mono = {}
    for e in sorted(map(tuple, el.exponents), key=sum):
        if sum(e) == 0:
            mono[e] = sp.Integer(1)
            continue
        i = next(j for j, v in enumerate(e) if v)
        prev = tuple(v - (j == i) for j, v in enumerate(e))
        mono[e] = b.s(mono[prev] * vals[i])
    qv = []
    for r in range(14):
        for n in range(9):
            qv.append(b.s(sum(_f(c) * mono[tuple(e)] for c, e in zip(el.Q[r, n], el.exponents) if c != 0.0)))
    Tout = [R[i][j] for i in range(3) for j in range(3)] + list(t)
    prog = Program(name="ik_general_fill", inputs=inputs, statements=b.stmts,
                   outputs=[Output("qv", qv), Output("T", Tout)],
                   doc="general 6R IK: the pose's right side Qv (14 x 9) and the target (R, t)")
    steps = b.steps()
    out = cse(prog, Names("t"))
    out.steps = steps
    return out

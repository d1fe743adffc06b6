"""The IK section of a general_6r plan (derive/ik/families/general_6r.py) to read:
the loop equation, the line of axis 6 in the target, the 14 Raghavan–Roth
equations ``P(θ3) X45 = Q(l, w) X12`` of this arm, the eigen-variable and
lift the plan chose (with the rank reason), the companion eigenproblem, the
back-substitution, the Newton polish and the flags, with the tolerances the
code uses (imported from it, not restated).

:func:`equations` builds the 14 equations as sympy objects from the plan's
numbers (full precision); the document prints them rounded, and
tests/test_latex.py evaluates the same objects at a generating q.
"""
from __future__ import annotations

import numpy as np
import sympy as sp

from . import latex_eq as ld
from . import latex_ik as li

C = sp.symbols("c1:7", real=True)
S = sp.symbols("s1:7", real=True)
POSE = sp.symbols("l_x l_y l_z w_x w_y w_z", real=True)
#: the rows of the 14 equations (general_6r._ROW_NAMES) in LaTeX
ROWS = ("p_x", "p_y", "p_z", "l_x", "l_y", "l_z", r"p\cdot p", r"p\cdot l", r"(p\times l)_x",
        r"(p\times l)_y", r"(p\times l)_z", r"\bigl((p\cdot p)l-2(p\cdot l)p\bigr)_x",
        r"\bigl((p\cdot p)l-2(p\cdot l)p\bigr)_y", r"\bigl((p\cdot p)l-2(p\cdot l)p\bigr)_z")
#: rows printed in full (the others by their size)
SHOWN = (0, 3)
#: significant digits of the printed coefficients
DIGITS = 4


def monomials(a: int, b: int):
    """X of joints a, b in general_runtime.MONOS order."""
    from ..ik.general_runtime import MONOS
    out = []
    for sa, ca, sb, cb in MONOS:
        out.append((S[a - 1] if sa else 1) * (C[a - 1] if ca else 1) * (S[b - 1] if sb else 1)
                   * (C[b - 1] if cb else 1))
    return sp.Matrix(out)


def equations(pl):
    """(P (14 × 9, entries a + b c3 + d s3), Q (14 × 9, polynomials in l, w of degree <= 3),
    X45, X12): the arm's equations ``P X45 = Q X12`` with the plan's coefficients."""
    el = pl.general
    mono = [sp.Mul(*[v ** int(k) for v, k in zip(POSE, e)]) for e in el.exponents]
    P = sp.Matrix(14, 9, lambda r, m: sum(sp.Float(float(el.P[r, m, j]), 17) * f
                                          for j, f in enumerate((1, C[2], S[2])) if el.P[r, m, j] != 0))
    Q = sp.Matrix(14, 9, lambda r, n: sum(sp.Float(float(c), 17) * mono[e]
                                          for e, c in enumerate(el.Q[r, n]) if c != 0))
    return P, Q, monomials(4, 5), monomials(1, 2)


def pose_line(pl, T):
    """(l, w) of the target T (4 × 4): l = R(g) k6, w = (g p6 − p1) / L, g = T M⁻¹ (the plan's numbers)."""
    K, Pp, M = pl.arrays
    Rg = T[:3, :3] @ M[:3, :3].T
    tg = T[:3, 3] - Rg @ M[:3, 3]
    return Rg @ K[5], (Rg @ Pp[5] + tg - Pp[0]) / pl.general.scale


#: printed coefficients below this (in units of L) are round-off of terms that cancel: not printed
PRINT_ZERO = 1e-12


def _rounded(e):
    """``e`` as printed: coefficients to DIGITS digits, whole numbers as integers, round-off dropped."""
    e = sp.sympify(e)
    reps = {}
    for f in e.atoms(sp.Float):
        x = float(f"{float(f):.{DIGITS}g}")
        reps[f] = 0 if abs(float(f)) < PRINT_ZERO else sp.Integer(int(x)) if x == int(x) else sp.Float(x, DIGITS)
    return sp.expand(e.xreplace(reps)) if reps else e


_NAMES = {**{C[i]: f"c_{{{i + 1}}}" for i in range(6)}, **{S[i]: f"s_{{{i + 1}}}" for i in range(6)},
          **{v: f"{v.name[0]}_{{{v.name[2]}}}" for v in POSE}}


def _tex(e):
    return ld.tex(_rounded(e), _NAMES)


def _vec(lhs, X):
    return rf"{lhs} = \bigl(" + ", ".join(_tex(x) for x in X) + r"\bigr)^{T}"


def _num(x):
    return li.fmt_number(float(f"{float(x):.{DIGITS}g}") + 0.0)


def _triple(v):
    return "(" + ", ".join(_num(x) for x in v) + ")"


def general_context(pl):
    """The template context ``ik`` of a general_6r plan (templates/latex/ik.tex.j2)."""
    from ..ik import general_runtime as rt
    from ..ik.families.base import DUPLICATE_TOL, POSE_TOL, SINGULAR_TOL
    el = pl.general
    K, Pp, M = pl.arrays
    v = el.variable
    a, b = (j for j in (3, 4, 5) if j != v)
    size = rt.LIFTS[el.lift][1]
    P, Q, X45, X12 = equations(pl)
    shown = []
    for r in SHOWN:
        lhs = sp.expand((P[r, :] * X45)[0])
        rhs = sp.expand((Q[r, :] * X12)[0])
        shown.append(dict(name=ROWS[r], lhs=ld.eq_lines(r"\text{left}", _rounded(lhs), _NAMES),
                          rhs=ld.eq_lines(r"\text{right}", _rounded(rhs), _NAMES)))
    nz_p = int(np.count_nonzero(np.any(np.abs(el.P) >= PRINT_ZERO, axis=2)))
    nz_q = int(np.count_nonzero(el.Q))
    sample = [rf"P_{{1,{m + 1}}} = {_tex(P[0, m])}" for m in range(9) if _rounded(P[0, m]) != 0][:3]
    deg = {int(s) for s in el.exponents.sum(axis=1)}
    lift_rows = (rf"\bigl[\,N P X_{{45}} ;\ x_{{{a}}}\, N P X_{{45}}\,\bigr]" if el.lift == "x" else
                 rf"\bigl[\,N P X_{{45}} ;\ x_{{{a}}} N P X_{{45}} ;\ x_{{{b}}} N P X_{{45}} ;\ "
                 rf"x_{{{a}}} x_{{{b}}} N P X_{{45}}\,\bigr]")
    return dict(
        general=True, family=r"general\_\allowbreak{}6r", max_solutions=pl.max_solutions,
        k6=_triple(K[5]), p6=_triple(Pp[5]), p1=_triple(Pp[0]), scale=_num(el.scale),
        x45=_vec("X_{45}", X45), x12=_vec("X_{12}", X12),
        shown=shown, nz_p=nz_p, nz_q=nz_q, pose_monomials=len(el.exponents),
        degrees=", ".join(str(d) for d in sorted(deg)), p_sample=ld.pack(sample),
        dropped=li.fmt_number(float(f"{el.dropped:.2g}")), seconds=f"{el.seconds:.2f}",
        variable=v, others=(a, b), lift=el.lift, lift_rows=lift_rows, size=size, comp=2 * size,
        lift_cols=("x_{%d}^i x_{%d}^j,\\ i \\le 3,\\ j \\le 2" % (a, b) if el.lift == "x" else
                   "x_{%d}^i x_{%d}^j,\\ i, j \\le 3" % (a, b)),
        lift_shape="12 \\times 12" if el.lift == "x" else "24 \\times 16",
        deficits=", ".join(str(d) for d in el.deficits),
        conditions=", ".join(li.fmt_number(float(f"{c:.3g}")) for c in el.conditions),
        real_tol=li.fmt_number(rt.REAL_TOL), rank_tol=li.fmt_number(rt.RANK_TOL),
        merge_tol=li.fmt_number(rt.MERGE_TOL), newton=rt.NEWTON_STEPS,
        pose_tol=li.fmt_number(POSE_TOL), singular_tol=li.fmt_number(SINGULAR_TOL),
        duplicate_tol=li.fmt_number(DUPLICATE_TOL))

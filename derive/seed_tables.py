"""The counts behind the seed's operation-count tables (6.2, 6.3, section 6.2)
in literal mode: ``derive tables`` (derive/commands/tables.py) and the LaTeX
document's tables (derive/printers/latex_doc.py) both take them from here.

Literal mode writes each textbook formula out over generic symbols (no zero is
known, nothing is shared between formulas) as a staged program and counts it
with the same counter as the generated code.
"""
from __future__ import annotations


import sympy as sp

from .algebra import dualquat as dq
from .algebra import quaternion as qa
from .opcount import Counts, count_literal

#: The seed's printed figures: (mul, add).
SEED_62 = {"rotation matrix product": (27, 18, 9), "quaternion product": (16, 12, 4)}
SEED_63 = {"homogeneous matrix product": (64, 48, 16), "dual quaternion product": (48, 34, 8)}


def seed_chain(form: str, n: int):
    """Section 6.2: (plain mul, plain add, optimised mul, optimised add) for n links."""
    if form == "dh":
        return 64 * (n - 1), 48 * (n - 1), 48 * (n - 1), 36 * (n - 1)
    if form == "poe":
        return 64 * n, 48 * n, 48 * n, 36 * n
    if form == "quaternion":
        return (32 * (2 * n - 1) + 16 * (n - 1), 24 * (2 * n - 1) + 12 * (n - 1) + 11,
                16 * (n - 1) + 24 * (2 * n - n - 1), 18 * (2 * n - n - 1) + 12 * (n - 1) + 6)
    if form == "dualquat":
        return 48 * (n - 1) + 96, 34 * (n - 1) + 68, 40 * (n - 1) + 80, 30 * (n - 1) + 18
    raise ValueError(form)


class _Gen:
    """Fresh generic symbols."""

    def __init__(self):
        self.i = 0

    def syms(self, k):
        out = [sp.Symbol(f"g{self.i + j}") for j in range(k)]
        self.i += k
        return out


def _materialise(values, gen):
    """Stage: the literal formulas are counted, their results become new symbols."""
    exprs = list(values)
    return exprs, gen.syms(len(exprs))


class Literal:
    """A staged literal program: formulas appended, counted as written."""

    def __init__(self):
        self.gen = _Gen()
        self.exprs = []

    def stage(self, values):
        exprs, syms = _materialise(values, self.gen)
        self.exprs.extend(exprs)
        return syms

    def counts(self) -> Counts:
        return count_literal(self.exprs)


def _matrix_product(n):
    """The product of two generic n x n matrices, written out."""
    L = Literal()
    A = sp.Matrix(n, n, L.gen.syms(n * n))
    B = sp.Matrix(n, n, L.gen.syms(n * n))
    L.stage(list(A * B))
    return L.counts()


def rotation_matrix_product():
    return _matrix_product(3)


def quaternion_product():
    L = Literal()
    L.stage(qa.qmul(L.gen.syms(4), L.gen.syms(4)))
    return L.counts()


def homogeneous_product():
    """A 4x4 written out in full, as the seed counts it (its last row too)."""
    return _matrix_product(4)


def dual_quaternion_product():
    L = Literal()
    a = (tuple(L.gen.syms(4)), tuple(L.gen.syms(4)))
    b = (tuple(L.gen.syms(4)), tuple(L.gen.syms(4)))
    r, d = dq.dq_mul(a, b)
    L.stage(list(r) + list(d))
    return L.counts()


def literal_chain(form: str, n: int) -> Counts:
    """FK of an n-link arm written out as the seed writes it (section 6.2):
    dh: n-1 products of 4x4 link matrices; poe: n products of 4x4 (n exponentials
    and M); quaternion: n-1 quaternion products for the rotation and 2n-1
    sandwiches q p q* (two quaternion products each) for the translation (seed eq.
    5.44-5.45), plus the vector sums; dualquat: n-1 dual quaternion products and
    the point transform σ (1 + ε p) σ* (two more)."""
    L = Literal()
    g = L.gen
    if form in ("dh", "poe"):
        k = n - 1 if form == "dh" else n
        T = sp.Matrix(4, 4, g.syms(16))
        for _ in range(k):
            T = sp.Matrix(4, 4, L.stage(list(T * sp.Matrix(4, 4, g.syms(16)))))
        return L.counts()
    if form == "quaternion":
        r = g.syms(4)
        for _ in range(n - 1):
            r = L.stage(qa.qmul(r, g.syms(4)))
        # q^o_i = q_{i-1} p_i q_{i-1}* - q_i p_i q_i* + q^o_{i-1}, end: q p_ep q* + q^o_n
        t = None
        for k in range(2 * n - 1):
            qk = g.syms(4)
            p = g.syms(4)
            s = L.stage(qa.qmul(L.stage(qa.qmul(qk, p)), qa.qconj(qk)))
            if t is None:
                t = s[1:]
            else:
                t = L.stage([a + b for a, b in zip(t, s[1:])])
        return L.counts()
    if form == "dualquat":
        s = (tuple(g.syms(4)), tuple(g.syms(4)))
        for _ in range(n - 1):
            r, d = dq.dq_mul(s, (tuple(g.syms(4)), tuple(g.syms(4))))
            s = (tuple(L.stage(r)), tuple(L.stage(d)))
        point = (tuple(g.syms(4)), tuple(g.syms(4)))
        r, d = dq.dq_mul(s, point)
        x = (tuple(L.stage(r)), tuple(L.stage(d)))
        L.stage(list(sum(dq.dq_mul(x, dq.dq_conj(s)), ())))
        return L.counts()
    raise ValueError(form)


NOTES = {
    "dual quaternion product": "the seed prints 34 add; written out, the three quaternion "
                               "products give 36 and combining the two dual terms 4 more",
}


def product_rows():
    """Rows of tables 6.2 and 6.3: each product written out over generic
    symbols and counted, beside the seed's figures (dicts with the columns of
    ``derive tables``)."""
    out = []
    for table, seed, products in (("6.2", SEED_62, (("rotation matrix product", rotation_matrix_product, "matrix"),
                                                    ("quaternion product", quaternion_product, "quaternion"))),
                                  ("6.3", SEED_63, (("homogeneous matrix product", homogeneous_product, "matrix"),
                                                    ("dual quaternion product", dual_quaternion_product,
                                                     "dualquat")))):
        for name, fn, form in products:
            m, a, st = seed[name]
            c = fn()
            out.append(dict(table=table, operation=name, formulation=form, n="", storage=st, mul=c.mul,
                            add=c.add, neg=c.neg, div=c.div, sqrt=c.sqrt, trig=c.trig, seed_mul=m,
                            seed_add=a, note=NOTES.get(name, agree(c, m, a))))
    return out


CHAIN_NOTES = {
    "quaternion": "the seed adds 11 for the translation sums; written out, summing the "
                  "2n-1 sandwiched vectors takes 3(2n-2) adds",
    "dualquat": "each written-out dual quaternion product has 40 adds where the seed "
                "counts 34 (see table 6.3)",
}


def agree(c, m, a, form=None):
    if (c.mul, c.add) == (m, a):
        return "agrees"
    note = f"differs by {c.mul - m:+d} mul, {c.add - a:+d} add"
    if form in CHAIN_NOTES:
        note += ": " + CHAIN_NOTES[form]
    return note

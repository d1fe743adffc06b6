"""The expression walker shared by every code printer and the op counter.

It prints a sympy expression tree node by node and counts each operator it
writes, so the counts of a program are, by construction, the operators of the
code that is emitted.  Subclasses choose the spelling (function names, number
literals, array access) but not the structure.
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

from ..counts import Counts
from ..program import Assign, Branch

ATOM, UNARY, MUL, ADD, CMP = 6, 5, 4, 3, 2

_FUNCS = {sp.sin: "sin", sp.cos: "cos", sp.tan: "tan", sp.atan: "atan", sp.atan2: "atan2",
          sp.acos: "acos", sp.asin: "asin"}


class ExprPrinter:
    func_names = {}  # language spelling of "sin", "sqrt", "fmax", …

    def __init__(self, names=None):
        self.counts = Counts()
        self.names = dict(names or {})  # Symbol -> printed name

    # -- spelling (overridden) ------------------------------------------------
    def number(self, x: float) -> str:
        return repr(float(x))

    def symbol(self, s) -> str:
        return self.names.get(s, s.name)

    def logic_and(self, parts) -> str:
        return " && ".join(parts)

    def call(self, name, args) -> str:
        return f"{self.func_names.get(name, name)}({', '.join(args)})"

    # -- the walker -----------------------------------------------------------
    def expr(self, e) -> str:
        return self._p(sp.sympify(e))[0]

    def _p(self, e):
        """(text, precedence)."""
        if e.is_Symbol:
            return self.symbol(e), ATOM
        if e.is_Number or (e.is_number and not e.free_symbols and not isinstance(e, sp.Piecewise)):
            v = float(e)  # constants (pi, -pi/2, sqrt(2) …) are folded at generation time
            return self.number(v), (ATOM if v >= 0 else UNARY)
        if e is sp.true or e is sp.false:
            raise ValueError("boolean constant in arithmetic")
        if e.is_Add:
            return self._add(e)
        if e.is_Mul:
            return self._mul(e)
        if e.is_Pow:
            return self._pow(e)
        if e.func in _FUNCS:
            name = _FUNCS[e.func]
            self.counts.trig_by_name[name] += 1
            return self.call(name, [self._p(a)[0] for a in e.args]), ATOM
        if isinstance(e, (sp.Max, sp.Min)):
            name = "fmax" if isinstance(e, sp.Max) else "fmin"
            args = [self._p(a)[0] for a in e.args]
            self.counts.cmp += len(args) - 1
            text = args[0]
            for a in args[1:]:
                text = self.call(name, [text, a])
            return text, ATOM
        if type(e).__name__ == "Cbrt":
            self.counts.sqrt += 1  # a root, counted with the square roots
            return self.call("cbrt", [self._p(e.args[0])[0]]), ATOM
        if type(e).__name__ == "CopySign":
            self.counts.cmp += 1  # a sign test and a selection, no arithmetic
            return self.call("copysign", [self._p(a)[0] for a in e.args]), ATOM
        if isinstance(e, sp.Abs):
            self.counts.cmp += 1
            return self.call("fabs", [self._p(e.args[0])[0]]), ATOM
        if isinstance(e, sp.Piecewise):
            return self._piecewise(list(e.args)), ATOM
        if isinstance(e, sp.And):
            parts = [self._wrap(a, CMP) for a in e.args]
            return self.logic_and(parts), CMP - 1
        if isinstance(e, sp.core.relational.Relational):
            self.counts.cmp += 1
            a = self._wrap(e.lhs, ADD)
            b = self._wrap(e.rhs, ADD)
            return f"{a} {e.rel_op} {b}", CMP
        raise NotImplementedError(f"cannot print {type(e).__name__}: {e}")

    def _piecewise(self, pieces):
        (val, cond), rest = pieces[0], pieces[1:]
        if cond is sp.true or not rest:
            return self._p(val)[0]
        return self.select(self.expr(cond), self._p(val)[0], self._piecewise(rest))

    def select(self, cond, a, b) -> str:
        return f"({cond} ? {a} : {b})"

    def _wrap(self, e, prec):
        text, p = self._p(e)
        return f"({text})" if p < prec else text

    def _add(self, e):
        parts = []
        for i, (neg, t) in enumerate(_signed_terms(e)):
            if neg:
                if i == 0:
                    if not t.is_Number:
                        self.counts.neg += 1  # a negative literal is folded
                    parts.append("-" + self._wrap(t, UNARY))
                else:
                    self.counts.add += 1
                    parts.append(" - " + self._wrap(t, MUL))
            else:
                if i:
                    self.counts.add += 1
                    parts.append(" + " + self._wrap(t, ADD + 1))
                else:
                    parts.append(self._wrap(t, ADD))
        return "".join(parts), ADD

    def _mul(self, e):
        coeff, factors, num, den = _mul_parts(e)
        if coeff == -1:
            self.counts.neg += 1
            return "-" + self._wrap(factors, UNARY), UNARY
        if coeff == 2 and len(factors) == 1 and factors[0].is_Symbol:
            self.counts.add += 1  # 2 x is printed x + x
            t = self.symbol(factors[0])
            return f"{t} + {t}", ADD
        num_texts = []
        for kind, f in num:
            if kind == "const":
                num_texts.append(self.number(float(f)))
            else:
                num_texts.extend(self._factor_texts(f))
        if not num_texts:
            num_texts = [self.number(1.0)]
        self.counts.mul += len(num_texts) - 1
        text = "*".join(num_texts)
        prec = UNARY if coeff < 0 else MUL
        if den:
            den_texts = []
            for f in den:
                den_texts.extend(self._factor_texts(f))
            self.counts.mul += len(den_texts) - 1
            self.counts.div += 1
            dtext = "*".join(den_texts)
            if len(den_texts) > 1:
                dtext = f"({dtext})"
            text = f"{text}/{dtext}"
        return text, prec

    def _factor_texts(self, f):
        """A factor of a product as the texts multiplied (x**3 -> [x, x, x])."""
        if f.is_Pow and f.exp.is_Integer and f.exp > 0:
            t = self._wrap(f.base, UNARY + 1)
            n = int(f.exp)
            # the base is printed once per use: count its inner operators n times
            for _ in range(n - 1):
                self._p(f.base)
            return [t] * n
        return [self._wrap(f, MUL + 1 if not f.is_Pow else MUL)]

    def _pow(self, e):
        b, x = e.args
        if x == sp.Rational(1, 2):
            self.counts.sqrt += 1
            return self.call("sqrt", [self._p(b)[0]]), ATOM
        if x == -sp.Rational(1, 2):
            self.counts.sqrt += 1
            self.counts.div += 1
            return f"{self.number(1.0)}/{self.call('sqrt', [self._p(b)[0]])}", MUL
        if x.is_Integer and x > 0:
            texts = self._factor_texts(e)
            self.counts.mul += len(texts) - 1
            return "*".join(texts), MUL
        if x.is_Integer and x < 0:
            texts = self._factor_texts(sp.Pow(b, -x))
            self.counts.mul += len(texts) - 1
            self.counts.div += 1
            d = "*".join(texts)
            return f"{self.number(1.0)}/{('(' + d + ')') if len(texts) > 1 else d}", MUL
        raise NotImplementedError(f"cannot print power {e}")

    # -- programs -------------------------------------------------------------
    def count(self, program) -> Counts:
        self.counts = Counts()
        self.statements(program.statements, lambda *a: None)
        for o in program.outputs:
            for e in o.exprs:
                self.expr(e)
        return self.counts

    def grouped_statements(self, stmts, emit, write_group):
        """statements() of a top-level list, its atan2 assignments made together
        by write_group(calls) where :func:`atan2_group` finds such a group
        (``atan2_batched``: how many, 0 if none)."""
        split = atan2_group(stmts)
        self.atan2_batched = 0
        if split is None:
            self.statements(stmts, emit)
            return
        before, calls, after = split
        self.statements(before, emit)
        self.atan2_batched = len(calls)
        write_group(calls)
        self.statements(after, emit)

    def statements(self, stmts, emit, depth=0):
        """Walk statements, calling emit(kind, depth, *texts) for each line."""
        for st in stmts:
            if isinstance(st, Assign):
                emit("assign", depth, self.symbol(st.symbol), self.expr(st.expr))
            elif isinstance(st, Branch):
                emit("declare", depth, [self.symbol(p) for p in st.phis])
                for i, (cond, body) in enumerate(st.cases):
                    if cond is None:
                        emit("else", depth)
                    else:
                        emit("if" if i == 0 else "elif", depth, self.expr(cond))
                    self.statements(body, emit, depth + 1)
                emit("end", depth)
            else:
                raise TypeError(st)


@lru_cache(maxsize=1 << 16)
def _signed_terms(e) -> tuple:
    """The terms of a sum as printed: ``(negative, magnitude or term)``, the
    positive terms first (a - b rather than -b + a), each group in sympy's
    order.  Cached: every printer (op counter, NumPy, scalar Python, C) walks
    the same expressions, and sympy's term ordering is the costly part."""
    terms = e.as_ordered_terms()
    pos = tuple((False, t) for t in terms if not _negative(t))
    return pos + tuple((True, -t) for t in terms if _negative(t))


@lru_cache(maxsize=1 << 16)
def _mul_parts(e) -> tuple:
    """A product as printed: ``(-1, -e, None, None)`` for a negation, else
    ``(coeff, factors, numerator, denominator)``, the numerator as ``("const",
    coeff)`` (when not 1) and ``("f", factor)`` entries, the denominator as the
    positive powers of the factors with negative exponents.  Cached as
    :func:`_signed_terms` is."""
    coeff, rest = e.as_coeff_Mul()
    if coeff == -1:
        return coeff, -e, None, None
    factors = sp.Mul.make_args(rest)
    num, den = [], []
    if coeff != 1:  # a constant factor (its sign folded into the literal)
        num.append(("const", coeff))
    for f in factors:
        if f.is_Pow and f.exp.is_Number and f.exp < 0:
            den.append(sp.Pow(f.base, -f.exp))
        else:
            num.append(("f", f))
    return coeff, factors, tuple(num), tuple(den)


def _negative(t) -> bool:
    if t.is_Number:
        return t < 0
    c, _ = t.as_coeff_Mul()
    return c.is_Number and c < 0


def atan2_group(stmts):
    """(before, calls, after): the top-level atan2 assignments (calls), the
    statements that do not depend on them (before, in order) and those that do
    (after, in order), so that the calls can be made together (the C's one
    vectorisable loop, the one-pose Python's one np.arctan2); None for fewer
    than two calls or when a call's arguments depend on another call."""
    calls = [st for st in stmts if isinstance(st, Assign) and isinstance(st.expr, sp.atan2)]
    if len(calls) < 2:
        return None
    ids = {id(st) for st in calls}
    tainted = {st.symbol for st in calls}
    before, after = [], []
    for st in stmts:
        if id(st) in ids:
            continue
        if _uses(st) & tainted:
            after.append(st)
            tainted |= _defines(st)
        else:
            before.append(st)
    if any(st.expr.free_symbols & tainted for st in calls):
        return None
    return before, calls, after


def _uses(st) -> set:
    if isinstance(st, Assign):
        return set(st.expr.free_symbols)
    out = set()
    for cond, body in st.cases:
        if cond is not None:
            out |= cond.free_symbols
        for b in body:
            out |= _uses(b)
    return out


def _defines(st) -> set:
    if isinstance(st, Assign):
        return {st.symbol}
    out = set(st.phis)
    for _, body in st.cases:
        for b in body:
            out |= _defines(b)
    return out

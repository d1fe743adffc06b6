"""sympy's ``opt_cse`` (sympy.simplify.cse_main, order ``"none"``, no matrix
expressions) with its sign tests made without assumption queries.

``sp.cse(exprs, symbols=names, order="none")`` with no optimizations is
``tree_cse(exprs, iter(names), opt_cse(exprs, "none"), "none")``;
:func:`cse` is that with :func:`opt_cse` below, which finds the same
substitutions in the same order.  The difference is how it asks whether a
product or a sum "could extract a minus sign": sympy's ``Mul`` test builds
``-e`` to compare it with ``e`` (true only with an infinite coefficient) and
then asks the coefficient ``is_extended_negative``, an assumption query that
builds the facts of every new rational number; here the sign of a rational
coefficient is read from its numerator.  On the 2577 expressions of the
three_parallel_703 test arm's ``ik_poe`` this is about a third of
``opt_cse``'s time.
"""
from __future__ import annotations

import importlib

import sympy as sp
from sympy.core.containers import OrderedSet
from sympy.utilities.iterables import iterable

# the module, not the function sympy.simplify.cse re-exported under the same name
_cm = importlib.import_module("sympy.simplify.cse_main")
Unevaluated, match_common_args, topological_sort, tree_cse = (
    _cm.Unevaluated, _cm.match_common_args, _cm.topological_sort, _cm.tree_cse)


def cse(exprs, names):
    """``sp.cse(exprs, symbols=names, order="none")`` for a list of sympy
    expressions without matrices: (replacements, reduced expressions)."""
    return tree_cse(exprs, iter(names), opt_cse(exprs), order="none")


def minus(e) -> bool:
    """``e.could_extract_minus_sign()``.  A rational number: its sign.  A
    product whose first factor is rational: sympy returns False if ``e ==
    -e`` (a coefficient c finite and nonzero makes -e's coefficient -c, so
    never), else ``c.is_extended_negative``: the numerator's sign.  A product
    whose first factor is no number: False either way.  A sum: sympy's count
    of negative terms (each by this test) and its tie break."""
    if e.is_Rational:
        return e.p < 0
    if e.is_Mul:
        c = e.args[0]
        if c.is_Rational:
            return c.p < 0
        if not c.is_Number:
            return False
        return e.could_extract_minus_sign()
    if e.is_Add:
        neg = sum(1 for a in e.args if minus(a))
        pos = len(e.args) - neg
        if pos != neg:
            return pos < neg
        return bool(e.sort_key() < (-e).sort_key())
    return e.could_extract_minus_sign()


def _factors(m):
    """``m.args_cnc(cset=False)`` of a product: for a commutative one (c, [])
    with c its factors, a negative number other than -1 in front split into
    -1 and its magnitude (a rational's sign read from its numerator)."""
    if not m.is_commutative:
        return m.args_cnc(cset=False)
    c = list(m.args)
    c0 = c[0]
    negative = (c0.p < 0) if c0.is_Rational else (c0.is_Number and c0.is_extended_negative)
    if negative and c0 is not sp.S.NegativeOne:
        c[:1] = [sp.S.NegativeOne, -c0]
    return c, []


def opt_cse(exprs) -> dict:
    """``sympy.simplify.cse_main.opt_cse(exprs, order="none")`` for
    expressions without matrices, with :func:`minus` and :func:`_factors`
    for its sign tests."""
    opt_subs = {}
    adds, muls = OrderedSet(), OrderedSet()
    seen_subexp, collapsible_subexp = set(), set()

    def find_opts(expr):
        if not isinstance(expr, (sp.Basic, Unevaluated)):
            return
        if expr.is_Atom or expr.is_Order:
            return
        if iterable(expr):
            list(map(find_opts, expr))
            return
        if expr in seen_subexp:
            return
        seen_subexp.add(expr)
        list(map(find_opts, expr.args))
        if minus(expr):
            neg_expr = sp.Add(*(-i for i in expr.args)) if isinstance(expr, sp.Add) else -expr
            if not neg_expr.is_Atom:
                opt_subs[expr] = Unevaluated(sp.Mul, (sp.S.NegativeOne, neg_expr))
                seen_subexp.add(neg_expr)
                expr = neg_expr
        if isinstance(expr, (sp.Mul, sp.Add)):
            if len(expr.args) == 1:
                collapsible_subexp.add(expr)
            else:
                (muls if isinstance(expr, sp.Mul) else adds).add(expr)
        elif isinstance(expr, sp.Pow):
            base, exp = expr.base, expr.exp
            if exp.could_extract_minus_sign():
                opt_subs[expr] = Unevaluated(sp.Pow, (sp.Pow(base, -exp), -1))

    for e in exprs:
        if isinstance(e, (sp.Basic, Unevaluated)):
            find_opts(e)

    # multinary operations with a single argument collapse
    edges = [(s, s.args[0]) for s in collapsible_subexp if s.args[0] in collapsible_subexp]
    for e in reversed(topological_sort((collapsible_subexp, edges))):
        opt_subs[e] = opt_subs.get(e.args[0], e.args[0])

    # products split into their commutative part
    commutative_muls = OrderedSet()
    for m in muls:
        c, nc = _factors(m)
        if c:
            c_mul = m.func(*c)
            if nc:
                opt_subs[m] = m.func(*nc) if c_mul == 1 else m.func(c_mul, m.func(*nc), evaluate=False)
            if len(c) > 1:
                commutative_muls.add(c_mul)

    match_common_args(sp.Add, adds, opt_subs)
    match_common_args(sp.Mul, commutative_muls, opt_subs)
    return opt_subs

"""``Max`` and ``Min`` for the IK programs: sympy's, built without evaluation
where evaluation provably changes nothing.

``sp.Max(*args)`` (``Min`` likewise) flattens nested Max, drops its
identity, factors nested Min/Max, and compares every pair of arguments
(``x >= y``, an assumption query on ``x - y``), dropping the dominated ones;
then it stores the remaining set, ordered.  When every argument is a plain
real symbol ``s`` or an affine form ``c0 + c1 s`` (rational ``c0``, ``c1 !=
0``), with at most one finite number among them, no two with the same
``(s, c1)``, every difference ``x - y`` is an affine function of real
variables that is not constant: it takes both signs, so no sound comparison
decides it and nothing is dropped; there is nothing nested to flatten or
factor.  The result is then ``Max(*args, evaluate=False)`` (the same set,
ordered the same way), built without the pairwise queries: most of the
programs' Max/Min are of indicator symbols such as ``Max(ls, 1 - fits)``.
"""
from __future__ import annotations

import math

import sympy as sp

_REAL = sp.Symbol("x", real=True).assumptions0


def _affine_key(a):
    """(s, c1) for a = s, c1 s or c0 + c1 s (rationals, s a symbol with only
    the assumption real), else None."""
    if a.is_Add:
        if len(a.args) != 2 or not a.args[0].is_Rational:
            return None
        a = a.args[1]
    c = sp.S.One
    if a.is_Mul:
        if len(a.args) != 2 or not a.args[0].is_Rational:
            return None
        c, a = a.args
    if a.is_Symbol and a.assumptions0 == _REAL:
        return a, c
    return None


def _unevaluated_is_evaluated(args) -> bool:
    """Whether the evaluated Max/Min of ``args`` (sympified) is the
    unevaluated one (see the module docstring)."""
    keys, numbers = set(), 0
    for a in args:
        if a.is_Rational or (a.is_Float and math.isfinite(float(a))):
            numbers += 1
            if numbers > 1:
                return False
            continue
        k = _affine_key(a)
        if k is None or k in keys:
            return False
        keys.add(k)
    return len(keys) + numbers >= 2 and len(keys) >= 1


def Max(*args):
    """``sp.Max(*args)``."""
    args = [sp.sympify(a) for a in args]
    if _unevaluated_is_evaluated(args):
        return sp.Max(*args, evaluate=False)
    return sp.Max(*args)


def Min(*args):
    """``sp.Min(*args)``."""
    args = [sp.sympify(a) for a in args]
    if _unevaluated_is_evaluated(args):
        return sp.Min(*args, evaluate=False)
    return sp.Min(*args)

"""Operation counts by the rules of shared/CONVENTIONS.md.

``mul`` binary multiplications (a constant factor other than ±1 counts, x**2 is
one), ``add`` binary additions and subtractions, ``neg`` unary minus that could
not be folded into an add, ``div``, ``sqrt`` and ``trig`` calls (by name), and
``cmp`` comparisons (branches), reported apart.

Two modes share these rules:
- *derived*: :func:`count_program` counts a :class:`~derive.program.Program` by
  walking exactly the expression trees the printers print (the printers call
  the same walker, so the counts are those of the emitted code);
- *literal*: :func:`count_literal` counts a textbook formula written out
  as is, without CSE (what reproduces the seed's tables 6.2 and 6.3).
"""
from __future__ import annotations

from .counts import TRIG, Counts
from .printers.base import ExprPrinter

__all__ = ["TRIG", "Counts", "count_program", "count_literal"]


def count_program(program) -> Counts:
    """Derived counts: the operators of the program as the printers emit it
    (every printer spells the same walk; the counts do not depend on the spelling)."""
    return ExprPrinter().count(program)


def count_literal(exprs) -> Counts:
    """Literal counts of expressions written out as is (no CSE, no expansion)."""
    p = ExprPrinter()
    for e in exprs:
        p.expr(e)
    return p.counts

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

__all__ = ["TRIG", "Counts", "count_program", "count_body", "count_per_solution", "count_literal"]


def count_program(program) -> Counts:
    """Derived counts: the operators of the program as the printers emit it
    (every printer spells the same walk; the counts do not depend on the spelling),
    with its per-solution program (near-ideal IK) counted once per solution slot:
    :func:`count_body` plus :func:`count_per_solution`."""
    return count_body(program) + count_per_solution(program)


def count_body(program) -> Counts:
    """The operators of the program's own body (what its ``ops:`` line leads with)."""
    return ExprPrinter().count(program)


def count_per_solution(program) -> Counts:
    """The per-solution program's counts times the number of solution slots
    (the length of the ``fl`` output): the most it adds per call; zero when
    there is none."""
    per = getattr(program, "per_solution", None)
    out = Counts()
    if per is None:
        return out
    one = ExprPrinter().count(per)
    for o in program.outputs:
        if o.name == "fl":
            for _ in o.exprs:
                out += one
    return out


def count_literal(exprs) -> Counts:
    """Literal counts of expressions written out as is (no CSE, no expansion)."""
    p = ExprPrinter()
    for e in exprs:
        p.expr(e)
    return p.counts

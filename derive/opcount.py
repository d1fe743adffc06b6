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

from collections import Counter
from dataclasses import dataclass, field

TRIG = ("sin", "cos", "tan", "atan2", "atan", "acos", "asin")


@dataclass
class Counts:
    mul: int = 0
    add: int = 0
    neg: int = 0
    div: int = 0
    sqrt: int = 0
    cmp: int = 0
    trig_by_name: Counter = field(default_factory=Counter)

    @property
    def trig(self) -> int:
        return sum(self.trig_by_name.values())

    def __iadd__(self, other: "Counts"):
        self.mul += other.mul
        self.add += other.add
        self.neg += other.neg
        self.div += other.div
        self.sqrt += other.sqrt
        self.cmp += other.cmp
        self.trig_by_name.update(other.trig_by_name)
        return self

    def __add__(self, other):
        out = Counts()
        out += self
        out += other
        return out

    def as_dict(self):
        d = dict(mul=self.mul, add=self.add, neg=self.neg, div=self.div, sqrt=self.sqrt,
                 trig=self.trig)
        if self.cmp:
            d["cmp"] = self.cmp
        return d

    def line(self) -> str:
        """``mul=N add=N neg=N div=N sqrt=N trig=N (sin=6 cos=6)`` — the banner form."""
        s = (f"mul={self.mul} add={self.add} neg={self.neg} div={self.div} "
             f"sqrt={self.sqrt} trig={self.trig}")
        if self.trig:
            s += " (" + " ".join(f"{k}={self.trig_by_name[k]}" for k in TRIG
                                 if self.trig_by_name[k]) + ")"
        if self.cmp:
            s += f" cmp={self.cmp}"
        return s


def count_program(program) -> Counts:
    """Derived counts: the operators of the program as the printers emit it."""
    from .printers.c import CPrinter
    return CPrinter().count(program)


def count_literal(exprs) -> Counts:
    """Literal counts of expressions written out as is (no CSE, no expansion)."""
    from .printers.c import CPrinter
    p = CPrinter()
    for e in exprs:
        p.expr(e)
    return p.counts

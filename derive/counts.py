"""The operation counts of a piece of code (the rules are in :mod:`derive.opcount`).

A leaf module: the expression walker (:mod:`derive.printers.base`) fills a
:class:`Counts` as it prints, and the op counter (:mod:`derive.opcount`) runs
that walker; neither imports the other's users.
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

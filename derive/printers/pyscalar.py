"""Python-float spelling of the shared walker: one pose, ``math`` functions.

The same program the NumPy printer prints, for a single point: selections are
conditional expressions (only the chosen side is evaluated) and branches are
``if``/``elif``/``else`` statements.  ``math`` raises where NumPy returns NaN or
inf (``sqrt`` of a negative, a division by zero, ``acos`` outside [-1, 1]): the
generated module catches that and evaluates the pose on the array path instead,
so both paths give the same results.  Max/Min against a constant ``c`` are
``(c if c >= x else x)`` (NaN propagates as with ``np.maximum``; Python's
``max`` does not), ``x`` bound once with ``:=`` when it is an expression; other
Max/Min of two are ``(a if a >= b else b if b >= a else math.nan)`` inline (the
same NaN rule; an operand that is an expression bound once with ``:=``).

atan2 is ``math.atan2``: NumPy's vectorised arctan2 (SIMD, e.g. SVML on
AVX-512) and libm's can differ in the last bit, so an angle of the one-pose path
may be one ulp off the array path's; flags and validity are computed before the
angles and are the same.  (np.arctan2 of the one pose's angles made the paths
bitwise equal but cost a sixth of the one-pose time.)
"""
from __future__ import annotations

import re

from ..program import Assign
from .base import ExprPrinter, _defines, _uses


def registers(program) -> dict:
    """Symbol -> register name for the top-level assignments of a one-point
    program, each register reused once its value is dead (a linear scan over
    the statements in order: a value's last use is the last top-level statement
    that reads it, a branch reading what its cases read, or the end for the
    outputs).  CPython keeps every local alive to the function's end: with one
    name per temporary the TX60's poe IK held some 300 floats, against 85 locals
    now, and a 600-statement test function took 1.4 times as long as with
    reused names (likely because freed floats are reused while still in
    cache).  A register is free for a statement's target
    once the statement's right-hand side has read it; symbols a branch assigns
    keep their names."""
    stmts = program.statements
    end = len(stmts)
    last = {}
    for k, st in enumerate(stmts):
        for s in _uses(st):
            last[s] = k
    for o in program.outputs:
        for e in o.exprs:
            for s in e.free_symbols:
                last[s] = end
    taken = {s.name for st in stmts for s in _defines(st) | _uses(st)}
    taken |= {s.name for o in program.outputs for e in o.exprs for s in e.free_symbols}
    prefix = next(p for p in ("r", "_r", "__r", "___r") if not any(
        n.startswith(p) and n[len(p):].isdigit() for n in taken))
    names, free, count = {}, [], 0
    dying = {}  # statement index -> registers whose value it reads last
    for k, st in enumerate(stmts):
        for reg in dying.pop(k, ()):
            free.append(reg)
        if not isinstance(st, Assign):
            continue
        if free:
            reg = free.pop()
        else:
            reg, count = f"{prefix}{count}", count + 1
        names[st.symbol] = reg
        dying.setdefault(max(last.get(st.symbol, k), k) + (0 if st.symbol in last else 1), []).append(reg)
    return names


_LITERAL = re.compile(r"-?[0-9][0-9.e+-]*\Z")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class MathPrinter(ExprPrinter):
    func_names = {"sin": "math.sin", "cos": "math.cos", "tan": "math.tan", "atan2": "math.atan2",
                  "atan": "math.atan", "acos": "math.acos", "asin": "math.asin",
                  "sqrt": "math.sqrt", "fabs": "abs",
                  "copysign": "math.copysign"}

    def __init__(self, names=None):
        super().__init__(names)
        self._temps = 0

    def call(self, name, args) -> str:
        if name in ("fmax", "fmin") and len(args) == 2:
            lit = [bool(_LITERAL.match(a)) for a in args]
            if lit[0] != lit[1]:
                c, x = (args[0], args[1]) if lit[0] else (args[1], args[0])
                op = ">=" if name == "fmax" else "<="
                if _NAME.match(x):
                    return f"({c} if {c} {op} {x} else {x})"
                t = f"_m{self._temps}"
                self._temps += 1
                return f"({c} if {c} {op} ({t} := {x}) else {t})"
        if name in ("fmax", "fmin") and len(args) == 2:
            # np.maximum/np.minimum inline: NaN when either side is NaN
            op = ">=" if name == "fmax" else "<="
            a, b = (self._bound(x) for x in args)
            self.counts.cmp += 1  # the second comparison, written for NaN
            return f"({a[1]} if {a[0]} {op} {b[0]} else {b[1]} if {b[1]} {op} {a[1]} else math.nan)"
        if name == "cbrt":  # math.cbrt is Python 3.11+
            return f"math.copysign(abs({args[0]}) ** (1.0 / 3.0), {args[0]})"
        return super().call(name, args)

    def _bound(self, x):
        """(first use, later uses) of an operand evaluated once: a name or a
        literal as it is, an expression bound to a fresh temporary with ``:=``."""
        if _NAME.match(x) or _LITERAL.match(x):
            return x, x
        t = f"_m{self._temps}"
        self._temps += 1
        return f"({t} := {x})", t

    def select(self, cond, a, b) -> str:
        return f"({a} if {cond} else {b})"

    def logic_and(self, parts) -> str:
        return " and ".join(f"({p})" for p in parts)

    def lines(self, program, indent="    "):
        """Body lines (the function's own indentation included); the top-level
        temporaries in registers (:func:`registers`)."""
        self.names.update(registers(program))
        out = []
        empty = []  # per open block: whether it has no statement yet

        def emit(kind, depth, *a):
            pad = indent * (depth + 1)
            if kind == "assign":
                out.append(f"{pad}{a[0]} = {a[1]}")
                if empty:
                    empty[-1] = False
            elif kind == "declare":
                pass
            elif kind in ("if", "elif", "else"):
                if kind != "if" and empty and empty[-1]:
                    out.append(f"{pad}{indent}pass")
                if kind == "if":
                    out.append(f"{pad}if {a[0]}:")
                elif kind == "elif":
                    out.append(f"{pad}elif {a[0]}:")
                else:
                    out.append(f"{pad}else:")
                if kind == "if":
                    empty.append(True)
                else:
                    empty[-1] = True
            elif kind == "end":
                if empty.pop():
                    out.append(f"{pad}{indent}pass")
                if empty:
                    empty[-1] = False

        self.statements(program.statements, emit)
        return out

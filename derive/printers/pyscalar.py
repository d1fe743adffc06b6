"""Python-float spelling of the shared walker: one pose, ``math`` functions.

The same program the NumPy printer prints, for a single point: selections are
conditional expressions (only the chosen side is evaluated) and branches are
``if``/``elif``/``else`` statements.  ``math`` raises where NumPy returns NaN or
inf (``sqrt`` of a negative, a division by zero, ``acos`` outside [-1, 1]): the
generated module catches that and evaluates the pose on the array path instead,
so both paths give the same results.  Max/Min against a constant ``c`` are
``(c if c >= x else x)`` (NaN propagates as with ``np.maximum``; Python's
``max`` does not), ``x`` bound once with ``:=`` when it is an expression; other
Max/Min call ``_maximum``/``_minimum``, which propagate NaN the same way.

atan2 is NumPy's: math.atan2 and NumPy's vectorised arctan2 differ in the last
bit on some inputs, which would reorder tied solutions and move copies at a
joint limit between the two paths.  When a program's top-level atan2 calls do
not depend on one another (:func:`~.base.atan2_group`, as in the C's one loop)
they are one ``np.arctan2`` on two lists; otherwise each call is
``_atan2(y, x)``, the module's ``float(np.arctan2(y, x))``.
"""
from __future__ import annotations

import re

from .base import ExprPrinter

_LITERAL = re.compile(r"-?[0-9][0-9.e+-]*\Z")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class MathPrinter(ExprPrinter):
    func_names = {"sin": "math.sin", "cos": "math.cos", "tan": "math.tan", "atan2": "_atan2",
                  "atan": "math.atan", "acos": "math.acos", "asin": "math.asin",
                  "sqrt": "math.sqrt", "fmax": "_maximum", "fmin": "_minimum", "fabs": "abs",
                  "copysign": "math.copysign"}

    def __init__(self, names=None):
        super().__init__(names)
        self._temps = 0
        self.atan2_batched = 0  # atan2 calls of the last lines() written as one np.arctan2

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
        if name == "cbrt":  # math.cbrt is Python 3.11+
            return f"math.copysign(abs({args[0]}) ** (1.0 / 3.0), {args[0]})"
        return super().call(name, args)

    def select(self, cond, a, b) -> str:
        return f"({a} if {cond} else {b})"

    def logic_and(self, parts) -> str:
        return " and ".join(f"({p})" for p in parts)

    def lines(self, program, indent="    "):
        """Body lines (the function's own indentation included)."""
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

        self.grouped_statements(program.statements, emit, lambda calls: out.append(self._atan2_call(calls, indent)))
        return out

    def _atan2_call(self, calls, indent):
        """The atan2 assignments of a program as one np.arctan2 of two lists
        (one NumPy call instead of one per angle, rounded as the array path)."""
        ys = ", ".join(self.expr(st.expr.args[0]) for st in calls)
        xs = ", ".join(self.expr(st.expr.args[1]) for st in calls)
        names = ", ".join(self.symbol(st.symbol) for st in calls)
        return f"{indent}{names} = np.arctan2([{ys}], [{xs}]).tolist()"

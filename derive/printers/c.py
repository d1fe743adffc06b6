"""C99 spelling of the shared walker."""
from __future__ import annotations

import math

from .base import ExprPrinter


class CPrinter(ExprPrinter):
    # max/min as static inline selections (libm's fmax/fmin are calls at -O2)
    func_names = {"fmax": "derive_max", "fmin": "derive_min"}

    def number(self, x: float) -> str:
        if not math.isfinite(x):
            raise ValueError(f"non-finite constant {x!r} in generated code")
        t = repr(float(x))
        if "." not in t and "e" not in t:
            t += ".0"
        return t

    def lines(self, program, indent="    "):
        """Body lines of a program: declarations, branches, output stores."""
        out = []

        def emit(kind, depth, *a):
            pad = indent * (depth + 1)
            if kind == "assign":
                out.append(f"{pad}{'' if a[0] in declared else 'const double '}{a[0]} = {a[1]};")
            elif kind == "declare":
                for n in a[0]:
                    declared.add(n)
                out.append(f"{pad}double {', '.join(a[0])};")
            elif kind == "if":
                out.append(f"{pad}if ({a[0]}) {{")
            elif kind == "elif":
                out.append(f"{pad}}} else if ({a[0]}) {{")
            elif kind == "else":
                out.append(f"{pad}}} else {{")
            elif kind == "end":
                out.append(f"{pad}}}")

        declared = set()
        self.statements(program.statements, emit)
        for o in program.outputs:
            for i, e in enumerate(o.exprs):
                out.append(f"{indent}{o.name}[{i}] = {self.expr(e)};")
        return out

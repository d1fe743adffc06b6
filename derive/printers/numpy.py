"""NumPy spelling of the shared walker: element-wise over leading batch axes."""
from __future__ import annotations

from .base import ExprPrinter


class NumpyPrinter(ExprPrinter):
    func_names = {"sin": "np.sin", "cos": "np.cos", "tan": "np.tan", "atan2": "np.arctan2",
                  "atan": "np.arctan", "acos": "np.arccos", "asin": "np.arcsin",
                  "sqrt": "np.sqrt", "fmax": "np.maximum", "fmin": "np.minimum", "fabs": "np.abs",
                  "copysign": "np.copysign", "cbrt": "np.cbrt"}

    def select(self, cond, a, b) -> str:
        return f"np.where({cond}, {a}, {b})"

    def logic_and(self, parts) -> str:
        return " & ".join(f"({p})" for p in parts)

    def lines(self, program, indent="    "):
        """Body lines. A branch evaluates every case and selects element-wise."""
        out = []
        stack = []  # (phis, [conds], case index)

        def emit(kind, depth, *a):
            pad = indent * (1 + 0)
            if kind == "assign":
                name = a[0]
                if stack and name in stack[-1]["phis"]:
                    name = f"{name}__{len(stack[-1]['conds'])}"
                out.append(f"{pad}{name} = {a[1]}")
            elif kind == "declare":
                stack.append({"phis": a[0], "conds": [], "cond_names": []})
            elif kind in ("if", "elif"):
                top = stack[-1]
                cname = f"_c{len(top['conds'])}_{top['phis'][0]}"
                out.append(f"{pad}{cname} = {a[0]}")
                top["conds"].append(cname)
            elif kind == "else":
                top = stack[-1]
                top["conds"].append(None)
            elif kind == "end":
                top = stack.pop()
                conds = [c for c in top["conds"] if c is not None]
                for p in top["phis"]:
                    if top["conds"][-1] is None:
                        default = f"{p}__{len(top['conds'])}"
                        choices = [f"{p}__{k + 1}" for k in range(len(conds))]
                        out.append(f"{pad}{p} = np.select([{', '.join(conds)}], "
                                   f"[{', '.join(choices)}], {default})")
                    else:
                        raise ValueError("a branch needs an else case")

        self.statements(program.statements, emit)
        return out

"""LaTeX of programs: sympy's LaTeX printer, one aligned equation per statement."""
from __future__ import annotations

import re

import sympy as sp

from ..program import Assign, Branch


def symbol_names(exprs):
    names = {}
    for e in exprs:
        for s in sp.sympify(e).free_symbols:
            m = re.fullmatch(r"([a-zA-Z]+)(\d+)", s.name)
            if m:
                names[s] = f"{m.group(1)}_{{{m.group(2)}}}"
            elif "_" in s.name:
                head, tail = s.name.split("_", 1)
                names[s] = f"{head}_{{{tail}}}"
    return names


def latex(e, names) -> str:
    return sp.latex(sp.sympify(e), symbol_names=names, mul_symbol="dot",
                    inv_trig_style="full")


def statement_lines(stmts):
    """Aligned lines ``lhs &= rhs`` for assignments; branches as cases."""
    exprs = []
    for st in stmts:
        if isinstance(st, Assign):
            exprs += [st.symbol, st.expr]
    names = symbol_names(exprs)
    out = []
    for st in stmts:
        if isinstance(st, Assign):
            out.append(f"{latex(st.symbol, names)} &= {latex(st.expr, names)}")
        elif isinstance(st, Branch):
            for cond, body in st.cases:
                head = r"\text{otherwise}" if cond is None else r"\text{if } " + latex(cond, names)
                out.append(r"&\quad " + head)
                out += [r"&\qquad " + l.replace("&=", "=") for l in statement_lines(body)]
    return out


def outputs_lines(program):
    exprs = [e for o in program.outputs for e in o.exprs]
    names = symbol_names(exprs)
    out = []
    for o in program.outputs:
        for i, e in enumerate(o.exprs):
            out.append(rf"\mathrm{{{o.name}}}_{{{i}}} &= {latex(e, names)}")
    return out

"""Equation layout shared by the LaTeX document's printers (latex_doc and
latex_general): sympy to LaTeX with rounded decimals, a rough typeset width,
and equations broken between terms to fit the line."""
from __future__ import annotations

import re

import sympy as sp

#: widest equation line, in (roughly) characters of typeset math; the page's
#: text width holds about 95 at 10pt
LINE = 72


def _round(e):
    """Exact rationals (the decimals of numeric robots: 17/40) as decimals, up to
    10 digits; halves, thirds and quarters stay fractions."""
    e = sp.sympify(e)
    reps = {r: sp.Float(r, 10) for r in e.atoms(sp.Rational) if not r.is_Integer and r.q not in (2, 3, 4)}
    return e.xreplace(reps) if reps else e


def tex(e, names) -> str:
    s = sp.latex(_round(e), symbol_names=names, inv_trig_style="full")
    s = s.replace(r"\operatorname{atan}_{2}", r"\operatorname{atan2}")
    return re.sub(r"(\d\.\d*?)0{3,}\d?(?=\D|$)", r"\1", s)


def width(s: str) -> int:
    """Rough typeset width of LaTeX math, in characters."""
    s = re.sub(r"\\(left|right|bigl|bigr|Bigl|Bigr|quad|qquad|,|;|!|displaystyle|mathrm|operatorname)", "", s)
    s = re.sub(r"\\t?frac\{([^{}]*)\}\{([^{}]*)\}", lambda m: "x" * max(len(m.group(1)), len(m.group(2))), s)
    s = re.sub(r"\\[a-zA-Z]+", "x", s)
    s = re.sub(r"[{}^_ &]", "", s)
    return len(s)


def _chunks(e, names):
    """Pieces of ``e`` that may end a line: the terms of a sum, and the terms of
    the longest sum inside a product (with its other factors in front)."""
    s = tex(e, names)
    if width(s) <= LINE - 12:
        return [s]
    if e.is_Add:
        out = []
        for k, t in enumerate(e.as_ordered_terms()):
            neg = t.could_extract_minus_sign()
            sub = _chunks(-t if neg else t, names)
            lead = "- " if neg else ("+ " if k else "")
            out.append(lead + sub[0])
            out += sub[1:]
        return out
    if e.is_Mul:
        adds = [f for f in e.args if f.is_Add]
        if adds:
            addf = max(adds, key=lambda f: len(str(f)))
            rest = sp.Mul(*[f for f in e.args if f is not addf])
            pre = "" if rest == 1 else ("- " if rest == -1 else tex(rest, names) + " ")
            inner = _chunks(addf, names)
            if len(inner) == 1:
                return [pre + r"\bigl(" + inner[0] + r"\bigr)"]
            return [pre + r"\bigl(" + inner[0]] + inner[1:-1] + [inner[-1] + r"\bigr)"]
    return [s]


def eq_lines(lhs: str, e, names, rel="=") -> list:
    """Rows of an align* for ``lhs = e``, broken between terms to fit the line."""
    chunks = _chunks(sp.sympify(e), names)
    lines, cur = [], ""
    room = LINE - width(lhs)
    for c in chunks:
        if cur and width(cur + c) > room:
            lines.append(cur)
            cur = c
        else:
            cur = (cur + " " + c) if cur else c
    lines.append(cur)
    rows = [f"{lhs} &{rel} {lines[0]}"]
    rows += [rf"&\quad {ln}" for ln in lines[1:]]
    return rows


def pack(items, room=LINE - 6, sep=r",\quad "):
    """Short ``a = b`` items side by side, as many per row as fit."""
    rows, cur = [], []
    for it in items:
        if cur and width(sep.join(cur + [it])) > room:
            rows.append(sep.join(cur))
            cur = []
        cur.append(it)
    if cur:
        rows.append(sep.join(cur))
    return rows

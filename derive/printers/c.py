"""C99 spelling of the shared walker."""
from __future__ import annotations

import math

from .base import ExprPrinter, _defines, _uses
from .base import atan2_group as _atan2_group


class CPrinter(ExprPrinter):
    # max/min as static inline selections (libm's fmax/fmin are calls at -O2)
    func_names = {"fmax": "derive_max", "fmin": "derive_min"}

    def __init__(self, names=None, own_atan2: bool = True):
        super().__init__(names)
        self.own_atan2 = own_atan2
        self.atan2_batched = 0  # atan2 calls of the last lines() written as one loop
        if own_atan2:  # the file's branch-free atan2 (atan2_source), else libm's
            self.func_names = {**self.func_names, "atan2": OWN_ATAN2}

    def number(self, x: float) -> str:
        if not math.isfinite(x):
            raise ValueError(f"non-finite constant {x!r} in generated code")
        t = repr(float(x))
        if "." not in t and "e" not in t:
            t += ".0"
        return t

    def lines(self, program, indent="    "):
        """Body lines of a program: declarations, branches, output stores."""
        split = _atan2_group(program.statements) if self.own_atan2 else None
        self.atan2_batched = 0
        if split is None:
            out = self._statement_lines(program.statements, indent, indent)
        else:
            before, calls, after = split
            self.atan2_batched = len(calls)
            out = self._statement_lines(before, indent, indent)
            out.extend(self._atan2_loop(calls, indent))
            out.extend(self._statement_lines(after, indent, indent))
        return out + self._output_lines(program, indent)

    def lane_lines(self, program, lanes: int, indent="    "):
        """The program over the ``lanes`` lanes of a block (the batch kernel's
        structure of arrays) as loops ``for (size_t lane = 0; lane < lanes;
        lane++)``: inputs read as named (e.g. ``pose[i][lane]``), output i of
        ``name`` stored to ``name[i][lane]``.  When the atan2 calls can be made
        together (as in :meth:`lines`): a lane loop up to their arguments
        (stored to ``atan2_y``/``atan2_x``, with the values the rest reads in
        ``keep``), one loop of the atan2 calls over calls and lanes, and a lane
        loop for the rest; else one lane loop.  Sets ``atan2_batched`` (the
        calls in the atan2 loop) and ``loop_cmp`` (the loops' comparisons)."""
        head = f"{indent}for (size_t lane = 0; lane < {lanes}; lane++) {{"
        inner = indent + "    "
        split = _atan2_group(program.statements) if self.own_atan2 else None
        self.atan2_batched = 0
        if split is None:
            self.loop_cmp = 1
            return ([head, *self._statement_lines(program.statements, inner),
                     *self._output_lines(program, inner, "[lane]"), f"{indent}}}"])
        before, calls, after = split
        k = len(calls)
        self.atan2_batched, self.loop_cmp = k, 4
        needed = set().union(*(_uses(st) for st in after),
                             *(e.free_symbols for o in program.outputs for e in o.exprs))
        keep = [s for st in before for s in sorted(_defines(st), key=str) if s in needed]
        out = [f"{indent}double atan2_y[{k}][{lanes}], atan2_x[{k}][{lanes}], atan2_t[{k}][{lanes}];"]
        if keep:
            out.append(f"{indent}double keep[{len(keep)}][{lanes}];")
        out += [head, *self._statement_lines(before, inner)]
        for i, st in enumerate(calls):
            out.append(f"{inner}atan2_y[{i}][lane] = {self.expr(st.expr.args[0])};")
            out.append(f"{inner}atan2_x[{i}][lane] = {self.expr(st.expr.args[1])};")
        out += [f"{inner}keep[{j}][lane] = {self.symbol(s)};" for j, s in enumerate(keep)]
        out += [f"{indent}}}", f"{indent}for (int k = 0; k < {k}; k++) {{",
                f"{inner}for (size_t lane = 0; lane < {lanes}; lane++) {{",
                f"{inner}{indent}atan2_t[k][lane] = "
                f"{self.call('atan2', ['atan2_y[k][lane]', 'atan2_x[k][lane]'])};",
                f"{inner}}}", f"{indent}}}"]
        saved = dict(self.names)
        self.names.update({s: f"keep[{j}][lane]" for j, s in enumerate(keep)})
        self.names.update({st.symbol: f"atan2_t[{i}][lane]" for i, st in enumerate(calls)})
        try:
            out += [head, *self._statement_lines(after, inner),
                    *self._output_lines(program, inner, "[lane]"), f"{indent}}}"]
        finally:
            self.names = saved
        return out

    def _output_lines(self, program, indent, lane=""):
        return [f"{indent}{o.name}[{i}]{lane} = {self.expr(e)};"
                for o in program.outputs for i, e in enumerate(o.exprs)]

    def _statement_lines(self, stmts, base, unit="    "):
        """Lines of statements, ``base`` the indentation at depth 0, ``unit`` per depth."""
        out = []
        declared = set()

        def emit(kind, depth, *a):
            pad = base + unit * depth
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

        self.statements(stmts, emit)
        return out

    def _atan2_loop(self, calls, indent):
        """The atan2 assignments of a program as one loop over arrays of their
        arguments, which compilers vectorise (its own atan2 has no branches)."""
        k = len(calls)
        ys = ", ".join(self.expr(st.expr.args[0]) for st in calls)
        xs = ", ".join(self.expr(st.expr.args[1]) for st in calls)
        out = [f"{indent}const double atan2_y[{k}] = {{{ys}}};",
               f"{indent}const double atan2_x[{k}] = {{{xs}}};",
               f"{indent}double atan2_t[{k}];",
               f"{indent}for (int k = 0; k < {k}; k++) {{",
               f"{indent * 2}atan2_t[k] = {self.call('atan2', ['atan2_y[k]', 'atan2_x[k]'])};",
               f"{indent}}}"]
        out += [f"{indent}const double {self.symbol(st.symbol)} = atan2_t[{i}];"
                for i, st in enumerate(calls)]
        return out


#: Coefficients c0..c10 of atan(r) = r + r z (c0 + c1 z + ... + c10 z^10), z = r^2,
#: |r| <= tan(pi/8): the polynomial interpolating (atan(r)/r - 1)/z at the 11
#: Chebyshev nodes of [0, tan(pi/8)^2], solved at 60 digits with mpmath (relative
#: error of the approximation below 5e-18, a twentieth of an ulp).
ATAN_COEFFS = (-0.3333333333333333, 0.1999999999999552, -0.14285714284666542,
               0.11111111015256361, -0.09090904578123903, 0.07692183190826087,
               -0.06664511447381948, 0.0585814891280221, -0.0508544973794026,
               0.03923165829558719, -0.01917688711906226)


OWN_ATAN2 = "derive_atan2"


def atan2_source() -> str:
    """C99 text of ``static inline double derive_atan2(double y, double x)``
    (and its two bit-cast helpers): atan2 without branches or calls, written on
    the bits so that baseline x86-64 (SSE2: no 64-bit integer compares, no
    blends) still vectorises a loop calling it and scalar code has no
    data-dependent jumps.  |x|, |y| are ordered (non-negative doubles order as
    their bits) so that t = min/max <= 1; for t > tan(pi/8) the angle is
    pi/4 + atan((min - max)/(min + max)); the result m pi/4 +- atan(r), m in
    0..4, is added as m hi + (m lo +- p) with pi/4 = hi + lo (hi has three
    trailing zero bits, so m hi is exact).  Both zero: the divisor becomes the
    least subnormal.  Its domain is what the IK functions pass it for a pose
    they accept (their arguments are finite): |x|, |y| <= 2^1022 (min + max
    cannot overflow), one of them infinite, signed zeros and NaN as C99 Annex
    F's atan2; both infinite gives NaN (Annex F: an odd multiple of pi/4), and
    beyond 2^1022 min + max may overflow.  Leaving those two cases out (they
    cost a quarter of its operations) makes the IK's atan2 loop 7-13 % faster."""
    c = [CPrinter().number(v) for v in ATAN_COEFFS]
    return f"""#include <stdint.h>
#include <string.h>

// ops: mul=0 add=0 neg=0 div=0 sqrt=0 trig=0
static inline uint64_t derive_bits(double v) {{ uint64_t u; memcpy(&u, &v, sizeof u); return u; }}
// ops: mul=0 add=0 neg=0 div=0 sqrt=0 trig=0
static inline double derive_double(uint64_t u) {{ double v; memcpy(&v, &u, sizeof v); return v; }}

/* atan2(y, x) without branches or libm calls (within 2 ulp of libm's, see
 * tests/test_c_atan2.py) for |x|, |y| <= 2^1022 or one of them infinite, with
 * Annex F's signed zeros and NaN; NaN when both are infinite. */
// ops: mul=21 add=26 neg=0 div=1 sqrt=0 trig=0 cmp=0
static inline double derive_atan2(double y, double x)
{{
    const uint64_t SIGN = 0x8000000000000000u;
    const uint64_t bx = derive_bits(x), by = derive_bits(y);
    const uint64_t ux = bx & ~SIGN, uy = by & ~SIGN;
    /* non-negative doubles order as their bits: a < b iff (a - b) >> 63 */
    const uint64_t sw = (ux - uy) >> 63;
    const uint64_t msw = 0u - sw;
    const double num = derive_double(uy ^ ((uy ^ ux) & msw));
    const double den = derive_double(ux ^ ((ux ^ uy) & msw));
    const uint64_t big = (derive_bits(0.41421356237309503 * den) - derive_bits(num)) >> 63;
    const uint64_t mb = 0u - big;
    const double n2 = num - derive_double(derive_bits(den) & mb);
    const double d2 = den + derive_double(derive_bits(num) & mb);
    const uint64_t d2b = derive_bits(d2);
    const double r = n2 / derive_double(d2b | ((d2b - 1u) >> 63));
    const double z = r * r;
    const double z2 = z * z;
    const double z4 = z2 * z2;
    const double e0 = {c[0]} + {c[1]} * z;
    const double e1 = {c[2]} + {c[3]} * z;
    const double e2 = {c[4]} + {c[5]} * z;
    const double e3 = {c[6]} + {c[7]} * z;
    const double e4 = {c[8]} + {c[9]} * z;
    const double f0 = e0 + e1 * z2;
    const double f1 = e2 + e3 * z2;
    const double f2 = e4 + {c[10]} * z2;
    const double poly = (f0 + f1 * z4) + f2 * (z4 * z4);
    const double p = r + r * (z * poly);
    const uint64_t neg = bx >> 63;
    const uint64_t m1 = big + ((2u - 2u * big) & msw);
    const uint64_t m = m1 + ((4u - 2u * m1) & (0u - neg));
    const double md = derive_double(0x4330000000000000u | m) - 4503599627370496.0;
    const double sp = derive_double(derive_bits(p) ^ ((sw ^ neg) << 63));
    const double a = md * 0.7853981633974483 + (md * 3.061616997868383e-17 + sp);
    return derive_double((derive_bits(a) & ~SIGN) | (by & SIGN));
}}
"""

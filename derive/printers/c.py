"""C99 spelling of the shared walker."""
from __future__ import annotations

import math

from .base import ExprPrinter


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
        if self.own_atan2:
            self.grouped_statements(program.statements, emit, lambda calls: out.extend(self._atan2_loop(calls, indent)))
        else:
            self.atan2_batched = 0
            self.statements(program.statements, emit)
        for o in program.outputs:
            for i, e in enumerate(o.exprs):
                out.append(f"{indent}{o.name}[{i}] = {self.expr(e)};")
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
    trailing zero bits, so m hi is exact).  Both infinite: t = 1; beyond 2^1000
    both are scaled by 2^-8 so that min + max cannot overflow; both zero: the
    divisor becomes the least subnormal.  Signed zeros, infinities and NaN as
    C99 Annex F's atan2."""
    c = [CPrinter().number(v) for v in ATAN_COEFFS]
    return f"""#include <stdint.h>
#include <string.h>

// ops: mul=0 add=0 neg=0 div=0 sqrt=0 trig=0
static inline uint64_t derive_bits(double v) {{ uint64_t u; memcpy(&u, &v, sizeof u); return u; }}
// ops: mul=0 add=0 neg=0 div=0 sqrt=0 trig=0
static inline double derive_double(uint64_t u) {{ double v; memcpy(&v, &u, sizeof v); return v; }}

/* atan2(y, x) without branches or libm calls (within 2 ulp of libm's, see
 * tests/test_c_atan2.py); Annex F's signed zeros, infinities and NaN. */
// ops: mul=23 add=30 neg=0 div=1 sqrt=0 trig=0 cmp=0
static inline double derive_atan2(double y, double x)
{{
    const uint64_t SIGN = 0x8000000000000000u, ONE = 0x3ff0000000000000u;
    const uint64_t bx = derive_bits(x), by = derive_bits(y);
    const uint64_t ux = bx & ~SIGN, uy = by & ~SIGN;
    /* non-negative doubles order as their bits: a < b iff (a - b) >> 63 */
    const uint64_t sw = (ux - uy) >> 63;
    const uint64_t msw = 0u - sw;
    uint64_t lo = uy ^ ((uy ^ ux) & msw);
    uint64_t hi = ux ^ ((ux ^ uy) & msw);
    const uint64_t t = (lo ^ 0x7ff0000000000000u) | (hi ^ 0x7ff0000000000000u);
    const uint64_t mi = 0u - (((t - 1u) & ~t) >> 63);
    lo = lo ^ ((lo ^ ONE) & mi);
    hi = hi ^ ((hi ^ ONE) & mi);
    const uint64_t sc = (0x7e70000000000000u - hi) >> 63;
    const double s = derive_double(ONE - (sc << 55));
    const double num = derive_double(lo) * s;
    const double den = derive_double(hi) * s;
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

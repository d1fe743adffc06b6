"""The generated C's own atan2 (derive/printers/c.py's ``atan2_source``) against
libm's atan2: compiled with the strict flags, within 2 ulp over a dense sweep of
the circle at two scales, over random bit patterns (every exponent, subnormals,
infinities, NaN) and on the edge cases (signed zeros, infinities, NaN, the
extremes), with the same signed zeros and NaN as libm, within its domain
(|x|, |y| <= 2^1022 or one of them infinite; pairs of finite values beyond it
are counted and skipped); NaN when both are infinite, as documented."""
from __future__ import annotations

import subprocess

from derive.printers.c import atan2_source
from tests.cbuild import CC, CFLAGS

HARNESS = r"""
#include <stdio.h>
#include <stdint.h>
#include <string.h>
#include <math.h>
@ATAN2@
static int64_t ordered(double a)
{
    int64_t i;
    memcpy(&i, &a, sizeof i);
    return i < 0 ? INT64_MIN - i : i;
}
static double worst = 0.0;
static long bad = 0, n = 0, skipped = 0;
static void check(double y, double x)
{
    if (!isinf(x) && !isinf(y) && (fabs(x) > 0x1p1022 || fabs(y) > 0x1p1022)) {
        skipped++; /* outside the domain: min + max may overflow */
        return;
    }
    const double a = derive_atan2(y, x), b = atan2(y, x);
    n++;
    if (isinf(x) && isinf(y)) {
        if (!isnan(a)) {
            bad++;
            printf("both infinite at y=%a x=%a: %a, not NaN\n", y, x, a);
        }
        return;
    }
    if (isnan(a) || isnan(b)) {
        if (!(isnan(a) && isnan(b))) {
            bad++;
            printf("NaN mismatch at y=%a x=%a: %a, libm %a\n", y, x, a, b);
        }
        return;
    }
    if (a == 0.0 && b == 0.0 && signbit(a) != signbit(b)) {
        bad++;
        printf("signed zero at y=%a x=%a: %a, libm %a\n", y, x, a, b);
    }
    const int64_t d = ordered(a) - ordered(b);
    const double u = (double)(d < 0 ? -d : d);
    if (u > worst) {
        worst = u;
        printf("%g ulp at y=%a x=%a: %a, libm %a\n", u, y, x, a, b);
    }
}
static uint64_t rng = 88172645463325252ULL;
static double random_bits(void)
{
    double v;
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    memcpy(&v, &rng, sizeof v);
    return v;
}
int main(void)
{
    const long steps = 1000000;
    for (long i = 0; i < steps; i++) {
        const double t = -3.141592653589793 + 6.283185307179586 * ((double)i + 0.5) / (double)steps;
        check(sin(t), cos(t));
        check(1e-5 * sin(t), 3e-5 * cos(t));
        check(2e300 * sin(t), 2e300 * cos(t));
    }
    for (long i = 0; i < steps; i++) {
        const double y = random_bits();
        check(y, random_bits());
    }
    const double edge[] = {0.0, -0.0, 1.0, -1.0, 0.5, -3.0, HUGE_VAL, -HUGE_VAL, NAN, -NAN,
                           4.9406564584124654e-324, -4.9406564584124654e-324,
                           2.2250738585072014e-308, 1.7976931348623157e308,
                           -1.7976931348623157e308, 1e-300, 1e300};
    const int ne = (int)(sizeof edge / sizeof edge[0]);
    for (int i = 0; i < ne; i++) {
        for (int j = 0; j < ne; j++) {
            check(edge[i], edge[j]);
        }
    }
    printf("checked %ld, skipped %ld, worst %g ulp, %ld mismatches\n", n, skipped, worst, bad);
    return bad != 0 || worst > 2.0;
}
"""


def test_atan2_within_2_ulp_of_libm(tmp_path):
    src = tmp_path / "atan2_check.c"
    src.write_text(HARNESS.replace("@ATAN2@", atan2_source()))
    exe = tmp_path / "atan2_check"
    proc = subprocess.run([CC, *CFLAGS, "-o", str(exe), str(src), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0 and not (proc.stdout + proc.stderr).strip(), proc.stdout + proc.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout
    assert "checked 3998338, skipped 1951," in run.stdout, run.stdout

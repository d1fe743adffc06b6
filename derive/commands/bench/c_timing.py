"""The generated C, timed: a benchmark driver compiled with the solver (two
translation units, so no call is inlined into the timing loop), and the
hand-written OPW baseline beside the generated IK where the robot has an OPW
model."""
from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

from ...progress import bar
from .results import CC, CFLAGS, OPW_MODELS, POOL, Timing

#: The benchmark driver.  @INCLUDE@, @NJ@, @CALLS@ are filled in per robot;
#: BENCH_FK / BENCH_IK expand to a direct (not through a pointer) call loop.
DRIVER_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <time.h>
#include "@INCLUDE@"

#define NJ @NJ@
#define NSOL @NSOL@
#define POOL @POOL@

static double Q[POOL][NJ];
static double P[POOL][7];
static volatile double sink;

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void report(const char *kind, const char *form, double *t, int reps, long calls)
{
    qsort(t, (size_t)reps, sizeof(double), cmp_double);
    double med = reps % 2 ? t[reps / 2] : 0.5 * (t[reps / 2 - 1] + t[reps / 2]);
    printf("%s %s median_ns=%.3f min_ns=%.3f max_ns=%.3f reps=%d calls=%ld\n",
           kind, form, med, t[0], t[reps - 1], reps, calls);
}

/* xorshift64*: a fixed, portable pool of joint vectors in [-range, range] */
static unsigned long long rng_state = 0x9E3779B97F4A7C15ULL;
static double urand(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ULL) >> 11) / 9007199254740992.0;
}

/* calls per repetition so that one repetition takes about target_ns */
#define CALIBRATE(CALL, target_ns, calls_out) do { \
    long n_ = 64; \
    for (;;) { \
        double t0_ = now_ns(); \
        for (long i_ = 0; i_ < n_; i_++) { long i = i_; CALL; } \
        double dt_ = now_ns() - t0_; \
        if (dt_ > 0.2 * (target_ns) || n_ > (1L << 30)) { \
            double c_ = (double)n_ * (target_ns) / (dt_ > 1.0 ? dt_ : 1.0); \
            calls_out = c_ < 64.0 ? 64L : (long)c_; break; } \
        n_ *= 4; } } while (0)

#define TIME(KIND, FORM, CALL) do { \
    long calls; double t[reps]; \
    CALIBRATE(CALL, target_ns, calls); \
    for (int r = 0; r < reps; r++) { \
        double t0 = now_ns(); \
        for (long i = 0; i < calls; i++) { CALL; } \
        t[r] = (now_ns() - t0) / (double)calls; } \
    report(KIND, FORM, t, reps, calls); } while (0)

#define BENCH_FK(FN, FORM) do { double pose[7]; double acc = 0.0; \
    TIME("fk", FORM, (FN(Q[i & (POOL - 1)], pose), acc += pose[0])); sink = acc; } while (0)

#define BENCH_IK(FN, FORM) do { double qs[NSOL][NJ]; int fl[NSOL]; double acc = 0.0; \
    long nsol = 0; \
    for (int k = 0; k < POOL; k++) nsol += FN(P[k], qs, fl); \
    printf("solutions %s %ld of %d poses\n", FORM, nsol, POOL); \
    TIME("ik", FORM, (acc += FN(P[i & (POOL - 1)], qs, fl) + qs[0][0])); sink = acc; } while (0)

#ifdef BENCH_OPW
/* the hand-written OPW baseline (benchmarks/opw_baseline.c): its 8 solutions
 * are checked against the generated FK before it is timed */
#include "opw_baseline.h"
static const double OPW_PRM[7] = {@OPW_PRM@};
#define BENCH_OPW_IK() do { double qs[8][NJ]; double acc = 0.0; long good = 0; \
    for (int k = 0; k < POOL; k++) { \
        opw_ik(OPW_PRM, P[k], qs); \
        for (int s = 0; s < 8; s++) { \
            double pp[7], ep = 0.0, em = 0.0, eq = 0.0; \
            @DEFAULT_FK@(qs[s], pp); \
            for (int j = 0; j < 3; j++) ep += fabs(pp[j] - P[k][j]); \
            for (int j = 3; j < 7; j++) { em += fabs(pp[j] - P[k][j]); eq += fabs(pp[j] + P[k][j]); } \
            if (ep + (em < eq ? em : eq) < 1e-9) good++; } } \
    printf("solutions opw_baseline %ld of %d poses\n", good, POOL); \
    TIME("ik", "opw_baseline", (opw_ik(OPW_PRM, P[i & (POOL - 1)], qs), acc += qs[0][0])); \
    sink = acc; } while (0)
#endif

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 15;
    double target_ns = (argc > 2 ? atof(argv[2]) : 50.0) * 1e6;
    if (reps < 1) reps = 1;
    for (int k = 0; k < POOL; k++)
        for (int j = 0; j < NJ; j++)
            Q[k][j] = (2.0 * urand() - 1.0) * 3.0;
    for (int k = 0; k < POOL; k++)
        @DEFAULT_FK@(Q[k], P[k]);
@BENCH_CALLS@
    return 0;
}
"""


#: The hand-written C baseline of the OPW algorithm (Brandstötter et al. 2014)
#: in the checkout, timed beside the generated C IK when the robot has an OPW
#: model (``OPW_MODELS``).
OPW_BASELINE_C = Path(__file__).resolve().parents[3] / "benchmarks" / "opw_baseline.c"


def driver_source(gen, fk_forms, ik_forms, max_solutions, opw_prm=None) -> str:
    name = gen.robot.c_name
    calls = [f'    BENCH_FK({name}_fk_{f}, "{f}");' for f in fk_forms]
    calls += [f'    BENCH_IK({name}_ik_{f}, "{f}");' for f in ik_forms]
    src = DRIVER_C
    if opw_prm is not None:
        src = "#define BENCH_OPW 1\n" + src
        calls.append("    BENCH_OPW_IK();")
    prm = ", ".join(repr(float(v)) for v in (opw_prm or (0.0,) * 7))
    for k, v in {"@INCLUDE@": gen.h.name, "@NJ@": str(gen.robot.n),
                 "@NSOL@": str(max(1, max_solutions)), "@POOL@": str(POOL),
                 "@DEFAULT_FK@": f"{name}_fk", "@OPW_PRM@": prm,
                 "@BENCH_CALLS@": "\n".join(calls)}.items():
        src = src.replace(k, v)
    return src


def opw_baseline_params(robot_name):
    """(a1, a2, b, c1, c2, c3, c4) if the C baseline applies to this robot."""
    m = OPW_MODELS.get(robot_name)
    if m is None or not OPW_BASELINE_C.exists():
        return None
    return tuple(m[k] for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4"))



def run_c(gen, fk_forms, ik_forms, max_solutions, work, reps, target_ms, show=False):
    """Compile and run the driver: ({(kind, form): Timing}, {form: (solutions
    found, poses)}, the compile command).  ``show``: a progress bar over the
    timed functions (when stderr is a terminal)."""
    drv = Path(work) / "bench_main.c"
    opw = opw_baseline_params(gen.robot.name) if gen.robot.n == 6 else None
    if opw is not None and not OPW_BASELINE_C.exists():
        # benchmarks/ is part of the checkout, not of an installed wheel
        print(f"[bench] {OPW_BASELINE_C} not found (run from a checkout): no OPW baseline",
              file=sys.stderr)
        opw = None
    drv.write_text(driver_source(gen, fk_forms, ik_forms, max_solutions, opw))
    exe = Path(work) / "bench_main"
    extra = [f"-I{OPW_BASELINE_C.parent}", str(OPW_BASELINE_C)] if opw else []
    cmd = [CC, *CFLAGS, f"-I{gen.directory}", *extra[:1], "-o", str(exe), str(drv), str(gen.c),
           *extra[1:], "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the benchmark failed:\n$ {shlex.join(cmd)}\n{proc.stderr}")
    n_timed = len(fk_forms) + len(ik_forms) + (opw is not None)
    lines = []
    with subprocess.Popen([str(exe), str(reps), str(target_ms)], stdout=subprocess.PIPE,
                          text=True) as proc, \
            bar(total=n_timed, desc="bench: C", unit="function", enabled=show) as b:
        for line in proc.stdout:
            lines.append(line)
            if line.split()[:1] in (["fk"], ["ik"]):
                b.update(1)
    if proc.returncode != 0:
        raise RuntimeError(f"the benchmark driver failed (exit {proc.returncode})")
    timings, sols = {}, {}
    for line in lines:
        parts = line.split()
        if parts[0] in ("fk", "ik"):
            kv = dict(p.split("=") for p in parts[2:])
            timings[(parts[0], parts[1])] = Timing(float(kv["median_ns"]), float(kv["min_ns"]),
                                                   int(kv["reps"]), {"calls": int(kv["calls"])})
        elif parts[0] == "solutions":
            sols[parts[1]] = (int(parts[2]), int(parts[4]))
    return timings, sols, shlex.join(cmd)



"""``derive bench``: time the generated FK and IK, in C and NumPy (the seed's
figures 6.5 and 6.6, regenerated).

The robot is generated into a temporary directory with the same code path as
``derive ROBOT``.  Its C file is compiled with ``cc -O2 -std=c99`` together
with a small benchmark driver (``DRIVER_C`` below, a separate translation
unit, so no call is inlined into the timing loop); the driver times each
``<name>_fk_<form>`` and ``<name>_ik_<form>`` with ``clock_gettime`` over
many calls on a pool of 1024 seeded random joint vectors (for IK: their FK
poses) and prints the median over repeated runs in ns per call.  The NumPy
module is timed for one pose per call and for one batch of 10^5 poses.  If
``py_opw_kinematics`` (Rust behind a Python binding) is importable, its IK of
the TX60 is timed beside ours as a reference.  Results: a table on stdout,
two PNG bar charts, and a section in BENCHMARKS.md.
"""
from __future__ import annotations

import datetime as _dt
import os
import platform
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .args import ArgumentParser
from .. import genmod

CC = os.environ.get("CC", "cc")
CFLAGS = ("-O2", "-std=c99")
POOL = 1024
BATCH = 100_000
QUICK_BATCH = 10_000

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


@dataclass
class Timing:
    median: float          # ns per call (C, NumPy single) or ns per pose (batch)
    minimum: float
    reps: int
    extra: dict = field(default_factory=dict)


@dataclass
class Results:
    robot: str
    fk_forms: list
    ik_forms: list
    c: dict                # ("fk"|"ik", form) -> Timing
    np_single: dict        # ("fk"|"ik", form) -> Timing (ns per call)
    np_batch: dict         # ("fk"|"ik", form) -> Timing (ns per pose)
    ops_c: dict            # ("fk"|"ik", form) -> ops text
    ops_py: dict
    opw: dict              # name -> Timing, empty if not available
    batch: int
    quick: bool
    machine: dict
    command: str
    date: str
    solutions_c: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    reps_c: int = 0
    reps_single: int = 0
    reps_batch: int = 0
    target_ms: float = 0.0
    np_found: dict = field(default_factory=dict)   # form -> valid NumPy solutions on POOL poses


# ---------------------------------------------------------------------------
# operation counts from the emitted files

_OPS = re.compile(r"^\s*(?://|#)\s*ops:\s*(.*?)\s*(?:\*/)?\s*$")
_C_DEF = re.compile(r"^(?:void|int)\s+(\w+)\s*\(")
_PY_DEF = re.compile(r"^def\s+(\w+)\s*\(")


def ops_lines(path) -> dict:
    """{function name: the text after 'ops:'} for every function in a
    generated .c or .py file (the ops line just above the definition)."""
    out, last = {}, None
    for line in Path(path).read_text().splitlines():
        m = _OPS.match(line)
        if m:
            last = m.group(1)
            continue
        d = _C_DEF.match(line) or _PY_DEF.match(line)
        if d:
            if last is not None:
                out[d.group(1)] = last
            last = None
    return out


def short_ops(text: str, keys=None) -> str:
    """'mul=64 add=39 neg=4 div=0 sqrt=0 trig=12 (sin=6 cos=6) cmp=1' ->
    '64 mul 39 add 4 neg 12 trig 1 cmp' (zeros dropped; only ``keys`` if given)."""
    main = re.sub(r"\([^)]*\)", " ", text)
    parts = [f"{v} {k}" for k, v in re.findall(r"(\w+)=(\d+)", main)
             if v != "0" and (keys is None or k in keys)]
    return " ".join(parts) if parts else "0"


# ---------------------------------------------------------------------------
# machine description


def machine_info() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        uname = subprocess.run(["uname", "-a"], capture_output=True, text=True).stdout.strip()
    except OSError:
        uname = " ".join(platform.uname())
    try:
        cc = subprocess.run([CC, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        cc = CC
    try:
        load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        load = "?"
    return dict(uname=uname, cpu=cpu, ncpu=os.cpu_count(), cc=cc, cflags=" ".join(CFLAGS),
                python=platform.python_version(), numpy=np.__version__, load=load)


# ---------------------------------------------------------------------------
# C


#: The hand-written C baseline of the OPW algorithm (Brandstötter et al. 2014)
#: in the checkout, timed beside the generated C IK when the robot has an OPW
#: model (``OPW_MODELS``).
OPW_BASELINE_C = Path(__file__).resolve().parents[2] / "benchmarks" / "opw_baseline.c"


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



def run_c(gen, fk_forms, ik_forms, max_solutions, work, reps, target_ms):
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
    proc = subprocess.run([str(exe), str(reps), str(target_ms)], capture_output=True, text=True,
                          check=True)
    timings, sols = {}, {}
    for line in proc.stdout.splitlines():
        parts = line.split()
        if parts[0] in ("fk", "ik"):
            kv = dict(p.split("=") for p in parts[2:])
            timings[(parts[0], parts[1])] = Timing(float(kv["median_ns"]), float(kv["min_ns"]),
                                                   int(kv["reps"]), {"calls": int(kv["calls"])})
        elif parts[0] == "solutions":
            sols[parts[1]] = (int(parts[2]), int(parts[4]))
    return timings, sols, shlex.join(cmd)


# ---------------------------------------------------------------------------
# NumPy and the reference


def _time_single(fn, arg, reps, target_s):
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn(arg)
        dt = time.perf_counter() - t0
        if dt > 0.2 * target_s or n >= 1 << 20:
            break
        n *= 4
    n = max(1, int(n * target_s / max(dt, 1e-9)))
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n):
            fn(arg)
        ts.append((time.perf_counter() - t0) / n * 1e9)
    return Timing(statistics.median(ts), min(ts), reps, {"calls": n})


def _time_batch(fn, arg, reps, size):
    fn(arg)  # warm-up
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn(arg)
        ts.append((time.perf_counter() - t0) / size * 1e9)
    return Timing(statistics.median(ts), min(ts), reps, {"batch": size})


def run_numpy(mod, fk_forms, ik_forms, reps_single, reps_batch, target_s, batch):
    rng = np.random.default_rng(2024)
    Qb = rng.uniform(-3.0, 3.0, (batch, mod.N_JOINTS))
    Pb = mod.fk(Qb)
    q1, p1 = Qb[0].copy(), Pb[0].copy()
    single, bat = {}, {}
    for f in fk_forms:
        single[("fk", f)] = _time_single(lambda q, f=f: mod.fk(q, form=f), q1, reps_single, target_s)
        bat[("fk", f)] = _time_batch(lambda q, f=f: mod.fk(q, form=f), Qb, reps_batch, batch)
    for f in ik_forms:
        single[("ik", f)] = _time_single(lambda p, f=f: mod.ik(p, form=f), p1, reps_single, target_s)
        bat[("ik", f)] = _time_batch(lambda p, f=f: mod.ik(p, form=f), Pb, reps_batch, batch)
    return single, bat, Qb, Pb


#: py_opw_kinematics' model of the TX2-60 (radians, no offsets or flips):
#: the same chain as staubli_tx60.yaml, q_opw = q and the same 4x4 poses
#: (pinned in tests/test_ik_reference.py).
OPW_MODELS = {"staubli_tx60": dict(a1=0.0, a2=0.0, b=0.02, c1=0.375, c2=0.29, c3=0.31, c4=0.07)}


def run_opw(robot_name, mod, Qb, reps_single, reps_batch, target_s, batch):
    """Timings of py_opw_kinematics (Rust behind a Python binding), or {} with
    the reason as a note."""
    if robot_name not in OPW_MODELS:
        return {}, f"py_opw_kinematics: no OPW model of {robot_name} known here"
    try:
        from py_opw_kinematics import KinematicModel, Robot as OPWRobot
    except ImportError:
        return {}, "py_opw_kinematics not installed: no reference timing"
    opw = OPWRobot(KinematicModel(**OPW_MODELS[robot_name]), degrees=False)
    Ts = opw.batch_forward(Qb)
    ours = mod.fk_matrix(Qb[:100])
    err = float(np.abs(Ts.as_matrix()[:100] - ours).max())
    if err > 1e-9:
        return {}, f"py_opw_kinematics: its FK differs from ours by {err:.1e}: not timed"
    T1 = Ts[0]
    out = {"inverse (one pose, all solutions)":
           _time_single(opw.inverse, T1, reps_single, target_s),
           "batch_inverse (one solution per pose)":
           _time_batch(opw.batch_inverse, Ts, reps_batch, batch)}
    return out, None


# ---------------------------------------------------------------------------
# the whole benchmark


def run(robot="staubli_tx60", quick=False, log=None) -> Results:
    log = log or (lambda *a: None)
    reps_c, target_ms = (3, 5.0) if quick else (15, 50.0)
    reps_single, reps_batch, target_s = (3, 2, 0.02) if quick else (9, 7, 0.2)
    batch = QUICK_BATCH if quick else BATCH
    with tempfile.TemporaryDirectory(prefix="derive-bench-") as work:
        log(f"[bench] generating {robot}")
        gen = genmod.generate(robot, work)
        mod = genmod.import_module(gen.py)
        fk_forms = list(mod.FORMS)
        ik_forms = list(getattr(mod, "IK_FORMS", ()))
        nsol = int(getattr(mod, "MAX_SOLUTIONS", 1))
        oc, op = ops_lines(gen.c), ops_lines(gen.py)
        name = gen.robot.c_name
        ops_c = {("fk", f): oc.get(f"{name}_fk_{f}", "?") for f in fk_forms}
        ops_c.update({("ik", f): oc.get(f"{name}_ik_{f}", "?") for f in ik_forms})
        ops_py = {("fk", f): op.get(f"_fk_{f}", "?") for f in fk_forms}
        ops_py.update({("ik", f): op.get(f"_ik_{f}", "?") for f in ik_forms})
        log(f"[bench] C: {CC} {' '.join(CFLAGS)}, {reps_c} repetitions of ~{target_ms:g} ms")
        c, sols, _ = run_c(gen, fk_forms, ik_forms, nsol, work, reps_c, target_ms)
        log(f"[bench] NumPy: one call ({reps_single} repetitions), batch {batch} ({reps_batch})")
        single, bat, Qb, Pb = run_numpy(mod, fk_forms, ik_forms, reps_single, reps_batch,
                                        target_s, batch)
        np_found = {f: float(mod.ik(Pb[:POOL], form=f).valid.sum()) for f in ik_forms}
        opw, note = run_opw(gen.robot.name, mod, Qb, reps_single, reps_batch, target_s, batch)
    res = Results(robot=gen.robot.c_name, fk_forms=fk_forms, ik_forms=ik_forms, c=c,
                  np_single=single, np_batch=bat, ops_c=ops_c, ops_py=ops_py, opw=opw,
                  batch=batch, quick=quick, machine=machine_info(), command="",
                  date=_dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
                  solutions_c=sols, reps_c=reps_c, reps_single=reps_single,
                  reps_batch=reps_batch, target_ms=target_ms)
    if note:
        res.notes.append(note)
    for f, n in np_found.items():
        if n < 0.5 * nsol * POOL:
            res.notes.append(f"WARNING: the NumPy ik(form={f!r}) returned only {int(n)} valid "
                             f"solutions for {POOL} reachable poses (C: "
                             f"{sols.get(f, ('?',))[0]}): its time is that of the computation, "
                             "its output is wrong")
    res.np_found = np_found
    return res


# ---------------------------------------------------------------------------
# output


def _fmt(ns: float) -> str:
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    if ns >= 1e4:
        return f"{ns / 1e3:.1f} µs"
    if ns >= 1e3:
        return f"{ns / 1e3:.2f} µs"
    return f"{ns:.1f} ns"


def table_rows(res: Results):
    rows = []
    for kind, forms in (("fk", res.fk_forms), ("ik", res.ik_forms)):
        for f in forms:
            k = (kind, f)
            rows.append([f"{kind}_{f}", short_ops(res.ops_c.get(k, "?")),
                         _fmt(res.c[k].median) if k in res.c else "–",
                         _fmt(res.np_single[k].median), _fmt(res.np_batch[k].median)])
    k = ("ik", "opw_baseline")
    if k in res.c:
        rows.append(["ik, OPW baseline (hand-written C)", "not counted", _fmt(res.c[k].median),
                     "–", "–"])
    return rows


HEADERS = ["function", "ops (C, from the `ops:` line)", "C, per call",
           "NumPy, one call", "NumPy, per pose in a batch"]


def markdown_table(res: Results) -> str:
    hdr = list(HEADERS)
    hdr[-1] = f"NumPy, per pose in a batch of {res.batch}"
    lines = ["| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)]
    for r in table_rows(res):
        lines.append("| " + " | ".join(r) + " |")
    return "\n".join(lines)


def text_table(res: Results) -> str:
    rows = [HEADERS] + table_rows(res)
    w = [max(len(r[i]) for r in rows) for i in range(len(HEADERS))]
    out = []
    for j, r in enumerate(rows):
        out.append("  ".join(c.ljust(w[i]) if i < 2 else c.rjust(w[i]) for i, c in enumerate(r)))
        if j == 0:
            out.append("  ".join("-" * x for x in w))
    return "\n".join(out)


def opw_lines(res: Results):
    return [f"{k}: {_fmt(t.median)}" + (" per pose" if "batch" in t.extra else " per call")
            for k, t in res.opw.items()]


def section(res: Results, png_names=()) -> str:
    m = res.machine
    L = [f"<!-- derive bench {res.robot}: begin -->",
         f"## {res.robot}" + (" (quick run: fewer repetitions, smaller batch)" if res.quick else ""),
         "",
         f"- date: {res.date}",
         f"- command: `{res.command}`",
         f"- machine: `{m['uname']}`",
         f"- CPU: {m['cpu']} ({m['ncpu']} logical CPUs)",
         f"- compiler: {m['cc']}; flags `{m['cflags']}` (driver and solver in separate "
         "translation units: every call is a real call)",
         f"- Python {m['python']}, NumPy {m['numpy']}; load average at the end "
         f"{m.get('load', '?')} (1, 5, 15 min)",
         "",
         f"Medians over repeated runs ({res.reps_c} in C, {res.reps_single} for one NumPy "
         f"call, {res.reps_batch} for a NumPy batch). C: ns per call, each repetition a loop "
         f"of calls lasting ~{res.target_ms:g} ms over a pool of {POOL} seeded random joint "
         "vectors in [-3, 3] rad (IK: their FK poses). NumPy, one call: `fk(q)` / `ik(pose)` "
         "on a single `(6,)` / `(7,)` input, Python call overhead included. NumPy, batch: one "
         f"call on {res.batch} inputs, divided by {res.batch}. Solutions found by the C IK "
         f"on the {POOL} pool poses: " +
         (", ".join(f"{f} {v[0]}" for f, v in res.solutions_c.items() if f != "opw_baseline")
          or "–") + ".",
         "",
         markdown_table(res),
         "",
         *([f"The OPW baseline is `benchmarks/opw_baseline.c`, the closed form of "
            "Brandstötter, Angerer and Hofbaur (2014) written by hand in C99 from the paper "
            "(8 solutions per call, no validity flags), compiled with the same flags; "
            f"{res.solutions_c['opw_baseline'][0]} of its {8 * POOL} solutions on the pool "
            "meet their pose to 1e-9 by the generated FK.", ""]
           if "opw_baseline" in res.solutions_c else []),
         "The seed timed its Matlab 7 implementations on an Intel Core 2 Duo 2.2 GHz "
         "(its table 6.4); these are the generated solvers on the machine above.",
         ""]
    if res.opw:
        L += ["Reference: `py_opw_kinematics` (Rust `rs-opw-kinematics` behind a Python "
              "binding; the time includes the binding and its scipy `RigidTransform` "
              "conversion; `batch_inverse` returns one solution per pose, not all eight):",
              ""]
        L += [f"- {x}" for x in opw_lines(res)]
        L.append("")
    for n in res.notes:
        L += [f"- {n}", ""]
    if png_names:
        L += ["Charts (the seed's figures 6.5 and 6.6): " +
              ", ".join(f"[{Path(p).name}]({p})" for p in png_names), ""]
    L.append(f"<!-- derive bench {res.robot}: end -->")
    return "\n".join(L) + "\n"


BENCH_HEADER = ("# Benchmarks\n\n"
                "Written by `derive bench ROBOT` (see `derive/bench.py`); each robot's section "
                "is replaced when the command is run again. Operation counts are the `ops:` "
                "lines of the emitted C functions.\n\n")


def update_markdown(path, res: Results, png_names=()) -> Path:
    path = Path(path)
    text = path.read_text() if path.exists() else BENCH_HEADER
    new = section(res, png_names)
    pat = re.compile(rf"<!-- derive bench {re.escape(res.robot)}: begin -->.*?"
                     rf"<!-- derive bench {re.escape(res.robot)}: end -->\n?", re.DOTALL)
    if pat.search(text):
        text = pat.sub(lambda _m: new, text, count=1)
    else:
        if not text.endswith("\n\n"):
            text = text.rstrip("\n") + "\n\n"
        text += new
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def charts(res: Results, out_dir) -> list:
    """PNG bar charts: FK times per formulation (figure 6.5) and IK times
    (figure 6.6), one panel per implementation."""
    from .arm3d import pyplot
    plt = pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind, forms, fig_no in (("fk", res.fk_forms, "6.5"), ("ik", res.ik_forms, "6.6")):
        if not forms:
            continue
        panels = [("C (-O2), ns per call", {f: res.c[(kind, f)].median for f in forms if (kind, f) in res.c}),
                  ("NumPy, one call, µs", {f: res.np_single[(kind, f)].median / 1e3 for f in forms}),
                  (f"NumPy, batch of {res.batch}, ns per pose",
                   {f: res.np_batch[(kind, f)].median for f in forms})]
        ref = {}
        if kind == "ik" and ("ik", "opw_baseline") in res.c:
            ref[0] = ("OPW baseline\n(hand-written C)", res.c[("ik", "opw_baseline")].median)
        if kind == "ik" and res.opw:
            for k, t in res.opw.items():
                if "batch" in t.extra:
                    ref[2] = ("opw (Rust)\n1 sol./pose", t.median)
                else:
                    ref[1] = ("opw (Rust)\nall sol.", t.median / 1e3)
        fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.4))
        for i, (ax, (title, vals)) in enumerate(zip(axes, panels)):
            labels = [f"{f}\n{short_ops(res.ops_c.get((kind, f), '?'), ('mul', 'add'))}\n"
                      f"{short_ops(res.ops_c.get((kind, f), '?'), ('div', 'sqrt', 'trig'))}"
                      if i == 0 else f for f in vals]
            heights = [vals[f] for f in vals]
            colors = [f"C{forms.index(f)}" for f in vals]
            if i in ref:
                labels.append(ref[i][0])
                heights.append(ref[i][1])
                colors.append("0.6")
            bars = ax.bar(range(len(labels)), heights, color=colors)
            ax.set_xticks(range(len(labels)))
            ax.set_xticklabels(labels, fontsize=6.5)
            ax.set_title(title, fontsize=10)
            for b, h in zip(bars, heights):
                ax.annotate(f"{h:.0f}" if h >= 100 else f"{h:.3g}", (b.get_x() + b.get_width() / 2, h), ha="center",
                            va="bottom", fontsize=8)
            ax.set_ylim(0, max(heights) * 1.18 if heights else 1)
        what = "forward" if kind == "fk" else "inverse"
        fig.suptitle(f"{res.robot}: {what} kinematics times by formulation (cf. the seed's "
                     f"figure {fig_no}), medians; under the C bars the ops of each C function "
                     "(mul add / div sqrt trig)",
                     fontsize=9)
        fig.tight_layout()
        p = out_dir / f"{res.robot}_{kind}_times.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def _rel(p: Path, base: Path) -> str:
    try:
        return os.path.relpath(p.resolve(), base.resolve())
    except ValueError:
        return str(p)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = ArgumentParser(prog="derive bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("robot", nargs="?", default="staubli_tx60")
    ap.add_argument("--out", default="bench", help="directory of the PNG charts (default: bench)")
    ap.add_argument("--markdown", default="BENCHMARKS.md",
                    help="Markdown file whose section for ROBOT is written or replaced "
                         "(default: BENCHMARKS.md)")
    ap.add_argument("--quick", action="store_true",
                    help="fewer repetitions and a batch of 10^4 (for tests; numbers are noisier)")
    ap.add_argument("-q", "--quiet", action="store_true")
    args = ap.parse_args(argv)
    log = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr, flush=True))
    res = run(args.robot, quick=args.quick, log=log)
    as_module = Path(sys.argv[0]).resolve() == Path(__file__).resolve().parents[1] / "__main__.py"
    res.command = shlex.join((["python", "-m"] if as_module else []) + ["derive", "bench", *argv])
    print(f"{res.robot}: medians ({'quick' if res.quick else 'full'} run)")
    print(text_table(res))
    for line in opw_lines(res):
        print(f"py_opw_kinematics (Rust behind Python) {line}")
    for n in res.notes:
        print(n)
    pngs = charts(res, args.out)
    md = Path(args.markdown)
    names = [_rel(p, md.parent) for p in pngs]
    update_markdown(md, res, names)
    log(f"[bench] wrote {', '.join(str(p) for p in pngs)} and the {res.robot} section of {md}")
    return 0

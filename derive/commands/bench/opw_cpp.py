"""The generated scalar C IK against opw_kinematics (the hand-written C++
closed form of OPW arms, Eigen-based; its headers are not part of derive and
are found with ``--opw-include DIR``), per call at -O3, interleaved in one
process.

Four translation units, so that every call is a real call: the generated
``<name>.c`` (``cc -O3 -std=c99``), the same file built again as the vector
batch kernel (``-DDERIVE_VECTOR_BATCH -fno-math-errno -fno-trapping-math``, its
functions renamed ``<name>_vec_*`` by macros), a wrapper that calls
``opw_kinematics::inverse<double>`` (``g++ -O3 -std=c++17``) and the driver.
Before timing, on the pool of 1024 seeded random joint vectors (in [-3, 3]
rad) and their FK poses: opw's ``forward`` against the generated FK, and the
solution sets: every exact solution of ``<name>_ik`` among opw's finite ones
and every finite opw solution that meets its pose (to 1e-9 by the generated
FK) among ours, angles compared modulo 2 pi to 1e-7 rad.  Then repetitions of
~``target_ms`` each, the two solvers and ``<name>_ik_batch`` of both builds
(one call on BIG seeded random FK poses each, per pose; the vector build's
solutions, flags and counts compared with the scalar ``<name>_ik`` first) in
turn, the order reversed every repetition; medians and min-max over the
repetitions.
"""
from __future__ import annotations

import os
import re
import shlex
import statistics
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from .results import CC, OPW_MODELS, POOL

CXX = os.environ.get("CXX", "g++")
C_FLAGS = ("-O3", "-std=c99")
VECTOR_FLAGS = ("-DDERIVE_VECTOR_BATCH", "-fno-math-errno", "-fno-trapping-math")
#: Poses of the batch timings.
BIG = 100000
CXX_FLAGS = ("-O3", "-DNDEBUG", "-std=c++17")
EIGEN_DIRS = (Path("/usr/include/eigen3"), Path("/usr/local/include/eigen3"))

#: The checkout's default --opw-include: shared/ beside the repository.
DEFAULT_INCLUDE = (Path(__file__).resolve().parents[3].parent / "shared" / "third_party"
                   / "opw_kinematics" / "include")

WRAPPER_CPP = r"""
#include <opw_kinematics/opw_kinematics.h>

static const opw_kinematics::Parameters<double> &params()
{
    static opw_kinematics::Parameters<double> p = [] {
        opw_kinematics::Parameters<double> q;
        q.a1 = @A1@; q.a2 = @A2@; q.b = @B@; q.c1 = @C1@; q.c2 = @C2@; q.c3 = @C3@; q.c4 = @C4@;
        return q;
    }();
    return p;
}

opw_kinematics::Solutions<double> opw_ik(const Eigen::Isometry3d &pose)
{
    return opw_kinematics::inverse<double>(params(), pose);
}

Eigen::Isometry3d opw_fk(const std::array<double, 6> &q)
{
    return opw_kinematics::forward<double>(params(), q);
}
"""

DRIVER_CPP = r"""
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <algorithm>
#include <array>
#include <Eigen/Geometry>
#include <opw_kinematics/opw_kinematics.h>
extern "C" {
#include "@HEADER@"
void @NAME@_vec_ik_batch(size_t n, const double *poses, double *q, int *flags, int *counts, int threads);
}

#define NJ 6
#define NSOL @NSOL@
#define POOL @POOL@

opw_kinematics::Solutions<double> opw_ik(const Eigen::Isometry3d &pose);
Eigen::Isometry3d opw_fk(const std::array<double, 6> &q);

static double Q[POOL][NJ];
static double P[POOL][7];
static Eigen::Isometry3d T[POOL];
#define BIG @BIG@
static double BP[BIG][7];
static double BQ[BIG * NSOL * NJ];
static int BF[BIG * NSOL];
static int BC[BIG];
static volatile double sink;

static double clock_ns(clockid_t c)
{
    timespec ts;
    clock_gettime(c, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}
/* the time this thread ran (not the time it waited for a core: the machine is shared) */
static double now_ns() { return clock_ns(CLOCK_THREAD_CPUTIME_ID); }
static double wall_ns() { return clock_ns(CLOCK_MONOTONIC); }

static unsigned long long rng_state = 0x9E3779B97F4A7C15ULL;
static double urand()
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ULL) >> 11) / 9007199254740992.0;
}

static double wrapped(double a)
{
    return std::fabs(std::remainder(a, 2.0 * M_PI));
}

static bool same(const double *a, const double *b)
{
    for (int j = 0; j < NJ; j++)
        if (!(wrapped(a[j] - b[j]) < 1e-7)) return false;
    return true;
}

static Eigen::Isometry3d to_iso(const double p[7])
{
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = Eigen::Quaterniond(p[3], p[4], p[5], p[6]).toRotationMatrix();
    t.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
    return t;
}

static double pose_error(const double q[NJ], const Eigen::Isometry3d &target)
{
    double p[7];
    @NAME@_fk(q, p);
    Eigen::Isometry3d t = to_iso(p);
    return std::max((t.linear() - target.linear()).cwiseAbs().maxCoeff(),
                    (t.translation() - target.translation()).cwiseAbs().maxCoeff());
}

static double derive_loop(long calls)
{
    double qs[NSOL][NJ];
    int fl[NSOL];
    double acc = 0.0;
    for (long i = 0; i < calls; i++) acc += @NAME@_ik(P[i & (POOL - 1)], qs, fl) + qs[0][0];
    return acc;
}

static double opw_loop(long calls)
{
    double acc = 0.0;
    for (long i = 0; i < calls; i++) acc += opw_ik(T[i & (POOL - 1)])[0][0];
    return acc;
}

typedef void (*batch_fn)(size_t, const double *, double *, int *, int *, int);

static double batch_calls(batch_fn f, long calls)
{
    double acc = 0.0;
    for (long i = 0; i < calls; i++) {
        f(BIG, &BP[0][0], BQ, BF, BC, 1);
        acc += BQ[0];
    }
    return acc;
}

static double batch_loop(long calls) { return batch_calls(@NAME@_ik_batch, calls); }
static double lanes_loop(long calls) { return batch_calls(@NAME@_vec_ik_batch, calls); }

/* poses of BIG whose vector-batch solutions, flags or count differ from @NAME@_ik's */
static long lanes_differ()
{
    @NAME@_vec_ik_batch(BIG, &BP[0][0], BQ, BF, BC, 1);
    long bad = 0;
    for (long k = 0; k < BIG; k++) {
        double qs[NSOL][NJ];
        int fl[NSOL];
        int n = @NAME@_ik(BP[k], qs, fl);
        bool same = n == BC[k];
        for (int i = 0; same && i < n; i++) {
            same = fl[i] == BF[k * NSOL + i];
            for (int j = 0; same && j < NJ; j++)
                same = std::memcmp(&qs[i][j], &BQ[(k * NSOL + i) * NJ + j], sizeof(double)) == 0;
        }
        bad += !same;
    }
    return bad;
}

typedef double (*loop_fn)(long);

static long calibrate(loop_fn f, double target_ns)
{
    long n = 16;
    for (;;) {
        double t0 = now_ns();
        sink = f(n);
        double dt = now_ns() - t0;
        if (dt > 0.2 * target_ns || n > (1L << 30)) {
            double c = (double)n * target_ns / (dt > 1.0 ? dt : 1.0);
            return c < 4.0 ? 4L : (long)c;
        }
        n *= 4;
    }
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? std::atoi(argv[1]) : 21;
    double target_ns = (argc > 2 ? std::atof(argv[2]) : 50.0) * 1e6;
    for (int k = 0; k < POOL; k++) {
        for (int j = 0; j < NJ; j++) Q[k][j] = (2.0 * urand() - 1.0) * 3.0;
        @NAME@_fk(Q[k], P[k]);
        T[k] = to_iso(P[k]);
    }
    for (long k = 0; k < BIG; k++) {
        double q[NJ];
        for (int j = 0; j < NJ; j++) q[j] = (2.0 * urand() - 1.0) * 3.0;
        @NAME@_fk(q, BP[k]);
    }
    /* correctness first */
    double fk_err = 0.0;
    long n_exact = 0, n_opw = 0, n_opw_good = 0, ours_in_opw = 0, opw_in_ours = 0;
    long gen_ours = 0, gen_opw = 0, same_sets = 0;
    for (int k = 0; k < POOL; k++) {
        std::array<double, 6> qa;
        for (int j = 0; j < NJ; j++) qa[j] = Q[k][j];
        Eigen::Isometry3d f = opw_fk(qa);
        fk_err = std::max(fk_err, std::max((f.linear() - T[k].linear()).cwiseAbs().maxCoeff(),
                                           (f.translation() - T[k].translation()).cwiseAbs().maxCoeff()));
        double qs[NSOL][NJ];
        int fl[NSOL];
        int n = @NAME@_ik(P[k], qs, fl);
        opw_kinematics::Solutions<double> o = opw_ik(T[k]);
        int exact = 0, found = 0, good = 0, matched_o = 0;
        bool g1 = false, g2 = false;
        for (int i = 0; i < n; i++) {
            if (!(fl[i] & 1)) continue;
            exact++;
            if (same(qs[i], Q[k])) g1 = true;
            for (int s = 0; s < 8; s++)
                if (same(qs[i], o[s].data())) { found++; break; }
        }
        for (int s = 0; s < 8; s++) {
            bool finite = true;
            for (int j = 0; j < NJ; j++) finite = finite && std::isfinite(o[s][j]);
            if (!finite) continue;
            n_opw++;
            if (!(pose_error(o[s].data(), T[k]) < 1e-9)) continue;
            good++;
            if (same(o[s].data(), Q[k])) g2 = true;
            for (int i = 0; i < n; i++)
                if ((fl[i] & 1) && same(qs[i], o[s].data())) { matched_o++; break; }
        }
        n_exact += exact;
        n_opw_good += good;
        ours_in_opw += found;
        opw_in_ours += matched_o;
        gen_ours += g1;
        gen_opw += g2;
        same_sets += (found == exact && matched_o == good);
    }
    std::printf("check poses=%d fk_err=%.3g exact=%ld opw_finite=%ld opw_good=%ld "
                "ours_in_opw=%ld opw_in_ours=%ld gen_ours=%ld gen_opw=%ld same_sets=%ld "
                "big=%d lanes_differ=%ld\n",
                POOL, fk_err, n_exact, n_opw, n_opw_good, ours_in_opw, opw_in_ours, gen_ours,
                gen_opw, same_sets, BIG, lanes_differ());
    /* timing: the solvers in turn, the order swapped every repetition */
    loop_fn fns[4] = {derive_loop, opw_loop, batch_loop, lanes_loop};
    const char *names[4] = {"derive", "opw", "batch", "lanes"};
    long per[4] = {1, 1, BIG, BIG};
    long calls[4] = {0, 0, 1, 1};
    for (int f = 0; f < 2; f++) calls[f] = calibrate(fns[f], target_ns);
    for (int r = 0; r < reps; r++) {
        for (int m = 0; m < 4; m++) {
            int f = (r % 2 == 0) ? m : 3 - m;
            double w0 = wall_ns(), t0 = now_ns();
            sink = fns[f](calls[f]);
            double ns = (now_ns() - t0) / (double)(calls[f] * per[f]);
            double wall = (wall_ns() - w0) / (double)(calls[f] * per[f]);
            std::printf("time %s rep=%d ns=%.3f wall=%.3f calls=%ld\n", names[f], r, ns, wall, calls[f]);
        }
    }
    return 0;
}
"""


@dataclass
class OpwCpp:
    """The comparison's outcome: ``times`` {"derive"|"opw"|"batch": [ns per
    call (batch: per pose) of each repetition]}, the check counts, the commands."""
    times: dict = field(default_factory=dict)
    wall: dict = field(default_factory=dict)
    check: dict = field(default_factory=dict)
    commands: list = field(default_factory=list)
    include: str = ""
    eigen: str = "?"
    c_flags: tuple = (CC, *C_FLAGS)
    vector_flags: tuple = VECTOR_FLAGS
    cxx_flags: tuple = (CXX, *CXX_FLAGS)
    target_ms: float = 0.0

    def median(self, k):
        return statistics.median(self.times[k])

    @property
    def ratio(self):
        """derive / opw: the median over the repetitions of the ratio within one
        repetition (the two ran back to back)."""
        return self.ratio_of("derive", "opw")

    def ratio_of(self, a, b):
        """a / b: the median over the repetitions of the ratio within one."""
        return statistics.median(x / y for x, y in zip(self.times[a], self.times[b]))

    def correct(self) -> bool:
        c = self.check
        return (c["fk_err"] < 1e-9 and c["same_sets"] == c["poses"] and c["gen_ours"] == c["poses"]
                and c["ours_in_opw"] == c["exact"] and c["opw_in_ours"] == c["opw_good"]
                and c.get("lanes_differ", 0) == 0)


def eigen_dir() -> Optional[Path]:
    return next((d for d in EIGEN_DIRS if (d / "Eigen" / "Geometry").is_file()), None)


def eigen_version(d: Path) -> str:
    """``3.4.0`` from Eigen's Macros.h, or ``?``."""
    try:
        text = (d / "Eigen" / "src" / "Core" / "util" / "Macros.h").read_text()
    except OSError:
        return "?"
    v = [re.search(rf"#define EIGEN_{k}_VERSION (\d+)", text) for k in ("WORLD", "MAJOR", "MINOR")]
    return ".".join(m.group(1) for m in v) if all(v) else "?"


def find(include) -> tuple:
    """(opw include directory, Eigen directory) or (None, why not)."""
    inc = Path(include) if include else DEFAULT_INCLUDE
    if not (inc / "opw_kinematics" / "opw_kinematics.h").is_file():
        return None, (f"opw_kinematics C++ headers not found in {inc} (--opw-include DIR): "
                      "no opw_kinematics comparison")
    eig = eigen_dir()
    if eig is None:
        return None, ("Eigen headers not found (Debian: libeigen3-dev) : no opw_kinematics "
                      "comparison")
    return (inc, eig), ""


def _shown(p: Path) -> str:
    """A path as BENCHMARKS.md shows it: relative to the checkout when inside its parent."""
    try:
        return os.path.relpath(p, Path(__file__).resolve().parents[3])
    except ValueError:
        return str(p)


def _run(cmd):
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"building the opw_kinematics comparison failed:\n$ {shlex.join(cmd)}\n"
                           f"{proc.stdout}{proc.stderr}")


def run_opw_cpp(gen, include, work, reps=21, target_ms=50.0) -> tuple:
    """(OpwCpp or None, note).  ``gen``: the generated robot (genmod), ``include``:
    --opw-include (None: the checkout's default)."""
    name = gen.robot.c_name
    model = OPW_MODELS.get(gen.robot.name)
    if model is None:
        from ...ik.structure import analyse
        st = analyse(gen.robot)
        wrist = (f"{name}'s axes 4, 5, 6 do not meet: the wrist centre is {st.wrist_residual:.3g} m "
                 "off them" if st.n == 6 and not st.spherical_wrist else "")
        return None, (f"opw_kinematics C++: no OPW model of {name}: not compared (opw_kinematics "
                      "solves ortho-parallel arms with a spherical wrist" + (f"; {wrist})" if wrist else ")"))
    dirs, why = find(include)
    if dirs is None:
        return None, why
    inc, eig = dirs
    work = Path(work)
    wrap = work / "opw_wrap.cpp"
    src = WRAPPER_CPP
    for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4"):
        src = src.replace(f"@{k.upper()}@", repr(float(model[k])))
    wrap.write_text(src)
    drv = work / "opw_main.cpp"
    drv.write_text(DRIVER_CPP.replace("@HEADER@", gen.h.name).replace("@NAME@", name)
                   .replace("@NSOL@", "8").replace("@POOL@", str(POOL)).replace("@BIG@", str(BIG)))
    vec = work / "solver_vec.c"
    vec.write_text(vector_unit(gen))
    incs = [f"-I{inc}", f"-I{eig}", f"-I{gen.directory}"]
    objs = [work / "solver.o", work / "opw_wrap.o", work / "opw_main.o", work / "solver_vec.o"]
    cmds = [[CC, *C_FLAGS, f"-I{gen.directory}", "-c", str(gen.c), "-o", str(objs[0])],
            [CC, *C_FLAGS, *VECTOR_FLAGS, f"-I{gen.directory}", "-c", str(vec), "-o", str(objs[3])],
            [CXX, *CXX_FLAGS, *incs, "-c", str(wrap), "-o", str(objs[1])],
            [CXX, *CXX_FLAGS, *incs, "-c", str(drv), "-o", str(objs[2])],
            [CXX, *map(str, objs), "-o", str(work / "opw_main"), "-lm"]]
    for c in cmds:
        _run(c)
    out = subprocess.run([str(work / "opw_main"), str(reps), str(target_ms)], capture_output=True,
                         text=True, check=True).stdout
    res = OpwCpp(commands=[shlex.join(c) for c in cmds], include=_shown(inc), eigen=eigen_version(eig),
                 target_ms=target_ms)
    for line in out.splitlines():
        parts = line.split()
        if parts[0] == "check":
            res.check = {k: float(v) if k == "fk_err" else int(v)
                         for k, v in (p.split("=") for p in parts[1:])}
        elif parts[0] == "time":
            kv = dict(p.split("=") for p in parts[2:])
            res.times.setdefault(parts[1], []).append(float(kv["ns"]))
            res.wall.setdefault(parts[1], []).append(float(kv["wall"]))
    return res, ""


def vector_unit(gen) -> str:
    """A C file that is ``<name>.c`` with every function the header declares
    renamed ``<name>_vec_*`` (macros before the #include), so that a second
    build of it links beside the first."""
    name = gen.robot.c_name
    funcs = sorted(set(re.findall(rf"\b{name}_(\w+)\s*\(", gen.h.read_text())))
    lines = [f"#define {name}_{f} {name}_vec_{f}" for f in funcs]
    return "\n".join(lines + [f'#include "{gen.c.name}"', ""])


def cxx_version() -> str:
    try:
        return subprocess.run([CXX, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        return CXX

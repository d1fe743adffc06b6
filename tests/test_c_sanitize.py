"""The generated C IK of two shipped robots under AddressSanitizer and
UndefinedBehaviorSanitizer, driven over 10^5 poses per robot.

The C of ``generated/<robot>/`` (kept byte-identical to a fresh run by
test_golden.py) is compiled with a small driver written below, with
``cc -std=c99 -Wall -Wextra -Werror -fsanitize=address,undefined
-fsanitize=float-cast-overflow -fno-sanitize-recover=all -g`` (the float-cast
check is not part of GCC's ``undefined`` group; the IK casts its flags to int).
The driver reads the poses from a binary file, calls every ``<name>_ik_<form>``
and ``<name>_ik`` on each with heap buffers of exactly MAX_SOLUTIONS rows (so
that ASan sees any write past them), and writes the count, the solution rows
and the flags to a binary file that this module reads.

Poses: reachable ones (reference FK of random joints), singular ones (wrist
θ5 = 0 and 1e-10, elbow stretched and folded, wrist centre on axis 1 or, with
a shoulder offset, as near to it as it gets),
unreachable ones, huge positions (1e10 … 1e300 m and the rejection bound
itself, ± a few ulps), denormal and signed-zero components, quaternion norms
at the 1e-6 tolerance edge, NaN/inf components and random bit patterns.

Checked against the rule documented in README.md ("Generated interface"),
computed here in double precision in the order the rule states:

- -1 exactly where a component is NaN/inf, |qw² + qx² + qy² + qz² − 1| > 2e-6
  or |x| + |y| + |z| >= <NAME>_IK_POSITION_LIMIT (1e6 times the arm's length
  scale, checked against the reference robot);
- otherwise 0 … MAX_SOLUTIONS solutions, every value finite, flags exact or
  least-squares (bit 0 xor bit 1), rows past the count untouched;
- every solution flagged exact reproduces the pose (its quaternion normalised)
  by the reference FK of tests/reference.py to 1e-9;
- no sanitizer report: exit status 0 and nothing on stderr.
"""
from __future__ import annotations

import concurrent.futures as cf
import math
import os
import re
import subprocess

import numpy as np
import pytest

import reference as ref
import shipped

GENERATED = shipped.GENERATED
ROBOTS = ("staubli_tx60", "puma560")
N_POSES = 100_000
CC = "cc"
SAN_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-fsanitize=address,undefined",
             "-fsanitize=float-cast-overflow", "-fno-sanitize-recover=all", "-g")
#: the README's rules: quaternion norm² tolerance, position bound factor
NORM2_TOL = 2e-6
POSITION_FACTOR = 1e6
#: a solution flagged exact reproduces the pose to this (rotation entries, metres)
EXACT_TOL = 1e-9
CANARY = 12345.678901
CANARY_INT = -123456789
SAN_ENV = dict(ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=99",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=98")

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "@NAME@.h"

#define NJ @UNAME@_N_JOINTS
#define MS @UNAME@_MAX_SOLUTIONS

typedef int (*ik_fn)(const double pose[7], double q[][NJ], int flags[]);
static const ik_fn FNS[] = { @FUNCS@ };

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: %s poses.bin out.bin\n", argv[0]);
        return 2;
    }
    FILE *in = fopen(argv[1], "rb");
    FILE *out = fopen(argv[2], "wb");
    if (!in || !out) {
        fprintf(stderr, "cannot open the files\n");
        return 2;
    }
    /* exactly sized heap buffers: ASan reports any access past them */
    double *pose = malloc(7 * sizeof *pose);
    double (*q)[NJ] = malloc(MS * sizeof *q);
    int *flags = malloc(MS * sizeof *flags);
    if (!pose || !q || !flags) {
        return 2;
    }
    while (fread(pose, sizeof(double), 7, in) == 7) {
        for (size_t f = 0; f < sizeof FNS / sizeof FNS[0]; f++) {
            for (int i = 0; i < MS; i++) {
                for (int j = 0; j < NJ; j++) {
                    q[i][j] = @CANARY@;
                }
                flags[i] = @CANARY_INT@;
            }
            int n = FNS[f](pose, q, flags);
            if (fwrite(&n, sizeof n, 1, out) != 1 || fwrite(q, sizeof *q, MS, out) != MS
                || fwrite(flags, sizeof *flags, MS, out) != MS) {
                fprintf(stderr, "write failed\n");
                return 2;
            }
        }
    }
    free(pose);
    free(q);
    free(flags);
    fclose(in);
    return fclose(out) == 0 ? 0 : 2;
}
"""


def _cc(args, cwd):
    return subprocess.run([CC, *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def sanitizers(tmp_path_factory):
    """Skip (with the compiler's words) where cc cannot build and run a
    trivial program with the sanitizers."""
    d = tmp_path_factory.mktemp("san_probe")
    (d / "t.c").write_text("#include <stdio.h>\nint main(void) { int a[2] = {1, 2}; "
                           "printf(\"%d\\n\", a[1]); return 0; }\n")
    try:
        p = _cc([*SAN_FLAGS, "-o", "t", "t.c"], d)
    except FileNotFoundError:
        pytest.skip(f"no C compiler '{CC}'")
    if p.returncode != 0:
        pytest.skip(f"'{CC}' cannot build with {' '.join(SAN_FLAGS)}: {(p.stdout + p.stderr).strip()[:300]}")
    r = subprocess.run([str(d / "t")], capture_output=True, text=True, env={**os.environ, **SAN_ENV})
    if r.returncode != 0 or r.stdout != "2\n":
        pytest.skip(f"a trivial program built with the sanitizers does not run here "
                    f"(rc={r.returncode}): {r.stderr.strip()[:300]}")
    # they do report: a heap overflow, a signed overflow and a float-to-int overflow
    for what, body, word in (
            ("heap overflow", "double *p = malloc(7 * sizeof *p); p[argc + 6] = 1.0; free(p);", "AddressSanitizer"),
            ("signed overflow", "int i = 2147483647 - 1 + argc; i += argc; printf(\"%d\\n\", i);", "runtime error"),
            ("float-cast overflow", "double x = 1e300 * argc; int i = (int)x; printf(\"%d\\n\", i);",
             "runtime error")):
        (d / "bad.c").write_text("#include <stdio.h>\n#include <stdlib.h>\n"
                                 f"int main(int argc, char **argv) {{ (void)argv; {body} return 0; }}\n")
        p = _cc([*SAN_FLAGS, "-o", "bad", "bad.c"], d)
        assert p.returncode == 0, f"the {what} probe does not compile: {p.stderr}"
        r = subprocess.run([str(d / "bad")], capture_output=True, text=True, env={**os.environ, **SAN_ENV})
        assert r.returncode != 0 and word in r.stderr, \
            f"the sanitizers do not report a {what} (rc={r.returncode}): {r.stderr[-500:]}"
    return d


# ---------------------------------------------------------------------------
# the robots: header facts and the reference model
# ---------------------------------------------------------------------------

def header_facts(name):
    h = (GENERATED / name / f"{name}.h").read_text()
    u = name.upper()
    ms = int(re.search(rf"#define {u}_MAX_SOLUTIONS (\d+)", h).group(1))
    nj = int(re.search(rf"#define {u}_N_JOINTS (\d+)", h).group(1))
    limit = float(re.search(rf"#define {u}_IK_POSITION_LIMIT (\S+)", h).group(1))
    funcs = re.findall(rf"^int ({name}_ik(?:_(?:dh|poe|quaternion|dualquat))?)\(", h, re.M)  # not _ik_nearest
    return ms, nj, limit, funcs


def length_scale(r):
    """README: the largest distance of a joint point or the home position from
    the base origin, at least 1 mm (here from the reference model)."""
    pts = [j.point for j in r.joints] + [r.M[:3, 3]]
    return max(1e-3, max(float(np.linalg.norm(p)) for p in pts))


def line_meet(k1, p1, k2, p2):
    """The closest points of two non-parallel lines."""
    n = np.cross(k1, k2)
    d = p2 - p1
    t1 = np.cross(d, k2) @ n / (n @ n)
    t2 = np.cross(d, k1) @ n / (n @ n)
    return p1 + t1 * k1, p2 + t2 * k2


def wrist_point(r):
    a, b = line_meet(r.joints[3].axis, r.joints[3].point, r.joints[4].axis, r.joints[4].point)
    assert np.linalg.norm(a - b) < 1e-9, f"{r.name}: axes 4, 5 do not meet"
    return 0.5 * (a + b)


def wrist_centre(r, T):
    """w = T M⁻¹ p_w for matrices (..., 4, 4)."""
    G = T @ np.linalg.inv(r.M)
    return np.einsum("...ij,j->...i", G[..., :3, :3], wrist_point(r)) + G[..., :3, 3]


def elbow_extremes(r):
    """θ3 that stretch and fold the elbow: the distance of the wrist centre from
    the foot o of the common normal on axis 1 does not depend on θ1, and with
    θ2 = 0 its square is C + A cos θ3 + B sin θ3 (fitted at three angles)."""
    j = r.joints
    o, _ = line_meet(j[0].axis, j[0].point, j[1].axis, j[1].point)

    def d2(t3):
        q = np.zeros((np.size(t3), r.n))
        q[:, 2] = t3
        w = wrist_centre(r, r.fk_matrix(q))
        return np.sum((w - o) ** 2, axis=-1)

    f0, f1, f2 = d2(np.array([0.0, math.pi / 2, math.pi]))
    C, A = 0.5 * (f0 + f2), 0.5 * (f0 - f2)
    B = f1 - C
    t_max = math.atan2(B, A)
    return t_max, (t_max + math.pi if t_max <= 0 else t_max - math.pi)


def nearest_axis1_theta2(r, q):
    """θ2 that puts the wrist centre at its least distance from axis 1 (on it,
    without a shoulder offset): with axes 1, 2 meeting in o and n = k1 × k2,
    g(θ2) = (w − o)·n vanishes; at θ1 = 0, g = c + A cos θ2 + B sin θ2 (w moves
    on a circle about axis 2), fitted at three angles, one root chosen at random
    per sample.  Rotating about axis 1 keeps the distance, so θ1 stays."""
    j = r.joints
    o, _ = line_meet(j[0].axis, j[0].point, j[1].axis, j[1].point)
    nv = np.cross(j[0].axis, j[1].axis)
    nv /= np.linalg.norm(nv)

    def g(t2):
        qq = q.copy()
        qq[:, 0] = 0.0
        qq[:, 1] = t2
        return (wrist_centre(r, r.fk_matrix(qq)) - o) @ nv

    g0, g1, g2 = g(0.0), g(math.pi / 2), g(math.pi)
    c, A = 0.5 * (g0 + g2), 0.5 * (g0 - g2)
    B = g1 - c
    rho = np.hypot(A, B)
    sign = np.where(np.arange(len(q)) % 2 == 0, 1.0, -1.0)
    t2 = np.arctan2(B, A) + sign * np.arccos(np.clip(-c / rho, -1.0, 1.0))
    t2 = np.mod(t2 + math.pi, 2 * math.pi) - math.pi
    assert np.abs(g(t2)).max() < 1e-12, f"{r.name}: the wrist centre is not nearest axis 1"
    return t2


def random_quats(rng, n):
    qv = rng.normal(size=(n, 4))
    return qv / np.linalg.norm(qv, axis=1, keepdims=True)


# ---------------------------------------------------------------------------
# the poses
# ---------------------------------------------------------------------------

def make_poses(r, limit, seed):
    """(N_POSES, 7) poses of every kind, with a label per pose."""
    rng = np.random.default_rng(seed)
    L = length_scale(r)
    parts = []

    def add(label, P):
        parts.append((label, np.asarray(P, dtype=float).reshape(-1, 7)))

    def fk_poses(q):
        return ref.matrix_to_pose(r.fk_matrix(q))

    add("reachable", fk_poses(r.sample(10_000, seed)))
    for t5, n in ((0.0, 5_000), (1e-10, 2_000), (-1e-14, 1_000)):
        q = r.sample(n, seed + 1)
        q[:, 4] = t5
        add(f"wrist θ5 = {t5:g}", fk_poses(q))
    t_max, t_min = elbow_extremes(r)
    for t3, what in ((t_max, "stretched"), (t_min, "folded")):
        q = r.sample(2_000, seed + 2)
        q[:, 2] = t3
        add(f"elbow {what}", fk_poses(q))
    q = r.sample(3_000, seed + 7)
    q[:, 1] = nearest_axis1_theta2(r, q)
    add("wrist centre nearest axis 1", fk_poses(q))
    # wrist centre on axis 1 (for an arm with a shoulder offset: unreachable,
    # least-squares): w = p1 + h k1, p = w − R M⁻¹ p_w
    n = 2_000
    j1 = r.joints[0]
    h = rng.uniform(-L, L, n)
    w = j1.point + h[:, None] * j1.axis
    quat = random_quats(rng, n)
    Rm = ref.quat_to_matrix(quat)
    G = np.linalg.inv(r.M)
    v = G[:3, :3] @ wrist_point(r) + G[:3, 3]
    add("wrist centre on axis 1", np.concatenate([w - np.einsum("nij,j->ni", Rm, v), quat], axis=1))
    # unreachable: positions scaled by 1.5 … 1e5
    P = fk_poses(r.sample(10_000, seed + 3))
    P[:, :3] *= 10.0 ** rng.uniform(0.2, 5.0, (len(P), 1))
    add("unreachable", P)
    # huge: |coordinates| 1e10 … 1e300, all three or one of them
    n = 10_000
    P = np.concatenate([rng.uniform(-1, 1, (n, 3)), random_quats(rng, n)], axis=1)
    P[:, :3] *= 10.0 ** rng.uniform(10, 300, (n, 3))
    one = np.flatnonzero(rng.random(n) < 0.3)          # one huge coordinate, two of about 1 m
    keep = rng.integers(0, 3, len(one))
    small = rng.uniform(-1, 1, (len(one), 3))
    small[np.arange(len(one)), keep] = P[one, keep]
    P[one, :3] = small
    add("huge", P)
    # around the bound: |x| + |y| + |z| = limit · (1 + k ulp), and 1e6 L ± 1e-9 relative
    n = 5_000
    dirs = rng.normal(size=(n, 3))
    dirs /= np.abs(dirs).sum(axis=1, keepdims=True)
    scale = np.where(rng.random(n) < 0.8, limit + rng.integers(-4, 5, n) * np.spacing(limit),
                     POSITION_FACTOR * L * (1 + rng.choice([-1e-9, 1e-9], n)))
    add("at the position bound", np.concatenate([dirs * scale[:, None], random_quats(rng, n)], axis=1))
    # denormal, tiny and signed-zero components
    n = 5_000
    tiny = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2e-308, -1e-310, 1e-300, 1e-200])
    P = fk_poses(r.sample(n, seed + 4))
    P[:, :3] = np.where(rng.random((n, 3)) < 0.6, rng.choice(tiny, (n, 3)), P[:, :3])
    k = rng.integers(0, 4, n)
    axis_quat = np.zeros((n, 4))
    axis_quat[np.arange(n), k] = rng.choice([1.0, -1.0], n)
    P[:, 3:] = np.where((rng.random(n) < 0.5)[:, None], axis_quat, P[:, 3:])
    mask = (rng.random((n, 4)) < 0.4) & (axis_quat == 0)
    P[:, 3:] = np.where(mask, rng.choice(tiny, (n, 4)), P[:, 3:])
    add("denormal / ±0", P)
    # quaternion norm at the tolerance edge: |q|² = 1 ± 2e-6 (1 + k·1e-12), ± a few ulps
    n = 8_000
    P = fk_poses(r.sample(n, seed + 5))
    target = 1 + rng.choice([-1, 1], n) * NORM2_TOL * (1 + rng.integers(-3, 4, n) * 1e-12)
    P[:, 3:] *= np.sqrt(target)[:, None]
    P[:, 3] += rng.integers(-3, 4, n) * np.spacing(1.0)
    add("quaternion norm at the edge", P)
    # NaN / inf in one or more components
    n = 8_000
    P = fk_poses(r.sample(n, seed + 6))
    mask = rng.random((n, 7)) < 0.2
    mask[np.arange(n), rng.integers(0, 7, n)] = True
    P = np.where(mask, rng.choice([np.nan, np.inf, -np.inf], (n, 7)), P)
    add("NaN / inf", P)
    # anything at all: random bit patterns, and random magnitudes
    n = N_POSES - sum(len(p) for _, p in parts)
    half = n // 2
    bits = rng.integers(0, 2 ** 63, (half, 7), dtype=np.uint64) | (rng.integers(0, 2, (half, 7), dtype=np.uint64) << np.uint64(63))
    add("random bits", bits.view(np.float64))
    mag = rng.choice([-1.0, 1.0], (n - half, 7)) * 10.0 ** rng.uniform(-320, 300, (n - half, 7))
    mag[:, 3:] = np.where(rng.random((n - half, 1)) < 0.5, random_quats(rng, n - half), mag[:, 3:])
    add("random magnitudes", mag)
    labels = np.concatenate([[lab] * len(p) for lab, p in parts])
    return np.concatenate([p for _, p in parts]), labels


def expected_rejected(P, limit):
    """The README's rule, in double precision in its own order."""
    with np.errstate(all="ignore"):
        n2 = ((P[:, 3] * P[:, 3] + P[:, 4] * P[:, 4]) + P[:, 5] * P[:, 5]) + P[:, 6] * P[:, 6]
        s = (np.abs(P[:, 0]) + np.abs(P[:, 1])) + np.abs(P[:, 2])
        return ~((np.abs(n2 - 1.0) <= NORM2_TOL) & (s < limit))


# ---------------------------------------------------------------------------
# build and run
# ---------------------------------------------------------------------------

def build_driver(name, funcs, d):
    src = (DRIVER.replace("@NAME@", name).replace("@UNAME@", name.upper())
           .replace("@FUNCS@", ", ".join(funcs)).replace("@CANARY@", repr(CANARY))
           .replace("@CANARY_INT@", str(CANARY_INT)))
    (d / "driver.c").write_text(src)
    exe = d / "driver"
    p = _cc([*SAN_FLAGS, f"-I{GENERATED / name}", "-o", str(exe), "driver.c",
             str(GENERATED / name / f"{name}.c"), "-lm"], d)
    out = (p.stdout + p.stderr).strip()
    assert p.returncode == 0 and not out, f"compiling {name} with the sanitizers failed:\n{out}"
    return exe


def run(name, d, P, nj, ms, nf):
    (d / "poses.bin").write_bytes(np.ascontiguousarray(P, dtype="<f8").tobytes())
    proc = subprocess.run([str(d / "driver"), "poses.bin", "out.bin"], cwd=d, capture_output=True,
                          text=True, env={**os.environ, **SAN_ENV})
    assert proc.returncode == 0 and not proc.stderr.strip(), (
        f"{name}: the driver under the sanitizers exited {proc.returncode}:\n{proc.stderr[-4000:]}")
    rec = np.dtype([("n", "<i4"), ("q", "<f8", (ms, nj)), ("flags", "<i4", (ms,))])
    out = np.fromfile(d / "out.bin", dtype=rec)
    assert len(out) == len(P) * nf, f"{name}: {len(out)} records for {len(P)} poses x {nf} functions"
    return out.reshape(len(P), nf)


@pytest.fixture(scope="module")
def results(sanitizers, tmp_path_factory):
    """{robot: (poses, labels, limit, funcs, records (N, functions))}."""
    prepared = {}
    for name in ROBOTS:
        ms, nj, limit, funcs = header_facts(name)
        r = ref.load_robot(name)
        d = tmp_path_factory.mktemp(f"san_{name}")
        P, labels = make_poses(r, limit, seed=sum(map(ord, name)))
        prepared[name] = (r, ms, nj, limit, funcs, d, P, labels)

    def one(name):
        r, ms, nj, limit, funcs, d, P, labels = prepared[name]
        build_driver(name, funcs, d)
        return name, (r, ms, limit, funcs, P, labels, run(name, d, P, nj, ms, len(funcs)))

    with cf.ThreadPoolExecutor(max_workers=2) as ex:
        return dict(ex.map(one, ROBOTS))


@pytest.mark.parametrize("name", ROBOTS)
def test_position_limit_is_the_documented_rule(results, name):
    r, ms, limit, funcs, P, labels, out = results[name]
    want = POSITION_FACTOR * length_scale(r)
    assert abs(limit - want) <= 1e-12 * want, f"{name}: IK_POSITION_LIMIT {limit!r}, README rule gives {want!r}"
    assert ms == 8 and f"{name}_ik" in funcs and len(funcs) >= 4, (ms, funcs)


@pytest.mark.parametrize("name", ROBOTS)
def test_counts_follow_the_rule(results, name):
    r, ms, limit, funcs, P, labels, out = results[name]
    rej = expected_rejected(P, limit)
    for f, fn in enumerate(funcs):
        n = out[:, f]["n"]
        assert np.all((n >= -1) & (n <= ms)), f"{fn}: counts outside -1…{ms}: {sorted(set(n[(n < -1) | (n > ms)]))}"
        wrong = (n == -1) != rej
        if wrong.any():
            i = int(np.argmax(wrong))
            raise AssertionError(f"{fn}: {int(wrong.sum())} poses against the rejection rule, first "
                                 f"({labels[i]}) {P[i].tolist()!r}: returned {n[i]}, rule says "
                                 f"{'reject' if rej[i] else 'accept'}")
    # every category really was exercised: reachable poses solved, huge ones rejected
    n = out[:, -1]["n"]
    assert np.all(n[labels == "reachable"] >= 1), f"{name}: reachable poses without a solution"
    assert np.all(n[labels == "huge"] == -1), f"{name}: huge positions accepted"
    edge = labels == "quaternion norm at the edge"
    assert (n[edge] == -1).any() and (n[edge] >= 0).any(), f"{name}: the norm edge is one-sided"
    bound = labels == "at the position bound"
    assert (n[bound] == -1).any() and (n[bound] >= 0).any(), f"{name}: the position bound is one-sided"


@pytest.mark.parametrize("name", ROBOTS)
def test_solutions_finite_and_packed(results, name):
    r, ms, limit, funcs, P, labels, out = results[name]
    rows = np.arange(ms)
    for f, fn in enumerate(funcs):
        n = out[:, f]["n"]
        q = out[:, f]["q"]
        fl = out[:, f]["flags"]
        used = rows[None, :] < n[:, None]
        fin = np.isfinite(q).all(axis=-1)
        bad = used & ~fin
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            raise AssertionError(f"{fn}: {int(bad.sum())} solutions with NaN/inf, first pose ({labels[i]}) "
                                 f"{P[i].tolist()!r}: {q[i][used[i]].tolist()}")
        untouched = np.all(q[~used] == CANARY) and np.all(fl[~used] == CANARY_INT)
        assert untouched, f"{fn}: rows past the returned count were written"
        fu = fl[used]
        ok = ((fu & 1) ^ ((fu >> 1) & 1)).astype(bool) & (fu >= 0) & (fu <= 7)
        assert ok.all(), f"{fn}: flags neither exact nor least-squares: {sorted(set(fu[~ok]))}"


@pytest.mark.parametrize("name", ROBOTS)
def test_exact_solutions_reproduce_the_pose(results, name):
    r, ms, limit, funcs, P, labels, out = results[name]
    checked = 0
    # <name>_ik calls the default formulation: the same records, checked once
    default = re.search(rf"return ({name}_ik_\w+)\(", (GENERATED / name / f"{name}.c").read_text()).group(1)
    a, b = out[:, funcs.index(f"{name}_ik")], out[:, funcs.index(default)]
    assert a.tobytes() == b.tobytes(), f"{name}_ik and {default} differ"
    for f, fn in enumerate(funcs):
        if fn == f"{name}_ik":
            continue
        rec = out[:, f]
        exact = (np.arange(ms)[None, :] < rec["n"][:, None]) & ((rec["flags"] & 1) == 1)
        idx = np.argwhere(exact)
        q = rec["q"][idx[:, 0], idx[:, 1]]
        F = r.fk_matrix(q)
        Pt = P[idx[:, 0]]               # accepted poses: finite, |q| within 1e-6 of 1
        Tt = ref.pose_to_matrix(np.concatenate(
            [Pt[:, :3], Pt[:, 3:] / np.linalg.norm(Pt[:, 3:], axis=1, keepdims=True)], axis=1))
        res = np.maximum(np.abs(F[:, :3, :3] - Tt[:, :3, :3]).max(axis=(1, 2)),
                         np.abs(F[:, :3, 3] - Tt[:, :3, 3]).max(axis=1))
        bad = ~(res <= EXACT_TOL)
        if bad.any():
            w = int(np.argmax(np.where(bad, np.nan_to_num(res, nan=np.inf), -1)))
            i = idx[w, 0]
            raise AssertionError(f"{fn}: {int(bad.sum())}/{len(res)} exact solutions do not reproduce the "
                                 f"pose to {EXACT_TOL:g}; worst ({labels[i]}) residual {res[w]:.3e} at pose "
                                 f"{P[i].tolist()!r}, q = {q[w].tolist()!r}")
        checked += len(res)
        for lab in ("reachable", "wrist θ5 = 0", "elbow stretched", "wrist centre nearest axis 1"):
            assert exact[labels == lab].any(axis=1).all(), f"{fn}: {lab} poses without an exact solution"
    print(f"[test_c_sanitize] {name}: {len(P)} poses x {len(funcs)} functions, {checked} exact solutions "
          f"checked by the reference FK, {int((out[:, -1]['n'] == -1).sum())} poses rejected")


def _load_module(name):
    return shipped.module(name)


@pytest.mark.parametrize("name", ROBOTS)
def test_numpy_agrees_with_c_on_these_poses(results, name):
    """The NumPy ik() on the same 10^5 poses: rejected exactly where the C
    returns -1, the same number of valid solutions otherwise (validity and
    flags come from the same arithmetic), every valid value finite, and no
    RuntimeWarning."""
    import warnings
    r, ms, limit, funcs, P, labels, out = results[name]
    mod = _load_module(name)
    assert mod.IK_POSITION_LIMIT == limit
    for f, fn in enumerate(funcs):
        form = None if fn == f"{name}_ik" else fn[len(name) + 4:]
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            res = mod.ik(P, form=form)
        n = out[:, f]["n"]
        np.testing.assert_array_equal(res.rejected, n == -1, err_msg=f"{fn}: NumPy rejected vs C -1")
        count = res.valid.sum(axis=-1)
        diff = ~res.rejected & (count != n)
        assert not diff.any(), (f"{fn}: NumPy and C counts differ at {int(diff.sum())} poses, first "
                                f"({labels[np.argmax(diff)]}) {P[np.argmax(diff)].tolist()!r}")
        assert np.isfinite(res.q[res.valid]).all(), f"{fn}: NumPy valid solutions with NaN/inf"

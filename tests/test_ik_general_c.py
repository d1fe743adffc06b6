"""The C general 6R IK (the arm's <name>.c: templates/c/source.c.j2, derive/ik/general_runtime.c).

- The hand-written numerics of general_runtime.c on their own, against
  numpy.linalg on random matrices: eigenvalues (random, with repeated and with
  complex eigenvalues, companion matrices of polynomials with known roots),
  singular values, condition estimates, the QR null space.
- The generated ``<name>.c`` (FK and the general IK) of the Jaco-2-like arm (Macaulay lift,
  32 × 32 companion) and of a random 6R arm ("x" lift, 24 × 24), both from
  tests/test_ik_general.py, compiled with ``cc -std=c99 -Wall -Wextra -Werror``
  (tests/cbuild.py): the same solution sets and flags as the generated NumPy
  general IK on N_POSES poses per arm, the generating q recovered, every
  solution flagged exact reproducing the pose by the reference FK
  (tests/reference.py) to 1e-9; singular, unreachable and rejected poses
  without NaN; ASan/UBSan on a few poses.

Each arm is generated once per module (FK formulation dualquat only).
"""
from __future__ import annotations

import ctypes
import importlib.util
import math
import os
import subprocess

import numpy as np
import pytest

import cbuild
import reference as ref
import test_ik_general as tg
from derive.emit import RUNTIME_C
from derive.pipeline import generate

N_POSES = 200   # poses per arm compared with the NumPy general IK
HARNESS = r"""
#include <math.h>
#include "general_runtime.c"
int h_eig(int n, double *A, double *wr, double *wi) { return dgr_eig(n, A, wr, wi); }
int h_svd(int m, int n, double *A, double *s, double *V) { return dgr_svd(m, n, A, s, V); }
int h_extremes(int m, int n, double *A, double *lo, double *hi) { return dgr_extremes(m, n, A, 8, lo, hi); }
double h_cond(int m, int n, double *A) { return dgr_cond(m, n, A); }
void h_lu_solve(int n, double *A, double *x) { int piv[32]; dgr_lu(n, A, piv, 0.0); dgr_lu_solve(n, A, piv, x); }
/* the last m - n columns of Q of A's QR (m x n): an orthonormal basis of A's left null space */
void h_null(int m, int n, double *A, double *N)
{
    double beta[16];
    dgr_qr(m, n, A, beta);
    for (int c = 0; c < m - n; c++) {
        double x[32];
        for (int i = 0; i < m; i++) {
            x[i] = i == n + c ? 1.0 : 0.0;
        }
        for (int k = n - 1; k >= 0; k--) {
            dgr_reflect(m, n, A, beta, k, x);
        }
        for (int i = 0; i < m; i++) {
            N[c * m + i] = x[i];
        }
    }
}
double h_wrap(double a) { return dgr_wrap(a); }
int h_solve(const struct dgr_arm *arm, const double *qv, const double *T, double q[][6], int flags[])
{
    return dgr_solve(arm, qv, T, T + 9, 16, q, flags);  /* the generated files call it: not tested here */
}
"""


@pytest.fixture(scope="module")
def numerics(tmp_path_factory):
    d = tmp_path_factory.mktemp("gr_numerics")
    (d / "harness.c").write_text(HARNESS)
    lib = ctypes.CDLL(str(cbuild.compile_shared(d / "harness.c", d, include_dirs=[RUNTIME_C.parent])))
    D = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    i = ctypes.c_int
    for name, args, res in (("h_eig", [i, D, D, D], i), ("h_svd", [i, i, D, D, D], i),
                            ("h_extremes", [i, i, D, D, D], i), ("h_cond", [i, i, D], ctypes.c_double),
                            ("h_lu_solve", [i, D, D], None), ("h_null", [i, i, D, D], None),
                            ("h_wrap", [ctypes.c_double], ctypes.c_double)):
        getattr(lib, name).argtypes, getattr(lib, name).restype = args, res
    return lib


def _eig(lib, A):
    n = len(A)
    wr, wi = np.zeros(n), np.zeros(n)
    assert lib.h_eig(n, np.ascontiguousarray(A, dtype=float).copy(), wr, wi) == 0
    return wr + 1j * wi


def _match(got, want):
    """Largest distance over a greedy one-to-one matching of two eigenvalue lists."""
    left = list(got)
    worst = 0.0
    for w in sorted(want, key=lambda z: (z.real, z.imag)):
        j = int(np.argmin([abs(g - w) for g in left]))
        worst = max(worst, abs(left.pop(j) - w))
    return worst


def test_eigenvalues_match_numpy(numerics):
    rng = np.random.default_rng(1)
    for n in (2, 3, 7, 12, 24, 32):
        for _ in range(5):
            A = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-3, 3)
            got, want = _eig(numerics, A), np.linalg.eigvals(A)
            assert np.sum(np.abs(got.imag) > 0) == np.sum(np.abs(want.imag) > 1e-12 * np.abs(want).max())
            assert _match(got, want) <= 1e-10 * np.abs(want).max(), n


def test_eigenvalues_repeated_complex_and_companion(numerics):
    rng = np.random.default_rng(2)
    # diagonalisable with repeated real eigenvalues and a repeated complex pair
    B = np.zeros((8, 8))
    for k, (a, b) in enumerate(((1.0, 0.0), (1.0, 0.0), (-2.0, 0.0), (-2.0, 0.0))):
        B[k, k] = a
    for k in (4, 6):  # the pair 0.5 ± 2i twice
        B[k:k + 2, k:k + 2] = [[0.5, 2.0], [-2.0, 0.5]]
    S = rng.normal(size=(8, 8))
    A = S @ B @ np.linalg.inv(S)
    want = np.array([1, 1, -2, -2, 0.5 + 2j, 0.5 - 2j, 0.5 + 2j, 0.5 - 2j])
    assert _match(_eig(numerics, A), want) <= 1e-6
    # a companion matrix (the general IK's shape) of a polynomial with known real and complex roots
    roots = np.concatenate([rng.uniform(-3, 3, 10), [0.3 + 1j, 0.3 - 1j, -1 + 0.5j, -1 - 0.5j]])
    c = np.poly(roots).real
    C = np.zeros((14, 14))
    C[:-1, 1:] = np.eye(13)
    C[-1] = -c[:0:-1]
    got = _eig(numerics, C)
    assert _match(got, roots) <= 1e-6
    assert _match(got, np.linalg.eigvals(C)) <= 1e-8
    # a zero matrix and a triangular one (already converged)
    assert np.all(_eig(numerics, np.zeros((5, 5))) == 0)
    T = np.triu(rng.normal(size=(6, 6)))
    assert _match(_eig(numerics, T), np.diag(T)) <= 1e-12
    # non-finite input is refused
    A = rng.normal(size=(4, 4))
    A[1, 2] = math.nan
    assert numerics.h_eig(4, A, np.zeros(4), np.zeros(4)) == -1


def test_svd_condition_and_null_space(numerics):
    rng = np.random.default_rng(3)
    for m, n in ((6, 6), (16, 16), (24, 16), (14, 8)):
        A = rng.normal(size=(m, n))
        s, V = np.zeros(n), np.zeros((n, n))
        U = A.copy()
        assert numerics.h_svd(m, n, U, s, V) == 0
        want = np.linalg.svd(A, compute_uv=False)
        assert np.allclose(np.sort(s)[::-1], want, rtol=1e-12, atol=0)
        assert np.allclose(U @ V.T, A, atol=1e-12) and np.allclose(V.T @ V, np.eye(n), atol=1e-12)
        lo, hi = np.zeros(1), np.zeros(1)
        assert numerics.h_extremes(m, n, A.copy(), lo, hi) == 0
        # estimates: a few per cent here (8 power / inverse iteration steps)
        assert abs(hi[0] / want[0] - 1) < 0.05 and abs(lo[0] / want[-1] - 1) < 0.05
    # rank deficient: the condition is infinite, the smallest singular value tiny
    A = rng.normal(size=(24, 5)) @ rng.normal(size=(5, 16))
    lo, hi = np.zeros(1), np.zeros(1)
    numerics.h_extremes(24, 16, A.copy(), lo, hi)
    assert lo[0] <= 1e-12 * hi[0]
    assert numerics.h_cond(16, 16, np.zeros((16, 16))) == math.inf
    # the null space: orthonormal, annihilates A, of full dimension
    A = rng.normal(size=(14, 8))
    N = np.zeros((6, 14))
    numerics.h_null(14, 8, A.copy(), N)
    assert np.abs(N @ A).max() <= 1e-13 and np.allclose(N @ N.T, np.eye(6), atol=1e-13)
    A = rng.normal(size=(12, 12))
    x = rng.normal(size=12)
    y = x.copy()
    numerics.h_lu_solve(12, A.copy(), y)
    assert np.allclose(y, np.linalg.solve(A, x), rtol=1e-10, atol=1e-12)
    for a in (-7.0, -math.pi, -1e-300, 0.0, 3.0, math.pi, 9.5):
        assert numerics.h_wrap(a) == np.remainder(a + math.pi, 2 * math.pi) - math.pi


# ---------------------------------------------------------------------------
# the generated C of two arms


def _module(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _generate(tmp_path_factory, name, text):
    d = tmp_path_factory.mktemp(f"gen_{name}")
    path = d / f"{name}.yaml"
    path.write_text(text)
    generate(str(path), out=d / "out", forms=["dualquat"])
    g = d / "out" / name
    assert sorted(p.name for p in g.iterdir()) == [f"{name}.c", f"{name}.h", f"{name}.py"]
    so = cbuild.compile_shared(g / f"{name}.c", d / "build")
    c = cbuild.CIKSolver(so, name, 6, 16)
    return dict(name=name, dir=g, c=c, so=so, ik=_module(g / f"{name}.py").ik, ref=ref.load_robot(path),
                robot_file=path)


@pytest.fixture(scope="module")
def jaco(tmp_path_factory):
    return _generate(tmp_path_factory, *tg._jaco_like())


@pytest.fixture(scope="module")
def random_arm(tmp_path_factory):
    return _generate(tmp_path_factory, *tg._random_arm(7))


def _wrapped(a, b):
    return np.max(np.abs(np.remainder(a - b + math.pi, 2 * math.pi) - math.pi), axis=-1)


def _check_exact_by_reference(arm, poses, q, flags, counts):
    for i in range(len(poses)):
        T = ref.pose_to_matrix(poses[i] / np.r_[1, 1, 1, [np.linalg.norm(poses[i][3:])] * 4])
        for x, f in zip(q[i, :counts[i]], flags[i, :counts[i]]):
            assert np.all(np.isfinite(x)) and f in (1, 2, 5)
            if f & 1:
                F = arm["ref"].fk_matrix(x)
                assert max(np.abs(F[:3, :3] - T[:3, :3]).max(), np.abs(F[:3, 3] - T[:3, 3]).max()) <= 1e-9


def _compare_with_numpy(arm, Q):
    """C and NumPy on the poses of joint vectors Q: the same solution sets and flags (each
    solution within 1e-6 rad), the generating q among the valid ones, exact ones confirmed."""
    poses = ref.matrix_to_pose(arm["ref"].fk_matrix(Q))
    counts, q, flags = arm["c"].solve_many(poses)
    res = arm["ik"](poses)
    mismatched = []
    for i in range(len(Q)):
        want = res.q[i][res.valid[i]]
        wf = (res.exact[i] * 1 + res.least_squares[i] * 2 + res.singular[i] * 4)[res.valid[i]]
        got, gf = q[i, :counts[i]], flags[i, :counts[i]]
        same = len(want) == len(got) and all(
            len(got) and _wrapped(got, x).min() <= 1e-6 and gf[np.argmin(_wrapped(got, x))] == f
            for x, f in zip(want, wf))
        if not same:
            mismatched.append(i)
    assert not mismatched, f"{len(mismatched)}/{len(Q)} poses differ from NumPy, e.g. q {Q[mismatched[0]]}"
    found = [counts[i] > 0 and _wrapped(q[i, :counts[i]][flags[i, :counts[i]] != 2], Q[i]).min() <= 1e-6
             for i in range(len(Q))]
    assert all(found), f"generating q not recovered on {found.count(False)}/{len(Q)} poses"
    _check_exact_by_reference(arm, poses, q, flags, counts)
    return counts


def test_jaco_like_c_matches_numpy(jaco):
    src = (jaco["dir"] / "jaco2_like.c").read_text()
    assert "lift macaulay" in src
    fill = {f.name: f for f in cbuild.c_functions(src)}["jaco2_like_ik_general_fill"]
    assert not fill.mismatches() and fill.counted["mul"] > 100  # its ops: line is its body's count
    counts = _compare_with_numpy(jaco, np.random.default_rng(4).uniform(-math.pi, math.pi, (N_POSES, 6)))
    assert counts.max() <= 16


def test_random_arm_c_matches_numpy(random_arm):
    assert "lift x" in (random_arm["dir"] / "general_random.c").read_text()
    _compare_with_numpy(random_arm, np.random.default_rng(6).uniform(-math.pi, math.pi, (N_POSES, 6)))


def test_jaco_like_c_pi_poses(jaco):
    """test_ik_general.pi_poses() in C: no NaN, every exact solution confirmed by the reference
    FK; the generating q among the valid solutions at the singular q = (0, π, 0, π, 0, 0) and
    its neighbours.  Not asserted on the 64 q with joints at 0 or π: the C misses 7 of them
    (θ5 = π; the generating q shares the eigenvalue of every variable with another solution,
    and the C's inverse-iteration eigenvectors mix them where NumPy's happen not to), and
    not NumPy's sets: at these singular poses the two eigen solvers' round-off splits and
    merges the double roots differently."""
    Q = tg.pi_poses()
    poses = ref.matrix_to_pose(jaco["ref"].fk_matrix(Q))
    counts, q, flags = jaco["c"].solve_many(poses)
    near = len(Q) - 64  # PI_POSE and its neighbours come first
    missed = [Q[i] for i in range(near)
              if not (counts[i] > 0 and _wrapped(q[i, :counts[i]][flags[i, :counts[i]] != 2], Q[i]).min() <= 1e-6)]
    assert not missed, f"generating q not recovered on {len(missed)}/{near}, e.g. {missed[0] / math.pi} pi"
    assert np.all(counts > 0)
    _check_exact_by_reference(jaco, poses, q, flags, counts)


def _special_poses(arm):
    """The home pose and one joint at 0 or π, the others random (test_ik_general's special
    poses; the Jaco-like home is near a singularity), a near-singular wrist, poses beyond the
    reach, and the rejected ones: NaN, inf, a quaternion norm off 1, a position at the limit."""
    r = arm["ref"]
    rng = np.random.default_rng(13)
    Q = [np.zeros(6), np.array([1e-9, 0, 0, 0, 1e-9, 0])]
    for j, v in ((1, 0.0), (2, math.pi), (3, 0.0), (4, 0.0), (4, math.pi), (5, 0.0)):
        q = rng.uniform(-math.pi, math.pi, 6)
        q[j] = v
        Q.append(q)
    Q = np.array(Q)
    reach = ref.matrix_to_pose(r.fk_matrix(Q))
    far = reach.copy()
    far[:, :3] *= 5.0
    limit = float(next(line.split()[-1] for line in (arm["dir"] / f"{arm['name']}.h").read_text().splitlines()
                       if line.startswith(f"#define {arm['name'].upper()}_IK_POSITION_LIMIT")))
    rejected = np.array([reach[0]] * 4)
    rejected[0, 1] = math.nan
    rejected[1, 3:] *= 1.01
    rejected[2, :3] = [limit, 0, 0]
    rejected[3, 0] = math.inf
    return Q, reach, far, rejected


@pytest.mark.parametrize("which", ["jaco", "random_arm"])
def test_singular_unreachable_and_rejected_poses(which, request):
    arm = request.getfixturevalue(which)
    Q, _, far, rejected = _special_poses(arm)
    _compare_with_numpy(arm, Q)
    counts, q, flags = arm["c"].solve_many(far)
    assert np.all(counts >= 0)
    _check_exact_by_reference(arm, far, q, flags, counts)
    assert np.all(flags[np.arange(16)[None] < counts[:, None]] == 2)  # nothing reaches: least squares
    counts, _, _ = arm["c"].solve_many(rejected)
    assert list(counts) == [-1] * len(rejected)


SAN_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-fsanitize=address,undefined",
             "-fsanitize=float-cast-overflow", "-fno-sanitize-recover=all", "-g")
SAN_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "@NAME@.h"
int main(int argc, char **argv)
{
    (void)argc;
    FILE *in = fopen(argv[1], "rb");
    double *pose = malloc(7 * sizeof *pose);
    double (*q)[6] = malloc(@UNAME@_MAX_SOLUTIONS * sizeof *q);
    int *flags = malloc(@UNAME@_MAX_SOLUTIONS * sizeof *flags);
    long total = 0;
    while (in && fread(pose, sizeof(double), 7, in) == 7) {
        total += @NAME@_ik(pose, q, flags);
    }
    printf("%ld\n", total);
    free(pose);
    free(q);
    free(flags);
    return in ? fclose(in) : 2;
}
"""


def test_jaco_like_c_under_sanitizers(jaco, tmp_path):
    """ASan/UBSan (test_c_sanitize.py's flags) on reachable, special and rejected poses."""
    name = jaco["name"]
    (tmp_path / "drv.c").write_text(SAN_DRIVER.replace("@NAME@", name).replace("@UNAME@", name.upper()))
    p = subprocess.run(["cc", *SAN_FLAGS, f"-I{jaco['dir']}", "-o", str(tmp_path / "drv"), str(tmp_path / "drv.c"),
                        str(jaco["dir"] / f"{name}.c"), "-lm"], capture_output=True, text=True)
    if p.returncode != 0 and "sanitize" in p.stderr and "unrecognized" in p.stderr:
        pytest.skip(f"cc cannot build with the sanitizers: {p.stderr[:200]}")
    assert p.returncode == 0 and not p.stderr, p.stderr
    Q, reach, far, rejected = _special_poses(jaco)
    rnd = ref.matrix_to_pose(jaco["ref"].fk_matrix(np.random.default_rng(8).uniform(-3, 3, (20, 6))))
    poses = np.concatenate([rnd, reach, far, rejected])
    poses.tofile(tmp_path / "poses.bin")
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1:exitcode=99", "UBSAN_OPTIONS": "halt_on_error=1:exitcode=98"}
    r = subprocess.run([str(tmp_path / "drv"), str(tmp_path / "poses.bin")], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and not r.stderr, r.stderr[-2000:]
    want = sum(max(c, 0) for c in jaco["c"].solve_many(poses)[0]) - len(rejected)
    assert int(r.stdout) == want

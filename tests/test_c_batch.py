"""The batch C kernels <name>_ik_batch / <name>_fk_batch against the single-pose
<name>_ik / <name>_fk of the same file, built with cc -std=c99 -Wall -Wextra
-Werror (tests/cbuild.py): the same solutions, flags and counts bit for bit on
FK poses, random (mostly unreachable) poses and rejected ones (NaN, quaternion
norm 1.01, |x| = 1e7 m beyond <NAME>_IK_POSITION_LIMIT), and the slots
after a pose's solutions left as they were.  The sources are the shipped files
in generated/ (kept equal to a fresh run by test_golden.py)."""
from __future__ import annotations

import ctypes
import platform
import subprocess

import numpy as np
import pytest

import shipped

GENERATED = shipped.GENERATED
D = ctypes.POINTER(ctypes.c_double)
I = ctypes.POINTER(ctypes.c_int)
FILL = 12345.678901


def _lib(name):
    lib = ctypes.CDLL(str(shipped.library(name)))
    for fn, args in ((f"{name}_fk", [D, D]), (f"{name}_fk_batch", [ctypes.c_size_t, D, D, ctypes.c_int])):
        getattr(lib, fn).argtypes, getattr(lib, fn).restype = args, None
    if hasattr(lib, f"{name}_ik_batch"):
        lib[f"{name}_ik"].argtypes, lib[f"{name}_ik"].restype = [D, D, I], ctypes.c_int
        f = lib[f"{name}_ik_batch"]
        f.argtypes, f.restype = [ctypes.c_size_t, D, D, I, I, ctypes.c_int], None
    return lib


def _p(a, t=D):
    return a.ctypes.data_as(t)


@pytest.mark.parametrize("name", ["staubli_tx60", "ur5", "puma560", "franka_panda"])
def test_batch_kernels_equal_single_calls(name):
    lib = _lib(name)
    nj = int(open(GENERATED / name / f"{name}.h").read().split(f"{name.upper()}_N_JOINTS ")[1].split()[0])
    rng = np.random.default_rng(7)
    Q = np.ascontiguousarray(rng.uniform(-3, 3, (200, nj)))
    Q[:20, 4] = 0.0
    poses = np.full((len(Q), 7), FILL)
    lib[f"{name}_fk_batch"](len(Q), _p(Q), _p(poses), 1)
    for k, q in enumerate(Q):
        one = np.empty(7)
        lib[f"{name}_fk"](_p(np.ascontiguousarray(q)), _p(one))
        assert np.array_equal(one, poses[k]), (k, one, poses[k])
    if not hasattr(lib, f"{name}_ik_batch"):
        return
    nmax = int(open(GENERATED / name / f"{name}.h").read().split(f"{name.upper()}_MAX_SOLUTIONS ")[1].split()[0])
    R = rng.normal(size=(60, 4))
    R /= np.linalg.norm(R, axis=1)[:, None]
    U = np.concatenate([rng.uniform(-1, 1, (60, 3)), R], axis=1)
    bad = np.array([[np.nan, 0, 0, 1, 0, 0, 0], [0.1, 0.1, 0.1, 1.01, 0, 0, 0], [1e7, 0, 0, 1, 0, 0, 0]])
    P = np.ascontiguousarray(np.concatenate([poses, U, bad]))
    n = len(P)
    q = np.full((n, nmax, nj), FILL)
    flags = np.full((n, nmax), -7, dtype=np.intc)
    counts = np.full(n, -9, dtype=np.intc)
    lib[f"{name}_ik_batch"](n, _p(P), _p(q), _p(flags, I), _p(counts, I), 2)
    assert (counts == -1).sum() >= len(bad) and (counts > 0).sum() >= len(Q)
    for k in range(n):
        q1 = np.full((nmax, nj), FILL)
        f1 = np.full(nmax, -7, dtype=np.intc)
        c1 = lib[f"{name}_ik"](_p(np.ascontiguousarray(P[k])), _p(q1), _p(f1, I))
        assert c1 == counts[k], k
        assert np.array_equal(q1, q[k], equal_nan=True) and np.array_equal(f1, flags[k]), k


#: The build of the vector batch kernel (<name>_ik_lanes behind <name>_ik_batch):
#: GCC vectorises its lane loops with these two flags, which change no result.
VECTOR_FLAGS = ("-DDERIVE_VECTOR_BATCH", "-fno-math-errno", "-fno-trapping-math")


def _hard_poses(lib, name, nj, rng, n_fk):
    """FK poses of random q (a fifth with q5 = 0: the wrist singular; a fifth with
    q3 = 0), random poses (mostly unreachable: the clamped branches), rejected
    ones; n_fk + n_fk + 5 poses, not a multiple of the block size."""
    Q = rng.uniform(-3, 3, (n_fk, nj))
    Q[: n_fk // 5, 4] = 0.0
    Q[n_fk // 5: 2 * n_fk // 5, 2] = 0.0
    Q = np.ascontiguousarray(Q)
    poses = np.empty((n_fk, 7))
    lib[f"{name}_fk_batch"](n_fk, _p(Q), _p(poses), 1)
    R = rng.normal(size=(n_fk, 4))
    R /= np.linalg.norm(R, axis=1)[:, None]
    U = np.concatenate([rng.uniform(-1.2, 1.2, (n_fk, 3)), R], axis=1)
    bad = np.array([[np.nan, 0, 0, 1, 0, 0, 0], [0.1, 0.1, 0.1, 1.01, 0, 0, 0], [1e7, 0, 0, 1, 0, 0, 0],
                    [0, np.inf, 0, 1, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0]])
    return np.ascontiguousarray(np.concatenate([poses, U, bad]))


@pytest.mark.parametrize("name", ["staubli_tx60", "ur5"])
def test_vector_batch_kernel_equals_scalar_ik(name, tmp_path):
    """The lane kernel (-DDERIVE_VECTOR_BATCH, -O3) against <name>_ik of the
    default build, pose by pose, bit for bit: counts, solutions, flags, and the
    slots after the solutions left as they were; on x86-64 its lane loops are
    vector code (the macro adds packed square roots to the assembly)."""
    import cbuild
    so = cbuild.compile_shared(GENERATED / name / f"{name}.c", tmp_path, opt="-O3", extra=VECTOR_FLAGS)
    vec = ctypes.CDLL(str(so))
    f = vec[f"{name}_ik_batch"]
    f.argtypes, f.restype = [ctypes.c_size_t, D, D, I, I, ctypes.c_int], None
    one = _lib(name)
    head = open(GENERATED / name / f"{name}.h").read()
    nj = int(head.split(f"{name.upper()}_N_JOINTS ")[1].split()[0])
    nmax = int(head.split(f"{name.upper()}_MAX_SOLUTIONS ")[1].split()[0])
    P = _hard_poses(one, name, nj, np.random.default_rng(11), 1500)
    n = len(P)
    assert n % 8 != 0
    q = np.full((n, nmax, nj), FILL)
    flags = np.full((n, nmax), -7, dtype=np.intc)
    counts = np.full(n, -9, dtype=np.intc)
    f(n, _p(P), _p(q), _p(flags, I), _p(counts, I), 1)
    assert (counts == -1).sum() == 5 and (counts > 0).sum() >= 1500
    q1 = np.full((nmax, nj), FILL)
    f1 = np.full(nmax, -7, dtype=np.intc)
    for k in range(n):
        q1.fill(FILL)
        f1.fill(-7)
        c1 = one[f"{name}_ik"](_p(np.ascontiguousarray(P[k])), _p(q1), _p(f1, I))
        assert c1 == counts[k], k
        assert np.array_equal(q1, q[k], equal_nan=True) and np.array_equal(f1, flags[k]), k
    if platform.machine() in ("x86_64", "AMD64"):  # the macro adds packed square roots
        packed = []
        for macro in VECTOR_FLAGS[:1], ():
            asm = tmp_path / f"{name}{len(macro)}.s"
            subprocess.run([cbuild.CC, *cbuild.CFLAGS, "-O3", *macro, *VECTOR_FLAGS[1:], "-S", "-o",
                            str(asm), str(GENERATED / name / f"{name}.c")], check=True)
            packed.append(asm.read_text().count("sqrtpd"))
        assert packed[0] >= packed[1] + 4, packed

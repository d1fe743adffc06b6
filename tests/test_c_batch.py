"""The batch C kernels <name>_ik_batch / <name>_fk_batch against the single-pose
<name>_ik / <name>_fk of the same file, built with cc -std=c99 -Wall -Wextra
-Werror (tests/cbuild.py): the same solutions, flags and counts bit for bit on
FK poses, random (mostly unreachable) poses and rejected ones (NaN, quaternion
norm 1.01, |x| = 1e7 m beyond <NAME>_IK_POSITION_LIMIT), and the slots
after a pose's solutions left as they were.  The sources are the shipped files
in generated/ (kept equal to a fresh run by test_golden.py)."""
from __future__ import annotations

import ctypes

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

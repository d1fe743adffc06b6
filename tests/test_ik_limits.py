"""Joint limits and seeds of the generated IK (README, "Generated interface"):
``LIMITS`` / ``JOINT_TYPES`` in the NumPy module, ``<NAME>_LIMITS`` in the C
header, ``ik(pose, within_limits=True, seed=...)`` and the C
``<name>_ik_nearest``.

Arms: the shipped staubli_tx60 and ur5 (their files in generated/, kept equal
to a fresh run by test_golden.py), and a TX60 variant written here with a
joint without limits, a joint whose limits exclude the principal angle range
in part ([1, 5]), a narrow wrist range and a joint range of 20 rad (four 2 pi
copies of one angle fit in it), so that many poses have no solution within
the limits.  A URDF written here checks the loader's limits (``continuous``
has none).

Everything is compared with computations written in this file from the
robot file (read by tests/reference.py, not by derive) and from the plain
``ik()`` result: the copies within limits enumerated per joint over a range
of multiples of 2 pi, the seed ordering by brute force over every copy
combination within the limits.
"""
from __future__ import annotations

import ctypes
import itertools
import math

import numpy as np
import pytest

import cbuild
import reference as ref
import shipped
from derive import genmod

TWO_PI = 2.0 * math.pi
GENERATED = shipped.GENERATED
#: multiples of 2 pi tried per joint by the independent enumerations (angles
#: within +-pi, limits and seeds within +-10 rad: |k| <= 3 is enough; 5 is slack)
K_RANGE = range(-5, 6)
TOL = 1e-9

VARIANT = """\
name: tx60_limits_variant
source: tests/test_ik_limits.py (the staubli_tx60 geometry, other limits)
joints:
- {name: joint_1, type: revolute, axis: [0, 0, 1], point: [0, 0, 0.375], limits: [1.0, 5.0]}
- {name: joint_2, type: revolute, axis: [0, 1, 0], point: [0, 0, 0.375], limits: [-2.225295, 2.225295]}
- {name: joint_3, type: revolute, axis: [0, 1, 0], point: [0, 0.02, 0.665], limits: [-2.487094, 2.487094]}
- {name: joint_4, type: revolute, axis: [0, 0, 1], point: [0, 0.02, 0.665]}
- {name: joint_5, type: revolute, axis: [0, 1, 0], point: [0, 0.02, 0.975], limits: [0.2, 1.5]}
- {name: joint_6, type: revolute, axis: [0, 0, 1], point: [0, 0.02, 1.045], limits: [-10, 10]}
home: {position: [0, 0.02, 1.045], orientation: [1, 0, 0, 0]}
"""

URDF = """<?xml version="1.0"?>
<robot name="limits_urdf">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-1.25" upper="2.5" effort="1" velocity="1"/></joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="tip"/>
    <origin xyz="0.1 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0.0125" upper="0.375" effort="1" velocity="1"/></joint>
</robot>
"""


# ---------------------------------------------------------------------------
# arms

class Arm:
    """A generated arm: its NumPy module, its robot file read by the reference and,
    given ``so`` (the compiled C), the C ``<name>_ik_nearest`` (None: NumPy only)."""
    def __init__(self, name, mod, so, robot_file):
        self.name = name
        self.mod = mod
        self.ref = ref.load_robot(robot_file)
        lim = [j.limits for j in self.ref.joints]
        self.lo = np.array([l[0] if l else -np.inf for l in lim])
        self.hi = np.array([l[1] if l else np.inf for l in lim])
        self.revolute = np.array([j.type == "revolute" for j in self.ref.joints])
        self.limited = np.array([l is not None for l in lim])
        if so is None:
            return
        self.lib = ctypes.CDLL(str(so))
        f = self.lib[f"{name}_ik_nearest"]
        f.argtypes = [ctypes.POINTER(ctypes.c_double)] * 3
        f.restype = ctypes.c_int
        self.c_nearest = f

    def nearest(self, pose, seed):
        """The C <name>_ik_nearest: (return value, q or None); q[] is checked
        untouched (canaries) when -1 is returned, and never written past N_JOINTS."""
        n = self.ref.n
        p = np.ascontiguousarray(pose, dtype=float)
        s = np.ascontiguousarray(seed, dtype=float)
        q = np.full(n + 1, 12345.678901)
        dp = ctypes.POINTER(ctypes.c_double)
        rc = self.c_nearest(p.ctypes.data_as(dp), s.ctypes.data_as(dp), q.ctypes.data_as(dp))
        assert q[n] == 12345.678901, "ik_nearest wrote past q[N_JOINTS - 1]"
        if rc < 0:
            assert rc == -1 and (q == 12345.678901).all(), (rc, q)
            return rc, None
        return rc, q[:n]


@pytest.fixture(scope="module", params=("staubli_tx60", "ur5", "variant"))
def arm(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(f"limits_{request.param}")
    if request.param == "variant":
        path = tmp / "tx60_limits_variant.yaml"
        path.write_text(VARIANT)
        gen = genmod.generate(str(path), tmp / "out", forms=["poe"])
        return Arm(gen.robot.c_name, genmod.import_module(gen.py), cbuild.compile_shared(gen.c, tmp), path)
    name = request.param
    return Arm(name, shipped.module(name), shipped.library(name), ref.resolve_robot_path(name))


def poses_of(arm, q):
    return ref.matrix_to_pose(arm.ref.fk_matrix(q))


def random_q(arm, n, seed):
    """Joint vectors over the whole circle (beyond the limits too)."""
    return np.random.default_rng(seed).uniform(-math.pi, math.pi, (n, arm.ref.n))


def copies(arm, j, theta):
    """Independent: the values theta + 2 pi k within joint j's limits (a joint
    without limits: theta itself; prismatic: theta if within its limits)."""
    if not arm.revolute[j] or not arm.limited[j]:
        return [theta] if arm.lo[j] <= theta <= arm.hi[j] else []
    return [theta + TWO_PI * k for k in K_RANGE if arm.lo[j] <= theta + TWO_PI * k <= arm.hi[j]]


def nearest_to(arm, j, theta, s):
    """Independent: the copy theta + 2 pi k nearest to s (revolute; brute force over k)."""
    if not arm.revolute[j]:
        return theta
    return min((theta + TWO_PI * k for k in K_RANGE), key=lambda v: abs(v - s))


def moves(q, seed):
    d = np.abs(np.asarray(q) - seed)
    return d.max(axis=-1), d.sum(axis=-1)


def flag_int(res, i, k):
    return int(res.exact[i, k]) | int(res.least_squares[i, k]) << 1 | int(res.singular[i, k]) << 2


# ---------------------------------------------------------------------------
# the constants

def _c_limits(header_dir, name, n, tmp):
    """<NAME>_LIMITS read through a shim compiled with the strict flags (the
    header alone: it must bring what its macro needs)."""
    shim = tmp / f"{name}_limits_shim.c"
    shim.write_text(f'#include "{name}.h"\n'
                    f"void limits_copy(double out[]);\n"
                    f"void limits_copy(double out[])\n{{\n"
                    f"    const double lim[{name.upper()}_N_JOINTS][2] = {name.upper()}_LIMITS;\n"
                    f"    for (int j = 0; j < {name.upper()}_N_JOINTS; j++) {{\n"
                    f"        out[2 * j] = lim[j][0];\n        out[2 * j + 1] = lim[j][1];\n    }}\n}}\n")
    lib = ctypes.CDLL(str(cbuild.compile_shared(shim, tmp, include_dirs=[header_dir])))
    out = np.zeros(2 * n)
    lib.limits_copy(out.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    return out.reshape(n, 2)


def test_limits_are_the_robot_files(arm, tmp_path):
    mod = arm.mod
    np.testing.assert_array_equal(mod.LIMITS, np.stack([arm.lo, arm.hi], axis=1))
    assert mod.JOINT_TYPES == tuple(j.type for j in arm.ref.joints)
    assert not mod.LIMITS.flags.writeable
    c = _c_limits(arm.mod.__file__.rsplit("/", 1)[0], arm.name, arm.ref.n, tmp_path)
    np.testing.assert_array_equal(c, mod.LIMITS)
    if arm.name.startswith("tx60_limits"):
        assert np.isinf(c[3]).all() and c[3, 0] < 0 < c[3, 1]


def test_urdf_limits(tmp_path):
    """<limit lower upper> of revolute and prismatic joints; continuous: none."""
    path = tmp_path / "limits_urdf.urdf"
    path.write_text(URDF)
    from derive.commands.cli import main
    assert main([str(path), "--base", "base", "--tip", "tip", "--name", "limits_urdf", "--out", str(tmp_path / "out"), "-q"]) == 0
    d = tmp_path / "out" / "limits_urdf"
    mod = genmod.import_module(d / "limits_urdf.py")
    want = np.array([[-1.25, 2.5], [-np.inf, np.inf], [0.0125, 0.375]])
    np.testing.assert_array_equal(mod.LIMITS, want)
    assert mod.JOINT_TYPES == ("revolute", "revolute", "prismatic")
    np.testing.assert_array_equal(_c_limits(d, "limits_urdf", 3, tmp_path), want)
    assert not hasattr(mod, "ik")     # 3 joints: FK only, the limits all the same


def test_slot_count(arm):
    """MAX_LIMITED_SOLUTIONS: MAX_SOLUTIONS times the largest number of copies
    of one solution within the limits (per joint floor(width / 2 pi) + 1)."""
    per_joint = [math.floor((hi - lo) / TWO_PI) + 1 if rev and lim else 1
                 for lo, hi, rev, lim in zip(arm.lo, arm.hi, arm.revolute, arm.limited)]
    assert arm.mod.MAX_LIMITED_SOLUTIONS == arm.mod.MAX_SOLUTIONS * math.prod(per_joint)


# ---------------------------------------------------------------------------
# within_limits

def test_within_limits_keeps_exactly_the_copies_inside(arm):
    mod = arm.mod
    q = random_q(arm, 150, 1)
    P = poses_of(arm, q)
    base = mod.ik(P)
    lim = mod.ik(P, within_limits=True)
    S, L = mod.MAX_SOLUTIONS, mod.MAX_LIMITED_SOLUTIONS
    C = L // S
    assert lim.q.shape == (150, L, arm.ref.n) and lim.valid.shape == (150, L)
    assert lim.rejected.shape == (150,) and not lim.rejected.any()
    assert np.isnan(lim.q[~lim.valid]).all() and np.isfinite(lim.q[lim.valid]).all()
    seen = dict(filtered=0, several=0, shifted=0)
    for i in range(len(P)):
        for b in range(S):
            got = lim.q[i, b * C:(b + 1) * C][lim.valid[i, b * C:(b + 1) * C]]
            if not base.valid[i, b]:
                assert len(got) == 0
                continue
            per = [copies(arm, j, base.q[i, b, j]) for j in range(arm.ref.n)]
            want = np.array(list(itertools.product(*per))).reshape(-1, arm.ref.n)
            assert len(got) == len(want), (i, b, base.q[i, b], got, want)
            np.testing.assert_allclose(sorted(map(tuple, got)), sorted(map(tuple, want)), rtol=0, atol=1e-12)
            for k in np.flatnonzero(lim.valid[i, b * C:(b + 1) * C]) + b * C:
                assert (lim.exact[i, k], lim.least_squares[i, k], lim.singular[i, k]) == \
                    (base.exact[i, b], base.least_squares[i, b], base.singular[i, b])
            seen["filtered"] += len(want) == 0
            seen["several"] += len(want) > 1
            seen["shifted"] += any(abs(w - base.q[i, b, j]) > 1 for row in want for j, w in enumerate(row))
    # the data exercises each case: branches filtered out (where a joint's range is
    # narrower than 2 pi), several copies, copies away from the plain solution
    narrow = ((arm.hi - arm.lo) < TWO_PI).any()
    assert seen["several"] > 0 and seen["shifted"] > 0 and (seen["filtered"] > 0) == narrow, seen


def test_generating_q_within_limits_is_found(arm):
    """Joint vectors drawn inside the limits (revolute ones of the UR5 up to
    +-2 pi) are among the within-limits solutions of their pose."""
    mod = arm.mod
    box = np.stack([np.where(np.isfinite(arm.lo), arm.lo, -math.pi),
                    np.where(np.isfinite(arm.hi), arm.hi, math.pi)], axis=1)
    q = np.random.default_rng(2).uniform(box[:, 0], box[:, 1], (300, arm.ref.n))
    lim = mod.ik(poses_of(arm, q), within_limits=True)
    err = np.abs(lim.q - q[:, None, :]).max(axis=-1)
    err = np.where(lim.valid & lim.exact, err, np.inf).min(axis=-1)
    # away from the wrist singularity (where theta4, theta6 are not unique)
    regular = np.abs(np.sin(q[:, 4])) > 1e-3
    assert regular.sum() > 250
    assert (err[regular] < 1e-7).all(), np.sort(err[regular])[-5:]


# ---------------------------------------------------------------------------
# seed

def _seeds(arm, q, rng):
    """Seeds near the generating joints (shifted by random multiples of 2 pi)
    and seeds anywhere in +-7 rad."""
    n = len(q)
    near = q + rng.normal(0, 0.05, q.shape) + TWO_PI * rng.integers(-1, 2, q.shape) * arm.revolute
    far = rng.uniform(-7, 7, q.shape)
    return np.where((np.arange(n) % 2 == 0)[:, None], near, far)


def test_seed_orders_by_largest_move(arm):
    """No limits: every revolute angle is its copy nearest the seed, the valid
    solutions packed first in the brute-force order (largest move, then sum)."""
    mod = arm.mod
    rng = np.random.default_rng(3)
    q = random_q(arm, 120, 4)
    P = poses_of(arm, q)
    seed = _seeds(arm, q, rng)
    base = mod.ik(P)
    res = mod.ik(P, seed=seed)
    assert res.q.shape == base.q.shape
    for i in range(len(P)):
        rows = [b for b in range(mod.MAX_SOLUTIONS) if base.valid[i, b]]
        want = np.array([[nearest_to(arm, j, base.q[i, b, j], seed[i, j]) for j in range(arm.ref.n)]
                         for b in rows])
        wmove, wsum = moves(want, seed[i])
        n = len(rows)
        assert res.valid[i, :n].all() and not res.valid[i, n:].any()
        got = res.q[i, :n]
        gmove, gsum = moves(got, seed[i])
        np.testing.assert_allclose(gmove, np.sort(wmove), rtol=0, atol=1e-12)
        # lexicographic (move, sum), up to round-off between equal moves
        for a in range(n - 1):
            assert gmove[a] <= gmove[a + 1] + 1e-12
            if abs(gmove[a] - gmove[a + 1]) <= 1e-15:
                assert gsum[a] <= gsum[a + 1] + 1e-12
        # the same rows and flags, each matched to a brute-force row
        for a in range(n):
            b = int(np.argmin(np.abs(want - got[a]).max(axis=1)))
            assert np.abs(want[b] - got[a]).max() < 1e-12
            assert flag_int(res, i, a) == flag_int(base, i, rows[b])


def test_seed_with_limits_brute_force(arm):
    """within_limits and seed: the valid solutions are every combination of
    copies within the limits (joints without limits: nearest the seed), in
    the order of their largest move from the seed."""
    mod = arm.mod
    rng = np.random.default_rng(5)
    q = random_q(arm, 40, 6)
    P = poses_of(arm, q)
    seed = _seeds(arm, q, rng)
    base = mod.ik(P)
    res = mod.ik(P, within_limits=True, seed=seed)
    assert res.q.shape == (40, mod.MAX_LIMITED_SOLUTIONS, arm.ref.n)
    for i in range(len(P)):
        cands = []
        for b in np.flatnonzero(base.valid[i]):
            per = [copies(arm, j, base.q[i, b, j]) if arm.limited[j] or not arm.revolute[j]
                   else [nearest_to(arm, j, base.q[i, b, j], seed[i, j])] for j in range(arm.ref.n)]
            cands += list(itertools.product(*per))
        cands = np.array(cands).reshape(-1, arm.ref.n)
        n = len(cands)
        assert res.valid[i, :n].all() and not res.valid[i, n:].any(), (i, n, res.valid[i].sum())
        if n == 0:
            continue
        got = res.q[i, :n]
        np.testing.assert_allclose(sorted(map(tuple, got)), sorted(map(tuple, cands)), rtol=0, atol=1e-12)
        wmove, wsum = moves(cands, seed[i])
        gmove, gsum = moves(got, seed[i])
        np.testing.assert_allclose(gmove, np.sort(wmove), rtol=0, atol=1e-12)
        for a in range(n - 1):
            assert gmove[a] <= gmove[a + 1] + 1e-12
            if abs(gmove[a] - gmove[a + 1]) <= 1e-15:
                assert gsum[a] <= gsum[a + 1] + 1e-12
        order = np.lexsort((wsum, wmove))
        best = order[0]
        if n == 1 or max(abs(wmove[order[1]] - wmove[best]), abs(wsum[order[1]] - wsum[best])) > 1e-12:
            np.testing.assert_allclose(got[0], cands[best], rtol=0, atol=1e-12)
        assert ((got >= arm.lo) & (got <= arm.hi)).all()


def test_seed_broadcasts_and_checks_its_shape(arm):
    mod = arm.mod
    P = poses_of(arm, random_q(arm, 5, 7))
    seeds = np.random.default_rng(8).uniform(-3, 3, (3, 1, arm.ref.n))
    res = mod.ik(P, seed=seeds)
    assert res.q.shape == (3, 5, mod.MAX_SOLUTIONS, arm.ref.n) and res.rejected.shape == (3, 5)
    one = mod.ik(P[2], seed=seeds[1, 0])
    # the one-pose path (math.atan2) and the batch (NumPy's arctan2) may differ by an ulp
    np.testing.assert_allclose(res.q[1, 2], one.q, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(res.valid[1, 2], one.valid)
    lim = mod.ik(P[0], within_limits=True, seed=seeds)
    assert lim.q.shape == (3, 1, mod.MAX_LIMITED_SOLUTIONS, arm.ref.n)
    with pytest.raises(ValueError, match="shape"):
        mod.ik(P, seed=np.zeros(arm.ref.n - 1))
    with pytest.raises(ValueError, match="broadcast"):
        mod.ik(P, seed=np.zeros((4, arm.ref.n)))


# ---------------------------------------------------------------------------
# the C nearest solution

def test_c_nearest_agrees_with_numpy(arm):
    """<name>_ik_nearest against the first solution of ik(within_limits=True,
    seed=...): the same flags and joints; -1 exactly where NumPy has none."""
    mod = arm.mod
    rng = np.random.default_rng(9)
    q = random_q(arm, 300, 10)
    P = poses_of(arm, q)
    seed = _seeds(arm, q, rng)
    res = mod.ik(P, within_limits=True, seed=seed)
    none = ties = 0
    for i in range(len(P)):
        rc, qc = arm.nearest(P[i], seed[i])
        if not res.valid[i].any():
            none += 1
            if rc != -1:
                # only a copy within round-off of a limit may be judged apart
                edge = np.minimum(np.abs(qc - arm.lo), np.abs(qc - arm.hi)).min()
                assert edge < TOL, (i, rc, qc)
            continue
        assert rc >= 0, (i, res.q[i, 0])
        assert ((qc >= arm.lo) & (qc <= arm.hi)).all()
        if np.abs(qc - res.q[i, 0]).max() < TOL:
            assert rc == flag_int(res, i, 0)
        else:
            # a near tie: the C's pick is another valid solution as near as NumPy's first
            ties += 1
            err = np.abs(res.q[i] - qc).max(axis=-1)
            k = int(np.nanargmin(err))
            assert err[k] < TOL and rc == flag_int(res, i, k)
            assert moves(qc, seed[i])[0] <= moves(res.q[i, 0], seed[i])[0] + TOL
    assert ties <= len(P) // 100, ties       # (none in 300 here for the three arms)
    if arm.name.startswith("tx60_limits"):
        assert 0 < none < len(P)      # the narrow limits leave some poses without a solution


def test_c_nearest_rejects(arm):
    """-1, q untouched, for rejected poses and seeds with NaN/inf; NumPy then
    has no valid solution either."""
    mod = arm.mod
    q = random_q(arm, 4, 11)
    P = poses_of(arm, q)
    good = q[0]
    bad_poses = [P[0].copy() for _ in range(4)]
    bad_poses[0][0] = np.nan
    bad_poses[1][3] = 2.0                         # quaternion norm off 1
    bad_poses[2][:3] = 2 * mod.IK_POSITION_LIMIT
    bad_poses[3][6] = -np.inf
    for p in bad_poses:
        assert arm.nearest(p, good) == (-1, None)
        r = mod.ik(p, within_limits=True, seed=good)
        assert r.rejected and not r.valid.any()
    for v in (np.nan, np.inf, -np.inf):
        s = good.copy()
        s[2] = v
        assert arm.nearest(P[1], s) == (-1, None)
        assert not mod.ik(P[1], within_limits=True, seed=s).valid.any()
        assert not mod.ik(P[1], seed=s).valid.any()


# ---------------------------------------------------------------------------
# the C nearest solution under AddressSanitizer and UndefinedBehaviorSanitizer

SAN_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-fsanitize=address,undefined",
             "-fsanitize=float-cast-overflow", "-fno-sanitize-recover=all", "-g")

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "@NAME@.h"

#define NJ @UNAME@_N_JOINTS

int main(int argc, char **argv)
{
    long n;
    FILE *f = fopen(argv[1], "rb");
    if (argc != 3 || !f || fread(&n, sizeof n, 1, f) != 1) {
        return 2;
    }
    double *in = malloc((size_t)n * (7 + NJ) * sizeof(double));
    double *out = malloc((size_t)n * (1 + NJ) * sizeof(double));
    if (fread(in, sizeof(double), (size_t)n * (7 + NJ), f) != (size_t)n * (7 + NJ)) {
        return 2;
    }
    fclose(f);
    for (long i = 0; i < n; i++) {
        /* heap buffers of exactly the documented sizes, so that ASan sees any access past them */
        double *pose = malloc(7 * sizeof(double));
        double *seed = malloc(NJ * sizeof(double));
        double *q = malloc(NJ * sizeof(double));
        memcpy(pose, in + i * (7 + NJ), 7 * sizeof(double));
        memcpy(seed, in + i * (7 + NJ) + 7, NJ * sizeof(double));
        int rc = @NAME@_ik_nearest(pose, seed, q);
        out[i * (1 + NJ)] = rc;
        for (int j = 0; j < NJ; j++) {
            out[i * (1 + NJ) + 1 + j] = rc >= 0 ? q[j] : 0.0;
        }
        free(pose);
        free(seed);
        free(q);
    }
    f = fopen(argv[2], "wb");
    if (!f || fwrite(out, sizeof(double), (size_t)n * (1 + NJ), f) != (size_t)n * (1 + NJ)) {
        return 2;
    }
    fclose(f);
    free(in);
    free(out);
    return 0;
}
"""


def test_c_nearest_under_sanitizers(arm, tmp_path):
    """Reachable, unreachable and rejected poses with ordinary, huge, denormal
    and non-finite seeds: no sanitizer report, -1 exactly for rejected poses and
    non-finite seeds or when nothing lies within the limits (NumPy), otherwise
    finite joints within the limits and a flags value of ik."""
    import subprocess
    n_j = arm.ref.n
    rng = np.random.default_rng(12)
    q = random_q(arm, 400, 13)
    P = poses_of(arm, q)
    far = P[:50].copy()
    far[:, :3] *= 10.0                                  # unreachable: least-squares solutions
    bad = P[:30].copy()
    bad[np.arange(30), rng.integers(0, 7, 30)] = rng.choice([np.nan, np.inf, -np.inf], 30)
    poses = np.concatenate([P, far, bad])
    seeds = _seeds(arm, np.concatenate([q, q[:50], q[:30]]), rng)
    hostile = rng.choice([1e300, -1e308, 5e-324, -0.0, 1e17, np.inf, -np.inf, np.nan], (150, n_j))
    pick = rng.random((150, n_j)) < 0.5
    seeds[:150] = np.where(pick, hostile, seeds[:150])
    src = tmp_path / "driver.c"
    src.write_text(DRIVER.replace("@NAME@", arm.name).replace("@UNAME@", arm.name.upper()))
    exe = tmp_path / "driver"
    c_file = arm.mod.__file__[:-3] + ".c"
    proc = subprocess.run(["cc", *SAN_FLAGS, f"-I{tmp_path}", f"-I{c_file.rsplit('/', 1)[0]}", "-o", str(exe),
                           str(src), c_file, "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0 and not (proc.stdout + proc.stderr).strip(), proc.stderr[-3000:]
    inp = tmp_path / "in.bin"
    with open(inp, "wb") as fh:
        fh.write(np.array([len(poses)], dtype=np.int64).tobytes())
        fh.write(np.ascontiguousarray(np.concatenate([poses, seeds], axis=1)).tobytes())
    outp = tmp_path / "out.bin"
    run = subprocess.run([str(exe), str(inp), str(outp)], capture_output=True, text=True, timeout=600,
                         env=dict(ASAN_OPTIONS="detect_leaks=1:exitcode=99",
                                  UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=98"))
    assert run.returncode == 0 and not run.stderr.strip(), run.stderr[-3000:]
    out = np.fromfile(outp).reshape(len(poses), 1 + n_j)
    rc, qc = out[:, 0], out[:, 1:]
    res = arm.mod.ik(poses, within_limits=True, seed=np.where(np.isfinite(seeds), seeds, 0.0))
    must_fail = res.rejected | ~np.isfinite(seeds).all(axis=1)
    assert (rc[must_fail] == -1).all()
    ok = rc >= 0
    assert set(np.unique(rc[ok]).astype(int)) <= set(range(8))
    assert np.isfinite(qc[ok]).all() and ((qc[ok] >= arm.lo) & (qc[ok] <= arm.hi)).all()
    # where NumPy (with the same finite seed) has a solution within the limits, so does the C
    np.testing.assert_array_equal(ok, ~must_fail & res.valid.any(axis=1))
    assert ok[:400].sum() > 100 and ok[400:450].any() and not ok[450:].any()

"""A 7-joint arm whose free end joint leaves a 6R chain without a closed form:
example-robot-data's UFactory xArm7 (world -> link_eef) with joint7 free
(``derive ROBOT --free joint7``; no joint held free gives a closed-form family,
so the general 6R method solves the chain of joints 1-6 for the pose moved by
the free joint, derive/ik/free_target.py).  Generated once (poe FK only);
poses from Pinocchio's FK of the same URDF, an FK independent of derive's; the
emitted C compiled with the strict flags and called through ctypes.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

import cbuild
import reference as ref
import test_geometry as tg
from derive.genmod import import_module

URDF = ("xarm_description/urdf/xarm7.urdf", "world", "link_eef")
JOINTS = [f"joint{k}" for k in range(1, 8)]
N_ROUNDTRIP = 1000   # random joint vectors within the limits (one NumPy batch)
N_C = 200            # of them through the C
N_SWEEP = 5          # poses for ik_sweep
EXACT_TOL = 1e-10


def _wrap(d):
    return (d + math.pi) % (2 * math.pi) - math.pi


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    import derive
    pytest.importorskip("pinocchio")
    path = tg._erd_robots() / URDF[0]
    robot = derive.robot(str(path), base=URDF[1], tip=URDF[2])
    out = tmp_path_factory.mktemp("free_general")
    files = derive.generate(robot, out, forms=["poe"], free="joint7")
    mod = import_module(files.file(".py"))
    lib = ctypes.CDLL(str(cbuild.compile_shared(files.file(".c"), out / "build")))
    lim = mod.LIMITS
    q = np.random.default_rng(11).uniform(lim[:, 0], lim[:, 1], size=(N_ROUNDTRIP, 7))
    P = ref.matrix_to_pose(tg._pin_fk(path, URDF[1], URDF[2], JOINTS, q))
    return dict(mod=mod, lib=lib, name=files.robot.c_name, path=path, q=q, P=P,
                res=mod.ik(P, free=q[:, 6]), robot=robot)


def _pin_pose(arm, q):
    return ref.matrix_to_pose(tg._pin_fk(arm["path"], URDF[1], URDF[2], JOINTS, q))


def _check_exact(arm, res, P):
    """No NaN among the valid solutions; every exact one reproduces its pose by Pinocchio's FK."""
    assert not np.isnan(res.q[res.valid]).any()
    Pb = np.broadcast_to(P[..., None, :], res.q.shape[:-1] + (7,))
    assert ref.max_pose_error(_pin_pose(arm, res.q[res.exact]), Pb[res.exact]) <= EXACT_TOL


def test_general_method_with_the_free_joint_recovers_q(arm):
    mod, q, res = arm["mod"], arm["q"], arm["res"]
    assert mod.IK_FORMS == ("general",) and mod.MAX_SOLUTIONS == 16 and mod.FREE_JOINT == 6
    d = np.abs(_wrap(res.q - q[:, None, :])).max(axis=-1)
    near = np.where(res.exact, d, np.inf).min(axis=-1)
    assert (near <= 1e-8).all(), f"{(near > 1e-8).sum()} of {len(q)} not recovered, e.g. q = {q[np.argmax(near)]}"
    # the free joint's column holds the value given, on every valid solution
    assert np.all(res.q[..., 6][res.valid] == np.broadcast_to(q[:, None, 6], res.valid.shape)[res.valid])
    _check_exact(arm, res, arm["P"])


def test_c_agrees_with_numpy(arm):
    """<name>_ik(pose, free, q, flags) and _ik_nearest against the NumPy module."""
    mod, P, q = arm["mod"], arm["P"][:N_C], arm["q"][:N_C]
    ms = mod.MAX_SOLUTIONS
    f = arm["lib"][f"{arm['name']}_ik"]
    f.argtypes = [ctypes.c_void_p] * 4
    f.restype = ctypes.c_int
    nearest = arm["lib"][f"{arm['name']}_ik_nearest"]
    nearest.argtypes = [ctypes.c_void_p] * 4
    nearest.restype = ctypes.c_int
    for k in range(N_C):
        pose, free = np.ascontiguousarray(P[k]), np.array([q[k, 6]])
        qc, fl = np.full((ms, 7), np.nan), np.zeros(ms, dtype=np.intc)
        n = f(pose.ctypes.data, free.ctypes.data, qc.ctypes.data, fl.ctypes.data)
        want = mod.ik(P[k], free=q[k, 6])
        # the same set (the order is the eigen solvers' and may differ), the same exact flags
        qn, en = want.q[want.valid], want.exact[want.valid]
        assert n == len(qn), k
        for x, g in zip(qc[:n], fl[:n]):
            d = np.abs(_wrap(qn - x)).max(axis=-1)
            assert d.min() <= 1e-8 and en[np.argmin(d)] == bool(g & 1), (k, d.min())
        seed, out = np.ascontiguousarray(q[k]), np.zeros(7)
        got = nearest(pose.ctypes.data, free.ctypes.data, seed.ctypes.data, out.ctypes.data)
        assert got >= 0 and got & 1 and np.abs(_wrap(out - seed)).max() <= 1e-8, k
    # a free value that is not a number: the pose is rejected by both
    bad = np.array([math.nan])
    assert f(np.ascontiguousarray(P[0]).ctypes.data, bad.ctypes.data, qc.ctypes.data, fl.ctypes.data) == -1
    assert mod.ik(P[0], free=math.nan).rejected and not mod.ik(P[0], free=math.nan).valid.any()


def test_ik_sweep_is_the_union_of_its_values(arm):
    """ik_sweep over the free joint's limits: every value's solutions are ik(pose, free=value)'s
    (the density of the sweep near a generating q is measured on the closed-form arms, test_ik_free.py;
    here one general solve per value and pose makes a dense sweep slow)."""
    mod, P = arm["mod"], arm["P"][:N_SWEEP]
    sw = mod.ik_sweep(P, samples=8, refine=1)
    assert np.all(np.diff(sw.free, axis=-1) >= 0) and np.all(sw.q[..., 6][sw.valid] == sw.free[sw.valid])
    lo, hi = mod.LIMITS[6]
    assert sw.free.min() == lo and sw.free.max() == hi
    ms = mod.MAX_SOLUTIONS
    for k in range(N_SWEEP):
        for j in range(0, sw.free.shape[-1], ms):
            one = mod.ik(P[k], free=sw.free[k, j])
            part = slice(j, j + ms)
            assert np.array_equal(sw.valid[k, part], one.valid)
            np.testing.assert_array_equal(sw.q[k, part][one.valid], one.q[one.valid])
    _check_exact(arm, type(sw)(*[a[:5] for a in sw]), P[:5])


def test_explain_suggests_and_explains_the_general_free_joint(arm):
    import derive
    text, has_ik = derive.explain(arm["robot"])
    assert not has_ik and "suggested: --free joint7" in text and "general 6R method" in text
    text, has_ik = derive.explain(arm["robot"], free="joint7")
    assert has_ik and "free joint: joint7" in text and "family: general_6r" in text


def test_general_method_that_loses_solutions_is_refused(arm, tmp_path, monkeypatch):
    """The generation-time round trip (derive/ik/general_check.py): a run time that loses
    solutions (here plan.solve made to keep only the first solution of each pose, as an
    elimination that loses them would) is refused with a one-line reason, nothing written;
    the real one passes it (the fixture generated)."""
    import derive
    from derive.ik import plan as plan_mod
    from derive.robot import RobotError
    real = plan_mod.solve
    monkeypatch.setattr(plan_mod, "solve", lambda pl, T: real(pl, T)[:1])
    with pytest.raises(RobotError, match=r"round trip returned the generating joint vector for \d+ of 32"):
        derive.generate(arm["robot"], tmp_path, forms=["poe"], free="joint7")
    assert not any(tmp_path.iterdir())

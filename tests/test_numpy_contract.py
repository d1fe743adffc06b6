"""The input checks of the generated NumPy module (generated/<robot>/<robot>.py,
kept identical to a fresh run by test_golden.py) and its agreement with the C
on which poses are rejected.

- ``ik()`` of a finite (..., 4, 4) that is not a rigid transform (last row
  not 0 0 0 1 to 1e-6, R^T R off I by more than 2e-6, det R < 0) raises
  ValueError; within the tolerances it solves like the 7-vector pose; NaN/inf
  matrices are rejected poses (``rejected`` True, nothing valid), like 7-vectors;
- no RuntimeWarning escapes ik, fk, fk_matrix, pose_to_matrix for huge, NaN,
  denormal and singular inputs (``warnings.simplefilter("error")``);
- wrong shapes are a ValueError naming the shape;
- ``rejected`` is the README's rule and is exactly where the C returns -1.

Poses and matrices come from the reference FK of tests/reference.py.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import reference as ref
import shipped
from test_c_sanitize import expected_rejected, length_scale

ROBOTS = ("staubli_tx60", "puma560", "thesis_arm")


def _load(name):
    return shipped.module(name)


@pytest.fixture(scope="module", params=ROBOTS)
def arm(request):
    name = request.param
    r = ref.load_robot(name)
    q = r.sample(200, 17)
    T = r.fk_matrix(q)
    return name, _load(name), r, q, T, ref.matrix_to_pose(T)


def test_limit_constant_is_the_rule(arm):
    name, mod, r, q, T, P = arm
    want = 1e6 * length_scale(r)
    assert abs(mod.IK_POSITION_LIMIT - want) <= 1e-12 * want, (mod.IK_POSITION_LIMIT, want)


@pytest.mark.parametrize("what,change", [
    ("last row", lambda T: T.__setitem__((3, 0), 1e-5)),
    ("last row", lambda T: T.__setitem__((3, 3), 1 + 1e-5)),
    ("last row", lambda T: T.__setitem__((3, 3), 0.0)),
    ("orthonormal", lambda T: T[:3, :3].__imul__(1 + 1e-5)),
    ("orthonormal", lambda T: T[:3, 0].__iadd__(1e-4 * T[:3, 1])),
    ("orthonormal", lambda T: T[:3, :3].__imul__(0.0)),
    ("reflection", lambda T: T[:3, 2].__imul__(-1.0)),
])
def test_matrix_that_is_not_rigid_is_a_value_error(arm, what, change):
    name, mod, r, q, T, P = arm
    bad = T[:5].copy()
    change(bad[3])
    # the change really breaks rigidity by more than the tolerance (checked independently)
    R = bad[3, :3, :3]
    assert (np.abs(bad[3, 3] - [0, 0, 0, 1]).max() > 1e-6 or np.abs(R.T @ R - np.eye(3)).max() > 2e-6
            or np.linalg.det(R) < 0)
    with pytest.raises(ValueError, match=what):
        mod.ik(bad[3])
    with pytest.raises(ValueError, match=what):
        mod.ik(bad)                            # one bad matrix in a batch
    with pytest.raises(ValueError, match=what):
        mod.ik(bad.reshape(5, 1, 4, 4), form=mod.IK_FORMS[-1])


def test_matrix_within_tolerance_solves_like_the_pose(arm):
    name, mod, r, q, T, P = arm
    Tm = T[:50].copy()
    Tm[:, :3, :3] *= 1 + 4e-7                  # R^T R - I = 8e-7: accepted
    Tm[:, 3, :3] = 5e-7
    a = mod.ik(Tm)
    b = mod.ik(P[:50])
    assert not a.rejected.any()
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_allclose(a.q[a.valid], b.q[b.valid], atol=1e-5)


def test_nonfinite_matrix_is_a_rejected_pose(arm):
    name, mod, r, q, T, P = arm
    Tm = T[:4].copy()
    Tm[0, 0, 3] = np.nan
    Tm[1, 1, 1] = np.inf
    Tm[2, 3, 3] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = mod.ik(Tm)
    assert res.rejected.tolist() == [True, True, True, False]
    assert not res.valid[:3].any() and np.isnan(res.q[:3]).all() and res.valid[3].any()


def _hostile_poses(r, P, limit, rng):
    n = len(P)
    out = [P]
    huge = P.copy()
    huge[:, :3] = rng.uniform(-1, 1, (n, 3)) * 10.0 ** rng.uniform(10, 300, (n, 3))
    out.append(huge)
    edge = P.copy()
    dirs = rng.normal(size=(n, 3))
    dirs /= np.abs(dirs).sum(axis=1, keepdims=True)
    edge[:, :3] = dirs * (limit + rng.integers(-3, 4, n) * np.spacing(limit))[:, None]
    out.append(edge)
    norm = P.copy()
    norm[:, 3:] *= np.sqrt(1 + rng.choice([-1, 1], n) * 2e-6 * (1 + rng.integers(-2, 3, n) * 1e-12))[:, None]
    out.append(norm)
    nan = P.copy()
    nan[np.arange(n), rng.integers(0, 7, n)] = rng.choice([np.nan, np.inf, -np.inf], n)
    out.append(nan)
    tiny = P.copy()
    tiny[:, :3] = rng.choice([0.0, -0.0, 5e-324, -1e-310], (n, 3))
    tiny[:, 3:] = [1.0, -0.0, 5e-324, 0.0]
    out.append(tiny)
    q = r.sample(n, 3)
    q[:, 4] = 0.0                               # wrist singular
    q[: n // 4] = 0.0                           # the home configuration
    out.append(ref.matrix_to_pose(r.fk_matrix(q)))
    zero = P.copy()
    zero[:, 3:] = 0.0
    out.append(zero)
    return np.concatenate(out)


def test_no_runtime_warning_escapes(arm):
    name, mod, r, q, T, P = arm
    rng = np.random.default_rng(5)
    X = _hostile_poses(r, P[:100], mod.IK_POSITION_LIMIT, rng)
    Tm = np.broadcast_to(np.eye(4), (3, 4, 4)).copy()
    Tm[0, :3, 3] = 1e300
    Tm[1, :3, 3] = np.nan
    Tm[2, :3, :3] = np.nan
    qs = np.array([[np.nan] * 6, [np.inf] * 6, [1e300] * 6, [-1e308] * 6, [5e-324] * 6, [0.0] * 6])
    with np.errstate(over="ignore", invalid="ignore"):
        X_huge = X * 1e300                      # quaternion components 1e300 too
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for form in (None,) + tuple(mod.IK_FORMS):
            res = mod.ik(X, form=form)
            assert np.isfinite(res.q[res.valid]).all()
            mod.ik(Tm, form=form)
        for form in (None,) + tuple(mod.FORMS):
            mod.fk(qs, form=form)
            mod.fk_matrix(qs, form=form)
        mod.pose_to_matrix(X)
        mod.pose_to_matrix(X_huge)
        mod.ik(X_huge)


@pytest.mark.parametrize("shape", [(), (6,), (8,), (2, 6), (4, 3), (3, 3), (3, 4), (4, 4, 3)])
def test_wrong_pose_shapes(arm, shape):
    name, mod, r, q, T, P = arm
    x = np.zeros(shape)
    if shape != (4, 4, 3):
        with pytest.raises(ValueError, match="shape"):
            mod.pose_to_matrix(x)
    with pytest.raises(ValueError, match="shape"):
        mod.ik(x)


@pytest.mark.parametrize("shape", [(), (5,), (7,), (2, 5), (6, 1)])
def test_wrong_joint_shapes(arm, shape):
    name, mod, r, q, T, P = arm
    with pytest.raises(ValueError, match="shape"):
        mod.fk(np.zeros(shape))
    with pytest.raises(ValueError, match="shape"):
        mod.fk_matrix(np.zeros(shape))


@pytest.fixture(scope="module")
def c_solver(arm):
    return shipped.ik_solver(arm[0])


def test_numpy_and_c_reject_the_same_poses(arm, c_solver):
    name, mod, r, q, T, P = arm
    rng = np.random.default_rng(11)
    X = _hostile_poses(r, P, mod.IK_POSITION_LIMIT, rng)
    rule = expected_rejected(X, mod.IK_POSITION_LIMIT)
    assert rule.any() and not rule.all()
    for form in (None,) + tuple(mod.IK_FORMS):
        res = mod.ik(X, form=form)
        c = np.array([c_solver.solve(p, form)[0] for p in X])
        np.testing.assert_array_equal(res.rejected, c == -1, err_msg=f"{name} form={form}: NumPy vs C")
        np.testing.assert_array_equal(res.rejected, rule, err_msg=f"{name} form={form}: NumPy vs the rule")
        assert not res.valid[res.rejected].any() and np.isnan(res.q[res.rejected]).all()
        assert (res.valid.sum(axis=-1)[~res.rejected] >= 1).all()

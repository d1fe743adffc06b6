"""The generated NumPy module's two evaluation paths and its chunked batches.

One pose (shape (7,) / (4, 4), or q of shape (N_JOINTS,)) goes through the
one-point functions (``_ik_*_1`` / ``_fk_*_1``: the same program printed with
``math`` on Python floats); a batch goes through the array functions, at most
``_CHUNK`` poses at a time.  Here every single-pose result is compared with the
array path's result for the same pose given as a batch of one, on FK poses
(random, wrist-singular q5 = 0, elbow-stretched q3 = 0), random poses that are
mostly unreachable, and rejected ones (NaN, quaternion norm off 1, position
beyond IK_POSITION_LIMIT); and chunked batches with the results of the same
poses evaluated in one block.  The modules are the shipped files in
generated/ (kept equal to a fresh run by test_golden.py).
"""
from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import shipped

IK_ROBOTS = ("staubli_tx60", "ur5", "puma560", "thesis_arm")
#: the one-point and array functions differ only where math's sin/cos/atan2 and
#: NumPy's (SIMD) loops round differently, by an ulp or so of an angle; absolute
#: tolerance on angles, flags equal
TOL = 1e-15


def _load(name):
    return shipped.module(name)


@pytest.fixture(scope="module", params=IK_ROBOTS)
def mod(request):
    return _load(request.param)


def _poses(m, n=120, seed=1):
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-3.0, 3.0, (n, m.N_JOINTS))
    Q[: n // 6, 4] = 0.0                       # wrist singular (q5 = 0)
    Q[n // 6: n // 3, 2] = 0.0                 # q3 = 0
    P = m.fk(Q)
    R = rng.normal(size=(n // 3, 4))
    R /= np.linalg.norm(R, axis=1)[:, None]
    R[R[:, 0] < 0] *= -1
    scale = m.IK_POSITION_LIMIT / 3.0
    U = np.concatenate([rng.uniform(-scale, scale, (n // 3, 3)), R], axis=1)
    bad = np.array([[np.nan, 0, 0, 1, 0, 0, 0], [0.1, 0.1, 0.1, 1.01, 0, 0, 0],
                    [m.IK_POSITION_LIMIT, 0, 0, 1, 0, 0, 0], [0.1, 0.2, np.inf, 1, 0, 0, 0]])
    return Q, np.concatenate([P, U, bad])


def _same(a, b, what, tol=TOL):
    """IKSolutions / arrays equal field by field: types, shapes, dtypes, booleans
    exactly, NaN where NaN, numbers to tol (0: bitwise)."""
    assert type(a) is type(b), what
    for i, (x, y) in enumerate(zip(a, b)):
        assert type(x) is type(y) and np.shape(x) == np.shape(y) and x.dtype == y.dtype, (what, i)
        if x.dtype == bool:
            assert np.array_equal(x, y), (what, i, x, y)
        elif tol == 0:
            assert np.array_equal(x, y, equal_nan=True), (what, i, np.nanmax(np.abs(x - y)))
        else:
            assert np.array_equal(np.isnan(x), np.isnan(y)), (what, i, x, y)
            assert np.allclose(x, y, rtol=0, atol=TOL, equal_nan=True), (what, i, np.nanmax(np.abs(x - y)))


def _array_path(m, p, form=None, **kw):
    """What ik() did for one pose before the one-point path: the array function
    on the (7,) pose (matrices converted first), then the options."""
    form = m.DEFAULT_IK_FORM if form is None else form
    with np.errstate(all="ignore"):
        if p.shape[-1] != 7:
            p = m._rigid_matrix_pose(p)
        res = m._ik_arrays(p, form)
        if kw:
            res = m._limits_and_seed(res, kw.get("within_limits", False), kw.get("seed"))
    return res


def test_one_pose_matches_array_path(mod):
    """Each pose alone (the one-point path) against the array function on all the
    poses at once (element-wise: row k is pose k's array-path result): flags,
    validity and NaN exactly, angles to TOL (these IK programs use no
    transcendental function but atan2, where math.atan2 and NumPy's vectorised
    arctan2 can differ in the last bit; the rest is arithmetic and sqrt,
    rounded alike)."""
    Q, P = _poses(mod)
    for form in mod.IK_FORMS:
        batch = _array_path(mod, P, form)
        scalar = 0
        for k, p in enumerate(P):
            scalar += mod._ik_one(p, form) is not None
            _same(mod.ik(p, form), type(batch)(*[a[k] for a in batch]), (form, k))
        # the one-point function itself evaluated (did not fall back) on the FK poses at least
        assert scalar >= len(Q), (form, scalar, len(P))


def test_one_matrix_and_options_match_array_path(mod):
    Q, P = _poses(mod, n=60, seed=2)
    M = mod.pose_to_matrix(P[:-4])
    rng = np.random.default_rng(3)
    seeds = rng.uniform(-4.0, 4.0, (len(M), mod.N_JOINTS))
    for k, (p, m4, s) in enumerate(zip(P, M, seeds)):
        _same(mod.ik(m4), _array_path(mod, m4), ("matrix", k))
        for kw in (dict(within_limits=True), dict(seed=s), dict(within_limits=True, seed=s)):
            _same(mod.ik(p, **kw), _array_path(mod, p, **kw), (kw, k))


def test_one_fk_matches_array_path(mod):
    Q, _ = _poses(mod)
    Q = np.concatenate([Q, [[np.nan] * mod.N_JOINTS, [0.0] * mod.N_JOINTS]])
    for form in mod.FORMS:
        for k, q in enumerate(Q):
            a, b = mod.fk(q, form), mod.fk(q[None], form)[0]
            assert type(a) is type(b) and a.shape == b.shape and a.dtype == b.dtype
            assert np.allclose(a, b, rtol=0, atol=TOL, equal_nan=True), (form, k, a, b)


def test_chunked_batches_equal_one_block(mod, monkeypatch):
    """Batches longer than _CHUNK (made small here) give what one block gives,
    with the batch shape kept, also with a seed broadcast against the poses."""
    Q, P = _poses(mod, n=120, seed=4)
    P = P[:120].reshape(4, 30, 7)
    Qb = Q[:120].reshape(4, 30, mod.N_JOINTS)
    seed = np.random.default_rng(5).uniform(-3, 3, (30, mod.N_JOINTS))
    whole_ik = mod.ik(P)
    whole_seed = mod.ik(P, within_limits=True, seed=seed)
    whole_m = mod.ik(mod.pose_to_matrix(P))
    whole_fk = mod.fk(Qb)
    monkeypatch.setattr(mod, "_CHUNK", 7)
    _same(mod.ik(P), whole_ik, "chunked")
    _same(mod.ik(P, within_limits=True, seed=seed), whole_seed, "chunked, seed")
    _same(mod.ik(mod.pose_to_matrix(P)), whole_m, "chunked, matrices")
    assert np.array_equal(mod.fk(Qb), whole_fk, equal_nan=True)
    with pytest.raises(ValueError):
        mod.ik(P, seed=np.zeros((3, mod.N_JOINTS)))   # does not broadcast: the block's error


def _peak_beyond_output(f, *args):
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        out = f(*args)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak - sum(np.asarray(a).nbytes for a in (out if isinstance(out, tuple) else (out,)))


def test_batch_memory_bounded():
    """20000 poses: the intermediates of one chunk, not of the whole batch
    (measured: the TX60 IK in one block peaks at ~3.2 kB a pose beyond its
    output, its FK at ~0.6 kB; 64 MB and 11.5 MB at 20000 poses)."""
    m = _load("staubli_tx60")
    Q = np.random.default_rng(6).uniform(-3, 3, (20000, 6))
    P = m.fk(Q)
    assert _peak_beyond_output(m.ik, P) < m._CHUNK * 8000
    assert _peak_beyond_output(m.fk, Q) < m._CHUNK * 1500

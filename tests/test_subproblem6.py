"""derive.ik.subproblems.sp6 (a conic on the unit circle: a quartic in the
half-angle tangent, fixed polishing steps) against the independent Newton
scan in tests/subproblem_reference.py."""
from __future__ import annotations

import math

import numpy as np

import subproblem_reference as spref
from derive.ik.subproblems import EXACT, LEAST_SQUARES, SINGULAR, rot, sp6

N_INSTANCES = 200      # random SP6 instances built from known angles
N_SCAN = 20            # of them also solved by the (slow) reference scan


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _lhs(h, k, p, t):
    return np.array([h[0] @ rot(k[0], t[0]) @ p[0] + h[1] @ rot(k[1], t[1]) @ p[1],
                     h[2] @ rot(k[2], t[0]) @ p[2] + h[3] @ rot(k[3], t[1]) @ p[3]])


def _instance(rng):
    h = [_unit(rng) for _ in range(4)]
    k = [_unit(rng) for _ in range(4)]
    p = list(rng.normal(size=(4, 3)) * 10.0 ** rng.uniform(-1, 1))
    t = rng.uniform(-math.pi, math.pi, 2)
    return (h, k, p, _lhs(h, k, p, t)), t


def _adist(a, b):
    return float(np.max(np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)))


def _scale(args):
    h, k, p, d = args
    return max(max(float(np.linalg.norm(x)) for x in p), float(np.max(np.abs(d))))


def test_sp6_returns_the_generating_angles():
    """The generating (θ1, θ2) is among the exact solutions (to 1e-8 rad);
    every exact or singular solution solves both equations to 1e-10 (relative)."""
    rng = np.random.default_rng(6)
    missed = []
    for i in range(N_INSTANCES):
        args, t = _instance(rng)
        sols = sp6(*args)
        assert 1 <= len(sols) <= 4
        for s, f in sols:
            if f != LEAST_SQUARES:
                assert np.max(np.abs(_lhs(*args[:3], s) - args[3])) <= 1e-10 * _scale(args), (i, s, f)
        if not any(_adist(s, t) < 1e-8 for s, f in sols if f != LEAST_SQUARES):
            missed.append(i)
    assert not missed, missed


def test_sp6_matches_the_scan():
    """Generic instances: the exact solutions are the reference scan's, one to one."""
    rng = np.random.default_rng(66)
    for i in range(N_SCAN):
        args, t = _instance(rng)
        mine = [s for s, f in sp6(*args) if f == EXACT]
        ref = spref.sp6(*args)
        assert len(mine) == len(ref), (i, mine, ref)
        for r in ref:
            assert min(_adist(r, s) for s in mine) < 1e-7, (i, r, mine)


def _planar(A, B, e):
    """An SP6 instance with the given coefficient rows: about z, h = x, and
    p = (a1, −a2, 0) gives hᵀR(z, θ)p = a · (cos θ, sin θ)."""
    z, x = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    P = lambda a: np.array([a[0], -a[1], 0.0])  # noqa: E731
    return [x] * 4, [z] * 4, [P(A[0]), P(B[0]), P(A[1]), P(B[1])], np.asarray(e, dtype=float)


def test_sp6_double_root_and_unreachable():
    # x2 = e − x1 on the unit circle with |e| = 2: the circles touch at x1 = x2 = e/2
    for ang in (0.0, 1.0, math.pi, -2.5):
        e = 2.0 * np.array([math.cos(ang), math.sin(ang)])
        sols = sp6(*_planar(np.eye(2), np.eye(2), e))
        assert len(sols) == 1 and sols[0][1] == SINGULAR, sols
        assert _adist(sols[0][0], (ang, ang)) < 1e-7
    # |e| = 2.5: no solution; the least-squares θ1 minimises |‖e − x1‖² − 1|: x1 along e
    sols = sp6(*_planar(np.eye(2), np.eye(2), (0.0, 2.5)))
    assert [f for _, f in sols] == [LEAST_SQUARES]
    assert _adist(sols[0][0], (math.pi / 2, math.pi / 2)) < 1e-7
    # a root at θ1 = π (t = tan(θ1/2) infinite without the shift)
    args = _planar(np.eye(2), np.array([[1.0, 2.0], [0.5, -1.0]]), (0.0, 0.0))
    t = (math.pi, 0.3)
    h, k, p, _ = args
    d = _lhs(h, k, p, t)
    assert any(_adist(s, t) < 1e-9 and f == EXACT for s, f in sp6(h, k, p, d))


def test_sp6_no_nan_on_random_unreachable():
    rng = np.random.default_rng(61)
    for _ in range(100):
        (h, k, p, d), _ = _instance(rng)
        for s, f in sp6(h, k, p, d * rng.uniform(-20, 20)):
            assert np.all(np.isfinite(s)) and f in (EXACT, SINGULAR, LEAST_SQUARES)

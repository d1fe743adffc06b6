"""derive.ik.subproblems.sp5 (closed-form quartic, fixed polishing steps)
against the independent scan in tests/subproblem_reference.py, and
quartic_real_roots against numpy.roots (companion-matrix eigenvalues)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import subproblem_reference as spref
from derive.ik.subproblems import EXACT, SINGULAR, quartic_real_roots, rot, sp5

N_INSTANCES = 300      # random SP5 instances built from known angles
N_SCAN = 40            # of them also solved by the (slow) reference scan


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _instance(rng):
    k1, k2, k3 = _unit(rng), _unit(rng), _unit(rng)
    p1, p2, p3 = rng.normal(size=(3, 3))
    t = rng.uniform(-math.pi, math.pi, 3)
    p0 = rot(k2, t[1]) @ (p2 + rot(k3, t[2]) @ p3) - rot(k1, t[0]) @ p1
    return (p0, p1, p2, p3, k1, k2, k3), t


def _adist(a, b):
    return float(np.max(np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)))


def _residual(args, t):
    p0, p1, p2, p3, k1, k2, k3 = args
    return float(np.linalg.norm(p0 + rot(k1, t[0]) @ p1 - rot(k2, t[1]) @ (p2 + rot(k3, t[2]) @ p3)))


def test_sp5_returns_the_generating_angles():
    """Every instance: the generating (θ1, θ2, θ3) is among the solutions
    (to 1e-8 rad) unless it sits at a near-double root of the quartic;
    every exact solution solves the equation to 1e-10 (relative)."""
    rng = np.random.default_rng(5)
    missed = []
    for i in range(N_INSTANCES):
        args, t = _instance(rng)
        sols = sp5(*args)
        assert len(sols) <= 4
        scale = max(np.linalg.norm(args[0]) + np.linalg.norm(args[1]), np.linalg.norm(args[2]) + np.linalg.norm(args[3]))
        for s, f in sols:
            if f in (EXACT, SINGULAR):
                assert _residual(args, s) <= 1e-10 * scale, (i, s, f)
        if not any(_adist(s, t) < 1e-8 for s, f in sols if f != "least_squares"):
            missed.append(i)
    # measured: 1 in 2000 such instances has the generating angles at a quartic root that
    # round-off turns into a complex pair farther than NEAR_REAL_TOL (sp5_try, seed 0)
    assert len(missed) <= N_INSTANCES // 200, missed


def test_sp5_matches_the_scan():
    """Generic instances: the exact solutions are the reference scan's, one to one."""
    rng = np.random.default_rng(55)
    for i in range(N_SCAN):
        args, t = _instance(rng)
        mine = [s for s, f in sp5(*args) if f == EXACT]
        ref = spref.sp5(*args)
        assert len(mine) == len(ref), (i, mine, ref)
        for r in ref:
            assert min(_adist(r, s) for s in mine) < 1e-7, (i, r, mine)


@pytest.mark.parametrize("roots", [(1.0, 2.0, 3.0, 4.0), (-3.0, -1e-3, 2.5, 7.0), (0.5, 0.5001, 10.0, -20.0)])
def test_quartic_four_real_roots(roots):
    got = [z for z, _ in quartic_real_roots(np.poly(roots))]
    assert len(got) == 4
    assert np.allclose(sorted(got), sorted(roots), rtol=1e-9, atol=1e-12)


def test_quartic_double_and_complex_roots():
    # (z − 1)² (z − 3)(z + 2): the double root once, flagged
    got = quartic_real_roots(np.poly([1.0, 1.0, 3.0, -2.0]))
    assert [round(z, 9) for z, _ in got] == [-2.0, 1.0, 3.0]
    assert [d for _, d in got] == [False, True, False]
    # z⁴ + 1: no real root; (z² + 1)(z − 2)(z + 5): two
    assert quartic_real_roots([1.0, 0.0, 0.0, 0.0, 1.0]) == []
    got = quartic_real_roots(np.polymul([1.0, 0.0, 1.0], np.poly([2.0, -5.0])))
    assert np.allclose([z for z, _ in got], [-5.0, 2.0])


def test_quartic_random_against_numpy_roots():
    """Random quartics with real roots spread over scales: the same real roots
    as numpy.roots where those are well separated (gap > 1e-3 relative)."""
    rng = np.random.default_rng(7)
    for _ in range(500):
        r = rng.normal(size=4) * 10.0 ** rng.uniform(-2, 2)
        s = np.sort(r)
        if np.min(np.diff(s)) <= 1e-3 * max(1.0, np.max(np.abs(s))):
            continue
        c = np.poly(r) * rng.uniform(0.1, 10.0)
        got = np.array([z for z, _ in quartic_real_roots(c)])
        ref = np.sort(np.roots(c).real)
        assert len(got) == 4 and np.allclose(got, ref, rtol=1e-8, atol=1e-10 * np.max(np.abs(ref)))

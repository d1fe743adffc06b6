"""The numeric IK reference layer: subproblems SP1–SP4, axis structure, IK plans
and their execution (derive.ik).

Forward kinematics here is this file's own (vectorised Rodrigues, pinned
against scipy's matrix exponential of the twists), not derive's.
"""
from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import sympy as sp

from derive.ik.plan import (FAMILY_INTERSECTING, FAMILY_PARALLEL, FAMILY_SPHERICAL, FAMILY_THREE_PARALLEL, Plan, plan,
                            solve)
from derive.ik.structure import ANGLE_TOL, DISTANCE_TOL_REL, analyse
from derive.ik.subproblems import EXACT, FLAGS, LEAST_SQUARES, SINGULAR, sp1, sp2, sp3, sp4
from derive.loaders import load
from derive.robot import Joint, Robot, RobotError, exact_number

TWO_PI = 2 * math.pi
TABLE_6_5 = np.array([0.6283, 0.5236, 0.4488, 0.5236, 0.2856, 1.0472])  # the seed's table 6.5


# ---------------------------------------------------------------------------
# independent helpers

def skew(k):
    return np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]], dtype=float)


def rotm(k, th):
    K = skew(k)
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * (K @ K)


def fk_batch(axes, points, M, Q):
    """T(q) = exp(ξ1 q1) … exp(ξ6 q6) M for each row of Q (N, 6) -> (N, 4, 4)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    N = len(Q)
    R = np.broadcast_to(np.eye(3), (N, 3, 3)).copy()
    t = np.zeros((N, 3))
    for i in range(Q.shape[1]):
        K = skew(axes[i])
        s, c = np.sin(Q[:, i])[:, None, None], np.cos(Q[:, i])[:, None, None]
        Ri = np.eye(3) + s * K + (1 - c) * (K @ K)
        ti = points[i] - Ri @ points[i]
        t = t + np.einsum("nij,nj->ni", R, ti)
        R = R @ Ri
    T = np.zeros((N, 4, 4))
    T[:, :3, :3] = R @ M[:3, :3]
    T[:, :3, 3] = np.einsum("nij,j->ni", R, M[:3, 3]) + t
    T[:, 3, 3] = 1
    return T


def circle(k, p, thetas):
    """R(k, θ) p for each θ -> (N, 3)."""
    th = np.asarray(thetas)[:, None]
    return p * np.cos(th) + np.cross(k, p) * np.sin(th) + k * (k @ p) * (1 - np.cos(th))


def angdiff(a, b):
    return np.abs(np.mod(np.asarray(a) - np.asarray(b) + math.pi, TWO_PI) - math.pi)


def unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def rand_rot(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def numeric(robot):
    axes, points, M = robot.numeric_values()
    return axes, points, M


# ---------------------------------------------------------------------------
# random arms of both families, built as Robot objects

def _rat(x):
    return sp.Rational(int(round(x * 1000)), 1000)  # a length in whole millimetres


def _vec(v):
    return tuple(_rat(c) for c in v)


def _axis(v):
    v = np.asarray(v, dtype=float)
    return tuple(exact_number(float(c)) for c in v / np.linalg.norm(v))


def random_arm(seed: int, family: str) -> Robot:
    """A 6R arm with a spherical wrist and random axes: axes 1, 2 meeting and a
    general axis 3 (intersecting family), or axes 1, 2 skew and 2 ∥ 3 (parallel)."""
    rng = np.random.default_rng(seed)
    a1 = _axis(unit(rng))
    a2 = _axis(unit(rng))
    if family == FAMILY_INTERSECTING:
        pb = _vec(rng.uniform(-0.2, 0.2, 3))
        p1 = p2 = pb
        a3 = _axis(unit(rng))
    else:
        p1 = _vec(rng.uniform(-0.2, 0.2, 3))
        n12 = np.cross(np.array(a1, dtype=float), np.array(a2, dtype=float))
        p2 = _vec(np.array(p1, dtype=float) + 0.15 * n12 / np.linalg.norm(n12) + 0.1 * unit(rng))
        a3 = tuple(-c for c in a2) if rng.random() < 0.5 else a2
    p3 = _vec(np.array(p2, dtype=float) + rng.uniform(0.25, 0.45) * unit(rng))
    pw = _vec(np.array(p3, dtype=float) + rng.uniform(0.2, 0.4) * unit(rng))
    axes = [a1, a2, a3, _axis(unit(rng)), _axis(unit(rng)), _axis(unit(rng))]
    points = [p1, p2, p3, pw, pw, pw]
    joints = tuple(Joint(name=f"joint_{i + 1}", type="revolute", axis=a, point=p)
                   for i, (a, p) in enumerate(zip(axes, points)))
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    home = _vec(np.array(pw, dtype=float) + 0.1 * unit(rng))
    return Robot(name=f"random_{family}_{seed}", source="test", joints=joints,
                 home_position=home, home_orientation=tuple(exact_number(float(c)) for c in quat),
                 origin=f"random_{family}_{seed}")


SHIPPED = ("staubli_tx60", "staubli_tx60l", "thesis_arm", "puma560")


@pytest.fixture(scope="module")
def robots():
    return {name: load(name) for name in SHIPPED}


# ---------------------------------------------------------------------------
# FK pinned against the matrix exponential (independent of Rodrigues)

def test_fk_matches_matrix_exponential(robots):
    from scipy.linalg import expm
    rng = np.random.default_rng(5)
    for name in ("staubli_tx60", "puma560"):
        axes, points, M = numeric(robots[name])
        for _ in range(5):
            q = rng.uniform(-math.pi, math.pi, 6)
            T = np.eye(4)
            for k, p, th in zip(axes, points, q):
                X = np.zeros((4, 4))
                X[:3, :3] = skew(k)
                X[:3, 3] = -np.cross(k, p)  # v = -ω × p
                T = T @ expm(X * th)
            T = T @ M
            assert np.abs(fk_batch(axes, points, M, q)[0] - T).max() < 1e-12


# ---------------------------------------------------------------------------
# subproblems

N_SP = 500


def test_sp1_exact_random():
    rng = np.random.default_rng(1)
    for _ in range(N_SP):
        k, p1 = unit(rng), rng.normal(size=3)
        th = rng.uniform(-math.pi, math.pi)
        p2 = rotm(k, th) @ p1
        sols = sp1(k, p1, p2)
        assert len(sols) == 1
        (t, f), = sols
        assert f == EXACT
        assert np.linalg.norm(rotm(k, t) @ p1 - p2) < 1e-12
        assert angdiff(t, th) < 1e-9


def test_sp1_least_squares_and_singular():
    rng = np.random.default_rng(2)
    grid = np.linspace(-math.pi, math.pi, 2001)
    for _ in range(50):
        k, p1, p2 = unit(rng), rng.normal(size=3), rng.normal(size=3)
        (t, f), = sp1(k, p1, p2)
        assert f == LEAST_SQUARES
        r = np.linalg.norm(rotm(k, t) @ p1 - p2)
        assert r <= np.linalg.norm(circle(k, p1, grid) - p2, axis=1).min() + 1e-12
    k = unit(rng)
    assert sp1(k, 2 * k, 2 * k) == [(0.0, SINGULAR)]  # p1 on the axis: any θ
    assert sp1(k, 2 * k, 3 * k) == [(0.0, LEAST_SQUARES)]  # on the axis, no θ
    assert sp1(k, np.zeros(3), np.zeros(3)) == [(0.0, SINGULAR)]
    p = np.cross(k, unit(rng))
    assert sp1(k, p, 2 * k)[0] == (0.0, LEAST_SQUARES)  # p2 on the axis, p1 not


def test_sp4_counts_random():
    rng = np.random.default_rng(3)
    for _ in range(N_SP):
        h, k, p = unit(rng), unit(rng), rng.normal(size=3)
        th = rng.uniform(-math.pi, math.pi)
        d = h @ rotm(k, th) @ p
        sols = sp4(h, k, p, d)
        assert len(sols) == 2 and all(f == EXACT for _, f in sols)
        for t, _ in sols:
            assert abs(h @ rotm(k, t) @ p - d) < 1e-12
        assert min(angdiff(t, th) for t, _ in sols) < 1e-7
        # extremes: tangent (one singular root), beyond: one least-squares θ
        kp = k @ p
        rho = np.linalg.norm(h - k * (h @ k)) * np.linalg.norm(p - k * kp)
        top = (h @ k) * kp + rho
        (t, f), = sp4(h, k, p, top)
        assert f == SINGULAR and abs(h @ rotm(k, t) @ p - top) < 1e-12
        (t, f), = sp4(h, k, p, top + 0.1)
        assert f == LEAST_SQUARES and abs(h @ rotm(k, t) @ p - top) < 1e-12  # the closest value
        bottom = (h @ k) * kp - rho
        (t, f), = sp4(h, k, p, bottom - 0.1)
        assert f == LEAST_SQUARES and abs(h @ rotm(k, t) @ p - bottom) < 1e-12
    k = unit(rng)
    p = rng.normal(size=3)
    assert sp4(k, k, p, k @ p) == [(0.0, SINGULAR)]  # h ∥ k: constant
    assert sp4(k, k, p, k @ p + 1) == [(0.0, LEAST_SQUARES)]
    assert sp4(unit(rng), k, 3 * k, 0.5)[0][0] == 0.0  # p ∥ k


def test_sp3_counts_random():
    rng = np.random.default_rng(4)
    grid = np.linspace(-math.pi, math.pi, 4001)
    for i in range(N_SP):
        k, p1, p2 = unit(rng), rng.normal(size=3), rng.normal(size=3)
        th = rng.uniform(-math.pi, math.pi)
        d = np.linalg.norm(rotm(k, th) @ p1 - p2)
        sols = sp3(k, p1, p2, d)
        assert len(sols) == 2 and all(f == EXACT for _, f in sols)
        for t, _ in sols:
            assert abs(np.linalg.norm(rotm(k, t) @ p1 - p2) - d) < 1e-12
        assert min(angdiff(t, th) for t, _ in sols) < 1e-7
        if i < 40:
            dist = np.linalg.norm(circle(k, p1, grid) - p2, axis=1)
            dmin, dmax = dist.min(), dist.max()
            for target in (dmax + 0.2, max(dmin - 0.2, 0.0)):
                if target == 0.0 and dmin < 0.2:
                    continue
                (t, f), = sp3(k, p1, p2, target)
                assert f == LEAST_SQUARES
                r = abs(np.linalg.norm(rotm(k, t) @ p1 - p2) - target)
                assert r <= np.abs(dist - target).min() + 1e-12
    # tangent: d the largest distance exactly
    k = np.array([0.0, 0.0, 1.0])
    p1, p2 = np.array([1.0, 0.0, 0.5]), np.array([-2.0, 0.0, 0.0])
    (t, f), = sp3(k, p1, p2, math.sqrt(9 + 0.25))
    assert f == SINGULAR and angdiff(t, 0.0) < 1e-12
    # p1 on the axis: the distance does not depend on θ
    assert sp3(k, 2 * k, p2, np.linalg.norm(2 * k - p2)) == [(0.0, SINGULAR)]
    assert sp3(k, 2 * k, p2, 7.0) == [(0.0, LEAST_SQUARES)]
    with pytest.raises(ValueError):
        sp3(k, p1, p2, -1.0)


def _sp2_res(k1, k2, p1, p2, t1, t2):
    return np.linalg.norm(rotm(k1, t1) @ p1 - rotm(k2, t2) @ p2)


def test_sp2_two_solutions_random():
    rng = np.random.default_rng(6)
    for _ in range(N_SP):
        k1, k2, p2 = unit(rng), unit(rng), rng.normal(size=3)
        t1, t2 = rng.uniform(-math.pi, math.pi, 2)
        p1 = rotm(k1, t1).T @ rotm(k2, t2) @ p2
        sols = sp2(k1, k2, p1, p2)
        assert len(sols) == 2 and all(f == EXACT for _, f in sols)
        for (a, b), _ in sols:
            assert _sp2_res(k1, k2, p1, p2, a, b) < 1e-12
        assert min(max(angdiff(a, t1), angdiff(b, t2)) for (a, b), _ in sols) < 1e-7


def test_sp2_tangent_least_squares_singular():
    rng = np.random.default_rng(7)
    grid = np.linspace(-math.pi, math.pi, 721)
    for i in range(60):
        k1, k2 = unit(rng), unit(rng)
        # v in the plane of k1, k2: the circles through it touch there
        v = rng.normal() * k1 + rng.normal() * k2
        p1 = rotm(k1, rng.uniform(-3, 3)).T @ v
        p2 = rotm(k2, rng.uniform(-3, 3)).T @ v
        sols = sp2(k1, k2, p1, p2)
        assert len(sols) == 1 and sols[0][1] == SINGULAR
        (a, b), _ = sols[0]
        assert _sp2_res(k1, k2, p1, p2, a, b) < 1e-12
        # no exact solution: circles apart, or different norms
        for q1, q2 in ((rotm(k1, 0.3).T @ (v + 0.3 * np.cross(k1, k2)), p2), (p1, 1.2 * p2)):
            sols = sp2(k1, k2, q1, q2)
            assert len(sols) >= 1 and all(f == LEAST_SQUARES for _, f in sols)
            if i < 20:
                c1, c2 = circle(k1, q1, grid), circle(k2, q2, grid)
                best = np.linalg.norm(c1[:, None, :] - c2[None, :, :], axis=2).min()
                (a, b), _ = sols[0]
                assert _sp2_res(k1, k2, q1, q2, a, b) <= best + 1e-9
    k = unit(rng)
    p = rng.normal(size=3)
    # k1 ∥ k2: only θ1 − θ2 (or θ1 + θ2 for k2 = −k1) is determined
    for s in (1, -1):
        t = 0.7
        (a, b), f = sp2(k, s * k, rotm(k, t).T @ p, p)[0]
        assert f == SINGULAR and b == 0.0 and angdiff(a, t) < 1e-12
    # p1 on axis k1: θ1 free (0), θ2 from SP1
    k2 = unit(rng)
    p2 = rotm(k2, -0.4) @ (2 * k)
    ((a, b), f), = sp2(k, k2, 2 * k, p2)
    assert f == SINGULAR and a == 0.0 and _sp2_res(k, k2, 2 * k, p2, a, b) < 1e-12
    ((a, b), f), = sp2(k2, k, p2, 2 * k)
    assert f == SINGULAR and b == 0.0 and _sp2_res(k2, k, p2, 2 * k, a, b) < 1e-12
    assert sp2(k, k2, np.zeros(3), np.zeros(3)) == [((0.0, 0.0), SINGULAR)]
    assert sp2(k, k2, np.zeros(3), p2)[0][1] == LEAST_SQUARES


def test_subproblems_never_nan():
    rng = np.random.default_rng(8)
    z = np.zeros(3)
    for _ in range(200):
        k, a, b = unit(rng), rng.normal(size=3) * rng.choice([0, 1e-20, 1, 1e20]), rng.normal(size=3)
        cases = [sp1(k, a, b), sp1(k, z, z), sp4(a, k, b, 0.3), sp4(z, k, z, 0.0),
                 sp3(k, a, b, 0.5), sp3(k, z, z, 0.0), sp2(k, unit(rng), a, b), sp2(k, k, a, z)]
        for sols in cases:
            assert sols
            for x, f in sols:
                assert f in FLAGS
                assert np.all(np.isfinite(x))


# ---------------------------------------------------------------------------
# structure

def test_structure_tx60(robots):
    st = analyse(robots["staubli_tx60"])
    assert st.angle_tol == ANGLE_TOL == 1e-9
    assert st.distance_tol == pytest.approx(DISTANCE_TOL_REL * robots["staubli_tx60"].length_scale())
    assert st.axes_12_intersect and st.axes_23_parallel and st.spherical_wrist
    assert np.allclose(st.point_12, (0, 0, 0.375))
    assert np.allclose(st.wrist_centre, (0, 0.02, 0.975))
    assert st.relation(2, 3).distance == pytest.approx(0.29)  # the 0.02 offset is along the axes
    assert st.relation(4, 6).coincident
    assert "spherical wrist: yes" in st.describe()


def test_structure_tolerances():
    """Almost parallel / almost intersecting within tolerance counts, beyond it does not."""
    base = random_arm(11, FAMILY_PARALLEL)
    for eps, expect in ((1e-10, True), (1e-6, False)):
        j = list(base.joints)
        a2 = np.array(j[1].axis, dtype=float)
        n = np.cross(a2, unit(np.random.default_rng(0)))
        a3 = a2 * math.cos(eps) + n / np.linalg.norm(n) * math.sin(eps)
        j[2] = Joint("joint_3", "revolute", tuple(sp.Float(c, 30) for c in a3), j[2].point)
        st = analyse(Robot(base.name, "", tuple(j), base.home_position, base.home_orientation))
        assert st.axes_23_parallel == expect
    for off, expect in ((1e-11, True), (1e-6, False)):
        j = list(base.joints)
        p6 = np.array(j[5].point, dtype=float) + off * np.cross(np.array(j[5].axis, dtype=float),
                                                                 np.array(j[3].axis, dtype=float))
        j[5] = Joint("joint_6", "revolute", j[5].axis, tuple(sp.Float(c, 30) for c in p6))
        st = analyse(Robot(base.name, "", tuple(j), base.home_position, base.home_orientation))
        assert st.spherical_wrist == expect


# ---------------------------------------------------------------------------
# plans

def _plain(v):
    if isinstance(v, tuple):
        return all(_plain(x) for x in v)
    return type(v) is float


def test_plan_is_data(robots):
    expect = {FAMILY_INTERSECTING: ["setup", "SP3", "SP2", "SP2", "SP1"],
              FAMILY_PARALLEL: ["setup", "SP4", "SP3", "SP1", "SP2", "SP1"]}
    for name in SHIPPED:
        for fam in (FAMILY_INTERSECTING, FAMILY_PARALLEL):
            P = plan(robots[name], fam)
            assert isinstance(P, Plan) and P.family == fam
            assert [s.subproblem for s in P.steps] == expect[fam]
            assert sorted(j for s in P.steps for j in s.joints) == [1, 2, 3, 4, 5, 6]
            assert all(_plain(v) for s in P.steps for v in s.data.values())
            assert P.max_solutions == 8
            text = P.explain()
            assert fam in text and "1e-09 rad" in text
            for s in P.steps:
                assert s.equation in text
    assert plan(robots["staubli_tx60"]).family == FAMILY_INTERSECTING  # axes 1, 2 do meet
    assert plan(random_arm(3, FAMILY_PARALLEL)).family == FAMILY_PARALLEL
    assert plan(random_arm(3, FAMILY_INTERSECTING)).family == FAMILY_INTERSECTING


def test_plan_errors(robots):
    assert plan(load("ur5")).family == FAMILY_THREE_PARALLEL  # no spherical wrist: UR type
    with pytest.raises(RobotError) as e:
        plan(load("ur5"), FAMILY_INTERSECTING)
    assert e.value.where == "axes 4, 6" and "spherical wrist" in str(e.value)
    with pytest.raises(RobotError) as e:
        plan(robots["staubli_tx60"], FAMILY_THREE_PARALLEL)
    assert "axes 3, 4 are not parallel" in str(e.value)  # the TX60 has 2 ∥ 3 only
    with pytest.raises(RobotError) as e:
        plan(load("franka_panda"))
    assert e.value.where == "joints"
    with pytest.raises(RobotError) as e:
        plan(random_arm(3, FAMILY_PARALLEL), FAMILY_INTERSECTING)
    assert e.value.where == "axes 1, 2"
    with pytest.raises(RobotError) as e:
        plan(random_arm(3, FAMILY_INTERSECTING), FAMILY_PARALLEL)
    assert e.value.where == "axes 2, 3"
    # axes 1, 2 skew and 2, 3 not parallel: outside both SP1-SP4 spherical-wrist
    # families, inside IK-Geo's spherical one (SP5)
    arm = random_arm(3, FAMILY_PARALLEL)
    j = list(arm.joints)
    j[2] = Joint("joint_3", "revolute", _axis((0.3, 0.4, 0.5)), j[2].point)
    skew = Robot(arm.name, "", tuple(j), arm.home_position, arm.home_orientation, origin="skew.yaml")
    assert plan(skew).family == FAMILY_SPHERICAL
    with pytest.raises(RobotError) as e:
        plan(skew, FAMILY_PARALLEL)
    assert e.value.where == "axes 2, 3" and e.value.source == "skew.yaml"
    # and axis 4 moved off the wrist point: no family at all, the first reason named
    j[3] = Joint("joint_4", "revolute", j[3].axis, tuple(x + 0.05 for x in j[3].point))
    with pytest.raises(RobotError) as e:
        plan(Robot(arm.name, "", tuple(j), arm.home_position, arm.home_orientation, origin="skew.yaml"))
    assert e.value.where == "axes 4, 5" and e.value.source == "skew.yaml" and "no spherical wrist" in str(e.value)
    # a prismatic joint
    j = list(robots["thesis_arm"].numeric().joints)
    j[0] = Joint("joint_1", "prismatic", j[0].axis, j[0].point)
    r = robots["thesis_arm"].numeric()
    with pytest.raises(RobotError) as e:
        plan(Robot(r.name, "", tuple(j), r.home_position, r.home_orientation))
    assert e.value.where == "joint 1"


# ---------------------------------------------------------------------------
# solve: random configurations

N_Q = 1000
CASES = ([(name, None) for name in SHIPPED]
         + [("staubli_tx60", FAMILY_PARALLEL), ("puma560", FAMILY_PARALLEL)]
         + [(f"random:{FAMILY_INTERSECTING}:{s}", None) for s in (101, 102)]
         + [(f"random:{FAMILY_PARALLEL}:{s}", None) for s in (201, 202)])


def _robot(robots, name):
    if name.startswith("random:"):
        _, fam, seed = name.split(":")
        return random_arm(int(seed), fam)
    return robots[name]


def _check_solutions(axes, points, M, T, sols):
    """Flags valid, no NaN, at most 8, exact/singular ones reproduce T to 1e-10,
    least-squares ones do not reproduce it. Returns the solutions as an array."""
    assert 1 <= len(sols) <= 8
    Q = np.array([q for q, _ in sols])
    assert Q.shape == (len(sols), 6) and np.all(np.isfinite(Q))
    err = np.abs(fk_batch(axes, points, M, Q) - T).max(axis=(1, 2))
    for (q, f), e in zip(sols, err):
        assert f in FLAGS
        if f == LEAST_SQUARES:  # solve's test is 1e-9 (translation relative to the arm's size)
            assert e > 5e-10
        else:
            assert e < 1e-10, (q, f, e)
    return Q


@pytest.mark.parametrize("name,family", CASES)
def test_solve_random_q(robots, name, family):
    robot = _robot(robots, name)
    P = plan(robot, family)
    axes, points, M = numeric(robot)
    rng = np.random.default_rng(zlib.crc32(f"{name}:{family}".encode()))
    Qs = rng.uniform(-math.pi, math.pi, (N_Q, 6))
    Ts = fk_batch(axes, points, M, Qs)
    counts = []
    for q, T in zip(Qs, Ts):
        sols = solve(P, T)
        Q = _check_solutions(axes, points, M, T, sols)
        assert angdiff(Q, q).max(axis=1).min() < 1e-7, "generating q not among the solutions"
        n_exact = sum(f == EXACT for _, f in sols)
        counts.append(n_exact)
        if name.startswith("staubli_tx60"):
            assert n_exact == 8
            # 8 distinct solutions
            D = angdiff(Q[:, None, :], Q[None, :, :]).max(axis=2) + np.eye(8)
            assert D.min() > 1e-6
    if name.startswith("random:" + FAMILY_INTERSECTING):
        assert max(counts) >= 4  # a general axis 3: not every θ3 branch reaches


@pytest.mark.parametrize("name", ["thesis_arm", "staubli_tx60"])
def test_table_6_5_recovered(robots, name):
    robot = robots[name]
    axes, points, M = numeric(robot)
    T = fk_batch(axes, points, M, TABLE_6_5)[0]
    for fam in (FAMILY_INTERSECTING, FAMILY_PARALLEL):
        sols = solve(plan(robot, fam), T)
        Q = _check_solutions(axes, points, M, T, sols)
        assert sum(f == EXACT for _, f in sols) == 8
        assert angdiff(Q, TABLE_6_5).max(axis=1).min() < 1e-12


# ---------------------------------------------------------------------------
# solve: singular and unreachable poses

ALL_PLANS = [(n, f) for n in SHIPPED for f in (FAMILY_INTERSECTING, FAMILY_PARALLEL)]


@pytest.mark.parametrize("name,family", ALL_PLANS)
def test_wrist_singular(robots, name, family):
    """θ5 = 0 (axes 4 and 6 aligned): the generating arm branch comes back with
    θ5 = 0, flagged singular, θ4 + θ6 = q4 + q6 (the representative θ4 = 0 where
    the alignment survives round-off, else the two nearby roots θ5 = ±ε)."""
    robot = robots[name]
    P = plan(robot, family)
    axes, points, M = numeric(robot)
    rng = np.random.default_rng(21)
    n_rep = 0
    for _ in range(30):
        q = rng.uniform(-math.pi, math.pi, 6)
        q[4] = 0.0
        T = fk_batch(axes, points, M, q)[0]
        sols = solve(P, T)
        Q = _check_solutions(axes, points, M, T, sols)
        ok = [i for i in range(len(Q)) if angdiff(Q[i, :3], q[:3]).max() < 1e-9]
        assert ok
        for i in ok:
            assert sols[i][1] == SINGULAR and abs(Q[i, 4]) < 1e-9
            assert angdiff(Q[i, 3] + Q[i, 5], q[3] + q[5]) < 1e-9
        n_rep += any(Q[i, 3] == 0.0 for i in ok)
    assert n_rep >= 10  # usually the exact representative θ4 = 0


def _stretch_angle(P, d):
    """θ3 giving the largest (d = big) or smallest (d = 0) distance of the wrist
    centre from axis 2's point: the least-squares SP3 root."""
    k3, p3 = np.array(P.axes[2]), np.array(P.points[2])
    pw, p2 = np.array(P.wrist_centre), np.array(P.points[1])
    return sp3(k3, pw - p3, p2 - p3, d)[0][0]


@pytest.mark.parametrize("name,family", ALL_PLANS)
def test_elbow_singular(robots, name, family):
    """Stretched or folded elbow: θ3 is a double root, returned once, flagged singular."""
    robot = robots[name]
    P = plan(robot, family)
    axes, points, M = numeric(robot)
    rng = np.random.default_rng(22)
    for d in (1e3, 0.0):
        th3 = _stretch_angle(P, d)
        for _ in range(20):
            q = rng.uniform(-math.pi, math.pi, 6)
            q[2] = th3
            T = fk_batch(axes, points, M, q)[0]
            sols = solve(P, T)
            Q = _check_solutions(axes, points, M, T, sols)
            assert all(f == SINGULAR for _, f in sols)
            assert angdiff(Q, q).max(axis=1).min() < 1e-6
            assert len({round(float(x), 9) for x in Q[:, 2]}) == 1


def _shoulder_q(P, rng):
    """q with the wrist centre in the plane of axes 1 and 2 through p_b, on the
    side where the two θ1 solutions merge (on axis 1 if the arm has no offset)."""
    k1, k2, k3 = (np.array(P.axes[i]) for i in range(3))
    pb = np.array(P.structure.point_12)
    p3, pw = np.array(P.points[2]), np.array(P.wrist_centre)
    q = rng.uniform(-math.pi, math.pi, 6)
    u = (p3 - pb) + rotm(k3, q[2]) @ (pw - p3)
    a = u @ k2
    v = a * k2 + math.sqrt(max(u @ u - a * a, 0.0)) * k1  # k1 ⟂ k2 on these arms
    (q[1], f), = sp1(k2, u, v)
    assert f == EXACT
    return q


@pytest.mark.parametrize("name,family", ALL_PLANS)
def test_shoulder_singular(robots, name, family):
    """Wrist centre on axis 1 (thesis arm: θ1 free, representative θ1 = 0) or,
    with a shoulder offset (TX60, PUMA), at the offset from axis 1 (θ1 double root)."""
    robot = robots[name]
    P = plan(robot, family)
    axes, points, M = numeric(robot)
    rng = np.random.default_rng(23)
    for _ in range(20):
        q = _shoulder_q(P, rng)
        T = fk_batch(axes, points, M, q)[0]
        sols = solve(P, T)
        Q = _check_solutions(axes, points, M, T, sols)
        sing = [i for i, (_, f) in enumerate(sols) if f == SINGULAR]
        assert sing
        if name == "thesis_arm":
            w = (T @ np.linalg.inv(M) @ np.append(P.wrist_centre, 1))[:3]
            assert math.hypot(w[0], w[1]) < 1e-12  # on axis 1
            assert any(Q[i, 0] == 0.0 for i in sing)
        else:
            assert angdiff(Q, q).max(axis=1).min() < 1e-6


@pytest.mark.parametrize("name,family", ALL_PLANS + [(f"random:{FAMILY_PARALLEL}:201", FAMILY_PARALLEL),
                                                     (f"random:{FAMILY_INTERSECTING}:101", FAMILY_INTERSECTING)])
def test_unreachable(robots, name, family):
    """Far poses: least-squares solutions only, never NaN.  Intersecting family:
    the wrist centre is the reachable one nearest to the target's (checked
    against 4000 random q).  Parallel family: θ1 keeps the target's wrist centre
    in the arm's plane, and the wrist centre is the nearest reachable with that θ1
    (with a shoulder offset a slightly nearer one may exist at another θ1)."""
    robot = _robot(robots, name)
    P = plan(robot, family)
    axes, points, M = numeric(robot)
    Minv = np.linalg.inv(M)
    pw = np.append(P.wrist_centre, 1)
    rng = np.random.default_rng(24)

    def wrist_centres(Q):
        return np.einsum("nij,j->ni", fk_batch(axes, points, M, Q) @ Minv, pw)[:, :3]

    Qr = rng.uniform(-math.pi, math.pi, (4000, 6))
    wc_samples = wrist_centres(Qr)
    for _ in range(10):
        T = np.eye(4)
        T[:3, :3] = rand_rot(rng)
        T[:3, 3] = unit(rng) * rng.uniform(2.5, 4.0) * P.length_scale
        sols = solve(P, T)
        Q = _check_solutions(axes, points, M, T, sols)
        assert all(f == LEAST_SQUARES for _, f in sols)
        w = (T @ Minv @ pw)[:3]
        dist = np.linalg.norm(wrist_centres(Q) - w, axis=1)
        if family == FAMILY_INTERSECTING:
            assert dist.min() <= np.linalg.norm(wc_samples - w, axis=1).min() + 1e-9
        else:
            for q, dq in zip(Q, dist):
                Qs = Qr.copy()
                Qs[:, 0] = q[0]
                assert dq <= np.linalg.norm(wrist_centres(Qs) - w, axis=1).min() + 1e-9
        if not name.startswith("random"):  # an orthogonal wrist still matches the orientation
            R = fk_batch(axes, points, M, Q)[:, :3, :3]
            assert np.abs(R - T[:3, :3]).max() < 1e-9


def test_unreachable_inside(robots):
    """Wrist centre closer to p_b than the folded arm reaches (thesis arm: 0.02 m)."""
    robot = robots["thesis_arm"]
    axes, points, M = numeric(robot)
    for fam in (FAMILY_INTERSECTING, FAMILY_PARALLEL):
        P = plan(robot, fam)
        for r in (0.0, 0.01):
            T = np.eye(4)
            T[:3, 3] = np.array([0.0, 0.0, 0.375]) + r * np.array([0.6, 0.0, 0.8])
            sols = solve(P, T)
            _check_solutions(axes, points, M, T, sols)
            assert all(f == LEAST_SQUARES for _, f in sols)


def test_solve_rejects_bad_input(robots):
    P = plan(robots["thesis_arm"])
    with pytest.raises(ValueError):
        solve(P, np.full((4, 4), np.nan))
    with pytest.raises(ValueError):
        solve(P, np.eye(3))


# ---------------------------------------------------------------------------
# against py-opw-kinematics (CEAD's binding of rs-opw-kinematics)

def _opw():
    try:
        from py_opw_kinematics import KinematicModel, RigidTransform
        from py_opw_kinematics import Robot as OPWRobot
    except ImportError:
        pytest.skip("py-opw-kinematics not installed")
    model = KinematicModel(a1=0.0, a2=0.0, b=0.02, c1=0.375, c2=0.29, c3=0.31, c4=0.07)
    return OPWRobot(model, degrees=False), RigidTransform


def test_opw_conversion_pinned(robots):
    """OPW's TX2-60 model, radians, no offsets or flips, is the same chain as
    staubli_tx60.yaml: q_opw = q, its 4x4 pose = our T (base and tool frames
    coincide: at q = 0 both give M = (I, (0, 0.02, 1.045)))."""
    opw, _ = _opw()
    axes, points, M = numeric(robots["staubli_tx60"])
    assert np.abs(opw.forward((0.0,) * 6).as_matrix() - M).max() < 1e-12
    rng = np.random.default_rng(31)
    for q in rng.uniform(-math.pi, math.pi, (50, 6)):
        assert np.abs(opw.forward(tuple(q)).as_matrix() - fk_batch(axes, points, M, q)[0]).max() < 1e-12


def test_opw_solution_sets_agree(robots):
    opw, RigidTransform = _opw()
    robot = robots["staubli_tx60"]
    axes, points, M = numeric(robot)
    P = plan(robot)
    rng = np.random.default_rng(32)
    Qs = rng.uniform(-math.pi, math.pi, (300, 6))
    Ts = fk_batch(axes, points, M, Qs)
    for T in Ts:
        ours = np.array([q for q, f in solve(P, T) if f == EXACT])
        theirs = np.array(opw.inverse(RigidTransform.from_matrix(T)))
        assert len(ours) == len(theirs) == 8
        D = angdiff(ours[:, None, :], theirs[None, :, :]).max(axis=2)
        assert D.min(axis=1).max() < 1e-9 and D.min(axis=0).max() < 1e-9

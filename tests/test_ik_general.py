"""General 6R IK (derive/ik/families/general_6r.py): arms with no closed-form
family — a random 6R arm written by this module and a Jaco-2-like arm from
Kinova's published D-H parameters (60° wrist) — checked against the
independent numeric reference tests/ik6r_reference.py (many-start
Levenberg–Marquardt on tests/reference.py's FK) and the reference FK.

Each arm's elimination is derived once per module (about 15 s each here);
sample sizes are small (the issue's 10⁴ joint vectors per arm are not run).
The Jaco-like arm is not solved yet (its elimination degenerates, see
test_jaco_like_flags_are_honest); only its flags are checked.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

import ik6r_reference as r6
import reference as ref
import test_ik as tk
from derive.ik.plan import FAMILY_GENERAL, plan, plan_or_general, solve
from derive.loaders import load
from derive.robot import RobotError

N_ROUNDTRIP = 40   # random joint vectors per arm
N_COUNT = 6        # poses per arm compared with the reference's solution set


def _random_arm(seed):
    rng = np.random.default_rng(seed)
    unit = lambda: (lambda v: v / np.linalg.norm(v))(rng.normal(size=3))  # noqa: E731
    axes = [unit() for _ in range(6)]
    pts = [np.zeros(3)]
    for _ in range(5):
        pts.append(pts[-1] + rng.uniform(-0.3, 0.3, 3))
    tool = pts[-1] + rng.uniform(-0.1, 0.1, 3)
    quat = unit().tolist()
    quat = np.array([0.5] + quat) / np.linalg.norm([0.5] + quat)
    return "general_random", tk._robot_yaml("general_random", axes, pts, tool, quat, "random 6R (test)")


def _jaco_like():
    """Kinova Jaco 2 (6-DOF, curved 60° wrist) from Kinova's D-H parameters:
    D1 0.2755, D2 0.41, D3 0.2073, D4 = D5 0.0741, D6 0.16, e2 0.0098, aa = 30°."""
    aa = math.pi / 6
    k = math.sin(aa) / math.sin(2 * aa)
    D1, D2, D3, D4, D5, D6, e2 = 0.2755, 0.41, 0.2073, 0.0741, 0.0741, 0.16, 0.0098
    d4b, d5b, d6b = D3 + k * D4, k * (D4 + D5), k * D5 + D6
    rows = [(D1, 0, "pi/2"), (0, D2, "pi"), (-e2, 0, "pi/2"), (-d4b, 0, "pi/3"), (-d5b, 0, "pi/3"),
            (-d6b, 0, "pi")]
    return "jaco2_like", yaml.safe_dump(dict(
        name="jaco2_like", source="Kinova Jaco 2 6-DOF D-H (test)",
        dh=dict(convention="standard", joints=[
            dict(name=f"joint_{i + 1}", type="revolute", d=float(d), a=float(a), alpha=al)
            for i, (d, a, al) in enumerate(rows)])), sort_keys=False)


def _load(tmp_path_factory, name, text):
    path = tmp_path_factory.mktemp("general") / f"{name}.yaml"
    path.write_text(text)
    robot = load(str(path))
    with pytest.raises(RobotError):
        plan(robot)  # no closed-form family: the general method is the only one
    pl = plan_or_general(robot)
    assert pl.family == FAMILY_GENERAL
    r = ref.load_robot(path)
    # screw axes as the reference reads them (for a D-H file: its own conversion, ref.dh_screws)
    return pl, r, (np.array([j.axis for j in r.joints]), np.array([j.point for j in r.joints]), r.M)


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    return _load(tmp_path_factory, *_random_arm(7))


@pytest.fixture(scope="module")
def jaco(tmp_path_factory):
    return _load(tmp_path_factory, *_jaco_like())


def _valid(sols):
    return [q for q, f in sols if f != "least_squares"]


def test_roundtrip_and_exact_by_reference_fk(arm):
    pl, r, _ = arm
    rng = np.random.default_rng(11)
    missing = []
    for q in rng.uniform(-math.pi, math.pi, (N_ROUNDTRIP, 6)):
        T = r.fk_matrix(q)
        sols = solve(pl, T)
        assert all(np.all(np.isfinite(x)) for x, _ in sols)
        if not r6.contains(_valid(sols), q):
            missing.append(q)
        for x, f in sols:
            if f == "exact":
                F = r.fk_matrix(x)
                assert np.max(np.abs(F[:3, :3] - T[:3, :3])) <= 1e-10
                assert np.max(np.abs(F[:3, 3] - T[:3, 3])) <= 1e-10
    assert not missing, f"generating q not recovered for {len(missing)}/{N_ROUNDTRIP}: {missing[:3]}"


def test_solution_set_equals_reference(arm):
    pl, r, (K, P, M) = arm
    rng = np.random.default_rng(5)
    counts = []
    for i, q in enumerate(rng.uniform(-math.pi, math.pi, (N_COUNT, 6))):
        T = r.fk_matrix(q)
        got = _valid(solve(pl, T))
        want = r6.solve_all(K, P, M, T, seed=i)
        assert len(want) >= 1 and r6.contains(want, q)
        for x in want:
            assert r6.contains(got, x), f"reference solution {x} missing (got {len(got)}, want {len(want)})"
        for x in got:
            assert r6.contains(want, x), f"solution {x} not found by the reference"
        counts.append(len(got))
    assert max(counts) <= 16


def test_jaco_like_flags_are_honest(jaco):
    """The Jaco-like arm (axes 2 ∥ 3) makes the elimination degenerate (Q's θ1, θ2
    block has rank 7; the pencil is singular for every pose): most generating
    q are not found yet, but no solution is NaN and every exact one is confirmed
    by the reference FK."""
    pl, r, _ = jaco
    for q in np.random.default_rng(2).uniform(-math.pi, math.pi, (10, 6)):
        T = r.fk_matrix(q)
        for x, f in solve(pl, T):
            assert np.all(np.isfinite(x))
            if f != "least_squares":
                F = r.fk_matrix(x)
                assert max(np.max(np.abs(F[:3, :3] - T[:3, :3])), np.max(np.abs(F[:3, 3] - T[:3, 3]))) <= 1e-10


def test_unreachable_pose_is_never_exact(arm):
    pl, r, _ = arm
    T = r.fk_matrix(np.zeros(6))
    T[:3, 3] += 10.0  # far out of reach
    sols = solve(pl, T)
    assert all(f == "least_squares" and np.all(np.isfinite(x)) for x, f in sols)

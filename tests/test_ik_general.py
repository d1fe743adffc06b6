"""General 6R IK (derive/ik/families/general_6r.py): arms with no closed-form
family — a random 6R arm written by this module and a Jaco-2-like arm from
Kinova's published D-H parameters (60° wrist) — checked against the
independent numeric reference tests/ik6r_reference.py (many-start
Levenberg–Marquardt on tests/reference.py's FK) and the reference FK.

Each arm's elimination is derived once per module (about 1–15 s each here);
sample sizes are small (the issue's 10⁴ joint vectors per arm are not run).
The Jaco-like arm's 12 × 12 lift is singular for every variable; it is solved
by the projected Macaulay lift (families/general_6r.py, LIFTS).  UR5 with the
general method forced is compared with its closed form.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

import ik6r_reference as r6
import reference as ref
import test_ik as tk
from derive.ik.plan import FAMILY_GENERAL, forward, plan, plan_exact, plan_or_general, solve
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


def _check_roundtrip(pl, r, n, seed):
    """Generating q recovered on n random poses; no NaN; every exact solution confirmed by the reference FK."""
    missing = []
    for q in np.random.default_rng(seed).uniform(-math.pi, math.pi, (n, 6)):
        T = r.fk_matrix(q)
        sols = solve(pl, T)
        assert all(np.all(np.isfinite(x)) for x, _ in sols)
        if not r6.contains(_valid(sols), q):
            missing.append(q)
        for x, f in sols:
            if f == "exact":
                F = r.fk_matrix(x)
                assert max(np.max(np.abs(F[:3, :3] - T[:3, :3])), np.max(np.abs(F[:3, 3] - T[:3, 3]))) <= 1e-10
    assert not missing, f"generating q not recovered for {len(missing)}/{n}: {missing[:3]}"


def _check_sets(pl, r, K, P, M, n, seed):
    """The valid solutions equal the reference's on n random poses (each reference set holds the generating q)."""
    counts = []
    for i, q in enumerate(np.random.default_rng(seed).uniform(-math.pi, math.pi, (n, 6))):
        T = r.fk_matrix(q)
        got = _valid(solve(pl, T))
        want = r6.solve_all(K, P, M, T, seed=i)
        assert len(want) >= 1 and r6.contains(want, q)
        for x in want:
            assert r6.contains(got, x), f"reference solution {x} missing (got {len(got)}, want {len(want)})"
        for x in got:
            assert r6.contains(want, x), f"solution {x} not found by the reference"
        counts.append(len(got))
    return counts


def test_roundtrip_and_exact_by_reference_fk(arm):
    pl, r, _ = arm
    assert pl.general.lift == "x"  # a random arm: the 12 × 12 lift is regular
    _check_roundtrip(pl, r, N_ROUNDTRIP, 11)


def test_solution_set_equals_reference(arm):
    pl, r, (K, P, M) = arm
    assert max(_check_sets(pl, r, K, P, M, N_COUNT, 5)) <= 16


def test_jaco_like_uses_the_macaulay_lift(jaco):
    """Axes 2 ∥ 3 and a = 0 on joints 1, 3, 4, 5, 6: the 12 × 12 lift is singular for every
    variable (normal rank 10), so the generation-time choice is the projected 24 × 16 lift."""
    el = jaco[0].general
    assert el.lift == "macaulay" and min(el.deficits) > 0


def test_jaco_like_roundtrip(jaco):
    pl, r, _ = jaco
    _check_roundtrip(pl, r, N_ROUNDTRIP, 2)


def test_jaco_like_solution_set_equals_reference(jaco):
    pl, r, (K, P, M) = jaco
    assert max(_check_sets(pl, r, K, P, M, N_COUNT, 9)) <= 16


def test_jaco_like_special_poses(jaco):
    """Joints at 0 or π (the home pose is within 1.4e-8 |det J| / L³ of a singularity, where two
    eigenvalues polish to nearly one point): the generating q recovered, no NaN, every exact
    solution confirmed by the reference FK; at home the set equals the reference's."""
    pl, r, (K, P, M) = jaco
    rng = np.random.default_rng(13)
    for j, v in ((1, 0.0), (2, 0.0), (2, math.pi), (3, 0.0), (4, 0.0), (4, math.pi), (5, 0.0)):
        for q in rng.uniform(-math.pi, math.pi, (2, 6)):
            q[j] = v
            T = r.fk_matrix(q)
            sols = solve(pl, T)
            assert r6.contains(_valid(sols), q)
            for x, f in sols:
                assert np.all(np.isfinite(x))
                if f == "exact":
                    F = r.fk_matrix(x)
                    assert max(np.max(np.abs(F[:3, :3] - T[:3, :3])), np.max(np.abs(F[:3, 3] - T[:3, 3]))) <= 1e-10
    T = r.fk_matrix(np.zeros(6))
    got, want = _valid(solve(pl, T)), r6.solve_all(K, P, M, T)
    assert len(got) == len(want) and all(r6.contains(got, x) for x in want)


def test_unreachable_pose_is_never_exact(arm):
    pl, r, _ = arm
    T = r.fk_matrix(np.zeros(6))
    T[:3, 3] += 10.0  # far out of reach
    sols = solve(pl, T)
    assert all(f == "least_squares" and np.all(np.isfinite(x)) for x, f in sols)


@pytest.fixture(scope="module", params=["ur5", "staubli_tx60"])
def closed_and_general(request):
    robot = load(request.param)
    return plan(robot), plan_exact(robot, family=FAMILY_GENERAL)


def test_forced_general_equals_closed_form(closed_and_general):
    """--method general on a closed-form arm: the same valid solution sets as the closed form."""
    closed, general = closed_and_general
    assert general.family == FAMILY_GENERAL
    for q in np.random.default_rng(4).uniform(-math.pi, math.pi, (N_COUNT, 6)):
        T = forward(closed, q)
        want, got = _valid(solve(closed, T)), _valid(solve(general, T))
        assert r6.contains(want, q) and r6.contains(got, q)
        assert len(got) == len(want)
        assert all(r6.contains(got, x) for x in want)


@pytest.fixture(scope="module")
def jaco_generated(tmp_path_factory, jaco):
    """derive.generate on the Jaco-like arm (FK poe only): the NumPy general IK module, imported."""
    import importlib.util

    import derive
    name, text = _jaco_like()
    path = tmp_path_factory.mktemp("jaco_src") / f"{name}.yaml"
    path.write_text(text)
    files = derive.generate(str(path), tmp_path_factory.mktemp("jaco_out"), forms=["poe"])
    mods = {}
    for p in files:
        if p.suffix == ".py":
            spec = importlib.util.spec_from_file_location(p.stem, p)
            mods[p.stem] = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mods[p.stem])
    return files, mods[name], mods[f"{name}_ik_general"]


def test_generated_general_ik_matches_plan_and_reference_fk(jaco, jaco_generated):
    """The generated module's ik(): the generating q among its valid solutions, the same set as
    plan.solve, every exact solution confirmed by the reference FK; its fill program op-counted."""
    pl, r, _ = jaco
    files, fkmod, ikmod = jaco_generated
    assert files.counts["ik_general_fill"].mul > 0 and files.counts["ik_general_fill"].trig == 0
    assert "C jaco2_like_ik_general.c" in files.ik_note
    qs = np.random.default_rng(21).uniform(-math.pi, math.pi, (N_ROUNDTRIP, 6))
    res = ikmod.ik(fkmod.fk(qs, "poe"))
    assert res.q.shape == (N_ROUNDTRIP, ikmod.MAX_SOLUTIONS, 6) and not res.rejected.any()
    for i, q in enumerate(qs):
        T = r.fk_matrix(q)
        got = res.q[i][res.valid[i] & ~res.least_squares[i]]
        assert np.all(np.isfinite(got)) and r6.contains(got, q)
        want = _valid(solve(pl, T))
        assert len(got) == len(want) and all(r6.contains(got, x) for x in want)
        for x in res.q[i][res.exact[i]]:
            F = r.fk_matrix(x)
            assert max(np.max(np.abs(F[:3, :3] - T[:3, :3])), np.max(np.abs(F[:3, 3] - T[:3, 3]))) <= 1e-10


def test_generated_general_ik_rejects_bad_poses(jaco_generated):
    _, _, ikmod = jaco_generated
    bad = np.array([[np.nan, 0, 0, 1, 0, 0, 0], [0.1, 0, 0.3, 2.0, 0, 0, 0], [1e9, 0, 0, 1, 0, 0, 0]])
    res = ikmod.ik(bad)
    assert res.rejected.all() and not res.valid.any()


def test_method_general_explain(capsys):
    """--method general --explain: the general plan on a 6R arm (forced), a reason on a 7-joint arm."""
    from derive.commands.cli import main
    assert main(["ur5", "--method", "general", "--explain", "-q"]) == 0
    out = capsys.readouterr().out
    assert "family: general_6r" in out and "forced by --method general" in out and "C ur5_ik_general.c and .h" in out
    assert main(["franka_panda", "--method", "general", "--explain", "-q"]) == 0
    assert "no IK plan: the general method does not apply: 7 joints" in capsys.readouterr().out

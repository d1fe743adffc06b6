"""General 6R IK (derive/ik/families/general_6r.py): arms with no closed-form
family — a random 6R arm written by this module and a Jaco-2-like arm from
Kinova's published D-H parameters (60° wrist) — checked against the
independent numeric reference tests/ik6r_reference.py (many-start
Levenberg–Marquardt on tests/reference.py's FK) and the reference FK.

Each arm's elimination is derived once per module (about 1–15 s each here);
round-trip samples are small (the issue's 10⁴ joint vectors per arm are not run:
benchmarks/family_roundtrip.py); the solution sets are compared with the
reference on N_SETS = 100 poses per arm (the reference solves all of them in one
batch), and the reference itself on TX60 and UR5 with their closed forms.
The Jaco-like arm's 12 × 12 lift is singular for every variable; it is solved
by the projected Macaulay lift (families/general_6r.py, LIFTS).  UR5 with the
general method forced is compared with its closed form.

The generated Jaco-like arm (with joint limits) has its IK in its one NumPy
module <name>.py: the same solution sets as plan.solve, and the interface
checks the closed-form modules pass (tests/test_numpy_contract.py,
tests/test_ik_limits.py, run here on fewer poses, with the C <name>_ik_nearest
of its <name>.c); derive.load builds its C FK and IK (tests/test_ik_general_c.py
checks the C IK itself).
"""
from __future__ import annotations

import inspect
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import ik6r_reference as r6
import reference as ref
import shipped
import test_ik as tk
from derive.ik.plan import FAMILY_GENERAL, forward, plan, plan_exact, plan_or_general, solve
from derive.loaders import load
from derive.robot import RobotError

N_ROUNDTRIP = 40   # random joint vectors per arm
N_COUNT = 6        # poses per arm compared between --method general and the closed form
N_SETS = 100       # poses per general arm compared with the reference's solution set
N_DENSITY = 25     # poses per closed-form arm on which the reference finds the closed form's set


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


def _jaco_like(limits=None):
    """Kinova Jaco 2 (6-DOF, curved 60° wrist) from Kinova's D-H parameters:
    D1 0.2755, D2 0.41, D3 0.2073, D4 = D5 0.0741, D6 0.16, e2 0.0098, aa = 30°;
    ``limits``: (lower, upper) or None per joint (default: none)."""
    aa = math.pi / 6
    k = math.sin(aa) / math.sin(2 * aa)
    D1, D2, D3, D4, D5, D6, e2 = 0.2755, 0.41, 0.2073, 0.0741, 0.0741, 0.16, 0.0098
    d4b, d5b, d6b = D3 + k * D4, k * (D4 + D5), k * D5 + D6
    rows = [(D1, 0, "pi/2"), (0, D2, "pi"), (-e2, 0, "pi/2"), (-d4b, 0, "pi/3"), (-d5b, 0, "pi/3"),
            (-d6b, 0, "pi")]
    return "jaco2_like", yaml.safe_dump(dict(
        name="jaco2_like", source="Kinova Jaco 2 6-DOF D-H (test)",
        dh=dict(convention="standard", joints=[
            dict(name=f"joint_{i + 1}", type="revolute", d=float(d), a=float(a), alpha=al,
                 **({"limits": list(lim)} if lim else {}))
            for i, ((d, a, al), lim) in enumerate(zip(rows, limits or [None] * 6))])), sort_keys=False)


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


def _same_set(got, want) -> bool:
    return all(r6.contains(got, x) for x in want) and all(r6.contains(want, x) for x in got)


def _check_sets(pl, r, K, P, M, n, seed):
    """The valid solutions equal the reference's on n random poses (each reference set holds
    the generating q); the reference solves the n poses in one batch."""
    Q = np.random.default_rng(seed).uniform(-math.pi, math.pi, (n, 6))
    T = r.fk_matrix(Q)
    wants = r6.solve_many(K, P, M, T, seed=seed)
    counts, bad = [], []
    for i, (q, want) in enumerate(zip(Q, wants)):
        got = _valid(solve(pl, T[i]))
        assert len(want) >= 1 and r6.contains(want, q)
        if not _same_set(got, want):
            bad.append((i, len(got), len(want)))
        counts.append(len(got))
    assert not bad, f"{len(bad)}/{n} poses differ from the reference (pose, got, want): {bad[:5]}"
    return counts


def test_roundtrip_and_exact_by_reference_fk(arm):
    pl, r, _ = arm
    assert pl.general.lift == "x"  # a random arm: the 12 × 12 lift is regular
    _check_roundtrip(pl, r, N_ROUNDTRIP, 11)


def test_solution_set_equals_reference(arm):
    pl, r, (K, P, M) = arm
    assert max(_check_sets(pl, r, K, P, M, N_SETS, 5)) <= 16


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
    assert max(_check_sets(pl, r, K, P, M, N_SETS, 9)) <= 16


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
    # 60 LM iterations (the batch's 30 leave the starts near the double root up to ~1e-5 rad
    # apart: LM converges linearly there, and they count as distinct at 1e-6)
    got, want = _valid(solve(pl, T)), r6.solve_all(K, P, M, T, iters=60)
    assert len(got) == len(want) and all(r6.contains(got, x) for x in want)


#: a singular configuration of the Jaco-like arm (|det J| = 0; the eigenvalue joint θ4 at π,
#: a double eigenvalue): unpolished, the candidate is exact, and Newton steps along J's
#: near-null direction carried it 3e-4 rad away (now a step that does not decrease the
#: error is undone: general_runtime.polish_batch)
PI_POSE = (0.0, math.pi, 0.0, math.pi, 0.0, 0.0)


def pi_poses():
    """PI_POSE; its neighbours (θ1, θ6 changed; steps of 1e-7, 1e-5, 1e-3 rad in random
    directions); the 64 q with each joint at 0 or π (with θ3 = θ5 = π two solutions share
    θ4, M(x) has a 2-dimensional null space there and the eigenvector mixes them: the
    clustered eigenvalues make the run time solve with θ3 and θ5 as the variable too)."""
    rng = np.random.default_rng(23)
    q0 = np.array(PI_POSE)
    Q = [q0, q0 + np.r_[0.7, 0, 0, 0, 0, -1.9]]
    for h in (1e-7, 1e-5, 1e-3):
        d = rng.normal(size=(2, 6))
        Q += list(q0 + h * d / np.linalg.norm(d, axis=1, keepdims=True))
    Q += [np.array(b) * math.pi for b in np.ndindex(*(2,) * 6)]
    return np.array(Q)


def test_jaco_like_pi_poses(jaco):
    """pi_poses(): the generating q among the valid solutions, no NaN, every valid solution
    confirmed by the reference FK to POSE_TOL = 1e-9, the flag's definition (at two of these
    singular poses exact solutions are 5.5e-10 and 6.4e-10 off, not the 1e-10 of random
    poses).  No set comparison: at these singular poses the reference's starts converge to
    points up to ~1e-5 rad apart around a double root."""
    pl, r, _ = jaco
    missed = []
    for q in pi_poses():
        T = r.fk_matrix(q)
        sols = solve(pl, T)
        if not r6.contains(_valid(sols), q):
            missed.append(q)
        for x, f in sols:
            assert np.all(np.isfinite(x))
            if f != "least_squares":
                F = r.fk_matrix(x)
                assert max(np.max(np.abs(F[:3, :3] - T[:3, :3])), np.max(np.abs(F[:3, 3] - T[:3, 3]))) <= 1e-9
    assert not missed, f"generating q not recovered on {len(missed)}/{len(pi_poses())}: {np.array(missed[:3]) / math.pi} pi"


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


def test_reference_finds_the_closed_form_sets(closed_and_general):
    """The reference's density: on TX60 and UR5 (8 solutions per generic pose) its sets are
    the closed form's on N_DENSITY poses (the reference can miss a solution, never invent
    one: a miss would show here)."""
    closed, _ = closed_and_general
    r = ref.load_robot(closed.robot)
    K, P = np.array([j.axis for j in r.joints]), np.array([j.point for j in r.joints])
    Q = np.random.default_rng(8).uniform(-math.pi, math.pi, (N_DENSITY, 6))
    T = r.fk_matrix(Q)
    bad = [i for i, want in enumerate(r6.solve_many(K, P, r.M, T, seed=3))
           if not _same_set(_valid(solve(closed, T[i])), want)]
    assert not bad, f"{len(bad)}/{N_DENSITY} poses: the reference's set is not the closed form's, e.g. {Q[bad[0]]}"


#: joint limits of the generated Jaco-like arm (the geometry of _jaco_like): joint 1 four
#: 2 pi copies wide, joints 2 and 4 narrower than 2 pi (solutions filtered out), joint 5 two
#: copies, joints 3 and 6 without limits
JACO_LIMITS = ((-10.0, 10.0), (0.8, 5.4), None, (-2.0, 2.0), (-4.0, 4.0), None)
#: poses of the interface checks of tests/test_numpy_contract.py run on the generated arm
N_CONTRACT = 20


@pytest.fixture(scope="module")
def jaco_generated(tmp_path_factory):
    """derive.generate on the Jaco-like arm with JACO_LIMITS (FK poe only): (files, the imported
    NumPy module, the robot file)."""
    import derive
    from derive.genmod import import_module
    name, text = _jaco_like(JACO_LIMITS)
    path = tmp_path_factory.mktemp("jaco_src") / f"{name}.yaml"
    path.write_text(text)
    files = derive.generate(str(path), tmp_path_factory.mktemp("jaco_out"), forms=["poe"])
    return files, import_module(files.directory / f"{name}.py"), path


def test_general_ik_is_in_the_arm_module(jaco_generated):
    """One module: <name>.py has fk and ik with the closed-form modules' constants and
    IKSolutions; no second NumPy IK file; one C file: <name>.h declares the IK as a closed-form
    arm's header does (tests/test_ik_general_c.py checks what it computes)."""
    files, mod, path = jaco_generated
    assert sorted(p.name for p in files) == sorted(f"jaco2_like{e}" for e in (".py", ".h", ".c"))
    assert sorted(p.name for p in files.directory.iterdir()) == sorted(p.name for p in files)
    h = (files.directory / "jaco2_like.h").read_text()
    args = "(const double pose[7], double q[][JACO2_LIKE_N_JOINTS], int flags[]);"
    for decl in ("#define JACO2_LIKE_MAX_SOLUTIONS 16", "#define JACO2_LIKE_IK_POSITION_LIMIT ",
                 "int jaco2_like_ik" + args, "int jaco2_like_ik_general" + args,
                 "int jaco2_like_ik_nearest(const double pose[7], const double seed[], double q[]);",
                 "void jaco2_like_ik_batch(size_t n, const double *poses, double *q, int *flags, int *counts, "
                 "int threads);"):
        assert decl in h, decl
    closed = shipped.module("ur5")
    assert mod.IKSolutions._fields == closed.IKSolutions._fields
    assert mod.MAX_SOLUTIONS == 16 and mod.IK_FORMS == ("general",) and mod.DEFAULT_IK_FORM == "general"
    assert {n for n in dir(closed) if not n.startswith("_") and not inspect.ismodule(getattr(closed, n))} <= set(dir(mod))
    want = np.array([lim if lim else (-np.inf, np.inf) for lim in JACO_LIMITS])
    np.testing.assert_array_equal(mod.LIMITS, want)
    assert files.counts["ik_general_fill"].mul > 0 and files.counts["ik_general_fill"].trig == 0
    assert "jaco2_like_ik() in the C jaco2_like.c" in files.ik_note and "jaco2_like.py" in files.ik_note
    assert files.ik_forms == mod.IK_FORMS
    with pytest.raises(ValueError, match="general"):
        mod.ik(mod.fk(np.zeros(6)), form="poe")


def test_general_module_ops_comments(jaco_generated):
    """Every function of the general module but the run time it carries (general_runtime.py,
    NumPy linear algebra, said so in the module) has an '# ops:' line equal to the operators of
    its body (tests/test_fk.py's counter)."""
    import ast

    import test_fk as tf
    from derive.ik import general_runtime
    _, mod, _ = jaco_generated
    runtime = {n.name for n in ast.parse(Path(general_runtime.__file__).read_text()).body
               if isinstance(n, ast.FunctionDef)}
    funcs = tf.python_functions(Path(mod.__file__).read_text())
    assert runtime <= {f.name for f in funcs} and {"ik", "_ik_arrays", "_ik_general_fill"} <= {f.name for f in funcs}
    own = [f for f in funcs if f.name not in runtime]
    assert all(f.declared is not None for f in own), [f.name for f in own if f.declared is None]
    problems, msg = tf._ops_report("jaco2_like.py", own)
    assert not problems, msg


def test_emit_ikfast_needs_c_ik(tmp_path, capsys):
    """--emit ikfast on an arm whose IK is the general method: refused, saying why."""
    from derive.commands.cli import main
    name, text = _jaco_like()
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    assert main([str(path), "--forms", "poe", "--emit", "ikfast", "--out", str(tmp_path / "out"), "-q"]) != 0
    assert "needs the arm's IK; not written: the general 6R method has no IKFast wrapper" in capsys.readouterr().err
    assert not (tmp_path / "out" / name).exists()


def test_generated_general_ik_matches_plan_and_reference_fk(jaco, jaco_generated):
    """The generated module's ik(): the generating q among its valid solutions, the same set as
    plan.solve (the arm without limits: the same geometry), every exact solution confirmed by
    the reference FK."""
    pl, r, _ = jaco
    _, mod, _ = jaco_generated
    qs = np.random.default_rng(21).uniform(-math.pi, math.pi, (N_ROUNDTRIP, 6))
    res = mod.ik(mod.fk(qs))
    assert res.q.shape == (N_ROUNDTRIP, mod.MAX_SOLUTIONS, 6) and not res.rejected.any()
    for i, q in enumerate(qs):
        T = r.fk_matrix(q)
        got = res.q[i][res.valid[i] & ~res.least_squares[i]]
        assert np.all(np.isfinite(got)) and r6.contains(got, q)
        want = _valid(solve(pl, T))
        assert len(got) == len(want) and all(r6.contains(got, x) for x in want)
        for x in res.q[i][res.exact[i]]:
            F = r.fk_matrix(x)
            assert max(np.max(np.abs(F[:3, :3] - T[:3, :3])), np.max(np.abs(F[:3, 3] - T[:3, 3]))) <= 1e-10
        assert np.isnan(res.q[i][~res.valid[i]]).all()


@pytest.fixture(scope="module")
def contract(jaco_generated):
    """The (name, mod, r, q, T, P) tuple of tests/test_numpy_contract.py's arm fixture, for the
    generated Jaco-like arm (N_CONTRACT poses from the reference FK)."""
    _, mod, path = jaco_generated
    r = ref.load_robot(path)
    q = r.sample(N_CONTRACT, 17)
    T = r.fk_matrix(q)
    return "jaco2_like", mod, r, q, T, ref.matrix_to_pose(T)


def test_general_module_passes_the_numpy_contract(contract):
    """tests/test_numpy_contract.py's input checks on the general module: the position limit,
    non-rigid matrices (ValueError), matrices within tolerance (the same solutions as the pose:
    as sets, since the general method's slots are in eigenvalue order, not branches that keep
    their slot when the pose moves), NaN/inf matrices (rejected), no RuntimeWarning on hostile
    input, wrong shapes (ValueError)."""
    import test_numpy_contract as tn
    tn.test_limit_constant_is_the_rule(contract)
    for what, change in (("last row", lambda T: T.__setitem__((3, 0), 1e-5)),
                         ("orthonormal", lambda T: T[:3, :3].__imul__(1 + 1e-5)),
                         ("reflection", lambda T: T[:3, 2].__imul__(-1.0))):
        tn.test_matrix_that_is_not_rigid_is_a_value_error(contract, what, change)
    _, mod, _, _, T, P = contract
    Tm = T.copy()
    Tm[:, :3, :3] *= 1 + 4e-7                  # R^T R - I = 8e-7: accepted
    Tm[:, 3, :3] = 5e-7
    a, b = mod.ik(Tm), mod.ik(P)
    assert not a.rejected.any()
    np.testing.assert_array_equal(a.valid.sum(axis=1), b.valid.sum(axis=1))
    for i in range(len(P)):
        assert all(r6.contains(a.q[i][a.valid[i]], x, tol=1e-5) for x in b.q[i][b.valid[i]])
    tn.test_nonfinite_matrix_is_a_rejected_pose(contract)
    tn.test_no_runtime_warning_escapes(contract)
    for shape in ((), (6,), (8,), (2, 6), (4, 3), (3, 4), (4, 4, 3)):
        tn.test_wrong_pose_shapes(contract, shape)


def test_general_module_rejects_as_the_closed_form(contract):
    """rejected is the README's rule (tests/test_c_sanitize.py's expected_rejected, which the
    closed-form C and NumPy follow) on tests/test_numpy_contract.py's hostile poses; nothing is
    valid there and every accepted pose of the reference FK has a solution."""
    import test_numpy_contract as tn
    from test_c_sanitize import expected_rejected
    _, mod, r, _, _, P = contract
    X = tn._hostile_poses(r, P[:8], mod.IK_POSITION_LIMIT, np.random.default_rng(11))
    rule = expected_rejected(X, mod.IK_POSITION_LIMIT)
    assert rule.any() and not rule.all()
    res = mod.ik(X)
    np.testing.assert_array_equal(res.rejected, rule)
    assert not res.valid[res.rejected].any() and np.isnan(res.q[res.rejected]).all()
    assert np.isfinite(res.q[res.valid]).all()
    one = mod.ik(X[np.flatnonzero(rule)[0]])
    assert one.rejected.shape == () and one.rejected and not one.valid.any()


@pytest.fixture(scope="module")
def limits_arm(jaco_generated, tmp_path_factory):
    import cbuild
    import test_ik_limits as tl
    files, mod, path = jaco_generated
    so = cbuild.compile_shared(files.directory / "jaco2_like.c", tmp_path_factory.mktemp("jaco_c"))
    return tl.Arm("jaco2_like", mod, so, path)


def test_general_module_limits_and_seed(limits_arm):
    """tests/test_ik_limits.py's checks of LIMITS, MAX_LIMITED_SOLUTIONS, within_limits (the
    copies inside, enumerated independently), seed order with limits (brute force over the
    copies, the largest move first; joints without limits: the copy nearest the seed), seed
    broadcasting, on the general module."""
    import test_ik_limits as tl
    tl.test_slot_count(limits_arm)
    assert limits_arm.mod.MAX_LIMITED_SOLUTIONS == 16 * 4 * 2
    tl.test_within_limits_keeps_exactly_the_copies_inside(limits_arm)
    tl.test_seed_with_limits_brute_force(limits_arm)
    tl.test_seed_broadcasts_and_checks_its_shape(limits_arm)


def test_general_c_nearest(limits_arm):
    """tests/test_ik_limits.py's checks of the C <name>_ik_nearest on the general arm: the
    NumPy module's first solution of ik(within_limits=True, seed=...) (same joints, same
    flags, -1 exactly where NumPy has none), and -1 with q untouched for rejected poses
    and non-finite seeds."""
    import test_ik_limits as tl
    tl.test_c_nearest_agrees_with_numpy(limits_arm)
    tl.test_c_nearest_rejects(limits_arm)


def test_general_module_chunks_batches(contract, monkeypatch):
    """A batch longer than _CHUNK is solved _CHUNK poses at a time: the same result as in one
    block, with and without a seed, for poses and matrices."""
    _, mod, r, q, T, P = contract
    whole = mod.ik(P[:7].reshape(7, 1, 7))
    seed = q[:7] + 0.1
    near = mod.ik(P[:7], seed=seed)
    mats = mod.ik(T[:7])
    monkeypatch.setattr(mod, "_CHUNK", 3)
    for a, b in ((whole, mod.ik(P[:7].reshape(7, 1, 7))), (near, mod.ik(P[:7], seed=seed)),
                 (mats, mod.ik(T[:7]))):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


def _same_sets(a, b, tol=1e-6):
    """Per pose, the valid solutions of IKSolutions a and b: the same count, each of b's
    within tol (rad, wrapped) of one of a's with the same flags."""
    fa = a.exact * 1 + a.least_squares * 2 + a.singular * 4
    fb = b.exact * 1 + b.least_squares * 2 + b.singular * 4
    bad = []
    for i in range(len(a.q)):
        qa, qb = a.q[i][a.valid[i]], b.q[i][b.valid[i]]
        ok = len(qa) == len(qb)
        for x, f in zip(qb, fb[i][b.valid[i]]):
            if not ok:
                break
            d = np.abs(np.remainder(qa - x + math.pi, 2 * math.pi) - math.pi).max(axis=-1)
            ok = d.min() <= tol and fa[i][a.valid[i]][np.argmin(d)] == f
        if not ok:
            bad.append(i)
    assert not bad, f"{len(bad)}/{len(a.q)} poses differ, e.g. {bad[0]}"


def test_load_gives_c_fk_and_c_ik(jaco_generated, tmp_path):
    """derive.load of a general arm: the C FK and the C IK (compiled, no fallback warning,
    BUILD.ik == "c"): the NumPy module's solution sets and flags, one pose and a batch split
    over threads, the seed step applied; threads checked."""
    import warnings

    import derive
    files, mod, path = jaco_generated
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ext = derive.load(str(path), generated=files.directory.parent, cache=tmp_path)
    assert ext is not mod and ext.BUILD.ik == "c" and ext.BUILD.path.exists()
    assert ext.IK_FORMS == mod.IK_FORMS and ext.MAX_SOLUTIONS == 16 and ext.IKSolutions is mod.IKSolutions
    q = np.random.default_rng(31).uniform(-math.pi, math.pi, (4, 6))
    P = ext.fk(q)
    r = ref.load_robot(path)
    np.testing.assert_allclose(P, ref.matrix_to_pose(r.fk_matrix(q)), rtol=0, atol=1e-12)
    q = np.concatenate([q, np.random.default_rng(32).uniform(-math.pi, math.pi, (28, 6))])
    P = ext.fk(q)
    want = mod.ik(P)
    _same_sets(ext.ik(P, threads=2), want)
    _same_sets(ext.ik(P), want)
    one = ext.ik(P[0])
    _same_sets(type(one)(*[x[None] for x in one]), type(want)(*[x[:1] for x in want]))
    got = ext.ik(P, seed=q, threads=2)
    _same_sets(got, want)
    np.testing.assert_allclose(got.q[:, 0], q, rtol=0, atol=1e-9)  # the generating q comes first
    with pytest.raises(ValueError, match="threads"):
        ext.ik(P, threads=0)
    from derive import binding
    assert binding.c_has_ik("ur5", (shipped.directory("ur5") / "ur5.h").read_bytes())


def test_method_general_explain(capsys):
    """--method general --explain: the general plan on a 6R arm (forced), a reason on a 7-joint arm."""
    from derive.commands.cli import main
    assert main(["ur5", "--method", "general", "--explain", "-q"]) == 0
    out = capsys.readouterr().out
    assert "family: general_6r" in out and "forced by --method general" in out
    assert "ik() in the NumPy module ur5.py (IK formulation 'general') and ur5_ik() (with _ik_batch, _ik_nearest) in the C ur5.c and .h" in out
    assert main(["franka_panda", "--method", "general", "--explain", "-q"]) == 0
    assert "no IK plan: the general method does not apply: 7 joints" in capsys.readouterr().out

"""Self-checks of the independent reference (tests/reference.py) and of the
C helpers (tests/cbuild.py); they need neither the generator nor its output."""
from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

import cbuild
import reference as ref

TOL = 1e-12


def _rng(seed=7):
    return np.random.default_rng(seed)


def random_unit_quats(count, rng):
    qv = rng.normal(size=(count, 4))
    return ref.canonical_quat(qv / np.linalg.norm(qv, axis=-1, keepdims=True))


# --- the expression evaluator ------------------------------------------------

def test_safe_eval():
    p = {"l1": 0.29, "l2": 0.31}
    assert ref.safe_eval("l1 + l2", p) == 0.29 + 0.31
    assert ref.safe_eval("pi/2") == math.pi / 2
    assert ref.safe_eval("-pi/2") == -math.pi / 2
    assert ref.safe_eval(3) == 3.0
    assert ref.safe_eval("2*(l1 - l2)**2", p) == 2 * (0.29 - 0.31) ** 2
    for bad in ("__import__('os')", "l3", "l1.real", "[1]", "lambda: 1", "open('x')"):
        with pytest.raises(ValueError):
            ref.safe_eval(bad, p)


# --- quaternions ---------------------------------------------------------------

def test_quaternion_round_trips():
    rng = _rng()
    qs = random_unit_quats(5000, rng)
    R = ref.quat_to_matrix(qs)
    # R is a rotation
    assert np.max(np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3))) < 1e-14
    assert np.max(np.abs(np.linalg.det(R) - 1)) < 1e-14
    q2 = ref.matrix_to_quat(R)
    assert np.all(q2[:, 0] >= 0)
    assert np.max(np.abs(q2 - qs)) < 1e-14
    R2 = ref.quat_to_matrix(q2)
    assert np.max(np.abs(R2 - R)) < 1e-14


def test_quaternion_branches_near_half_turns():
    """Rotations by ~pi about each axis exercise all four Shepperd branches."""
    rng = _rng(3)
    axes = np.concatenate([np.eye(3), -np.eye(3), rng.normal(size=(50, 3))])
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    for theta in (math.pi, math.pi - 1e-9, math.pi - 1e-3, 1e-9, 0.0, 2.5):
        for a in axes:
            R = ref.rodrigues(a, theta)
            q = ref.matrix_to_quat(R)
            expect = ref.canonical_quat(ref.quat_from_axis_angle(a, theta))
            err = min(np.max(np.abs(q - expect)), np.max(np.abs(q + expect)))
            assert err < 1e-12, (a, theta, q, expect)
            assert np.max(np.abs(ref.quat_to_matrix(q) - R)) < 1e-14


def test_quaternion_conventions():
    """Hamilton (ij = k), w first, q = (cos t/2, sin t/2 d), p' = q p q*."""
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    assert np.allclose(ref.quat_mul(i, j), k)
    assert np.allclose(ref.quat_mul(j, k), i)
    assert np.allclose(ref.quat_mul(j, i), -k)
    rng = _rng(11)
    for _ in range(100):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        t = rng.uniform(-4, 4)
        p = rng.normal(size=3)
        qv = ref.quat_from_axis_angle(d, t)
        assert np.allclose(ref.quat_rotate(qv, p), ref.rodrigues(d, t) @ p, atol=1e-14)
        assert np.allclose(ref.quat_to_matrix(qv), ref.rodrigues(d, t), atol=1e-14)
    # z by +90 deg maps x to y
    qz = ref.quat_from_axis_angle([0, 0, 1], math.pi / 2)
    assert np.allclose(ref.quat_rotate(qz, [1, 0, 0]), [0, 1, 0], atol=1e-15)


def test_pose_helpers_and_sign():
    rng = _rng(5)
    qs = random_unit_quats(100, rng)
    P = np.concatenate([rng.normal(size=(100, 3)), qs], axis=-1)
    T = ref.pose_to_matrix(P)
    assert T.shape == (100, 4, 4)
    assert np.all(T[:, 3, :] == [0, 0, 0, 1])
    assert ref.max_pose_error(ref.matrix_to_pose(T), P) < 1e-14
    flipped = P.copy()
    flipped[:, 3:] *= -1
    assert ref.max_pose_error(flipped, P) == 0.0        # q and -q are one rotation
    off = P.copy()
    off[7, 1] += 1e-9
    assert abs(ref.max_pose_error(off, P) - 1e-9) < 1e-15
    with pytest.raises(AssertionError, match="worst sample 7"):
        ref.assert_poses_close(off, P, 1e-12, "x")
    nan = P.copy()
    nan[3, 0] = np.nan
    with pytest.raises(AssertionError):
        ref.assert_poses_close(nan, P, 1e-12, "nan")


# --- FK ----------------------------------------------------------------------

def test_rodrigues_and_prismatic_exp():
    j = ref.Joint("r", ref.REVOLUTE, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    T = ref.screw_exp(j, math.pi / 2)
    # rotation about the vertical line through (1, 0, 0): origin -> (1, -1, 0)
    assert np.allclose(T @ [0, 0, 0, 1], [1, -1, 0, 1], atol=1e-15)
    p = ref.Joint("p", ref.PRISMATIC, np.array([0.0, 0.6, 0.8]), np.zeros(3))
    T = ref.screw_exp(p, np.array([0.5, 2.0]))
    assert T.shape == (2, 4, 4)
    assert np.allclose(T[1, :3, 3], [0, 1.2, 1.6]) and np.allclose(T[1, :3, :3], np.eye(3))


def test_puma560_poe_equals_dh():
    """shared/robots/puma560.yaml (screw axes) vs derive/robots/puma560.yaml
    (standard D-H table), and the screws the reference derives from the table."""
    shared = ref.shared_dir()
    if shared is None:
        pytest.skip("shared/ (robot files beside the repository) is not present")
    screws = ref.load_robot(shared / "robots" / "puma560.yaml")
    table = ref.load_robot("puma560")
    assert table.dh is not None and table.dh.convention == "standard"
    assert screws.dh is None and screws.n == table.n == 6
    q = table.sample(1000, seed=560)
    # the sample lies within the limits (same in both files)
    lim = screws.limits()
    assert np.allclose(lim, table.limits())
    assert np.all((q >= lim[:, 0]) & (q <= lim[:, 1]))
    T_dh = ref.fk_dh(table.dh, q)
    T_poe = ref.fk_poe(screws.joints, screws.M, q)
    assert np.max(np.abs(T_dh - T_poe)) < TOL
    # PoE of the screws derived from the table
    T_poe2 = ref.fk_poe(table.joints, table.M, q)
    assert np.max(np.abs(T_dh - T_poe2)) < TOL
    ref.assert_poses_close(ref.matrix_to_pose(T_dh), screws.fk(q), TOL, "puma560", q)
    # the home pose given in the screw file equals the chain at q = 0
    assert np.max(np.abs(ref.fk_dh(table.dh, np.zeros(6)) - screws.M)) < 1e-15


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_dh_chain_equals_its_screws_with_offsets_signs_prismatic(convention):
    rng = _rng(17)
    rows = []
    for i in range(7):
        rows.append(ref.DHRow(
            name=f"j{i}", type=ref.PRISMATIC if i in (2, 5) else ref.REVOLUTE,
            d=rng.uniform(-0.5, 0.5), a=rng.uniform(-0.5, 0.5),
            alpha=rng.uniform(-math.pi, math.pi), theta=rng.uniform(-1, 1) if i in (2, 5) else 0.0,
            offset=rng.uniform(-1, 1), sign=-1.0 if i % 3 == 1 else 1.0))
    table = ref.DHTable(convention, rows)
    joints, M = ref.dh_screws(table)
    q = rng.uniform(-math.pi, math.pi, size=(500, 7))
    assert np.max(np.abs(ref.fk_dh(table, q) - ref.fk_poe(joints, M, q))) < TOL


def test_modified_dh_is_craig():
    """One modified link: Rx(alpha) Tx(a) Rz(theta) Tz(d)."""
    row = ref.DHRow("j", ref.REVOLUTE, d=0.3, a=0.2, alpha=math.pi / 2)
    A = ref.dh_link(row, "modified", math.pi / 2)
    # origin of the link frame: x = a, then d along the rotated z (= -y)
    assert np.allclose(A[:3, 3], [0.2, -0.3, 0.0], atol=1e-15)
    A = ref.dh_link(row, "standard", math.pi / 2)
    # standard: d along z, then a along the rotated x (= y)
    assert np.allclose(A[:3, 3], [0.0, 0.2, 0.3], atol=1e-15)


def test_thesis_arm_home_and_hand_checks():
    arm = ref.load_robot("thesis_arm")
    l0, l1, l2 = 0.375, 0.29, 0.31
    assert arm.params == {"l0": l0, "l1": l1, "l2": l2}
    expect_M = np.eye(4)
    expect_M[:3, 3] = [l1 + l2, 0, l0]
    assert np.array_equal(arm.M, expect_M)
    P0 = arm.fk(np.zeros(6))
    assert np.allclose(P0, [l1 + l2, 0, l0, 1, 0, 0, 0], atol=1e-15, rtol=0)
    # joint 1 by +90 deg about z: the wrist centre swings to +y
    P = arm.fk([math.pi / 2, 0, 0, 0, 0, 0])
    assert np.allclose(P[:3], [0, l1 + l2, l0], atol=1e-15)
    # joint 2 by +90 deg about y at the shoulder: the arm points down (-z)
    P = arm.fk([0, math.pi / 2, 0, 0, 0, 0])
    assert np.allclose(P[:3], [0, 0, l0 - l1 - l2], atol=1e-15)
    # joint 3 by -90 deg about y at the elbow: the forearm points up
    P = arm.fk([0, 0, -math.pi / 2, 0, 0, 0])
    assert np.allclose(P[:3], [l1, 0, l0 + l2], atol=1e-15)
    # the wrist joints do not move the wrist centre
    q = arm.sample(200, seed=1)
    q[:, :3] = 0
    assert np.allclose(arm.fk(q)[:, :3], [l1 + l2, 0, l0], atol=1e-15)
    # parameters can be overridden
    arm2 = ref.load_robot("thesis_arm", params={"l1": 0.5})
    assert np.allclose(arm2.M[:3, 3], [0.5 + l2, 0, l0])


@pytest.mark.parametrize("name", ref.SHIPPED_ROBOTS)
def test_shipped_robots_load_and_match_shared(name):
    r = ref.load_robot(name)
    assert r.name == name
    q = r.sample(100, seed=0)
    T = r.fk_matrix(q)
    assert T.shape == (100, 4, 4)
    assert np.max(np.abs(T[:, :3, :3] @ np.swapaxes(T[:, :3, :3], -1, -2) - np.eye(3))) < 1e-14
    assert np.max(np.abs(r.fk_matrix(np.zeros(r.n)) - r.M)) < 1e-15
    shared = ref.shared_dir()
    if shared is not None:
        s = ref.load_robot(shared / "robots" / f"{name}.yaml")
        ref.assert_poses_close(r.fk(q), s.fk(q), TOL, name, q)


def test_franka_home_orientation():
    r = ref.load_robot("franka_panda")
    assert r.n == 7
    assert np.allclose(r.M[:3, :3], np.diag([1.0, -1.0, -1.0]))


# --- the C helpers -----------------------------------------------------------

def test_count_c_ops_tokeniser():
    code = """
    const double c1 = cos(q[1]);
    double *p = pose;
    pose[0] = -1.5e-05*c1 + 0.5*q[0] - -x;   /* a - b */
    pose[1] = -(a*b) / sqrt(a*a + 2.0*b);     // -x
    p[2] = x*-0.25 + atan2(y, x) + sin(q[2]) + fabs(q[3]);
    if (pose[3] < 0.0) { pose[3] = -pose[3]; }
    t1 += a; t2 *= b; t3 -= 1e3; t4 /= 2;
    """
    c = cbuild.count_ops_c_expr(code)
    assert c["mul"] == 2 + 1 + 2 + 1 + 1        # 7
    assert c["add"] == 2 + 1 + 3 + 2            # 8 (+= and -= count)
    assert c["neg"] == 1 + 1 + 1                # '- -x', '-(a*b)', '-pose[3]'
    assert c["neg_literal"] == 2                # -1.5e-05, -0.25
    assert c["div"] == 2
    assert c["sqrt"] == 1
    assert c["trig"] == 3 and c["by_name"] == {"cos": 1, "atan2": 1, "sin": 1}
    assert c["cmp"] == 2                        # '<', and fabs (a selection, as the generator counts it)
    assert c["calls"] == {}


def test_c_functions_and_comments():
    src = """/* banner: do not edit */
#include <math.h>
#define X_N 2

static const double K[2] = {1.0, -2.0};

// helper
// ops: mul=2 add=1 neg=0 div=0 sqrt=0 trig=2 (sin=1 cos=1)
static inline double f(const double q[])
{
    return sin(q[0])*cos(q[1]) + 2.0*q[0];
}

// ops: mul=1 add=0 neg=1 div=0 sqrt=0 trig=0
void g(const double q[], double pose[7]) {
    pose[0] = -q[0]*K[1];
}

void h(void) { }
"""
    fs = cbuild.c_functions(src)
    assert [f.name for f in fs] == ["f", "g", "h"]
    assert fs[0].mismatches() == [] and fs[1].mismatches() == []
    assert fs[0].declared["by_name"] == {"sin": 1, "cos": 1}
    assert fs[2].declared is None and fs[2].mismatches()
    bad = cbuild.c_functions(src.replace("mul=1 add=0", "mul=2 add=0"))
    assert bad[1].mismatches() == ["g: mul declared 2, counted 1"]


@pytest.mark.skipif(shutil.which(cbuild.CC) is None, reason="no C compiler")
def test_compile_and_call(tmp_path):
    c = tmp_path / "toy.c"
    c.write_text("#include <math.h>\n"
                 "void toy_fk(const double q[], double pose[7]);\n"
                 "void toy_fk(const double q[], double pose[7]) {\n"
                 "  int i; for (i = 0; i < 7; i++) pose[i] = cos(q[0]) + i;\n}\n")
    so = cbuild.compile_shared(c, tmp_path / "build")
    s = cbuild.CSolver(so, "toy", 1)
    out = s.fk(np.array([[0.0], [math.pi]]))
    assert out.shape == (2, 7)
    assert np.allclose(out[0], np.arange(7) + 1) and np.allclose(out[1], np.arange(7) - 1)
    # a warning fails the build
    w = tmp_path / "warn.c"
    w.write_text("int warn(int x) { int unused; return x; }\n")
    with pytest.raises(cbuild.CompileError, match="unused"):
        cbuild.compile_shared(w, tmp_path / "build")
    # writing past pose[6] is caught
    o = tmp_path / "over.c"
    o.write_text("void over_fk(const double q[], double pose[8]);\n"
                 "void over_fk(const double q[], double pose[8]) { pose[7] = q[0]; }\n")
    with pytest.raises(AssertionError, match="past"):
        cbuild.CSolver(cbuild.compile_shared(o, tmp_path / "build"), "over", 1).fk(np.zeros((1, 1)))

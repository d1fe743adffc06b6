"""Loaders: YAML robot files, D-H tables and URDF -> Robot.

The kinematic checks use a numpy forward kinematics written here (Rodrigues,
product of exponentials, D-H link matrices), independent of derive.algebra.
"""
from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
import yaml

from derive.loaders import load, shipped_names
from derive.loaders.urdf import load_urdf
from derive.loaders.yaml_file import load_yaml
from derive.robot import RobotError

SHARED = Path("/work/shared/robots")
HALF_PI = repr(math.pi / 2)  # '1.5707963267948966'
PI = repr(math.pi)


# ---------------------------------------------------------------------------
# independent numeric reference

def rodrigues(w, theta):
    w = np.asarray(w, dtype=float)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + math.sin(theta) * W + (1 - math.cos(theta)) * (W @ W)


def twist_exp(axis, point, revolute, q):
    T = np.eye(4)
    if revolute:
        R = rodrigues(axis, q)
        T[:3, :3] = R
        T[:3, 3] = (np.eye(3) - R) @ np.asarray(point, dtype=float)
    else:
        T[:3, 3] = np.asarray(axis, dtype=float) * q
    return T


def poe_fk(axes, points, revolute, M, q):
    """T(q) = exp(xi_1 q_1) ... exp(xi_n q_n) M."""
    T = np.eye(4)
    for a, p, r, qi in zip(axes, points, revolute, q):
        T = T @ twist_exp(a, p, r, qi)
    return T @ M


def quat_matrix(w, x, y, z):
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def pose_matrix(position, quat):
    q = np.asarray(quat, dtype=float)
    q = q / np.linalg.norm(q)
    T = np.eye(4)
    T[:3, :3] = quat_matrix(*q)
    T[:3, 3] = position
    return T


def robot_arrays(robot):
    """(axes, points, revolute flags, M) of a loaded Robot as floats."""
    r = robot.numeric()
    axes = np.array([[float(c) for c in j.axis] for j in r.joints])
    points = np.array([[float(c) for c in j.point] for j in r.joints])
    M = pose_matrix([float(c) for c in r.home_position], [float(c) for c in r.home_orientation])
    return axes, points, [j.revolute for j in r.joints], M


def yaml_arrays(path):
    """The same from a screw-axis robot file read with plain yaml (floats)."""
    data = yaml.safe_load(Path(path).read_text())
    axes = np.array([j["axis"] for j in data["joints"]], dtype=float)
    points = np.array([j["point"] for j in data["joints"]], dtype=float)
    revolute = [j["type"] == "revolute" for j in data["joints"]]
    M = pose_matrix(data["home"]["position"], data["home"].get("orientation", [1, 0, 0, 0]))
    return axes, points, revolute, M


def random_q(rng, n, count):
    return rng.uniform(-math.pi, math.pi, size=(count, n))


def assert_same_fk(a, b, count, seed=0, tol=1e-12):
    (ax1, pt1, rv1, M1), (ax2, pt2, rv2, M2) = a, b
    assert len(ax1) == len(ax2)
    assert rv1 == rv2
    rng = np.random.default_rng(seed)
    worst = 0.0
    for q in random_q(rng, len(ax1), count):
        T1 = poe_fk(ax1, pt1, rv1, M1, q)
        T2 = poe_fk(ax2, pt2, rv2, M2, q)
        worst = max(worst, float(np.max(np.abs(T1 - T2))))
    assert worst < tol, f"FK differs by {worst:g}"


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def assert_error(fn, path, *words):
    with pytest.raises(RobotError) as exc:
        fn(path)
    msg = str(exc.value)
    assert str(path) in msg, msg
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"
    assert "\n" not in msg
    return msg


# ---------------------------------------------------------------------------
# YAML robot files

def test_shipped_robots_load():
    names = shipped_names()
    assert {"puma560", "staubli_tx60", "ur5", "thesis_arm"} <= set(names)
    for name in names:
        r = load(name)
        assert r.n >= 1
        axes, points, M = r.numeric_values()
        assert np.allclose(np.linalg.norm(axes, axis=1), 1, atol=1e-12)
        assert np.allclose(M[:3, :3] @ M[:3, :3].T, np.eye(3), atol=1e-12)
        assert r.origin.endswith(f"{name}.yaml")


@pytest.mark.parametrize("name", ["staubli_tx60", "ur5"])
def test_shipped_screw_files_match_shared(name):
    assert_same_fk(robot_arrays(load(name)), yaml_arrays(SHARED / f"{name}.yaml"), 50)


def test_parameters_stay_symbolic():
    r = load("thesis_arm")
    assert r.home_position[0].free_symbols == {sp.Symbol("l1", real=True), sp.Symbol("l2", real=True)}
    assert r.numeric().home_position == (sp.Rational(3, 5), 0, sp.Rational(3, 8))


GOOD = """\
name: two_link
parameters: {l1: 0.3, l2: 0.25}
joints:
- {name: j1, type: revolute, axis: [0, 0, 1], point: [0, 0, 0], limits: [-3, 3]}
- {name: j2, type: revolute, axis: AXIS2, point: POINT2, limits: LIMITS2}
home: {position: [l1 + l2, 0, 0], orientation: [1, 0, 0, 0]}
"""


def good_yaml(axis="[0, 0, 1]", point="[l1, 0, 0]", limits="[-2, 2]"):
    return GOOD.replace("AXIS2", axis).replace("POINT2", point).replace("LIMITS2", limits)


def test_yaml_good_file(tmp_path):
    r = load_yaml(write(tmp_path, "good.yaml", good_yaml()))
    assert r.name == "two_link" and r.n == 2
    assert r.joints[1].point[0] == sp.Symbol("l1", real=True)
    assert r.joints[1].limits == (-2.0, 2.0)


def test_yaml_near_unit_axis_is_normalised(tmp_path):
    s = 1 + 1e-8
    r = load_yaml(write(tmp_path, "near.yaml", good_yaml(axis=f"[{0.6 * s!r}, {0.8 * s!r}, 0]")))
    a = [float(c) for c in r.joints[1].axis]
    assert abs(math.sqrt(sum(c * c for c in a)) - 1) < 1e-15
    assert np.allclose(a, [0.6, 0.8, 0], atol=1e-15, rtol=0)
    assert r.joints[1].axis[2] == 0


@pytest.mark.parametrize("text, words", [
    (good_yaml(axis="[0, 0, 0]"), ["joint 2", "zero"]),
    (good_yaml(axis="[0, 0, 1.1]"), ["joint 2", "not unit", "1.1"]),
    (good_yaml(axis="[0, .nan, 1]"), ["joint 2", "non-finite"]),
    (good_yaml(point="[.inf, 0, 0]"), ["joint 2", "non-finite"]),
    (good_yaml(point="[l1, -.inf, 0]"), ["joint 2", "non-finite"]),
    (good_yaml(point="[l1 + l9, 0, 0]"), ["joint 2", "'l9' is not a number, a parameter"]),
    (good_yaml(limits="[2, -2]"), ["joint 2", "limits", "lower <= upper"]),
    (good_yaml(limits="[-2]"), ["joint 2", "limits must be [lower, upper]"]),
    (good_yaml(limits="[-2, .nan]"), ["joint 2", "non-finite"]),
    (good_yaml().replace("{name: j2, type: revolute", "{name: j2, type: spherical"),
     ["joint 2", "unknown joint type 'spherical'"]),
    (good_yaml().replace("axis: [0, 0, 1], point: [l1", "point: [l1"), ["joint 2", "missing field 'axis'"]),
    (good_yaml().replace("point: [l1, 0, 0], ", ""), ["joint 2", "missing field 'point'"]),
    (good_yaml().replace("{name: j2, type: revolute, ", "{name: j2, "), ["joint 2", "missing field 'type'"]),
    (good_yaml().split("home:")[0], ["missing field 'home'"]),
    (good_yaml().replace("l1 + l2, 0, 0", "l1 + l9, 0, 0"), ["home.position", "'l9' is not a number, a parameter"]),
])
def test_yaml_errors(tmp_path, text, words):
    assert text != good_yaml()
    p = write(tmp_path, "bad.yaml", text)
    assert_error(load_yaml, p, *words)
    assert_error(load, p, *words)  # the dispatcher passes the same error on


def test_load_unknown_spec():
    with pytest.raises(RobotError, match="not a shipped robot"):
        load("no_such_robot_xyz")


# ---------------------------------------------------------------------------
# D-H tables

def dh_standard(theta, d, a, alpha):
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0, sa, ca, d],
                     [0, 0, 0, 1]])


def dh_modified(theta, d, a, alpha):
    """Rx(alpha) Tx(a) Rz(theta) Tz(d) (Craig; a, alpha of the previous link)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st, 0, a],
                     [st * ca, ct * ca, -sa, -sa * d],
                     [st * sa, ct * sa, ca, ca * d],
                     [0, 0, 0, 1]])


def test_puma560_dh_matches_shared_screw_axes():
    r = load("puma560")
    assert r.dh is not None and r.dh.convention == "standard"
    axes, points, rev, M = robot_arrays(r)
    ref_axes, ref_points, ref_rev, ref_M = yaml_arrays(SHARED / "puma560.yaml")
    assert rev == ref_rev
    assert np.max(np.abs(axes - ref_axes)) < 1e-12
    assert np.max(np.abs(points - ref_points)) < 1e-12
    assert np.max(np.abs(M - ref_M)) < 1e-12
    data = yaml.safe_load((SHARED / "puma560.yaml").read_text())
    assert [j.limits for j in r.joints] == [tuple(j["limits"]) for j in data["joints"]]


def test_puma560_dh_fk_matches_dh_product():
    r = load("puma560")
    rows = yaml.safe_load(Path(r.origin).read_text())["dh"]["joints"]
    alpha = {"0": 0.0, "pi/2": math.pi / 2, "-pi/2": -math.pi / 2}
    ref = robot_arrays(r)
    rng = np.random.default_rng(3)
    for q in random_q(rng, 6, 50):
        T = np.eye(4)
        for row, qi in zip(rows, q):
            T = T @ dh_standard(qi, row["d"], row["a"], alpha[str(row["alpha"])])
        assert np.max(np.abs(T - poe_fk(*ref, q))) < 1e-12


MODIFIED_DH = """\
name: small_mdh
parameters: {l1: 0.4, l2: 0.35}
dh:
  convention: modified
  joints:
  - {name: j1, type: revolute, d: 0.3, a: 0, alpha: 0, offset: 0.2}
  - {name: j2, type: revolute, d: 0.05, a: 0.1, alpha: -pi/2, sign: -1, offset: -pi/2}
  - {name: j3, type: prismatic, theta: 0.3, a: l1, alpha: 0, offset: 0.15}
  - {name: j4, type: revolute, d: l2, a: 0.02, alpha: pi/2, offset: 0.1, sign: SIGN4}
  - {name: j5, type: revolute, d: 0, a: A5, alpha: -0.7}
  base: {position: [0.1, -0.2, 0.05], orientation: [0.9238795325112867, 0, 0, 0.3826834323650898]}
  tool: {position: [0, 0, 0.12], orientation: [0.7071067811865476, 0.7071067811865476, 0, 0]}
"""
# the same rows as numbers: (type, fixed theta or d, a, alpha, offset, sign)
MODIFIED_ROWS = [("r", 0.3, 0.0, 0.0, 0.2, 1),
                 ("r", 0.05, 0.1, -math.pi / 2, -math.pi / 2, -1),
                 ("p", 0.3, 0.4, 0.0, 0.15, 1),
                 ("r", 0.35, 0.02, math.pi / 2, 0.1, -1),
                 ("r", 0.0, 0.0, -0.7, 0.0, 1)]


def test_modified_dh_against_numeric_fk(tmp_path):
    p = write(tmp_path, "mdh.yaml", MODIFIED_DH.replace("SIGN4", "-1").replace("A5", "0"))
    r = load(p)
    assert r.dh.convention == "modified" and r.n == 5
    assert [j.type for j in r.joints] == ["revolute", "revolute", "prismatic", "revolute", "revolute"]
    ref = robot_arrays(r)
    base = pose_matrix([0.1, -0.2, 0.05], [0.9238795325112867, 0, 0, 0.3826834323650898])
    tool = pose_matrix([0, 0, 0.12], [0.7071067811865476, 0.7071067811865476, 0, 0])
    rng = np.random.default_rng(1)
    worst = 0.0
    for q in random_q(rng, 5, 100):
        T = base.copy()
        for (kind, fixed, a, alpha, offset, sign), qi in zip(MODIFIED_ROWS, q):
            if kind == "r":
                T = T @ dh_modified(sign * qi + offset, fixed, a, alpha)
            else:
                T = T @ dh_modified(fixed, sign * qi + offset, a, alpha)
        T = T @ tool
        worst = max(worst, float(np.max(np.abs(T - poe_fk(*ref, q)))))
    assert worst < 1e-12, worst


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace("convention: modified", "convention: craig"), ["dh.convention", "craig"]),
    (lambda t: t.replace("  convention: modified\n", ""), ["dh.convention", "None"]),
    (lambda t: t.replace("d: 0.05, a: 0.1, ", "d: 0.05, "), ["dh joint 2", "missing field 'a'"]),
    (lambda t: t.replace("sign: SIGN4", "sign: 2"), ["dh joint 4", "sign must be 1 or -1"]),
    (lambda t: t.replace("sign: SIGN4", "sign: minus"), ["dh joint 4", "sign must be 1 or -1"]),
    (lambda t: t.replace("a: A5", "a: l9"), ["dh joint 5", "'l9' is not a number, a parameter"]),
    (lambda t: t.replace("a: A5", "a: .nan"), ["dh joint 5", "non-finite"]),
    (lambda t: t.replace("type: prismatic", "type: screw"), ["dh joint 3", "unknown joint type"]),
])
def test_dh_errors(tmp_path, edit, words):
    text = edit(MODIFIED_DH)
    assert text != MODIFIED_DH
    text = text.replace("SIGN4", "1").replace("A5", "0")
    p = write(tmp_path, "bad_dh.yaml", text)
    assert_error(load, p, *words)


# ---------------------------------------------------------------------------
# URDF

# The UR5 as in ur_description (ur5_robot.urdf), with pi/2 written as the double
# closest to it (the original's 1.570796325 is 2e-10 off) so FK agrees to 1e-12.
UR5_URDF = f"""\
<?xml version="1.0"?>
<robot name="ur5" xmlns:xacro="http://ros.org/wiki/xacro">
  <link name="world"/>
  <link name="base_link"/>
  <link name="shoulder_link"/>
  <link name="upper_arm_link"/>
  <link name="forearm_link"/>
  <link name="wrist_1_link"/>
  <link name="wrist_2_link"/>
  <link name="wrist_3_link"/>
  <link name="ee_link"/>
  <link name="tool0"/>
  <link name="base"/>
  <joint name="world_joint" type="fixed">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="1 2 3" rpy="0.1 0.2 0.3"/>
  </joint>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0.0 0.0 0.089159" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185" upper="6.283185" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0.0 0.13585 0.0" rpy="0.0 {HALF_PI} 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185" upper="6.283185" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0.0 -0.1197 0.425" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141593" upper="3.141593" effort="150.0" velocity="3.15"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="0.0 0.0 0.39225" rpy="0.0 {HALF_PI} 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185" upper="6.283185" effort="28.0" velocity="3.2"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0.0 0.093 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185" upper="6.283185" effort="28.0" velocity="3.2"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0.0 0.0 0.09465" rpy="0.0 0.0 0.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185" upper="6.283185" effort="28.0" velocity="3.2"/>
  </joint>
  <joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="ee_link"/>
    <origin xyz="0.0 0.0823 0.0" rpy="0.0 0.0 {HALF_PI}"/>
  </joint>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="tool0"/>
    <origin xyz="0 0.0823 0" rpy="-{HALF_PI} 0 0"/>
  </joint>
  <joint name="base_link-base_fixed_joint" type="fixed">
    <parent link="base_link"/><child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 -{PI}"/>
  </joint>
  <transmission name="t1"><joint name="shoulder_pan_joint"/></transmission>
</robot>
"""

# The Staubli TX60 written by hand with rotated joint frames: joint 2 and 3
# frames are Rx(-pi/2) (their z is the base y), joint 5 is Rz(pi/2) with axis
# x, joint 6 is Rx(pi) with axis -z; joint 1 has the non-unit axis "0 0 2";
# joint 4's origin sits 0.135 m above the shared file's point on the same axis;
# fixed joints: a wrist spacer and the flange; a camera branch off link_3.
TX60_URDF = f"""\
<robot name="tx60_urdf">
  <link name="base_link"/> <link name="link_1"/> <link name="link_2"/>
  <link name="link_3"/> <link name="link_4"/> <link name="link_5"/>
  <link name="wrist_spacer"/> <link name="link_6"/> <link name="flange"/>
  <link name="camera"/> <link name="camera_optical"/>
  <joint name="joint_6" type="revolute">
    <parent link="wrist_spacer"/><child link="link_6"/>
    <origin rpy="{PI} 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-4.712389" upper="4.712389" effort="1" velocity="1"/>
  </joint>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.375"/>
    <axis xyz="0 0 2"/>
    <limit lower="-3.141593" upper="3.141593" effort="1" velocity="1"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0" rpy="-{HALF_PI} 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.225295" upper="2.225295" effort="1" velocity="1"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 -0.29 0.02" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.487094" upper="2.487094" effort="1" velocity="1"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <parent link="link_3"/><child link="camera"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.4 0.5 0.6"/>
  </joint>
  <joint name="camera_optical_joint" type="continuous">
    <parent link="camera"/><child link="camera_optical"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0 -0.135 0" rpy="{HALF_PI} 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.712389" upper="4.712389" effort="1" velocity="1"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0 0.175" rpy="0 0 {HALF_PI}"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.138028" upper="2.312561" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist_spacer_joint" type="fixed">
    <parent link="link_5"/><child link="wrist_spacer"/>
    <origin xyz="0 0 0.07" rpy="0 0 -{HALF_PI}"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <parent link="link_6"/><child link="flange"/>
    <origin rpy="{PI} 0 0"/>
  </joint>
</robot>
"""


@pytest.fixture
def ur5_urdf(tmp_path):
    return write(tmp_path, "ur5.urdf", UR5_URDF)


@pytest.fixture
def tx60_urdf(tmp_path):
    return write(tmp_path, "tx60.urdf", TX60_URDF)


def test_urdf_ur5_matches_robot_file(ur5_urdf):
    r = load_urdf(ur5_urdf, "base_link", "tool0")
    assert r.name == "ur5" and r.n == 6
    assert [j.name for j in r.joints] == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                          "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    assert r.source == "URDF ur5.urdf from base_link to tool0" and r.origin == str(ur5_urdf)
    ref_yaml = SHARED / "ur5.yaml"
    assert_same_fk(robot_arrays(r), yaml_arrays(ref_yaml), 200, seed=5)
    assert_same_fk(robot_arrays(r), robot_arrays(load("ur5")), 200, seed=6)
    data = yaml.safe_load(ref_yaml.read_text())
    assert [j.limits for j in r.joints] == [tuple(j["limits"]) for j in data["joints"]]
    # home quaternion canonical (w >= 0) and the exact values of the robot file
    w, x, y, z = (float(c) for c in r.home_orientation)
    assert w >= 0 and r.home_orientation[0] == 0 and r.home_orientation[1] == 0
    assert abs(y - math.sqrt(0.5)) < 1e-15 and abs(z - math.sqrt(0.5)) < 1e-15


def test_urdf_ur5_via_dispatcher_and_name(ur5_urdf):
    r = load(str(ur5_urdf), base="base_link", tip="tool0", name="my_ur5")
    assert r.name == "my_ur5"
    with pytest.raises(RobotError, match="--base and --tip"):
        load(str(ur5_urdf))


def test_urdf_ur5_other_base_and_tip(ur5_urdf):
    # from "world": the robot file's FK seen through the fixed world_joint
    r = load_urdf(ur5_urdf, "world", "ee_link")
    ax, pt, rv, M = yaml_arrays(SHARED / "ur5.yaml")
    W = pose_matrix([1, 2, 3], [1, 0, 0, 0])
    roll, pitch, yaw = 0.1, 0.2, 0.3
    Rz, Ry, Rx = rodrigues([0, 0, 1], yaw), rodrigues([0, 1, 0], pitch), rodrigues([1, 0, 0], roll)
    W[:3, :3] = Rz @ Ry @ Rx
    ee = np.eye(4)
    # ee_link = wrist_3 * Rz(pi/2), tool0 = wrist_3 * Rx(-pi/2): ee = tool0 * Rx(pi/2) Rz(pi/2)
    ee[:3, :3] = rodrigues([1, 0, 0], math.pi / 2) @ rodrigues([0, 0, 1], math.pi / 2)
    ref_axes = ax @ W[:3, :3].T
    ref_points = pt @ W[:3, :3].T + W[:3, 3]
    assert_same_fk(robot_arrays(r), (ref_axes, ref_points, rv, W @ M @ ee), 200, seed=7)
    # the chain may also start in the middle and end on a moving joint's link
    r2 = load_urdf(ur5_urdf, "upper_arm_link", "wrist_2_link")
    assert [j.name for j in r2.joints] == ["elbow_joint", "wrist_1_joint", "wrist_2_joint"]


def test_urdf_tx60_matches_robot_file(tx60_urdf):
    r = load_urdf(tx60_urdf, "base_link", "flange")
    assert r.name == "tx60_urdf" and r.n == 6
    assert [j.name for j in r.joints] == [f"joint_{i}" for i in range(1, 7)]
    assert_same_fk(robot_arrays(r), yaml_arrays(SHARED / "staubli_tx60.yaml"), 200, seed=11)
    # non-unit "0 0 2" normalised exactly; rotated frames give exact unit axes
    assert r.joints[0].axis == (0, 0, 1)
    assert r.joints[1].axis == (0, 1, 0) and r.joints[4].axis == (0, 1, 0)
    assert r.joints[5].axis == (0, 0, 1)
    # joint 4's point is another point on the same axis as the robot file's
    assert [float(c) for c in r.joints[3].point] == pytest.approx([0, 0.02, 0.8], abs=1e-15)
    assert r.home_orientation == (1, 0, 0, 0)
    assert [float(c) for c in r.home_position] == pytest.approx([0, 0.02, 1.045], abs=1e-15)
    data = yaml.safe_load((SHARED / "staubli_tx60.yaml").read_text())
    assert [j.limits for j in r.joints] == [tuple(j["limits"]) for j in data["joints"]]


def test_urdf_numbers_are_exact_decimals(tx60_urdf):
    r = load_urdf(tx60_urdf, "base_link", "flange")
    for j in r.joints:
        for c in j.axis + j.point:
            assert isinstance(c, (sp.Integer, sp.Rational)), c
    for c in r.home_position + r.home_orientation:
        assert isinstance(c, (sp.Integer, sp.Rational)), c
    assert abs(float(r.joints[2].point[2]) - 0.665) < 1e-15


def test_urdf_continuous_prismatic_and_defaults(tmp_path):
    p = write(tmp_path, "mixed.urdf", """\
    <robot name="mixed">
      <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
      <joint name="spin" type="continuous">
        <parent link="a"/><child link="b"/>
      </joint>
      <joint name="slide" type="prismatic">
        <parent link="b"/><child link="c"/>
        <origin xyz="0.5 0 0"/>
        <axis xyz="0 3 4"/>
        <limit lower="-0.1" upper="0.4" effort="1" velocity="1"/>
      </joint>
      <joint name="tool" type="fixed">
        <parent link="c"/><child link="d"/>
        <origin rpy="0 0 0.25"/>
      </joint>
    </robot>
    """)
    r = load_urdf(p, "a", "d")
    assert [j.type for j in r.joints] == ["revolute", "prismatic"]
    assert r.joints[0].axis == (1, 0, 0) and r.joints[0].point == (0, 0, 0)  # default axis, no origin
    assert r.joints[0].limits is None  # continuous
    assert r.joints[1].axis == (0, sp.Rational("0.6"), sp.Rational("0.8"))
    assert r.joints[1].limits == (-0.1, 0.4)
    w, x, y, z = (float(c) for c in r.home_orientation)
    assert (w, x, y) == pytest.approx((math.cos(0.125), 0, 0), abs=1e-15)
    assert z == pytest.approx(math.sin(0.125), abs=1e-15)
    # FK of the prismatic joint: translation along the normalised axis
    T = poe_fk(*robot_arrays(r), [0.0, 0.2])
    assert T[:3, 3] == pytest.approx([0.5, 0.12, 0.16], abs=1e-15)


def test_urdf_home_quaternion_w_nonnegative(tmp_path):
    # a rotation by nearly 2*pi about z: the naive quaternion would have w < 0
    p = write(tmp_path, "flip.urdf", f"""\
    <robot name="flip">
      <link name="a"/><link name="b"/><link name="c"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
      <joint name="f" type="fixed"><parent link="b"/><child link="c"/>
        <origin rpy="{PI} 0 {PI}"/></joint>
    </robot>
    """)
    r = load_urdf(p, "a", "c")
    q = [float(c) for c in r.home_orientation]
    assert q[0] >= 0
    R = quat_matrix(*q)
    assert R == pytest.approx(np.diag([-1.0, 1.0, -1.0]), abs=1e-12)
    assert r.home_orientation == (0, 0, 1, 0)


def test_urdf_home_quaternion_sign_large_angle(tmp_path):
    # Rx(-2.5): trace < 0, the quaternion from the largest diagonal comes out with w < 0
    p = write(tmp_path, "big.urdf", """\
    <robot name="big">
      <link name="a"/><link name="b"/><link name="c"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
      <joint name="f" type="fixed"><parent link="b"/><child link="c"/>
        <origin rpy="-2.5 0 0"/></joint>
    </robot>
    """)
    q = [float(c) for c in load_urdf(p, "a", "c").home_orientation]
    assert q == pytest.approx([math.cos(1.25), -math.sin(1.25), 0, 0], abs=1e-15)


# --- URDF errors -------------------------------------------------------------

def urdf_error(path, base, tip, *words):
    return assert_error(lambda p: load_urdf(p, base, tip), path, *words)


def test_urdf_error_base_missing(ur5_urdf):
    urdf_error(ur5_urdf, "base_lnk", "tool0", "base link 'base_lnk'", "not found", "base_link")


def test_urdf_error_tip_missing(ur5_urdf):
    urdf_error(ur5_urdf, "base_link", "tool1", "tip link 'tool1'", "not found", "tool0")


def test_urdf_error_no_chain(tx60_urdf, ur5_urdf):
    # camera (branch off link_3) and link_4 (the arm) are unrelated branches
    urdf_error(tx60_urdf, "camera", "link_6", "no chain", "'camera'", "'link_6'")
    # tip above base
    urdf_error(ur5_urdf, "tool0", "base_link", "no chain")
    # ee_link and tool0 are siblings
    urdf_error(ur5_urdf, "ee_link", "tool0", "no chain")


def test_urdf_error_only_fixed_joints(ur5_urdf):
    urdf_error(ur5_urdf, "wrist_3_link", "tool0", "no moving joint")
    urdf_error(ur5_urdf, "tool0", "tool0", "no moving joint")


def two_joint_urdf(tmp_path, joint2, name="bad.urdf"):
    return write(tmp_path, name, f"""\
    <robot name="bad">
      <link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
      {joint2}
    </robot>
    """)


J2_OK = ('<joint name="j2" type="revolute"><parent link="b"/><child link="c"/>'
         '<origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1"/></joint>')


def test_urdf_two_joint_template_loads(tmp_path):
    r = load_urdf(two_joint_urdf(tmp_path, J2_OK), "a", "c")
    assert r.n == 2 and r.joints[1].point == (0, 0, 2)


@pytest.mark.parametrize("old, new, words", [
    ('type="revolute"', 'type="floating"', ["joint 'j2'", "unsupported joint type 'floating'"]),
    ('type="revolute"', 'type="planar"', ["joint 'j2'", "unsupported joint type 'planar'"]),
    ('type="revolute"', 'type="ball"', ["joint 'j2'", "unknown joint type 'ball'"]),
    (' type="revolute"', '', ["joint 'j2'", "missing joint type"]),
    ('<parent link="b"/>', '', ["joint 'j2'", "missing <parent"]),
    ('<child link="c"/>', '', ["joint 'j2'", "missing <child"]),
    ('<child link="c"/>', '<child link="zz"/>', ["joint 'j2'", "'zz'", "not a <link>"]),
    ('axis xyz="0 1 0"', 'axis xyz="0 0 0"', ["joint 'j2'", "zero"]),
    ('axis xyz="0 1 0"', 'axis xyz="0 nan 1"', ["joint 'j2'", "non-finite", "axis"]),
    ('axis xyz="0 1 0"', 'axis xyz="0 1"', ["joint 'j2'", "malformed axis xyz"]),
    ('origin xyz="0 0 1"', 'origin xyz="0 0 inf"', ["joint 'j2'", "non-finite", "origin xyz"]),
    ('rpy="0 0 0"', 'rpy="0 0 x"', ["joint 'j2'", "malformed origin rpy"]),
    ('rpy="0 0 0"', 'rpy="0, 0, 0"', ["joint 'j2'", "malformed origin rpy"]),
    ('lower="-1"', 'lower="low"', ["joint 'j2'", "malformed limit lower"]),
    ('lower="-1" upper="1"', 'lower="1" upper="-1"', ["j2", "lower <= upper"]),
])
def test_urdf_joint_errors(tmp_path, old, new, words):
    assert old in J2_OK
    p = two_joint_urdf(tmp_path, J2_OK.replace(old, new, 1))
    urdf_error(p, "a", "c", *words)


def test_urdf_floating_joint_outside_chain_is_fine(tmp_path):
    extra = J2_OK + ('<link name="d"/><joint name="free" type="floating">'
                     '<parent link="a"/><child link="d"/></joint>')
    r = load_urdf(two_joint_urdf(tmp_path, extra), "a", "c")
    assert r.n == 2


def test_urdf_error_malformed_xml(tmp_path):
    p = write(tmp_path, "broken.urdf", UR5_URDF.replace("</robot>", "</robt>"))
    urdf_error(p, "base_link", "tool0", "not valid XML")
    p2 = write(tmp_path, "truncated.urdf", UR5_URDF[:200])
    urdf_error(p2, "base_link", "tool0", "not valid XML")
    p3 = write(tmp_path, "notrobot.urdf", "<sdf><model name='x'/></sdf>")
    urdf_error(p3, "base_link", "tool0", "not a URDF", "<sdf>")


def test_urdf_error_unreadable(tmp_path):
    urdf_error(tmp_path / "missing.urdf", "a", "b", "cannot read")


def test_urdf_error_link_with_two_parents(tmp_path):
    dup = J2_OK + ('<joint name="j3" type="fixed"><parent link="a"/><child link="c"/></joint>')
    urdf_error(two_joint_urdf(tmp_path, dup), "a", "c", "joint 'j3'", "already the child")


def test_unparseable_expression_is_a_clean_error(tmp_path):
    from derive.loaders import load
    from derive.robot import RobotError
    f = tmp_path / "bad_expr.yaml"
    f.write_text('name: x\njoints:\n  - {name: j1, type: revolute, axis: [0, 0, "np.float64(1)"], '
                 'point: [0, 0, 0]}\nhome: {position: [0, 0, 0]}\n')
    with pytest.raises(RobotError) as e:
        load(str(f))
    msg = str(e.value)
    assert str(f) in msg and "joint 1" in msg and "np.float64" in msg and "not a number, a parameter or an allowed function" in msg

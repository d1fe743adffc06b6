"""The geometry cleaner (derive/geometry.py): round-off snapped before derivation.

* single values: angles, unit vectors, lengths snapped only within the
  documented tolerances, never a genuine calibration offset;
* a URDF written here with 11-digit π (as example-robot-data writes it) gives
  the same generated code and op counts as the same arm written with
  full-precision π; ``--exact-geometry`` keeps the round-off (more ops);
* a D-H file with ``alpha: 1.57079632679`` gives the same arm as ``pi/2``;
* real URDFs (example-robot-data's Kinova j2s6s200 and Tiago arm): FK of the
  cleaned model matches Pinocchio to 1e-9 (the snaps move the geometry by
  far less), FK with ``--exact-geometry`` to round-off;
* ``--explain`` lists the snaps.
"""
from __future__ import annotations

import contextlib
import importlib.metadata
import io
import math
import re

import numpy as np
import pytest
import sympy as sp

from derive import geometry, loaders
from derive.commands.cli import main
from derive.genmod import import_module


# ---------------------------------------------------------------------------
# single values

def test_snap_angle():
    assert geometry.snap_angle(1.57079632679) == sp.pi / 2
    assert geometry.snap_angle(-3.14159265359) == -sp.pi
    assert geometry.snap_angle(0.523598775598) == sp.pi / 6
    assert geometry.snap_angle(0.261799387799) == sp.pi / 12
    assert geometry.snap_angle(math.pi / 2 + 2e-9) is None  # beyond the tolerance
    assert geometry.snap_angle(0.006) is None               # a calibration offset
    assert geometry.snap_angle(1.1344640138) is None         # 65 degrees: not a multiple of 15


def _is_unit(v):
    return abs(sum(float(c) ** 2 for c in v) - 1) < 1e-15


def test_snap_unit():
    assert geometry.snap_unit((4.9e-12, -1.0, 0.0)) == (0, -1, 0)
    h = math.sqrt(0.5)
    assert geometry.snap_unit((h + 1e-12, h - 1e-12, 0.0)) == (sp.sqrt(2) / 2, sp.sqrt(2) / 2, 0)
    assert geometry.snap_unit((0.5, -math.sqrt(3) / 2 + 3e-13, 0.0)) == (sp.Rational(1, 2), -sp.sqrt(3) / 2, 0)
    # an axis tilted by a calibration offset is left alone
    t = 0.006
    assert geometry.snap_unit((0.0, math.sin(t), math.cos(t))) is None
    # a zero snaps, the rest is rescaled to stay unit and moves by less than the tolerance
    v = (1e-11, 0.6, 0.8)
    s = geometry.snap_unit(v)
    assert s[0] == 0 and _is_unit(s)
    assert max(abs(float(a) - b) for a, b in zip(s, v)) < 1e-10
    # components that are special one by one but not together: only zeros snap
    s = geometry.snap_unit((0.5 + 1e-12, 0.5, math.sqrt(0.5)))
    assert s is None or _is_unit(s)


def test_clean_length():
    assert geometry.clean_length(sp.Rational("1.0000000000000004"), 1.0) == 1
    assert geometry.clean_length(sp.Rational("0.30000000000000004"), 1.0) == sp.Rational(3, 10)
    assert geometry.clean_length(sp.Rational("0.27549999999999997"), 1.0) == sp.Rational("0.2755")
    assert geometry.clean_length(sp.Rational("3e-14"), 0.5) == 0  # below 1e-12 x L
    assert geometry.clean_length(sp.Rational("3e-12"), 0.5) is None
    # genuine numbers stay as written
    for text in ("0.1234567890123", "0.0004", "0.15505", "1e-7"):
        assert geometry.clean_length(sp.Rational(text), 1.0) is None, text
    assert geometry.clean_length(sp.Symbol("l1"), 1.0) is None


# ---------------------------------------------------------------------------
# a URDF with 11-digit pi against the same arm with full-precision pi

def arm_urdf(half_pi: str, pi: str, sixth_pi: str) -> str:
    """A 6R arm with joints 1, 2 intersecting and a spherical wrist, every
    frame turned by multiples of pi/2 (the tool by pi/6 too)."""
    j = [
        ("j1", "base", "l1", "0 0 0.3", "0 0 0"),
        ("j2", "l1", "l2", "0 0 0", f"{half_pi} 0 0"),
        ("j3", "l2", "l3", "0.4 0 0", f"0 0 {half_pi}"),
        ("j4", "l3", "l4", "0.05 0.35 0", f"-{half_pi} 0 0"),
        ("j5", "l4", "l5", "0 0 0", f"{half_pi} 0 {pi}"),
        ("j6", "l5", "l6", "0 0 0", f"-{half_pi} 0 0"),
    ]
    out = ['<?xml version="1.0"?>', '<robot name="roundoff_arm">']
    for link in ("base", "l1", "l2", "l3", "l4", "l5", "l6", "tool"):
        out.append(f'  <link name="{link}"/>')
    for name, parent, child, xyz, rpy in j:
        out.append(f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                   f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="0 0 1"/>'
                   f'<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')
    out.append(f'  <joint name="tool_joint" type="fixed"><parent link="l6"/><child link="tool"/>'
               f'<origin xyz="0 0 0.1" rpy="{sixth_pi} 0 {half_pi}"/></joint>')
    out.append("</robot>")
    return "\n".join(out) + "\n"


ROUNDED = ("1.57079632679", "3.14159265359", "0.523598775598")  # as example-robot-data writes them
FULL = tuple(repr(x) for x in (math.pi / 2, math.pi, math.pi / 6))


def _derive(args):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(args)
    assert rc == 0
    return out.getvalue()


def _counts(table: str) -> dict:
    rows = {}
    for line in table.splitlines():
        m = re.match(r"\s+((?:fk|ik)_\w+)\s+((?:\d+\s*)+)$", line)
        if m:
            rows[m.group(1)] = tuple(int(x) for x in m.group(2).split())
    return rows


def _code(path):
    """The generated file without its banner lines (they name the input file)."""
    return "\n".join(line for line in path.read_text().splitlines() if "regenerate with" not in line)


def test_urdf_11_digit_pi_same_code_as_exact(tmp_path):
    files = {}
    for tag, values in (("rounded", ROUNDED), ("full", FULL)):
        p = tmp_path / tag / "arm.urdf"
        p.parent.mkdir()
        p.write_text(arm_urdf(*values))
        files[tag] = p
    args = ["--base", "base", "--tip", "tool", "--name", "roundoff_arm", "--forms", "poe", "-q"]
    tables = {tag: _derive([str(p), "--out", str(p.parent / "out"), *args]) for tag, p in files.items()}
    counts = {tag: _counts(t) for tag, t in tables.items()}
    assert set(counts["rounded"]) == {"fk_poe", "ik_poe"}
    assert counts["rounded"] == counts["full"]
    for ext in ("py", "c", "h"):
        a = files["rounded"].parent / "out" / "roundoff_arm" / f"roundoff_arm.{ext}"
        b = files["full"].parent / "out" / "roundoff_arm" / f"roundoff_arm.{ext}"
        assert _code(a) == _code(b), ext
    # the rounded file taken as written keeps the round-off: more operations
    raw = _counts(_derive([str(files["rounded"]), "--out", str(tmp_path / "raw"), *args,
                           "--exact-geometry", "--no-ik"]))
    assert raw["fk_poe"][0] > counts["rounded"]["fk_poe"][0]
    assert "--exact-geometry" in (tmp_path / "raw" / "roundoff_arm" / "roundoff_arm.c").read_text()


def _chain_fk_urdf(text: str, base: str, tip: str, q):
    """FK straight from URDF text (an independent reading: Trans · Rz Ry Rx ·
    Rot(axis, q) per joint, in float64 as written), for one q vector."""
    import xml.etree.ElementTree as ET
    root = ET.fromstring(text)
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain, link = [], tip
    while link != base:
        j = by_child[link]
        chain.append(j)
        link = j.find("parent").get("link")
    T, k = np.eye(4), 0
    for j in reversed(chain):
        o = j.find("origin")
        xyz = [float(v) for v in o.get("xyz").split()]
        r, p, y = (float(v) for v in o.get("rpy").split())
        def rot(axis, t):
            a = np.asarray(axis, float) / np.linalg.norm(axis)
            K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K
        A = np.eye(4)
        A[:3, :3] = rot([0, 0, 1], y) @ rot([0, 1, 0], p) @ rot([1, 0, 0], r)
        A[:3, 3] = xyz
        T = T @ A
        if j.get("type") != "fixed":
            B = np.eye(4)
            B[:3, :3] = rot([0, 0, 1], q[k])
            T = T @ B
            k += 1
    return T


def _max_err(A, B):
    return max(np.abs(A[..., :3, :3] - B[..., :3, :3]).max(), np.abs(A[..., :3, 3] - B[..., :3, 3]).max())


def test_urdf_cleaned_fk_matches_file_to_tolerance(tmp_path):
    """The cleaned arm differs from the file by the snaps alone (about 5e-12
    rad per joint): FK agrees with an FK read straight from the file to 1e-9,
    and the file taken as written agrees to 2e-12 (the loader rounds cos and
    sin values within 1e-12 of 0 or 1, such as sin(3.14159265359))."""
    text = arm_urdf(*ROUNDED)
    p = tmp_path / "arm.urdf"
    p.write_text(text)
    rng = np.random.default_rng(1)
    Q = rng.uniform(-3, 3, (200, 6))
    want = np.array([_chain_fk_urdf(text, "base", "tool", q) for q in Q])
    errs = {}
    for flag in ((), ("--exact-geometry",)):
        out = tmp_path / ("raw" if flag else "clean")
        _derive([str(p), "--base", "base", "--tip", "tool", "--name", "roundoff_arm", "--out", str(out), "--no-ik",
                 "--forms", "poe,dualquat", "-q", *flag])
        mod = import_module(out / "roundoff_arm" / "roundoff_arm.py")
        errs[flag] = max(_max_err(mod.fk_matrix(Q, form), want) for form in mod.FORMS)
    print(errs)
    assert errs[()] <= 1e-9
    # as written, up to the loader's own 1e-12 snap of cos/sin values to 0 and 1
    assert errs[("--exact-geometry",)] <= 2e-12
    assert errs[()] > errs[("--exact-geometry",)]  # the snap did change the geometry


def test_explain_lists_snaps(tmp_path):
    p = tmp_path / "arm.urdf"
    p.write_text(arm_urdf(*ROUNDED))
    text = _derive([str(p), "--base", "base", "--tip", "tool", "--explain", "-q"])
    assert "geometry cleaner" in text
    assert "joint 'j2': origin rpy[0] 1.57079632679 -> pi/2 (diff 4.9e-12)" in text
    assert "joint 'tool_joint': origin rpy[0] 0.523598775598 -> pi/6" in text
    robot = loaders.load(str(p), base="base", tip="tool")
    assert len(robot.snaps) == len(re.findall(r"^    .* -> .*\(diff ", text, re.M))
    assert all(s.diff <= geometry.ANGLE_TOL for s in robot.snaps)
    raw = _derive([str(p), "--base", "base", "--tip", "tool", "--explain", "--exact-geometry", "-q"])
    assert "geometry cleaner" not in raw
    assert loaders.load(str(p), base="base", tip="tool", exact_geometry=True).snaps == ()


DH_ARM = """
name: dh_roundoff
dh:
  convention: standard
  joints:
    - {{name: j1, d: 0.3, a: 0, alpha: {a}}}
    - {{name: j2, d: 0, a: 0.4, alpha: 0, offset: {a}}}
    - {{name: j3, d: 0, a: 0.05, alpha: {a}}}
    - {{name: j4, d: 0.35, a: 0, alpha: {na}}}
    - {{name: j5, d: 0, a: 0, alpha: {a}}}
    - {{name: j6, d: 0.1, a: 0, alpha: 0}}
"""


def test_dh_file_round_off_snapped(tmp_path):
    robots = {}
    for tag, a, na in (("rounded", "1.57079632679", "-1.57079632679"), ("exact", "'pi/2'", "'-pi/2'")):
        p = tmp_path / f"{tag}.yaml"
        p.write_text(DH_ARM.format(a=a, na=na))
        robots[tag] = loaders.load(str(p))
    r, e = robots["rounded"], robots["exact"]
    assert [row.alpha for row in r.dh.rows] == [row.alpha for row in e.dh.rows]
    assert [j.axis for j in r.joints] == [j.axis for j in e.joints]
    assert [j.point for j in r.joints] == [j.point for j in e.joints]
    assert r.home_orientation == e.home_orientation
    assert {s.field for s in r.snaps} == {"alpha", "offset"} and not e.snaps


# ---------------------------------------------------------------------------
# real URDFs from example-robot-data, against Pinocchio

def _erd_robots():
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    d = dist.locate_file("cmeel.prefix/share/example-robot-data/robots")
    if not d.is_dir():
        pytest.skip(f"example-robot-data has no {d}")
    return d


REAL = {
    "kinova": ("kinova_description/robots/kinova.urdf", "base", "j2s6s200_end_effector"),
    "tiago": ("tiago_description/robots/tiago.urdf", "torso_lift_link", "arm_7_link"),
}


def _pin_fk(path, base, tip, joint_names, Q):
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    fb, ft = model.getFrameId(base), model.getFrameId(tip)
    out = []
    for q in Q:
        x = pin.neutral(model)
        for name, v in zip(joint_names, q):
            jm = model.joints[model.getJointId(name)]
            if jm.nq == 2:  # continuous: (cos, sin)
                x[jm.idx_q], x[jm.idx_q + 1] = math.cos(v), math.sin(v)
            else:
                x[jm.idx_q] = v
        pin.framesForwardKinematics(model, data, x)
        out.append((data.oMf[fb].inverse() * data.oMf[ft]).homogeneous)
    return np.array(out)


@pytest.mark.parametrize("arm", sorted(REAL))
def test_real_urdf_cleaned_fk_matches_pinocchio(tmp_path, arm):
    rel, base, tip = REAL[arm]
    path = _erd_robots() / rel
    pytest.importorskip("pinocchio")
    robot = loaders.load(str(path), base=base, tip=tip)
    assert robot.snaps and max(s.diff for s in robot.snaps) <= geometry.ANGLE_TOL
    rng = np.random.default_rng(2)
    Q = rng.uniform(-2, 2, (100, robot.n))
    want = _pin_fk(path, base, tip, [j.name for j in robot.joints], Q)
    errs = {}
    for flag in ((), ("--exact-geometry",)):
        out = tmp_path / ("raw" if flag else "clean")
        _derive([str(path), "--base", base, "--tip", tip, "--out", str(out), "--no-ik",
                 "--forms", "poe,dualquat", "-q", *flag])
        mod = import_module(out / robot.c_name / f"{robot.c_name}.py")
        errs[flag] = max(_max_err(mod.fk_matrix(Q, form), want) for form in mod.FORMS)
    assert errs[()] <= 1e-9, errs
    assert errs[("--exact-geometry",)] <= 1e-12, errs

"""Every script in examples/ run as a user runs it (a subprocess, a temporary
output directory), its output checked against something independent: the
reference FK (tests/reference.py), pinocchio's FK of the URDF, the operators
counted in the emitted C text (tests/cbuild.py)."""
import os
import re
import runpy
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import cbuild
import reference as ref

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
KEYS = ("mul", "add", "neg", "div", "sqrt", "trig")


def run(args, cwd=REPO):
    env = dict(os.environ, PYTHONPATH=str(REPO))  # this checkout's derive, not an installed one
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    return proc.stdout


def count_rows(text, n_labels):
    """The rows of a printed count table: (labels...) -> {mul: ..., ...}."""
    rows = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == n_labels + len(KEYS) and all(p.isdigit() for p in parts[n_labels:]):
            rows[tuple(parts[:n_labels])] = dict(zip(KEYS, map(int, parts[n_labels:])))
    return rows


def c_counts(c_file, fn):
    f = {f.name: f for f in cbuild.c_functions(Path(c_file).read_text())}[fn]
    return {k: f.counted[k] for k in KEYS}


def test_chapter5_thesis_arm(tmp_path):
    out = run([sys.executable, str(EXAMPLES / "chapter5_thesis_arm.py"), str(tmp_path)])
    # the printed sympy pose, read back, against the reference FK with other lengths
    names = ("x", "y", "z", "qw", "qx", "qy", "qz")
    lines = (tmp_path / "pose_dualquat.txt").read_text().splitlines()
    assert len(lines) == 7
    for name, line in zip(names, lines):
        assert f"{name} = {line}" in out
    q = sp.symbols("q1:7", real=True)
    ls = sp.symbols("l0 l1 l2", real=True)
    loc = {str(s): s for s in (*q, *ls)}
    f = sp.lambdify((q, ls), [sp.parse_expr(t, local_dict=loc) for t in lines], "numpy")
    rng = np.random.default_rng(5)
    for lengths in ((0.375, 0.29, 0.31), (0.7, 0.2, 1.3)):
        r = ref.load_robot("thesis_arm", params=dict(zip(("l0", "l1", "l2"), lengths)))
        for qv in rng.uniform(-3, 3, (20, 6)):
            got = np.array(f(qv, lengths), dtype=float)
            ref.assert_poses_close(got[None], r.fk(qv[None]), 1e-12, "thesis_arm", q=qv[None])
    tex = (tmp_path / "fk_dualquat.tex").read_text()
    assert "\\begin{align" in tex and tex.strip() in out
    assert all(f"l_{{{i}}}" in tex for i in range(3))
    # the numeric counts are those of the emitted C (generated/ is checked in and golden)
    rows = count_rows(out, 2)
    c_file = REPO / "generated" / "thesis_arm" / "thesis_arm.c"
    for form in ("dh", "poe", "quaternion", "dualquat"):
        assert rows[(form, "numeric")] == c_counts(c_file, f"thesis_arm_fk_{form}"), form
    # the symbolic ones are those of the symbolic C the example wrote
    sym_c = tmp_path / "thesis_arm" / "thesis_arm.c"
    assert "const double p[]" in sym_c.read_text()
    for form in ("poe", "quaternion", "dualquat"):
        assert rows[(form, "symbolic")] == c_counts(sym_c, f"thesis_arm_fk_{form}"), form
    assert ("dh", "symbolic") not in rows
    # the seed's point (chapter 5): the dual quaternions need the fewest multiplications
    for kind in ("numeric", "symbolic"):
        muls = {f: c["mul"] for (f, k), c in rows.items() if k == kind}
        assert min(muls, key=muls.get) == "dualquat", muls


def ur5_urdf():
    import importlib.metadata
    try:
        files = importlib.metadata.distribution("example-robot-data").files or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    for f in files:
        if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
            return Path(f.locate())
    return None


def test_urdf_ik_path(tmp_path):
    urdf = ur5_urdf()
    if urdf is None:
        pytest.skip("example-robot-data (ur_description's URDF) not installed")
    pin = pytest.importorskip("pinocchio")
    run([sys.executable, str(EXAMPLES / "urdf_ik_path.py"), str(tmp_path)])
    data = np.loadtxt(tmp_path / "path.csv", delimiter=",")
    target, qs = data[:, :7], data[:, 7:]
    assert len(data) > 50
    # pinocchio's FK of the URDF at the solved angles reaches every target
    model = pin.buildModelFromUrdf(str(urdf))
    frame = model.getFrameId("tool0")
    base = model.getFrameId("base_link")
    mdata = model.createData()
    for tv, qv in zip(target, qs):
        pin.framesForwardKinematics(model, mdata, qv)
        T = mdata.oMf[base].inverse() * mdata.oMf[frame]
        got = ref.matrix_to_pose(T.homogeneous)
        ref.assert_poses_close(got[None], tv[None], 1e-9, "ur5 urdf", q=qv[None])
    # the path is a circle of the tool: radius 0.1 m about its start, one orientation
    centre = target[0, :3] + np.array([0, 0, 0.1])
    assert np.allclose(np.linalg.norm(target[:, :3] - centre, axis=1), 0.1)
    assert np.allclose(target[:, 3:], target[0, 3:])
    # each step takes the solution nearest the previous one among all 8 branches
    import importlib.util
    spec = importlib.util.spec_from_file_location("ur5_urdf_ex", tmp_path / "ur5_urdf" / "ur5_urdf.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    prev = np.concatenate([[[0.3, -1.2, 1.4, -1.6, -1.4, 0.2]], qs[:-1]])
    sol = mod.ik(target)
    wrapped = sol.q - prev[:, None, :]
    wrapped = (wrapped + np.pi) % (2 * np.pi) - np.pi       # each angle's nearest 2 pi copy
    best = np.where(sol.valid, np.abs(wrapped).max(axis=2), np.inf).min(axis=1)
    assert np.allclose(np.abs(qs - prev).max(axis=1), best, atol=1e-9)
    assert best.max() < 0.1  # a smooth path: no branch switch


def test_c_program(tmp_path):
    if shutil.which("make") is None or shutil.which(cbuild.CC) is None:
        pytest.skip("make or cc not found")
    src = EXAMPLES / "c_program"
    proc = subprocess.run(["make", f"BUILD={tmp_path}", f"CC={cbuild.CC}",
                           "CFLAGS=" + " ".join(cbuild.CFLAGS)], cwd=src,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "warning" not in (proc.stdout + proc.stderr).lower()
    r = ref.load_robot("staubli_tx60")
    for qv in r.sample(3, seed=11):
        out = subprocess.run([str(tmp_path / "tx60_ik"), *(f"{x:.17g}" for x in qv)], capture_output=True,
                             text=True, check=True).stdout
        sols = [np.array(line.split(":")[1].split(), dtype=float)
                for line in out.splitlines() if line.startswith("solution")]
        assert len(sols) >= 2
        want = r.fk(qv[None])
        for s in sols:
            ref.assert_poses_close(r.fk(s[None]), want, 1e-9, "tx60 C", q=s[None])
        near = np.array(re.search(r"nearest:(.*)", out).group(1).split(), dtype=float)
        assert np.abs(near - qv).max() < 1e-9  # the seed itself is a solution


def test_compare_formulations(tmp_path):
    out = run([sys.executable, str(EXAMPLES / "compare_formulations.py"), str(tmp_path)])
    arm = runpy.run_path(str(EXAMPLES / "compare_formulations.py"))  # the description, not main
    name = arm["NAME"]
    rows = count_rows(out, 1)
    assert {f for (f,) in rows} == {"dh", "poe", "quaternion", "dualquat"}
    c_file = tmp_path / name / f"{name}.c"
    for (form,), counts in rows.items():
        assert counts == c_counts(c_file, f"{name}_fk_{form}"), form
    # the generated FK against the reference PoE of the axes as the example gives them
    vals = arm["LENGTHS"]
    num = lambda v: ref.safe_eval(v, vals)  # noqa: E731
    joints = [ref.Joint(f"j{i}", "revolute", np.array(a, float), np.array([num(c) for c in p]))
              for i, (a, p) in enumerate(zip(arm["AXES"], arm["POINTS"]))]
    M = np.eye(4)
    M[:3, 3] = [num(c) for c in arm["HOME"]]
    import importlib.util
    spec = importlib.util.spec_from_file_location(f"{name}_ex", tmp_path / name / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    Q = np.random.default_rng(2).uniform(-3, 3, (200, 6))
    want = ref.matrix_to_pose(ref.fk_poe(joints, M, Q))
    for form in mod.FORMS:
        ref.assert_poses_close(mod.fk(Q, form), want, 1e-12, form, q=Q)

"""FK of arms that are not shipped: prismatic joints, skew axes given non-unit in
URDF-like fashion, a 7-joint chain with random axes, a home rotation — NumPy
and compiled C against the independent reference (tests/reference.py)."""
import importlib.util

import numpy as np
import pytest

from derive.commands.cli import main

import cbuild
import reference as ref

SCARA = """
name: scara_p
parameters: {h: 0.4, a: 0.3}
joints:
  - {name: j1, type: revolute, axis: [0, 0, 1], point: [0, 0, 0]}
  - {name: j2, type: revolute, axis: [0, 0, 1], point: [a, 0, 0]}
  - {name: j3, type: prismatic, axis: [0, 0, -1], point: [0.55, 0, h]}
  - {name: j4, type: revolute, axis: [0, 0.6, 0.8], point: [0.55, 0.1, h]}
home: {position: [0.55, 0, h], orientation: [0.5, 0.5, 0.5, 0.5]}
"""


def random_arm(seed, n=7):
    rng = np.random.default_rng(seed)
    lines = [f"name: random7_{seed}", "joints:"]
    for i in range(n):
        d = rng.normal(size=3)
        d = [float(x) for x in d / np.linalg.norm(d)]
        p = [float(x) for x in rng.uniform(-0.5, 0.5, size=3)]
        kind = "prismatic" if i == 3 else "revolute"
        lines.append(f"  - {{name: j{i + 1}, type: {kind}, axis: [{d[0]!r}, {d[1]!r}, {d[2]!r}], "
                     f"point: [{p[0]!r}, {p[1]!r}, {p[2]!r}]}}")
    q = rng.normal(size=4)
    q = [float(x) for x in q / np.linalg.norm(q) * np.sign(q[0])]
    t = [float(x) for x in rng.uniform(-1, 1, size=3)]
    lines.append(f"home: {{position: [{t[0]!r}, {t[1]!r}, {t[2]!r}], "
                 f"orientation: [{q[0]!r}, {q[1]!r}, {q[2]!r}, {q[3]!r}]}}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("text", [SCARA, random_arm(3), random_arm(11)], ids=["scara_p", "random7_3", "random7_11"])
def test_fk_matches_reference(tmp_path, text):
    robot_file = tmp_path / "arm.yaml"
    robot_file.write_text(text)
    assert main([str(robot_file), "--out", str(tmp_path), "-q"]) == 0
    r = ref.load_robot(robot_file)
    name = next(p for p in tmp_path.iterdir() if p.is_dir()).name
    d = tmp_path / name
    spec = importlib.util.spec_from_file_location(f"gen_{name}", d / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert not hasattr(mod, "ik")  # no closed-form family: FK only
    rng = np.random.default_rng(0)
    Q = rng.uniform(-2, 2, (500, mod.N_JOINTS))
    want = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, Q))
    so = cbuild.compile_shared(d / f"{name}.c", tmp_path / "build")
    c = cbuild.CSolver(so, name, mod.N_JOINTS)
    for form in mod.FORMS:
        assert ref.max_pose_error(mod.fk(Q, form), want) <= 1e-12, form
        assert ref.max_pose_error(c.fk(Q, form), want) <= 1e-12, form

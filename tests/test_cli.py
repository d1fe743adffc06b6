"""The command line: banners regenerate what they say, --forms restricts IK too,
--explain succeeds for FK-only arms."""
from __future__ import annotations

import ast
import shlex

from derive.commands.cli import main

URDF = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/><link name="l1"/><link name="left_tool"/><link name="right_tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="left_tool"/>
    <origin xyz="0.2 0.1 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l1"/><child link="right_tool"/>
    <origin xyz="0.2 -0.1 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


def _regenerate_command(py_file):
    line = ast.get_docstring(ast.parse(py_file.read_text())).splitlines()[0]
    return shlex.split(line.split("regenerate with `", 1)[1].rsplit("`", 1)[0])


def test_banner_command_regenerates_the_same_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "arm.urdf").write_text(URDF)
    runs = [["arm.urdf", "--base", "base", "--tip", "right_tool", "--name", "two_right", "--forms", "poe,dh"],
            ["staubli_tx60", "--forms", "poe", "--no-ik"]]
    for argv in runs:
        assert main([*argv, "--out", "a", "-q"]) == 0
        (gen,) = [p for p in (tmp_path / "a").iterdir() if p.is_dir()]
        cmd = _regenerate_command(next(gen.glob("*.py")))
        assert cmd[0] == "derive" and cmd[1:] == argv
        assert main([*cmd[1:], "--out", "b", "-q"]) == 0
        for f in gen.iterdir():
            assert (tmp_path / "b" / gen.name / f.name).read_bytes() == f.read_bytes(), f.name
        for d in ("a", "b"):
            import shutil
            shutil.rmtree(tmp_path / d)


def test_forms_restricts_ik(tmp_path):
    from derive.genmod import import_module
    assert main(["thesis_arm", "--forms", "poe,quaternion", "--out", str(tmp_path), "-q"]) == 0
    py = tmp_path / "thesis_arm" / "thesis_arm.py"
    mod = import_module(py)
    assert mod.FORMS == ("poe", "quaternion") and mod.IK_FORMS == ("poe", "quaternion")
    c = (tmp_path / "thesis_arm" / "thesis_arm.c").read_text()
    assert "thesis_arm_ik_poe(" in c and "thesis_arm_ik_dualquat(" not in c


def test_explain_succeeds_for_fk_only_arms(capsys):
    assert main(["franka_panda", "--explain", "-q"]) == 0
    out = capsys.readouterr().out
    assert "axis structure of franka_panda" in out and "no IK plan" in out


def test_command_line_errors_are_one_line(capsys):
    import pytest
    for argv in ([], ["staubli_tx60", "--nosuch"], ["draw", "staubli_tx60", "--pose", "1,2"],
                 ["simulate", "nosuch"], ["bench", "--quick", "--nosuch"], ["accuracy", "-n", "x"],
                 ["tables", "--format", "docx"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        err = capsys.readouterr().err
        assert e.value.code == 2 and len(err.strip().splitlines()) == 1, (argv, err)
        assert err.startswith("derive") and "error:" in err

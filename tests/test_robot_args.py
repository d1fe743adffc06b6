"""One set of robot arguments for every command: ``ROBOT --base --tip --name``.

A URDF with --base/--tip works with ``derive``, ``accuracy``, ``bench``,
``simulate`` and ``draw``; two chains of one URDF get two names and two
output directories; the banner's regenerate line is the command as typed,
also for a URDF whose file name is a shipped robot's.  The TX60 URDF is the
one of test_loaders.py (rounded π, fixed joints, a side branch); one
generation of it is shared by the commands (genmod caches per process).
"""
from __future__ import annotations

import ast
import re
import shlex

import numpy as np
import pytest

import reference as ref
from derive.commands.cli import main
from test_loaders import TX60_URDF

TWO_ARMS = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/><link name="l1"/><link name="left_hand"/><link name="right_hand"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="left_j2" type="revolute"><parent link="l1"/><child link="left_hand"/>
    <origin xyz="0.2 0.1 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="right_j2" type="revolute"><parent link="l1"/><child link="right_hand"/>
    <origin xyz="0.2 -0.1 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""
TX60_ARGS = ["--base", "base_link", "--tip", "flange"]
TX60_NAME = "tx60_urdf_flange"          # <robot name>_<tip>


def banner_command(py_file):
    line = ast.get_docstring(ast.parse(py_file.read_text())).splitlines()[0]
    return shlex.split(line.split("regenerate with `", 1)[1].rsplit("`", 1)[0])


@pytest.fixture(scope="module")
def tx60_urdf(tmp_path_factory):
    p = tmp_path_factory.mktemp("urdf") / "tx60.urdf"
    p.write_text(TX60_URDF)
    return str(p)


def test_two_chains_of_one_urdf_two_directories(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ur5.urdf").write_text(TWO_ARMS)  # named like a shipped robot
    for tip in ("left_hand", "right_hand"):
        assert main(["ur5.urdf", "--base", "base", "--tip", tip, "--out", "out", "-q"]) == 0
    dirs = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert dirs == ["two_left_hand", "two_right_hand"]
    for side in ("left", "right"):
        d = tmp_path / "out" / f"two_{side}_hand"
        c = (d / f"two_{side}_hand.c").read_text()
        assert f"void two_{side}_hand_fk_dualquat(" in c
        # the banner is the command as typed: the URDF path, not the shipped ur5
        cmd = banner_command(d / f"two_{side}_hand.py")
        assert cmd == ["derive", "ur5.urdf", "--base", "base", "--tip", f"{side}_hand"]
        assert main([*cmd[1:], "--out", "again", "-q"]) == 0
        for f in d.iterdir():
            assert (tmp_path / "again" / d.name / f.name).read_bytes() == f.read_bytes()
    # the two chains differ where they should: the second joint's point
    from derive.genmod import import_module
    left = import_module(tmp_path / "out" / "two_left_hand" / "two_left_hand.py")
    right = import_module(tmp_path / "out" / "two_right_hand" / "two_right_hand.py")
    assert np.isclose(left.fk(np.zeros(2))[1], 0.1) and np.isclose(right.fk(np.zeros(2))[1], -0.1)


def test_name_option_wins(tmp_path):
    urdf = tmp_path / "two.urdf"
    urdf.write_text(TWO_ARMS)
    assert main([str(urdf), "--base", "base", "--tip", "left_hand", "--name", "lefty",
                 "--out", str(tmp_path / "out"), "-q", "--no-ik"]) == 0
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["lefty"]


@pytest.mark.parametrize("command", ["", "accuracy", "bench", "simulate single", "draw"])
def test_every_command_takes_the_robot_arguments(command, capsys):
    argv = command.split() + ["--help"]
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 0
    usage = capsys.readouterr().out
    for opt in ("--base", "--tip", "--name", "-q"):
        assert re.search(rf"\s{opt}\b", usage), (command, opt)


def test_a_urdf_without_base_and_tip_is_one_line(tmp_path, capsys):
    urdf = tmp_path / "two.urdf"
    urdf.write_text(TWO_ARMS)
    for cmd in ([], ["accuracy"], ["bench", "--quick"], ["draw", "--pose", "0.4,0,0.5,1,0,0,0"]):
        rc = main([*cmd[:1], str(urdf), *cmd[1:]])
        err = capsys.readouterr().err
        assert rc == 2 and "--base and --tip" in err and len(err.strip().splitlines()) == 1, cmd


def test_accuracy_of_a_urdf(tx60_urdf, capsys):
    assert main(["accuracy", tx60_urdf, *TX60_ARGS, "-n", "30", "-q"]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"# IK accuracy of {TX60_NAME}")
    summary = text.split("random joint vectors")[1]
    rows = re.findall(r"\| (\w+) \| ([0-9.e+-]+) \| [0-9.e+-]+ \| ([0-9.e+-]+) \| (\d+) \|", summary)
    assert {r[0] for r in rows} == {"dh", "poe", "quaternion", "dualquat"}
    for form, worst, residual, missing in rows:
        assert float(worst) < 1e-8 and float(residual) < 1e-8 and missing == "0", form


def test_draw_of_a_urdf(tx60_urdf, tmp_path, capsys):
    # a pose of the shipped TX60 (the same arm) at a generic joint vector
    r = ref.load_robot("staubli_tx60")
    pose = r.fk(np.array([0.3, -0.4, 1.1, 0.5, 0.7, -0.2]))
    png = tmp_path / "tx60.png"
    assert main(["draw", tx60_urdf, *TX60_ARGS, "--pose", ",".join(f"{v:.17g}" for v in pose),
                 "--out", str(png), "-q"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "8 valid IK solution(s)" in capsys.readouterr().out


def test_simulate_with_a_urdf(tx60_urdf, tmp_path, capsys):
    assert main(["simulate", "single", tx60_urdf, *TX60_ARGS, "--out", str(tmp_path),
                 "--steps", "10", "--frames", "2", "-q"]) == 0
    assert "worst pose error" in capsys.readouterr().out
    assert (tmp_path / "single.csv").is_file()


def test_bench_of_a_urdf(tx60_urdf, tmp_path, capsys):
    md = tmp_path / "BENCHMARKS.md"
    assert main(["bench", tx60_urdf, *TX60_ARGS, "--quick", "--out", str(tmp_path / "png"),
                 "--markdown", str(md), "-q"]) == 0
    text = md.read_text()
    assert f"<!-- derive bench {TX60_NAME}: begin -->" in text
    assert f"command: `derive bench {tx60_urdf} --base base_link --tip flange --quick" in text
    assert "| ik_poe |" in text and "| fk_dualquat |" in text
    assert sorted(p.name for p in (tmp_path / "png").iterdir()) == [
        f"{TX60_NAME}_fk_times.png", f"{TX60_NAME}_ik_times.png"]


def test_long_chain_names_stay_unique_and_short():
    from derive.loaders import chain_name
    from derive.robot import MAX_NAME
    assert chain_name("baxter", "left_hand") == "baxter_left_hand"
    long_robot = "r" * 60
    a, b = chain_name(long_robot, "left_gripper_tip"), chain_name(long_robot, "right_gripper_tip")
    assert a != b and len(a) == len(b) == MAX_NAME and a.startswith("r" * 50)

"""The public API (``import derive``): the sympy poses of ``derive.fk`` against
the independent numeric reference (tests/reference.py) for every formulation,
numeric and symbolic (the symbols substituted with values other than the
file's); the op counts against a recount of the emitted C text; ``derive.ik``
and ``derive.generate`` against what the command line writes."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
import sympy as sp

import cbuild
import derive
import reference as ref
from derive.robot import RobotError

N_Q = 2          # joint vectors per case: evaluating a Piecewise pose in sympy takes ~0.5 s
TOL = 1e-12

NUMERIC = [("thesis_arm", f) for f in ("dh", "poe", "quaternion", "dualquat")] + \
          [("ur5", f) for f in ("dh", "poe", "quaternion", "dualquat")] + \
          [("puma560", "dh"), ("franka_panda", "dualquat")]
#: the thesis arm with l0, l1, l2 as symbols (a D-H table derived from the axes
#: is numeric, so dh is not among its symbolic formulations)
SYMBOLIC = [("thesis_arm", f) for f in ("poe", "quaternion", "dualquat")]
OTHER_LENGTHS = {"l0": 0.52, "l1": 0.41, "l2": 0.23}


def evaluate(exprs, values: dict) -> np.ndarray:
    sub = {s: sp.Float(v, 17) for s, v in values.items()}
    return np.array([float(e.xreplace(sub)) for e in exprs])


@pytest.mark.parametrize("name,form", NUMERIC, ids=[f"{n}-{f}" for n, f in NUMERIC])
def test_fk_pose_matches_the_reference(name, form):
    d = derive.fk(derive.robot(name), form)
    r = ref.load_robot(name)
    assert len(d.q) == r.n and d.parameters == () and len(d.pose) == 7
    assert all(isinstance(e, sp.Basic) for e in d.pose)
    assert set().union(*(e.free_symbols for e in d.pose)) <= set(d.q)
    for q in r.sample(N_Q, seed=len(name) + len(form)):
        got = evaluate(d.pose, dict(zip(d.q, q)))
        ref.assert_poses_close(got, r.fk(q), TOL, f"{name} {form}", q)
        assert got[3] >= 0  # canonical sign


@pytest.mark.parametrize("name,form", SYMBOLIC, ids=[f"{n}-{f}" for n, f in SYMBOLIC])
def test_symbolic_fk_pose_matches_the_reference(name, form):
    d = derive.fk(name, form, symbolic=True)
    assert [s.name for s in d.parameters] == list(OTHER_LENGTHS)
    assert set().union(*(e.free_symbols for e in d.pose)) <= set(d.q) | set(d.parameters)
    lengths = {s: OTHER_LENGTHS[s.name] for s in d.parameters}
    r = ref.load_robot(name, params=OTHER_LENGTHS)
    for q in r.sample(N_Q, seed=7):
        got = evaluate(d.pose, {**dict(zip(d.q, q)), **lengths})
        ref.assert_poses_close(got, r.fk(q), TOL, f"{name} {form} symbolic", q)
    # the file's values give the numeric robot's pose
    q = ref.load_robot(name).sample(1, seed=8)[0]
    got = evaluate([e.subs(d.parameter_values) for e in d.pose], dict(zip(d.q, q)))
    ref.assert_poses_close(got, ref.load_robot(name).fk(q), TOL, f"{name} {form} file values", q)


@pytest.mark.parametrize("form", ["quaternion", "dualquat"])
def test_fk_matrix_matches_the_reference(form):
    d = derive.fk("staubli_tx60", form)
    r = ref.load_robot("staubli_tx60")
    assert d.matrix.shape == (4, 4)
    for q in r.sample(2, seed=3):
        sub = {s: sp.Float(v, 17) for s, v in zip(d.q, q)}
        T = np.array(d.matrix.xreplace(sub).evalf(), dtype=float)
        assert np.abs(T - r.fk_matrix(q)).max() < TOL


def test_counts_are_those_of_the_emitted_c(tmp_path):
    """derive.fk(...).counts and generate(...).counts against a recount of the
    C text (tests/cbuild.py counts the operators token by token)."""
    files = derive.generate("thesis_arm", tmp_path, forms=["poe", "dualquat"], ik=False)
    funcs = {f.name: f for f in cbuild.c_functions(files.file(".c").read_text())}
    for form in ("poe", "dualquat"):
        c = derive.fk("thesis_arm", form).counts
        counted = funcs[f"thesis_arm_fk_{form}"].counted
        assert (c.mul, c.add, c.neg, c.div, c.sqrt, c.trig, c.cmp) == tuple(
            counted[k] for k in ("mul", "add", "neg", "div", "sqrt", "trig", "cmp")), form
        assert dict(c.trig_by_name) == counted["by_name"]
        assert files.counts[f"fk_{form}"].line() == c.line()


def test_latex_is_the_readable_fk_and_listing_the_program():
    d = derive.fk("thesis_arm", "dualquat", symbolic=True)
    text = d.latex()
    assert "\\begin{align" in text and "l_{0}" in text
    assert not re.search(r"\bu_\{?\d", text), "temporaries in the readable FK"
    listing = d.listing()
    assert listing.startswith("\\begin{align*}") and listing.rstrip().endswith("\\end{align*}")
    assert "l_{0}" in listing and "q_{1}" in listing


def test_ik_is_what_the_command_line_generates(capsys):
    """The plan prints as --explain prints it; the program's counts are the
    ``ops:`` line of the generated NumPy ik function in generated/ (which
    test_golden.py regenerates; the solvers are checked against references in
    test_ik*.py)."""
    from derive.commands.cli import main
    s = derive.ik("ur5", "poe")
    assert s.plan.family == "three_parallel_two_intersecting"
    assert main(["ur5", "--explain", "-q"]) == 0
    explained = capsys.readouterr().out.rstrip("\n").splitlines()
    plan_lines = str(s.plan).splitlines()
    # line 1 names the robot file (printed through printable() by --explain)
    assert plan_lines[1:] == explained[1:len(plan_lines)]
    assert s.explain().splitlines()[-1] == explained[-1]
    py = (ref.REPO / "generated" / "ur5" / "ur5.py").read_text().splitlines()
    i = next(k for k, line in enumerate(py) if line.startswith("def _ik_poe("))
    assert py[i - 1].strip() == f"# ops: {s.counts.line()}"
    assert "\\subsection*" in s.listing() and "\\begin{align*}" in s.listing()
    assert "atan2" in s.latex() or "operatorname{atan2}" in s.latex()


def test_ik_of_an_arm_without_a_plan_says_why():
    with pytest.raises(RobotError, match="6-joint arms only"):
        derive.ik("franka_panda")
    with pytest.raises(RobotError, match="not available"):
        derive.fk("franka_panda", "nosuch")


def test_generate_returns_the_written_paths(tmp_path):
    lines = []
    files = derive.generate(derive.robot("puma560"), tmp_path / "out", forms=["dh", "poe"],
                            emit=("code", "latex"), progress=lines.append, ik=False)
    assert isinstance(files, list) and all(p.is_file() for p in files)
    assert sorted(p.name for p in files) == ["puma560.c", "puma560.h", "puma560.py", "puma560.tex"]
    assert all(p.parent == tmp_path / "out" / "puma560" for p in files)
    assert files.fk_forms == ("dh", "poe") and files.ik_forms == () and list(files.counts) == [
        "fk_dh", "fk_poe"]
    assert any(line.startswith("[derive] FK dh:") for line in lines)
    assert any(line.startswith("[derive] wrote ") for line in lines)
    mod = __import__("derive.genmod", fromlist=["import_module"]).import_module(files.file(".py"))
    q = ref.load_robot("puma560").sample(4, seed=1)
    ref.assert_poses_close(mod.fk(q), ref.load_robot("puma560").fk(q), TOL, "puma560 generated")
    banner = files.file(".py").read_text().splitlines()[0]
    assert "regenerate with `derive puma560 --forms dh,poe --no-ik --emit code,latex`" in banner


def test_generate_refuses_before_writing(tmp_path):
    with pytest.raises(RobotError, match="not available"):
        derive.generate("franka_panda", tmp_path, forms=["dualquat", "nosuch"])
    with pytest.raises(RobotError, match="symbolic"):
        derive.generate("staubli_tx60", tmp_path, symbolic=True)
    with pytest.raises(RobotError, match="unknown value"):
        derive.generate("staubli_tx60", tmp_path, emit=("pdf",))
    assert list(tmp_path.iterdir()) == []


def test_api_names():
    import importlib
    for stage in ("derive.robot", "derive.fk", "derive.ik", "derive.ik.derive_ik", "derive.ik.plan"):
        importlib.import_module(stage)  # a late first import would rebind the package attribute
    assert callable(derive.robot) and callable(derive.fk) and callable(derive.ik)
    assert callable(derive.generate)
    for f in (derive.robot, derive.fk, derive.ik, derive.generate):
        assert f.__doc__ and "Args:" in f.__doc__ and "Returns:" in f.__doc__
    r = derive.robot("staubli_tx60", name="my_tx60")
    assert isinstance(r, derive.Robot) and r.name == "my_tx60" and r.n == 6
    assert derive.robot(r) is r
    assert math.isclose(float(r.home_position[2]), ref.load_robot("staubli_tx60").M[2, 3])

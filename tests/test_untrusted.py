"""Robot files, URDFs, names and command-line values are untrusted (SECURITY.md).

Every route by which input text reaches a generated file or the loader is tried
with text that would run, compile or expand if it escaped: a marker file must
never appear, the generated Python must import with nothing but its own code,
the C must compile without an extra symbol, LaTeX must not read another file,
and no file may be written outside --out.  Bad input is a one-line error with
exit status 2, never a traceback.
"""
from __future__ import annotations

import ast
import re
import shlex
import shutil
import subprocess
import time

import numpy as np
import pytest

from derive.commands.cli import main
from derive.genmod import import_module
from derive.robot import RobotError

import cbuild
import reference as ref


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the payloads name their marker file relative to here


def payloads(marker):
    """Text that does something if it escapes its docstring, comment or LaTeX text
    (``marker`` is created in the current directory)."""
    m = marker.name
    return {
        "python": f'x"""\nimport pathlib; pathlib.Path({m!r}).touch()\n"""',
        "python_backslash": 'x\\\n"""; import pathlib; pathlib.Path(' + repr(m) + ').touch() #',
        "c": "x */ int derive_injected(void) { return 1; } /* ",
        "c_line": "x\n int derive_injected(void) { return 1; } //",
        "latex": "\\input{secret}^^5cinput{secret}\\immediate\\write18{touch pwned}",
        "shell": f"$(touch {m}) `touch {m}`; touch {m}",
    }


def run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc, err):
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("derive"), err
    assert "Traceback" not in err


def files_under(root):
    return {p for p in root.rglob("*") if p.is_file()}


def check_outputs(gen_dir, marker, tmp_path, text_in_docstring=None):
    """The generated Python, C and LaTeX hold the untrusted text only as text."""
    py = next(gen_dir.glob("*.py"))
    tree = ast.parse(py.read_text(encoding="utf-8"))
    doc = ast.get_docstring(tree)
    if text_in_docstring is not None:
        assert text_in_docstring in doc
    body = tree.body[1:]  # everything but the docstring
    names = {n.id for n in ast.walk(ast.Module(body=body, type_ignores=[])) if isinstance(n, ast.Name)}
    assert "pathlib" not in names
    mod = import_module(py)
    assert not marker.exists(), "text from the input ran on import"
    # C: compiles with the strict flags; after preprocessing (comments gone) no injected code
    c = next(gen_dir.glob("*.c"))
    cbuild.compile_object(c, tmp_path)
    pre = subprocess.run([cbuild.CC, "-std=c99", "-E", "-P", str(c), f"-I{gen_dir}"],
                         capture_output=True, text=True, check=True).stdout
    assert not re.search(r"\bderive_injected\s*\(", pre)
    tex = next(gen_dir.glob("*.tex"), None)
    if tex is not None:
        text = re.sub(r"(?<!\\)%.*", "", tex.read_text(encoding="utf-8"))  # TeX comments dropped
        assert "\\input{secret}" not in text and "\\immediate" not in text and "^^5c" not in text
        if shutil.which("pdflatex"):
            (gen_dir / "secret.tex").write_text("SECRETCONTENT\n")
            proc = subprocess.run(["pdflatex", "-no-shell-escape", "-interaction=nonstopmode",
                                   "-halt-on-error", tex.name], cwd=gen_dir, capture_output=True,
                                  text=True, timeout=300)
            assert proc.returncode == 0, proc.stdout[-2000:]
            log = tex.with_suffix(".log").read_text(errors="replace")
            assert "secret.tex" not in log
            assert not (gen_dir / "pwned").exists()
    return mod


def write_arm(path, name="arm", source="s", params="{l0: 0.3}", extra=""):
    path.write_text(
        f"name: {name}\nsource: {source}\nparameters: {params}\njoints:\n"
        "- {name: j1, type: revolute, axis: [0, 0, 1], point: [0, 0, l0]}\n"
        "- {name: j2, type: revolute, axis: [0, 1, 0], point: [0, 0, l0]}\n"
        f"home: {{position: [0.2, 0, l0]}}\n{extra}", encoding="utf-8")
    return path


def yq(text):
    """A YAML double-quoted scalar holding ``text``."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


# -- names and sources reach generated files only as escaped text -----------------

@pytest.mark.parametrize("field", ["name", "source"])
@pytest.mark.parametrize("kind", ["python", "python_backslash", "c", "c_line", "latex", "shell"])
def test_robot_file_text_stays_text(tmp_path, capsys, field, kind):
    marker = tmp_path / "PWNED"
    text = payloads(marker)[kind]
    out = tmp_path / "out"
    robot = write_arm(tmp_path / "arm.yaml", **{field: yq(text)})
    before = files_under(tmp_path)
    rc, _, err = run([robot, "--out", out, "--symbolic", "--emit", "code,latex", "-q"], capsys)
    assert rc == 0, err
    written = files_under(tmp_path) - before
    assert written and all(out in p.parents for p in written)
    (gen_dir,) = [p for p in out.iterdir() if p.is_dir()]
    assert gen_dir.name.isidentifier() and gen_dir.name.isascii()
    check_outputs(gen_dir, marker, tmp_path)
    assert not marker.exists()


def test_banner_command_is_shell_quoted(tmp_path, capsys):
    marker = tmp_path / "PWNED"
    robot = tmp_path / f"a b $(touch {marker.name}).yaml"
    write_arm(robot)
    out = tmp_path / "out"
    rc, _, err = run([robot, "--out", out, "-q", "--name", "x;y"], capsys)
    assert rc == 0, err
    py = next((out / "x_y").glob("*.py"))
    line = ast.get_docstring(ast.parse(py.read_text())).splitlines()[0]
    cmd = line.split("regenerate with `", 1)[1].rsplit("`", 1)[0]
    assert shlex.split(cmd) == ["derive", str(robot), "--name", "x;y"]
    subprocess.run(["sh", "-c", f"true {cmd}"], cwd=tmp_path, check=True)  # pasted, nothing runs
    assert not marker.exists()


URDF = """<?xml version="1.0"?>
<robot name={name}>
  <link name={base}/><link name="l1"/><link name={tip}/>
  <joint name="j1" type="revolute"><parent link={base}/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link={tip}/>
    <origin xyz="0.2 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


def xq(text):
    return '"' + text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;").replace(
        "\n", "&#10;") + '"'


@pytest.mark.parametrize("route", ["robot_name", "base_link", "tip_link", "name_option"])
@pytest.mark.parametrize("kind", ["python", "c", "latex"])
def test_urdf_names_stay_text(tmp_path, capsys, route, kind):
    marker = tmp_path / "PWNED"
    text = payloads(marker)[kind]
    names = {"name": "arm", "base": "base", "tip": "tool"}
    key = {"robot_name": "name", "base_link": "base", "tip_link": "tip"}.get(route)
    if key:
        names[key] = text
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(URDF.format(**{k: xq(v) for k, v in names.items()}), encoding="utf-8")
    argv = [urdf, "--base", names["base"], "--tip", names["tip"], "--out", tmp_path / "out",
            "--emit", "code,latex", "-q"]
    if route == "name_option":
        argv += ["--name", text]
    rc, _, err = run(argv, capsys)
    assert rc == 0, err
    (gen_dir,) = [p for p in (tmp_path / "out").iterdir() if p.is_dir()]
    check_outputs(gen_dir, marker, tmp_path)


@pytest.mark.parametrize("name", ["../../escaped", "/tmp/abs", "..", "a/b", "a\\b", ".hidden", "é ü"])
def test_names_never_leave_out(tmp_path, capsys, name):
    (tmp_path / "d").mkdir()
    robot = write_arm(tmp_path / "d" / "arm.yaml", name=yq(name))
    out = tmp_path / "d" / "out"
    for argv in ([robot, "--out", out, "-q"], [robot, "--out", out, "-q", "--name", name]):
        before = files_under(tmp_path)
        rc, _, err = run(argv, capsys)
        assert rc == 0, err
        written = files_under(tmp_path) - before
        assert all(p.resolve().parent.parent == out.resolve() for p in written), written


# -- parameter names ---------------------------------------------------------------

@pytest.mark.parametrize("pname", ["q", "p", "pose", "np", "math", "out", "t0", "c1", "s2", "q1",
                                   "w3", "v0", "p0", "m5", "px", "qw", "int", "return", "class",
                                   "lambda", "sqrt", "pi", "double", "fabs", "_x", "l0*/", "N_JOINTS",
                                   "MAX_SOLUTIONS", "FORMS", "batch", "valid", "flags",
                                   "a b", "1l", "x" * 40, "é"])
def test_parameter_names_that_clash_are_refused(tmp_path, capsys, pname):
    robot = write_arm(tmp_path / "arm.yaml", params="{" + yq(pname) + ": 0.3, l0: 0.3}")
    rc, _, err = run([robot, "--out", tmp_path / "out", "--symbolic", "-q"], capsys)
    assert_one_line_error(rc, err)
    assert "parameters." in err and str(robot) in err


def test_parameter_names_that_do_not_clash_work_symbolically(tmp_path, capsys):
    text = """name: names_ok
parameters: {L: 0.3, a1: 0.2, d_4: 0.1, alpha_x: 0.05, lower: 0.7}
joints:
- {name: j1, type: revolute, axis: [0, 0, 1], point: [0, 0, L]}
- {name: j2, type: revolute, axis: [0, 1, 0], point: [a1, 0, L]}
- {name: j3, type: prismatic, axis: [1, 0, 0], point: [a1, d_4, L]}
home: {position: ["a1 + alpha_x*lower", d_4, L]}
"""
    robot = tmp_path / "arm.yaml"
    robot.write_text(text)
    rc, _, err = run([robot, "--out", tmp_path / "out", "--symbolic", "-q"], capsys)
    assert rc == 0, err
    gen = tmp_path / "out" / "names_ok"
    mod = import_module(gen / "names_ok.py")
    vals = {"L": 0.5, "a1": 0.1, "d_4": -0.2, "alpha_x": 0.3, "lower": 0.4}
    r = ref.load_robot(robot, params=vals)
    Q = np.random.default_rng(1).uniform(-2, 2, (50, 3))
    want = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, Q))
    for form in mod.FORMS:
        assert ref.max_pose_error(mod.fk(Q, form, **vals), want) <= 1e-12
    cbuild.compile_object(gen / "names_ok.c", tmp_path)


# -- expressions are read, never evaluated ---------------------------------------------

EVIL_EXPRESSIONS = [
    "__import__('os').system('touch {m}') and 0.3",
    "exec(\"open('{m}', 'w')\")",
    "().__class__.__bases__[0].__subclasses__()",
    "open('{m}', 'w')",
    "Symbol('x')",
    "lambda: 1",
    "[0.1][0]",
    "S('1')",
    "sympify('1')",
    "0.3 if 1 else 0",
]

ROBOT_FIELDS = {  # (where the text goes in a screw-axis file, what the error names)
    "point": ("j1", "point[2]"), "axis": ("j1", "axis[2]"), "limits": ("j1", "limits[0]"),
    "home.position": ("home.position", "[0]"), "home.orientation": ("home.orientation", "[0]"),
}


def screw_file(field, value):
    joint = {"point": "[0, 0, 0.3]", "axis": "[0, 0, 1]", "limits": "[-3, 3]"}
    home = {"position": "[0.2, 0, 0.3]", "orientation": "[1, 0, 0, 0]"}
    if field in joint:
        v = joint[field][1:-1].split(", ")
        v[2 if field != "limits" else 0] = value
        joint[field] = "[" + ", ".join(v) + "]"
    else:
        key = field.split(".")[1]
        v = home[key][1:-1].split(", ")
        v[0] = value
        home[key] = "[" + ", ".join(v) + "]"
    return ("name: f\njoints:\n"
            f"- {{name: j1, type: revolute, axis: {joint['axis']}, point: {joint['point']}, "
            f"limits: {joint['limits']}}}\n"
            f"home: {{position: {home['position']}, orientation: {home['orientation']}}}\n")


DH_FIELDS = ["d", "a", "alpha", "offset", "base", "tool"]


def dh_file(field, value):
    row = {"d": "0.3", "a": "0.1", "alpha": "0", "offset": "0"}
    base = tool = ""
    if field in row:
        row[field] = value
    elif field == "base":
        base = f"  base: {{position: [{value}, 0, 0]}}\n"
    else:
        tool = f"  tool: {{position: [0, 0, {value}]}}\n"
    return ("name: f\ndh:\n  convention: standard\n  joints:\n"
            f"  - {{name: j1, d: {row['d']}, a: {row['a']}, alpha: {row['alpha']}, offset: {row['offset']}}}\n"
            "  - {name: j2, d: 0, a: 0.2, alpha: 0}\n" + base + tool)


@pytest.mark.parametrize("expr", EVIL_EXPRESSIONS)
@pytest.mark.parametrize("field", list(ROBOT_FIELDS) + [f"dh.{f}" for f in DH_FIELDS])
def test_expressions_never_run(tmp_path, capsys, field, expr):
    marker = tmp_path / "PWNED"
    value = yq(expr.format(m=marker))
    text = dh_file(field[3:], value) if field.startswith("dh.") else screw_file(field, value)
    robot = tmp_path / "f.yaml"
    robot.write_text(text)
    rc, _, err = run([robot, "--out", tmp_path / "out", "-q"], capsys)
    assert_one_line_error(rc, err)
    assert str(robot) in err and not marker.exists()
    if not field.startswith("dh."):
        joint, what = ROBOT_FIELDS[field]
        assert joint in err and what in err, err
    else:
        assert field[3:] in err or "dh." in err, err


def test_expressions_that_hang_sympify_are_refused_quickly(tmp_path):
    from derive.loaders import load
    for text in ("9**9**9**9", "(10**64)**64", "((1+1/10**10)**64)**64", "2**-9**9",
                 "+" * 150 + "1", "1" * 199, "sin(" * 30 + "1" + ")" * 30, "(" * 60 + "1" + ")" * 60,
                 "1" * 201):
        robot = tmp_path / "f.yaml"
        robot.write_text(screw_file("point", yq(text)))
        t = time.perf_counter()
        try:
            load(str(robot))
        except RobotError as e:
            assert "\n" not in str(e) and "point[2]" in str(e)
        else:
            assert text == "(" * 60 + "1" + ")" * 60  # parentheses alone do not nest: the value 1
        assert time.perf_counter() - t < 5, f"{text!r} took {time.perf_counter() - t:.1f} s"  # a hang guard


@pytest.mark.parametrize("text, value", [("0.1 + 0.2*2", 0.5), ("l1 + l2", 0.5), ("pi/2 - pi/2", 0.0),
                                          ("2^-1", 0.5), ("l1^2 + l2^2 - 0.13 + 0.5", 0.5), ("sqrt(l1**2)", 0.2), ("-(l1 - 2*l2)", 0.4),
                                          ("deg(90)/pi", 0.5), ("atan2(l1, l1)*4/pi", 1.0),
                                          ("cos(0) - 1 + l2", 0.3), ("1e-3*500", 0.5)])
def test_plain_arithmetic_keeps_working(tmp_path, text, value):
    from derive.loaders import load
    robot = tmp_path / "f.yaml"
    robot.write_text("name: f\nparameters: {l1: 0.2, l2: 0.3}\n" + screw_file("point", yq(text)).split("\n", 1)[1])
    r = load(str(robot)).numeric()
    assert abs(float(r.joints[0].point[2]) - value) < 1e-15
    assert abs(ref.safe_eval(text, {"l1": 0.2, "l2": 0.3}) - value) < 1e-15


# -- bad input of every kind is a one-line error --------------------------------------

def test_bad_inputs_are_one_line_errors(tmp_path, capsys):
    arm = write_arm(tmp_path / "arm.yaml")
    (tmp_path / "x.yaml").mkdir()
    (tmp_path / "afile").write_text("")
    cases = {
        "huge length": screw_file("point", "1e300"),
        "huge int": screw_file("point", "1" * 400),
        "nan": screw_file("point", ".nan"),
        "long name": "name: " + "x" * 300 + "\n" + screw_file("point", "0").split("\n", 1)[1],
        "typo": screw_file("point", "0").replace("limits:", "limts:"),
        "top typo": "nmae: x\n" + screw_file("point", "0").split("\n", 1)[1],
        "not utf-8": None,
        "yaml bomb": "a: &a [" + ",".join(["x"] * 9) + "]\nb: &b [" + ",".join(["*a"] * 9) + "]\n",
        "list": "- 1\n- 2\n",
        "deep yaml": "[" * 5000 + "]" * 5000,
    }
    for label, text in cases.items():
        f = tmp_path / f"case_{label.replace(' ', '_')}.yaml"
        if text is None:
            f.write_bytes(b"name: \xff\xfe\n")
        else:
            f.write_text(text)
        rc, _, err = run([f, "--out", tmp_path / "out", "-q"], capsys)
        assert_one_line_error(rc, err)
        assert str(f) in err, (label, err)
    assert "did you mean 'limits'" in run([tmp_path / "case_typo.yaml", "-q"], capsys)[2]
    for argv in ([tmp_path / "x.yaml"], [arm, "--out", tmp_path / "afile"], ["nosuch"],
                 ["tables", "--robots", "nosuch"], ["accuracy", "nosuch"],
                 [tmp_path / "nosuch.urdf", "--base", "a", "--tip", "b"],
                 [arm, "--forms", "nosuch"], [arm, "--emit", "nosuch"]):
        rc, _, err = run([*argv, "-q"] if argv[0] not in ("tables", "accuracy") else argv, capsys)
        assert_one_line_error(rc, err)


def test_error_messages_are_one_line_whatever_the_names(tmp_path, capsys):
    f = tmp_path / "arm.yaml"
    f.write_text('name: a\njoints:\n- {name: "j1\\n\\u001b[31mred", type: revolute, axis: [0, 0, 2], '
                 'point: [0, 0, 0]}\nhome: {position: [0, 0, 0]}\n')
    rc, _, err = run([f, "-q"], capsys)
    assert_one_line_error(rc, err)
    assert "\x1b" not in err and "not unit" in err


@pytest.mark.parametrize("text", [
    "name: one\njoints:\n- {name: j1, type: revolute, axis: [0, 0, 1], point: [0.1, 0, 0]}\n"
    "home: {position: [0.3, 0, 0]}\n",
    "name: two\njoints:\n- {name: j1, type: revolute, axis: [0, 0, 1], point: [0, 0, 0]}\n"
    "- {name: j2, type: revolute, axis: [0, 0, 1], point: [0.3, 0, 0]}\n"
    "home: {position: [0.5, 0, 0], orientation: [0, 1, 0, 0]}\n",
    "name: slide\njoints:\n- {name: j1, type: prismatic, axis: [1, 0, 0], point: [0, 0, 0]}\n"
    "home: {position: [0.5, 0, 0]}\n",
    "name: planar\ndh:\n  convention: standard\n  joints:\n  - {name: j1, d: 0, a: 0.3, alpha: 0}\n"
    "  - {name: j2, d: 0, a: 0.25, alpha: 0}\n  - {name: j3, d: 0, a: 0.1, alpha: 0}\n",
    "name: planar_m\ndh:\n  convention: modified\n  joints:\n  - {name: j1, d: 0, a: 0, alpha: 0}\n"
    "  - {name: j2, d: 0, a: 0.25, alpha: 0}\n",
], ids=["one", "two", "slide", "planar", "planar_modified"])
def test_small_and_planar_arms_get_their_fk(tmp_path, capsys, text):
    robot = tmp_path / "arm.yaml"
    robot.write_text(text)
    rc, _, err = run([robot, "--out", tmp_path / "out", "-q"], capsys)
    assert rc == 0, err
    (gen,) = [p for p in (tmp_path / "out").iterdir() if p.is_dir()]
    mod = import_module(gen / f"{gen.name}.py")
    r = ref.load_robot(robot)
    Q = np.random.default_rng(2).uniform(-3, 3, (300, mod.N_JOINTS))
    if r.dh is not None:
        want = ref.matrix_to_pose(ref.fk_dh(r.dh, Q))
    else:
        want = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, Q))
    so = cbuild.compile_shared(gen / f"{gen.name}.c", tmp_path / "build")
    c = cbuild.CSolver(so, gen.name, mod.N_JOINTS)
    assert "dh" in mod.FORMS and "poe" in mod.FORMS
    for form in mod.FORMS:
        assert ref.max_pose_error(mod.fk(Q, form), want) <= 1e-12, form
        assert ref.max_pose_error(c.fk(Q, form), want) <= 1e-12, form

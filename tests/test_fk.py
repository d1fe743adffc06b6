"""Generated forward-kinematics solvers (NumPy module and C99) against the
independent reference in tests/reference.py.

The shipped robots' solvers are the checked-in generated/<name>/ files
(tests/shipped.py; tests/test_golden.py holds them equal to a fresh run);
variants (--forms, --symbolic, a robot given by path) are generated once per
session with ``derive.commands.cli.main`` into a temporary directory.  The
tests import the NumPy module, compile the C file with ``cc -std=c99 -Wall
-Wextra -Werror -O2 -shared -fPIC`` and compare both with the reference at
1000 seeded random joint vectors.
"""
from __future__ import annotations

import ast
import importlib.util
import inspect
import io
import re
import sys
import tokenize
import zlib
from pathlib import Path

import numpy as np
import pytest

import cbuild
import reference as ref
import shipped

TOL = 1e-12
N_SAMPLES = 1000
ALL_FORMS = ("dh", "poe", "quaternion", "dualquat")
DEFAULT_C_FORM = "dualquat"
SHIPPED = ref.SHIPPED_ROBOTS


def expected_forms(name: str, symbolic: bool = False) -> tuple:
    """Every formulation: 'dh' from the given D-H table (puma560) or one the
    generator derives from the screw axes; with --symbolic only from a given one
    (a derived table is numeric)."""
    r = ref.load_robot(name)
    return ALL_FORMS if (r.dh is not None or not symbolic) else ALL_FORMS[1:]


CASES = [(name, form) for name in SHIPPED for form in expected_forms(name)]
CASE_IDS = [f"{n}-{f}" for n, f in CASES]


def c_ident(name: str) -> str:
    s = re.sub(r"\W", "_", name)
    return "_" + s if s[:1].isdigit() else s


def seed_of(name: str) -> int:
    return zlib.crc32(name.encode())


def load_module(py_path: Path, modname: str):
    spec = importlib.util.spec_from_file_location(modname, py_path)
    assert spec is not None and spec.loader is not None, f"cannot import {py_path}"
    mod = importlib.util.module_from_spec(spec)
    old = sys.dont_write_bytecode
    sys.dont_write_bytecode = True          # keep __pycache__ out of the output
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.dont_write_bytecode = old
    return mod


class Generated:
    """Generate, import and compile lazily, once per (robot, flags); a shipped
    robot without flags is its checked-in generated/<name>/ (tests/shipped.py:
    test_golden holds it equal to a fresh run)."""

    def __init__(self, tmp_path_factory):
        self.factory = tmp_path_factory
        self._dirs, self._mods, self._libs, self._errors = {}, {}, {}, {}

    def _once(self, cache, key, make):
        if key in self._errors:
            pytest.fail(self._errors[key], pytrace=False)
        if key not in cache:
            try:
                cache[key] = make()
            except Exception as exc:                       # noqa: BLE001
                msg = f"{key}: {type(exc).__name__}: {exc}"
                self._errors[key] = msg
                raise
        return cache[key]

    def dir(self, robot: str, *flags: str) -> Path:
        if robot in SHIPPED and not flags:
            return shipped.directory(robot)

        def make():
            from derive.commands.cli import main
            out = self.factory.mktemp("gen")
            rc = main([str(robot), "--out", str(out), *flags])
            assert rc == 0, f"derive {robot} {' '.join(flags)} returned {rc}"
            name = ref.load_robot(robot).name
            d = out / name
            missing = [f"{name}{ext}" for ext in (".py", ".h", ".c")
                       if not (d / f"{name}{ext}").is_file()]
            assert not missing, f"derive {robot}: missing {missing} in {d}"
            return d
        return self._once(self._dirs, ("dir", str(robot), flags), make)

    def module(self, robot: str, *flags: str):
        if robot in SHIPPED and not flags:
            return shipped.module(robot)

        def make():
            d = self.dir(robot, *flags)
            name = d.name
            tag = re.sub(r"\W", "_", "_".join((str(robot),) + flags))
            return load_module(d / f"{name}.py", f"_derive_gen_{tag}_{len(self._mods)}")
        return self._once(self._mods, ("mod", str(robot), flags), make)

    def csolver(self, robot: str, *flags: str) -> cbuild.CSolver:
        if robot in SHIPPED and not flags:
            return shipped.fk_solver(robot)

        def make():
            d = self.dir(robot, *flags)
            name = d.name
            so = cbuild.compile_shared(d / f"{name}.c", self.factory.mktemp("build"))
            return cbuild.CSolver(so, c_ident(name), ref.load_robot(robot).n)
        return self._once(self._libs, ("lib", str(robot), flags), make)


@pytest.fixture(scope="session")
def gen(tmp_path_factory):
    return Generated(tmp_path_factory)


_SAMPLES: dict = {}


def samples(name: str) -> np.ndarray:
    if name not in _SAMPLES:
        _SAMPLES[name] = ref.load_robot(name).sample(N_SAMPLES, seed_of(name))
    return _SAMPLES[name].copy()


def reference_pose(name: str, q) -> np.ndarray:
    return ref.load_robot(name).fk(q)


def check_qw(P, label):
    P = np.asarray(P)
    bad = P[..., 3] < 0
    assert not bad.any(), (f"{label}: {int(bad.sum())} poses with qw < 0, e.g. "
                           f"{P.reshape(-1, 7)[np.argmax(bad.reshape(-1))]}")


# ---------------------------------------------------------------------------
# interface
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", SHIPPED)
def test_module_interface(gen, name):
    mod = gen.module(name)
    r = ref.load_robot(name)
    assert mod.N_JOINTS == r.n
    assert isinstance(mod.FORMS, tuple), f"FORMS is {type(mod.FORMS).__name__}, not tuple"
    assert set(mod.FORMS) == set(expected_forms(name)), \
        f"{name}: FORMS = {mod.FORMS}, expected {expected_forms(name)}"
    assert len(set(mod.FORMS)) == len(mod.FORMS)
    assert callable(mod.fk) and callable(mod.fk_matrix)


@pytest.mark.parametrize("name", SHIPPED)
def test_header_declarations(gen, name):
    d = gen.dir(name)
    h = (d / f"{name}.h").read_text()
    cid = c_ident(name)
    n = ref.load_robot(name).n
    m = re.search(rf"^\s*#\s*define\s+{cid.upper()}_N_JOINTS\s+\(?\s*(\d+)\s*\)?\s*$", h, re.M)
    assert m, f"{name}.h: no '#define {cid.upper()}_N_JOINTS n'"
    assert int(m.group(1)) == n
    proto = r"\s*\(\s*const\s+double\s+\w+\s*\[\s*\]\s*,\s*double\s+\w+\s*\[\s*7\s*\]\s*\)\s*;"
    missing = [f"{cid}_fk_{f}" for f in expected_forms(name)
               if not re.search(rf"\bvoid\s+{cid}_fk_{f}{proto}", h)]
    if not re.search(rf"\bvoid\s+{cid}_fk{proto}", h):
        missing.append(f"{cid}_fk")
    assert not missing, f"{name}.h lacks the prototypes {missing}"


@pytest.mark.parametrize("name", SHIPPED)
def test_header_compiles_standalone(gen, name, tmp_path):
    """The header is valid C99 on its own and its macro sizes q."""
    d = gen.dir(name)
    cid = c_ident(name)
    calls = "\n".join(f"    {cid}_fk_{f}(q, pose);" for f in expected_forms(name))
    drv = tmp_path / "driver.c"
    drv.write_text(f'#include "{name}.h"\n#include "{name}.h"\n'
                   f"void driver(double pose[7]);\n"
                   f"void driver(double pose[7])\n{{\n"
                   f"    double q[{cid.upper()}_N_JOINTS] = {{0}};\n{calls}\n"
                   f"    {cid}_fk(q, pose);\n}}\n")
    cbuild.compile_object(drv, tmp_path, include_dirs=[d])


@pytest.mark.parametrize("name", SHIPPED)
def test_c_compiles_without_warnings(gen, name):
    gen.csolver(name)


# ---------------------------------------------------------------------------
# numbers
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name,form", CASES, ids=CASE_IDS)
def test_numpy_fk_matches_reference(gen, name, form):
    mod = gen.module(name)
    q = samples(name)
    P = np.asarray(mod.fk(q, form=form))
    assert P.shape == (N_SAMPLES, 7)
    check_qw(P, f"{name} numpy {form}")
    ref.assert_poses_close(P, reference_pose(name, q), TOL, f"{name} numpy fk {form}", q)


@pytest.mark.parametrize("name,form", CASES, ids=CASE_IDS)
def test_c_fk_matches_reference(gen, name, form):
    c = gen.csolver(name)
    q = samples(name)
    P = c.fk(q, form)
    check_qw(P, f"{name} C {form}")
    ref.assert_poses_close(P, reference_pose(name, q), TOL, f"{name} C {name}_fk_{form}", q)


@pytest.mark.parametrize("name", SHIPPED)
def test_default_forms(gen, name):
    """numpy fk(q) with form=None, and C <name>_fk = <name>_fk_dualquat."""
    q = samples(name)
    expect = reference_pose(name, q)
    mod = gen.module(name)
    P = np.asarray(mod.fk(q))
    check_qw(P, f"{name} numpy default")
    ref.assert_poses_close(P, expect, TOL, f"{name} numpy fk(q) default form", q)
    T = np.asarray(mod.fk_matrix(q))
    assert np.max(np.abs(T - ref.load_robot(name).fk_matrix(q))) <= TOL
    c = gen.csolver(name)
    Pc = c.fk(q)
    ref.assert_poses_close(Pc, expect, TOL, f"{name} C {name}_fk", q)
    Pd = c.fk(q, DEFAULT_C_FORM)
    diff = float(np.max(np.abs(Pc - Pd)))
    assert diff <= 1e-14, f"{name}_fk differs from {name}_fk_{DEFAULT_C_FORM} by {diff:.3e}"


@pytest.mark.parametrize("name,form", CASES, ids=CASE_IDS)
def test_fk_matrix_consistent(gen, name, form):
    mod = gen.module(name)
    q = samples(name)
    T = np.asarray(mod.fk_matrix(q, form=form))
    assert T.shape == (N_SAMPLES, 4, 4)
    assert np.all(T[:, 3, :] == [0.0, 0.0, 0.0, 1.0]), "last row is not [0 0 0 1]"
    R = T[:, :3, :3]
    orth = float(np.max(np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3))))
    assert orth <= TOL, f"{name} {form}: rotation not orthonormal, error {orth:.3e}"
    assert np.all(np.linalg.det(R) > 0)
    err = float(np.max(np.abs(T - ref.load_robot(name).fk_matrix(q))))
    assert err <= TOL, f"{name} fk_matrix {form}: max error vs reference {err:.3e}"
    ref.assert_poses_close(ref.matrix_to_pose(T), np.asarray(mod.fk(q, form=form)), TOL,
                           f"{name} {form}: fk_matrix vs fk", q)


@pytest.mark.parametrize("name,form", CASES, ids=CASE_IDS)
def test_batch_shapes(gen, name, form):
    mod = gen.module(name)
    n = ref.load_robot(name).n
    q = samples(name)
    flat = np.asarray(mod.fk(q, form=form))
    flatT = np.asarray(mod.fk_matrix(q, form=form))
    q3 = q.reshape(10, 100, n)
    P3 = np.asarray(mod.fk(q3, form=form))
    T3 = np.asarray(mod.fk_matrix(q3, form=form))
    assert P3.shape == (10, 100, 7)
    assert T3.shape == (10, 100, 4, 4)
    assert np.max(np.abs(P3.reshape(-1, 7) - flat)) <= 1e-14
    assert np.max(np.abs(T3.reshape(-1, 4, 4) - flatT)) <= 1e-14
    ref.assert_poses_close(P3, reference_pose(name, q3), TOL, f"{name} {form} (10,100,n)")
    for i in (0, 517, 999):
        P1 = np.asarray(mod.fk(q[i], form=form))
        T1 = np.asarray(mod.fk_matrix(q[i], form=form))
        assert P1.shape == (7,), f"fk(q) with q of shape ({n},) gave shape {P1.shape}"
        assert T1.shape == (4, 4), f"fk_matrix(q) with q of shape ({n},) gave {T1.shape}"
        assert np.max(np.abs(P1 - flat[i])) <= 1e-14
        assert np.max(np.abs(T1 - flatT[i])) <= 1e-14
        check_qw(P1, f"{name} {form} single")


def test_puma560_dh_form_vs_chain_and_shared_screws(gen):
    """puma560's dh form agrees with the D-H chain of derive/robots/puma560.yaml
    and with the PoE of the screw axes in shared/robots/puma560.yaml."""
    name = "puma560"
    table = ref.load_robot(name)
    assert table.dh is not None
    q = samples(name)
    chain = ref.matrix_to_pose(ref.fk_dh(table.dh, q))
    mod, c = gen.module(name), gen.csolver(name)
    got = {"numpy dh": np.asarray(mod.fk(q, form="dh")), "C dh": c.fk(q, "dh")}
    for label, P in got.items():
        ref.assert_poses_close(P, chain, TOL, f"puma560 {label} vs D-H chain", q)
    shared = ref.shared_dir()
    if shared is None:
        pytest.skip("shared/robots/puma560.yaml (beside the repository) is not present")
    screws = ref.load_robot(shared / "robots" / "puma560.yaml")
    poe = ref.matrix_to_pose(ref.fk_poe(screws.joints, screws.M, q))
    for form in expected_forms(name):
        got[f"numpy {form}"] = np.asarray(mod.fk(q, form=form))
        got[f"C {form}"] = c.fk(q, form)
    for label, P in got.items():
        ref.assert_poses_close(P, poe, TOL, f"puma560 {label} vs shared screw axes", q)


def test_robot_given_by_path(gen):
    """ROBOT may be a path: the screw-axis puma560 from shared/, whose dh form
    uses a D-H table derived from its axes."""
    shared = ref.shared_dir()
    if shared is None:
        pytest.skip("shared/ (beside the repository) is not present")
    path = shared / "robots" / "puma560.yaml"
    mod = gen.module(str(path), "--no-ik")   # FK is what this test checks
    assert set(mod.FORMS) == {"dh", "poe", "quaternion", "dualquat"}, mod.FORMS
    r = ref.load_robot(path)
    q = samples("puma560")
    for form in mod.FORMS:
        ref.assert_poses_close(np.asarray(mod.fk(q, form=form)), r.fk(q), TOL,
                               f"{path} numpy {form}", q)


FORMS_FLAGS = ("--forms", "poe,dualquat", "--no-ik")


def test_forms_option(gen):
    """--forms poe,dualquat generates those two FK formulations only (with
    --no-ik: that --forms restricts the IK too is tests/test_cli.py's)."""
    mod = gen.module("ur5", *FORMS_FLAGS)
    assert set(mod.FORMS) == {"poe", "dualquat"}, f"FORMS = {mod.FORMS}"
    q = samples("ur5")
    for form in ("poe", "dualquat"):
        ref.assert_poses_close(np.asarray(mod.fk(q, form=form)), reference_pose("ur5", q),
                               TOL, f"ur5 --forms poe,dualquat: {form}", q)
    h = (gen.dir("ur5", *FORMS_FLAGS) / "ur5.h").read_text()
    assert "ur5_fk_quaternion" not in h
    c = gen.csolver("ur5", *FORMS_FLAGS)
    ref.assert_poses_close(c.fk(q, "poe"), reference_pose("ur5", q), TOL, "ur5 C poe", q)


# ---------------------------------------------------------------------------
# --symbolic
# ---------------------------------------------------------------------------

SYMBOLS = ("l0", "l1", "l2")


def _code_names(src: str) -> set:
    return {t.string for t in tokenize.generate_tokens(io.StringIO(src).readline)
            if t.type == tokenize.NAME}


def test_symbolic_names_appear(gen):
    d = gen.dir("thesis_arm", "--symbolic")
    py = (d / "thesis_arm.py").read_text()
    missing = [s for s in SYMBOLS if s not in _code_names(py)]
    assert not missing, f"thesis_arm --symbolic: {missing} do not appear in the code of the .py"


def test_symbolic_c_compiles(gen, tmp_path):
    d = gen.dir("thesis_arm", "--symbolic")
    cbuild.compile_shared(d / "thesis_arm.c", tmp_path)


def _c_param_order(header: str):
    """Order of the parameters in a symbolic C solver's p[] argument: from a
    header comment like 'p[] = {l0, l1, l2}', else the robot file's order."""
    m = re.search(r"\bp\s*\[\s*\]\s*=\s*\{([^}]*)\}", header)
    if m:
        return [t.strip() for t in m.group(1).split(",") if t.strip()]
    return list(ref.load_robot("thesis_arm").params)


def test_symbolic_c_parameters(gen):
    """The symbolic C solver: either the documented (q, pose) signature with
    the file's values, or (q, p, pose) with the link lengths in p[]."""
    d = gen.dir("thesis_arm", "--symbolic")
    h = (d / "thesis_arm.h").read_text()
    arr = r"const\s+double\s+\w+\s*\[\s*\]"
    out = r"double\s+\w+\s*\[\s*7\s*\]"
    c = gen.csolver("thesis_arm", "--symbolic")
    q = samples("thesis_arm")
    forms = expected_forms("thesis_arm", symbolic=True)
    if all(re.search(rf"\bvoid\s+thesis_arm_fk_{f}\s*\(\s*{arr}\s*,\s*{arr}\s*,\s*{out}\s*\)\s*;", h)
           for f in forms):
        order = _c_param_order(h)
        assert sorted(order) == sorted(SYMBOLS), f"p[] holds {order}"
        m = re.search(r"#\s*define\s+THESIS_ARM_N_PARAMETERS\s+(\d+)", h)
        if m:
            assert int(m.group(1)) == len(SYMBOLS)
        for p in ({"l0": 0.375, "l1": 0.29, "l2": 0.31}, {"l0": 0.5, "l1": 0.41, "l2": 0.23}):
            r = ref.load_robot("thesis_arm", params=p)
            pv = np.array([p[k] for k in order])
            for form in list(forms) + [None]:
                P = c.fk(q, form, params=pv)
                check_qw(P, f"thesis_arm --symbolic C {form}")
                ref.assert_poses_close(P, r.fk(q), TOL,
                                       f"thesis_arm --symbolic C fk_{form} p={p}", q)
    else:
        for form in list(forms) + [None]:
            ref.assert_poses_close(c.fk(q, form), reference_pose("thesis_arm", q), TOL,
                                   f"thesis_arm --symbolic C fk_{form} (q, pose)", q)


def _param_call_style(fn):
    sig = inspect.signature(fn)
    ps = sig.parameters
    if all(s in ps for s in SYMBOLS) or any(p.kind is p.VAR_KEYWORD for p in ps.values()):
        has_defaults = all(s in ps and ps[s].default is not inspect.Parameter.empty
                           for s in SYMBOLS)
        return "kwargs", has_defaults
    for key in ("params", "parameters"):
        if key in ps:
            return key, ps[key].default is not inspect.Parameter.empty
    return None, False


def test_symbolic_parameters(gen):
    """If fk/fk_matrix take the link lengths as parameters, they must give the
    reference FK of the arm with those lengths."""
    mod = gen.module("thesis_arm", "--symbolic")
    style, has_defaults = _param_call_style(mod.fk)
    if style is None:
        pytest.skip("thesis_arm --symbolic: fk() takes no l0/l1/l2 (or params) arguments, "
                    f"signature {inspect.signature(mod.fk)}; only the symbol names are checked")
    q = samples("thesis_arm")
    trials = [{"l0": 0.375, "l1": 0.29, "l2": 0.31}, {"l0": 0.5, "l1": 0.41, "l2": 0.23},
              {"l0": 1.25, "l1": 0.05, "l2": 0.9}]

    def call(fn, form, p):
        if style == "kwargs":
            return np.asarray(fn(q, form=form, **p))
        return np.asarray(fn(q, form=form, **{style: p}))

    for form in mod.FORMS:
        for p in trials:
            r = ref.load_robot("thesis_arm", params=p)
            ref.assert_poses_close(call(mod.fk, form, p), r.fk(q), TOL,
                                   f"thesis_arm --symbolic fk {form} {p}", q)
            err = float(np.max(np.abs(call(mod.fk_matrix, form, p) - r.fk_matrix(q))))
            assert err <= TOL, f"thesis_arm --symbolic fk_matrix {form} {p}: {err:.3e}"
        if has_defaults:
            ref.assert_poses_close(np.asarray(mod.fk(q, form=form)), reference_pose("thesis_arm", q),
                                   TOL, f"thesis_arm --symbolic fk {form} default lengths", q)


# ---------------------------------------------------------------------------
# banners and operation counts
# ---------------------------------------------------------------------------

VARIANTS = [(n, ()) for n in SHIPPED] + [("thesis_arm", ("--symbolic",))]
VARIANT_IDS = [n + "".join(f) .replace("--", "-") for n, f in VARIANTS]


def _banner(path: Path) -> str:
    """The comment (or module docstring) the file opens with; '' if none."""
    src = path.read_text()
    if path.suffix == ".py":
        lines = src.splitlines()
        block = []
        for ln in lines:
            if ln.startswith("#"):
                block.append(ln)
            else:
                break
        if block:
            return "\n".join(block)
        try:
            mod = ast.parse(src)
        except SyntaxError:
            return ""
        doc = ast.get_docstring(mod, clean=False)
        if doc is not None and src.lstrip().startswith(('"""', "'''", '"', "'", 'r"""')):
            return doc
        return ""
    m = re.match(r"/\*.*?\*/", src, re.S)
    if m:
        return m.group()
    m = re.match(r"(?://[^\n]*\n)+", src)
    return m.group() if m else ""


@pytest.mark.parametrize("name,flags", VARIANTS, ids=VARIANT_IDS)
def test_banner(gen, name, flags):
    d = gen.dir(name, *flags)
    files = sorted(p for p in d.iterdir() if p.is_file())
    assert {p.name for p in files} >= {f"{name}.py", f"{name}.h", f"{name}.c"}
    bad = []
    for p in files:
        b = _banner(p)
        if not b:
            bad.append(f"{p.name}: does not open with a banner comment")
        elif name not in b or "do not edit" not in b.lower():
            bad.append(f"{p.name}: banner lacks the robot name or 'do not edit': {b[:200]!r}")
    assert not bad, "\n".join(bad)


def _ops_report(label, funcs):
    bad = [f for f in funcs if f.declared is not None and f.mismatches()]
    problems = [m for f in bad for m in f.mismatches()]
    return problems, (f"{label}: {len(problems)} ops mismatches in {len(bad)}/{len(funcs)} "
                      "functions:\n" + "\n".join(problems) + "\n--- details:\n"
                      + "\n".join(f.describe() for f in bad))


@pytest.mark.parametrize("name,flags", VARIANTS, ids=VARIANT_IDS)
def test_c_every_function_has_ops_comment(gen, name, flags):
    d = gen.dir(name, *flags)
    funcs = cbuild.c_functions((d / f"{name}.c").read_text())
    cid = c_ident(name)
    required = {f"{cid}_fk_{f}" for f in expected_forms(name, "--symbolic" in flags)} | {f"{cid}_fk"}
    assert required <= {f.name for f in funcs}, \
        f"{name}.c: function definitions missing: {required - {f.name for f in funcs}}"
    missing = [f"{f.name} (line {f.line})" for f in funcs if f.declared is None]
    assert not missing, f"{name}.c: functions without an '// ops:' line just above: {missing}"


@pytest.mark.parametrize("name,flags", VARIANTS, ids=VARIANT_IDS)
def test_c_ops_comments(gen, name, flags):
    """The counts in each '// ops:' line equal the operators in the body."""
    d = gen.dir(name, *flags)
    funcs = cbuild.c_functions((d / f"{name}.c").read_text())
    problems, msg = _ops_report(f"{name}.c", funcs)
    assert not problems, msg


# --- the same rules for the Python module (static count of the body) -------

PY_TRIG = {"sin": "sin", "cos": "cos", "tan": "tan", "arctan2": "atan2", "atan2": "atan2",
           "arccos": "acos", "acos": "acos", "arcsin": "asin", "asin": "asin",
           "arctan": "atan", "atan": "atan"}


def _call_name(node: ast.Call):
    f = node.func
    if isinstance(f, ast.Name):
        return f.id
    if isinstance(f, ast.Attribute):
        return f.attr
    return None


def _structural(node) -> bool:
    """Shape/tuple arithmetic (e.g. q.shape[:-1] + (7,)) is not FK arithmetic."""
    for sub in ast.walk(node):
        if isinstance(sub, (ast.Tuple, ast.List)):
            return True
        if isinstance(sub, ast.Attribute) and sub.attr in ("shape", "ndim", "size"):
            return True
        if isinstance(sub, ast.Call) and _call_name(sub) == "len":
            return True
    return False


PY_SELECT = frozenset({"maximum", "minimum", "_maximum", "_minimum", "abs", "copysign"})


def count_ops_python(fn: ast.AST) -> dict:
    c = {k: 0 for k in cbuild.OP_KEYS}
    c.update(cmp=0, neg_literal=0, by_name={}, calls={}, structural=0)

    def binop(op, node):
        if _structural(node):
            c["structural"] += 1
        elif isinstance(op, ast.Mult):
            c["mul"] += 1
        elif isinstance(op, (ast.Add, ast.Sub)):
            c["add"] += 1
        elif isinstance(op, ast.Div):
            c["div"] += 1
        elif isinstance(op, ast.Pow) and isinstance(node.right, ast.Constant) \
                and isinstance(node.right.value, int) and node.right.value >= 2:
            c["mul"] += node.right.value - 1
        else:
            c["calls"][type(op).__name__] = c["calls"].get(type(op).__name__, 0) + 1

    for stmt in fn.body:
        for node in ast.walk(stmt):
            if isinstance(node, ast.BinOp):
                binop(node.op, node)
            elif isinstance(node, ast.AugAssign):
                binop(node.op, node)
            elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
                if isinstance(node.operand, ast.Constant):
                    c["neg_literal"] += 1
                else:
                    c["neg"] += 1
            elif isinstance(node, ast.Compare):
                operands = [node.left, *node.comparators]
                if _structural(node):           # shape checks such as q.ndim == 0
                    c["structural"] += 1
                elif not any(isinstance(o, ast.Constant) and (o.value is None or isinstance(o.value, str))
                           for o in operands):
                    c["cmp"] += sum(isinstance(o, (ast.Lt, ast.Gt, ast.LtE, ast.GtE, ast.Eq, ast.NotEq))
                                    for o in node.ops)
            elif isinstance(node, ast.Call):
                nm = _call_name(node)
                if nm in PY_SELECT:  # np.maximum / np.minimum / np.abs: a comparison each
                    c["cmp"] += 1
                elif nm == "sqrt":
                    c["sqrt"] += 1
                elif nm in PY_TRIG:
                    c["trig"] += 1
                    c["by_name"][PY_TRIG[nm]] = c["by_name"].get(PY_TRIG[nm], 0) + 1
                elif nm is not None:
                    c["calls"][nm] = c["calls"].get(nm, 0) + 1
    return c


def python_functions(src: str) -> list:
    tree = ast.parse(src)
    comments = {}
    for t in tokenize.generate_tokens(io.StringIO(src).readline):
        if t.type == tokenize.COMMENT:
            comments[t.start[0]] = t.string
    lines = src.splitlines()
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        start = min([node.lineno] + [dd.lineno for dd in node.decorator_list])
        block = []
        ln = start - 1
        while ln >= 1 and lines[ln - 1].lstrip().startswith("#"):
            block.insert(0, comments.get(ln, lines[ln - 1].strip()))
            ln -= 1
        ops = [b for b in block if "ops:" in b]
        comment = ops[-1] if ops else None
        out.append(cbuild.CFunction(name=node.name, line=node.lineno, comment=comment,
                                    declared=cbuild.parse_ops_comment(comment) if comment else None,
                                    counted=count_ops_python(node)))
    return out


@pytest.mark.parametrize("name,flags", VARIANTS, ids=VARIANT_IDS)
def test_python_every_function_has_ops_comment(gen, name, flags):
    d = gen.dir(name, *flags)
    funcs = python_functions((d / f"{name}.py").read_text())
    assert {"fk", "fk_matrix"} <= {f.name for f in funcs}
    missing = [f"{f.name} (line {f.line})" for f in funcs if f.declared is None]
    assert not missing, f"{name}.py: functions without a '# ops:' line just above: {missing}"


@pytest.mark.parametrize("name,flags", VARIANTS, ids=VARIANT_IDS)
def test_python_ops_comments(gen, name, flags):
    """The counts in each '# ops:' line equal the operators in the body
    (shape/tuple arithmetic and comparisons with None/str are not counted)."""
    d = gen.dir(name, *flags)
    funcs = python_functions((d / f"{name}.py").read_text())
    problems, msg = _ops_report(f"{name}.py", funcs)
    assert not problems, msg

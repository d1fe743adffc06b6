"""--emit latex: the derivation as a document to read.

Checked here: the document compiles with pdflatex without errors or overfull
boxes and within its page budget, its main text holds no generated temporary;
the FK equations it typesets (the very sympy objects, evaluated) agree with the
independent reference (tests/reference.py) at random joint values and, for the
symbolic arm, random link lengths; the IK constants and formulas it prints,
applied by hand to the seed's table 6.5 pose, give the table 6.5 angles; the
op-count table equals the ops: lines of the emitted NumPy module.

The IK closed form (derive/printers/latex_ik_formulas.py, the objects the
document prints) is evaluated here at poses of random joint values: every
real branch reproduces the pose by the reference FK, one of them is the
generating q, and the set equals the exact solutions of the NumPy module
(the generated one for the shipped arms, the plan's NumPy solver for the arms
of tests/test_ik_families.py, one per family).
"""
import math
import re
import shutil
import subprocess

import numpy as np
import sympy as sp
import pytest

import reference as ref
from derive import loaders
from derive.commands.cli import main
from derive.fk import available_forms
from derive.ik.plan import plan
from derive.printers import latex_doc, latex_fk, latex_ik, latex_ik_formulas

TABLE_6_5 = (0.6283, 0.5236, 0.4488, 0.5236, 0.2856, 1.0472)
#: the thesis_arm document's page budget (FK and IK, three formulations)
PAGES_THESIS = 25
#: the page budgets of the other documents (README "The derivation as a document"):
#: numeric, every formulation of the robot's FK, the IK section
PAGES = {"staubli_tx60": 30, "ur5": 30, "puma560": 30, "franka_panda": 30, "staubli_tx60l": 30,
         "thesis_arm": 30}
#: the IK section alone of one arm per family (tests/test_ik_families.py, test_ik_near.py)
PAGES_FAMILY = 10
HAVE_PDFLATEX = shutil.which("pdflatex") is not None
TEMPORARY = re.compile(r"(?<![A-Za-z\\])[tuw]_\{\d+\}")


@pytest.fixture(scope="module")
def thesis_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("tex")
    assert main(["thesis_arm", "--symbolic", "--emit", "code,latex", "--out", str(out), "-q"]) == 0
    return out / "thesis_arm"


def compile_tex(path):
    proc = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", path.name],
                          cwd=path.parent, capture_output=True, text=True, timeout=300)
    log = path.with_suffix(".log").read_text(errors="replace")
    assert proc.returncode == 0, proc.stdout[-3000:]
    m = re.search(r"Output written on .*\((\d+) pages?", log)
    assert m, log[-2000:]
    return int(m.group(1)), log


def main_text(text):
    return text.split(r"\appendix")[0]


def test_document_structure(thesis_out):
    text = (thesis_out / "thesis_arm.tex").read_text()
    body = main_text(text)
    for form in ("poe", "quaternion", "dualquat"):
        assert rf"(\texttt{{{form}}})" in body
    assert r"\section{Inverse kinematics}" in body and "SP3 for $\\theta_{3}$" in body
    # link lengths stay symbols, the seed's law of cosines for θ3: A = -l1 l2
    assert "A = - l_{1} l_{2}" in body
    assert r"x &= c_{1} \bigl(" in body or r"x &= \left(c_{2} l_{1}" in body or "x &= c_{1}" in body
    assert not TEMPORARY.search(body), TEMPORARY.search(body).group(0)
    for word in ("CopySign", "Piecewise", r"\text{otherwise}", r"\text{if }"):
        assert word not in body
    assert r"\appendix" not in text  # the listing only on request


@pytest.mark.skipif(not HAVE_PDFLATEX, reason="pdflatex not installed (Debian texlive-latex-base)")
def test_pdflatex_compiles_without_overfull_boxes(thesis_out):
    pages, log = compile_tex(thesis_out / "thesis_arm.tex")
    assert "Overfull \\hbox" not in log, re.findall(r"Overfull \\hbox.*", log)[:5]
    assert pages <= PAGES_THESIS


def _ops_lines(py_text):
    """{function: 'mul=… …'} from the '# ops:' line above each def."""
    out = {}
    lines = py_text.splitlines()
    for a, b in zip(lines, lines[1:]):
        m = re.match(r"# ops: (.*)", a)
        d = re.match(r"def _?(\w+)\(", b)
        if m and d:
            out[d.group(1)] = dict(re.findall(r"(mul|add|neg|div|sqrt|trig|cmp)=(\d+)", m.group(1)))
    return out


def test_op_count_table_equals_emitted_ops_lines(thesis_out):
    text = (thesis_out / "thesis_arm.tex").read_text()
    ops = _ops_lines((thesis_out / "thesis_arm.py").read_text())
    rows = re.findall(r"\\texttt\{(fk|ik)\\_(\w+)\} & (\d+) & (\d+) & (\d+) & (\d+) & (\d+) & (\d+) & (\d+)",
                      text)
    assert len(rows) == 6
    for kind, form, *nums in rows:
        want = ops[f"{kind}_{form}"]
        got = dict(zip(("mul", "add", "neg", "div", "sqrt", "trig", "cmp"), nums))
        for k in got:
            assert got[k] == want.get(k, "0"), (kind, form, k)


# ---------------------------------------------------------------------------
# the typeset FK against the reference

FK_CASES = [("thesis_arm", True, f) for f in ("poe", "quaternion", "dualquat")]
FK_CASES += [(name, False, f) for name in ("staubli_tx60", "ur5") for f in ("dh", "poe", "quaternion", "dualquat")]
FK_CASES += [("puma560", False, "dh"), ("puma560", False, "poe"), ("franka_panda", False, "poe"),
             ("staubli_tx60l", False, "dualquat"), ("thesis_arm", False, "dh")]


@pytest.mark.parametrize("name,symbolic,form", FK_CASES)
def test_typeset_fk_equals_reference(name, symbolic, form):
    robot = loaders.load(name)
    rng = np.random.default_rng(12)
    r = robot if symbolic else robot.numeric()
    eqs = latex_fk.fk_equations(r, form)
    for _ in range(3):
        params = {s.name: float(v) * rng.uniform(0.5, 1.5) for s, v in robot.parameters} if symbolic else None
        R = ref.load_robot(name, params)
        q = rng.uniform(-math.pi, math.pi, robot.n)
        pos, rot = latex_fk.evaluate(eqs, q, {s: params[s.name] for s, _ in robot.parameters}
                                     if symbolic else None)
        T = R.fk_matrix(q)
        assert np.abs(np.array(pos) - T[:3, 3]).max() < 1e-12
        rot = np.array(rot)
        if rot.shape == (4,):
            want = ref.matrix_to_quat(T[:3, :3])
            rot = rot if rot[0] >= 0 else -rot
            assert np.abs(rot - want).max() < 1e-12
        else:
            assert np.abs(rot - T[:3, :3]).max() < 1e-12


# ---------------------------------------------------------------------------
# the typeset IK on the seed's table 6.5

def _rot(k, t):
    return ref.rodrigues(np.asarray(k, float), t)


def _sp1(k, x, z):
    """The document's SP1: θ = atan2(kᵀ(x × z), xᵀz − (kᵀx)(kᵀz))."""
    k, x, z = (np.asarray(v, float) for v in (k, x, z))
    return math.atan2(k @ np.cross(x, z), x @ z - (k @ x) * (k @ z))


def _sp2(ka, kb, x, y):
    """The document's SP2: both (θa, θb) of R(ka, θa) R(kb, θb) x = y."""
    ka, kb, x, y = (np.asarray(v, float) for v in (ka, kb, x, y))
    kap = ka @ kb
    al = (kap * (kb @ x) - ka @ y) / (kap ** 2 - 1)
    be = (kap * (ka @ y) - kb @ x) / (kap ** 2 - 1)
    n = np.cross(ka, kb)
    g2 = (x @ x - al ** 2 - be ** 2 - 2 * kap * al * be) / (n @ n)
    out = []
    for sg in (1, -1):
        z = al * ka + be * kb + sg * math.sqrt(max(g2, 0)) * n
        out.append((_sp1(ka, z, y), _sp1(kb, x, z)))
    return out


def _angdiff(a, b):
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def test_typeset_ik_gives_table_6_5():
    robot = loaders.load("thesis_arm")
    values = robot.parameter_values
    docs = latex_ik.step_docs(plan(robot), robot, values)
    ev = lambda v: np.array([float(x.subs(values)) for x in v])  # noqa: E731
    const = [{c.tex.split(" = ")[0]: c for c in d.constants} for d in docs]
    assert [d.subproblem for d in docs] == ["setup", "SP3", "SP2", "SP2", "SP1"]
    assert all(c.value is not None for cs in const for c in cs.values())  # all named, no numbers
    T = ref.load_robot("thesis_arm").fk_matrix(np.array(TABLE_6_5))
    Minv = np.array(const[0]["M^{-1}"].value.subs(values), dtype=float)
    w = (T @ Minv @ np.append(ev(const[0]["p_w"].value), 1))[:3]
    # step 2: A cos θ3 + B sin θ3 = E with the printed A, B, C
    red = dict((k, v) for k, v in docs[1].reduced if not isinstance(v, str))
    A, B, C = (float(red[k].subs(values)) for k in ("A", "B", "C"))
    u, v = ev(const[1]["p_w - p_{3}"].value), ev(const[1]["p_b - p_{3}"].value)
    delta2 = float(np.sum((w - ev(const[1]["p_b"].value)) ** 2))
    E = 0.5 * (u @ u + v @ v - delta2) - C
    disc = A * A + B * B - E * E
    roots3 = [math.atan2(B, A) + sg * math.atan2(math.sqrt(max(disc, 0)), E) for sg in (1, -1)]
    found = []
    k = [ev(robot.joints[i].axis) for i in range(6)]
    pb = ev(const[1]["p_b"].value)
    for t3 in roots3:
        # step 3: R(k2, θ2) u = R(k1, −θ1) t
        uu = ev(const[2]["p_{3} - p_b"].value) + _rot(k[2], t3) @ ev(const[2]["p_w - p_{3}"].value)
        for t1, t2 in _sp2(k[0], k[1], uu, w - pb):
            Rw = (_rot(k[0], t1) @ _rot(k[1], t2) @ _rot(k[2], t3)).T @ T[:3, :3]
            # step 4: R(k5, θ5) k6 = R(k4, −θ4) R_w k6
            for t4, t5 in _sp2(k[3], k[4], k[5], Rw @ k[5]):
                vv = ev(const[4]["v"].value)
                t6 = _sp1(k[5], vv, (_rot(k[3], t4) @ _rot(k[4], t5)).T @ Rw @ vv)
                found.append((t1, t2, t3, t4, t5, t6))
    assert len(found) == 8
    best = min(max(_angdiff(a, b) for a, b in zip(s, TABLE_6_5)) for s in found)
    assert best < 1e-9


# ---------------------------------------------------------------------------
# every shipped robot, numeric, and ur5's three-parallel family

#: the formulations each robot's document is built with here (all four for the TX60 and
#: the UR5; the others share the FK equations of the reference test above, which are cached)
DOC_ROBOTS = {"staubli_tx60": None, "ur5": None, "puma560": ("dh", "poe"), "franka_panda": ("poe",),
              "staubli_tx60l": ("dualquat",), "thesis_arm": ("dh",)}


@pytest.mark.skipif(not HAVE_PDFLATEX, reason="pdflatex not installed (Debian texlive-latex-base)")
@pytest.mark.parametrize("name", DOC_ROBOTS)
def test_every_robot_document_compiles(tmp_path, name):
    robot = loaders.load(name)
    forms = DOC_ROBOTS[name] or available_forms(robot)
    try:
        plan(robot)
        ik = {f: None for f in ("poe",)}
    except Exception:
        ik = None
    text = latex_doc.document(robot, {f: None for f in forms}, ik, symbolic=False, version="test")
    assert not TEMPORARY.search(main_text(text))
    path = tmp_path / f"{name}.tex"
    path.write_text(text)
    pages, log = compile_tex(path)
    assert "Overfull \\hbox" not in log, re.findall(r"Overfull \\hbox.*", log)[:5]
    assert pages <= PAGES[name]
    if ik:
        assert r"\section{Inverse kinematics}" in text


@pytest.mark.skipif(not HAVE_PDFLATEX, reason="pdflatex not installed (Debian texlive-latex-base)")
def test_listing_appendix_in_two_columns(tmp_path):
    assert main(["puma560", "--forms", "dh", "--no-ik", "--emit", "latex,listing", "--out", str(tmp_path),
                 "-q"]) == 0
    path = tmp_path / "puma560" / "puma560.tex"
    text = path.read_text()
    assert r"\appendix" in text and r"\begin{multicols}{2}" in text.split(r"\appendix")[1]
    _, log = compile_tex(path)
    assert "Overfull \\hbox" not in log, re.findall(r"Overfull \\hbox.*", log)[:5]


def test_library_fragments_per_formulation():
    robot = loaders.load("thesis_arm")
    fk = latex_doc.fk_document(robot, "quaternion", symbolic=True)
    assert fk.startswith(r"\subsection{Forward kinematics with quaternions") and r"\documentclass" not in fk
    assert "l_{1}" in fk and not TEMPORARY.search(fk)
    ik = latex_doc.ik_document(robot, "dualquat", symbolic=True)
    assert r"\section{Inverse kinematics}" in ik and "SP2 for $\\theta_{4}, \\theta_{5}$" in ik
    assert latex_doc.ik_document(loaders.load("franka_panda"), "poe") == ""  # 7 joints: no IK plan


def test_dh_note_follows_the_family():
    """The dh note says what the family's dh code reads off the D-H rotation: Euler
    angles of the spherical wrist (TX60), (φ, θ5, θ6) of the UR family (UR5)."""
    tx60 = latex_doc.ik_document(loaders.load("staubli_tx60"), "dh")
    ur5 = latex_doc.ik_document(loaders.load("ur5"), "dh")
    assert "R_{36}" in tx60 and "R_{36}" not in ur5
    assert r"R_z(\varphi) R_x(\alpha_4) R_z(\theta_5)" in ur5


def test_seed_tables_match_derive_tables(thesis_out):
    """The document's tables 6.2 and 6.3 print the rows of ``derive tables --format latex``."""
    from derive.commands.tables import render, rows
    cli = {}
    for line in render(rows(robots=[], n_values=()), "latex").splitlines():
        cells = [c.strip() for c in line.rstrip("\\ ").split("&")]
        if cells[0] in ("6.2", "6.3"):
            # table operation formulation n mul add seed_mul seed_add note
            cli[cells[1]] = tuple(int(x) for x in (cells[6], cells[7], cells[4], cells[5]))
    doc = {}
    for m in re.finditer(r"^(6\.[23]) & ([a-z ]+) & (\d+) & (\d+) & (\d+) & (\d+) & (\d+) & (\d+) & (\d+) &",
                         (thesis_out / "thesis_arm.tex").read_text(), re.M):
        seed_mul, seed_add, seed_total, mul, add, total = (int(x) for x in m.groups()[3:])
        assert seed_total == seed_mul + seed_add and total == mul + add
        doc[m.group(2)] = (seed_mul, seed_add, mul, add)
    assert len(doc) == len(cli) == 4
    assert doc == cli


# ---------------------------------------------------------------------------
# the typeset IK closed form at poses of random joint values

N_IK_POSES = 4


def evaluate_formulas(F, T, values=None):
    """Every real branch of the closed form ``F`` for the 4x4 target ``T``: the
    definitions and angles evaluated in order, each ± step taken both ways (a
    branch whose square root is of a negative number does not exist); the
    angles in the arm's joint order."""
    rs, ts = F.pose
    env0 = {rs[i][j]: T[i, j] for i in range(3) for j in range(3)}
    env0.update({ts[i]: T[i, 3] for i in range(3)})
    env0.update(values or {})

    def fn(e):
        e = sp.sympify(e).subs(values or {})
        free = sorted(e.free_symbols, key=str)
        return sp.lambdify(free, e, "math"), free

    steps = [(st.sign, [(d.symbol, *fn(d.expr)) for d in st.defs], [(a.joint, *fn(a.expr)) for a in st.angles])
             for st in F.steps]
    out = []

    def walk(i, env):
        if i == len(steps):
            q = np.zeros(6)
            for j in range(1, 7):
                q[F.arm_joint(j) - 1] = env[F.angle_symbols[j][0]]
            out.append(q)
            return
        sign, defs, angles = steps[i]
        for sg in ((1.0, -1.0) if sign is not None else (None,)):
            e = dict(env)
            if sign is not None:
                e[sign] = sg
            try:
                for s, f, free in defs:
                    e[s] = f(*[e[x] for x in free])
                for j, f, free in angles:
                    th, c, s_ = F.angle_symbols[j]
                    e[th] = f(*[e[x] for x in free])
                    e[c], e[s_] = math.cos(e[th]), math.sin(e[th])
            except ValueError:  # sqrt of a negative number: the branch does not exist
                continue
            walk(i + 1, e)
    walk(0, env0)
    return out


def _angle_dist(a, b):
    return float(np.abs((np.asarray(a) - np.asarray(b) + math.pi) % (2 * math.pi) - math.pi).max())


def check_closed_form(robot, R, peer, rng, values=None, n=N_IK_POSES, tol=1e-9):
    """At n poses of random q: every branch of the typeset closed form reproduces
    the pose by the reference FK ``R``, one is q, and they are the exact
    solutions ``peer(T)`` gives (a list of angle vectors)."""
    F = latex_ik_formulas.formulas(plan(robot), robot)
    worst = 0.0
    for q in R.sample(n, int(rng.integers(1 << 30))):
        T = R.fk_matrix(q)
        sols = evaluate_formulas(F, T, values)
        assert sols
        for s in sols:
            err = np.abs(R.fk_matrix(s) - T).max()
            worst = max(worst, err)
            assert err < tol, (s, err)
        assert min(_angle_dist(s, q) for s in sols) < tol
        want = peer(T)
        assert len(want) == len(sols), (len(want), len(sols))
        for w in want:
            assert min(_angle_dist(s, w) for s in sols) < 1e-7
    return worst


def _module_peer(mod):
    def peer(T):
        r = mod.ik(ref.matrix_to_pose(T))
        return [r.q[i] for i in range(r.q.shape[0]) if r.valid[i] and r.exact[i]]
    return peer


def test_typeset_ik_closed_form_reproduces_poses(thesis_out):
    """thesis_arm (symbolic, at the file's and at random lengths), staubli_tx60 and ur5."""
    from derive.genmod import import_module
    rng = np.random.default_rng(65)
    robot = loaders.load("thesis_arm")
    vals = {s: float(v) for s, v in robot.parameter_values.items()}
    mod = import_module(thesis_out / "thesis_arm.py")
    check_closed_form(robot, ref.load_robot("thesis_arm"), _module_peer(mod), rng, vals)
    # the seed's table 6.5: its pose gives its angles
    F = latex_ik_formulas.formulas(plan(robot), robot)
    sols = evaluate_formulas(F, ref.load_robot("thesis_arm").fk_matrix(np.array(TABLE_6_5)), vals)
    assert len(sols) == 8 and min(_angle_dist(s, TABLE_6_5) for s in sols) < 1e-9
    for name in ("staubli_tx60", "ur5"):
        mod = import_module(ref.REPO / "generated" / name / f"{name}.py")
        check_closed_form(loaders.load(name).numeric(), ref.load_robot(name), _module_peer(mod), rng)


def _family_arms(tmp):
    """One arm per family: tests/test_ik_families.py's arms and its shipped ones, the
    near-ideal TX60 of tests/test_ik_near.py."""
    import test_ik_families as tf
    import test_ik_near as tn
    from derive.ik.plan import FAMILY_PARALLEL
    out = {}
    for key, text in list(tf.ARMS.items()) + [("tx60_cal", tn.tx60_calibrated())]:
        path = tmp / f"{key}.yaml"
        path.write_text(text)
        out[key] = (loaders.load(str(path)), ref.load_robot(path), None)
    out["staubli_tx60_parallel"] = (loaders.load("staubli_tx60"), ref.load_robot("staubli_tx60"), FAMILY_PARALLEL)
    return out


@pytest.fixture(scope="module")
def family_arms(tmp_path_factory):
    return _family_arms(tmp_path_factory.mktemp("families"))


def test_family_closed_form_reproduces_poses(family_arms):
    from derive.ik.plan import solve
    families = set()
    rng = np.random.default_rng(66)
    for key, (robot, R, family) in family_arms.items():
        if family is not None or key == "tx60_cal":
            continue
        pl = plan(robot)
        families.add(pl.family)
        peer = lambda T, pl=pl: [q for q, f in solve(pl, T) if f == "exact"]  # noqa: E731
        check_closed_form(robot.numeric(), R, peer, rng)
    assert len(families) == 5


def test_forced_parallel_family_closed_form():
    """spherical_two_parallel (the TX60 planned with it, no shipped arm has it alone)."""
    from derive.ik.plan import FAMILY_PARALLEL, solve
    robot = loaders.load("staubli_tx60").numeric()
    pl = plan(robot, family=FAMILY_PARALLEL)
    F = latex_ik_formulas.formulas(pl, robot)
    R = ref.load_robot("staubli_tx60")
    for q in R.sample(N_IK_POSES, 67):
        T = R.fk_matrix(q)
        sols = evaluate_formulas(F, T)
        assert all(np.abs(R.fk_matrix(s) - T).max() < 1e-9 for s in sols)
        assert min(_angle_dist(s, q) for s in sols) < 1e-9
        assert len(sols) == len([1 for _, f in solve(pl, T) if f == "exact"])


def test_near_ideal_closed_form_starts_the_polish(family_arms):
    """A near-ideal arm: the closed form is the ideal arm's; at poses of the true arm one
    branch lies within the idealisation's size of q (the Newton steps take it from there)."""
    robot, R, _ = family_arms["tx60_cal"]
    pl = plan(robot)
    assert pl.idealisation is not None
    F = latex_ik_formulas.formulas(pl, robot.numeric())
    for q in R.sample(N_IK_POSES, 68):
        sols = evaluate_formulas(F, R.fk_matrix(q))
        assert 1e-9 < min(_angle_dist(s, q) for s in sols) < 1e-2


@pytest.mark.skipif(not HAVE_PDFLATEX, reason="pdflatex not installed (Debian texlive-latex-base)")
def test_family_ik_sections_compile(tmp_path, family_arms):
    """The IK sections of one arm per family (and the near-ideal arm) in one document:
    no error, no overfull box, no temporary, each within PAGES_FAMILY pages."""
    parts, keys = [], []
    first = None
    for key, (robot, _, family) in family_arms.items():
        keys.append(key)
        if first is None:
            first = latex_doc.document(robot, {}, None, version="test")
        body = latex_doc.ik_document(robot, "poe", family=family)
        assert body and not TEMPORARY.search(body)
        n = len(latex_ik_formulas.formulas(plan(robot, family), robot.numeric()).steps)
        assert body.count(r"\operatorname{atan2}") >= n - 2  # the angle formulas are typeset
        parts.append(rf"\clearpage\typeout{{ARM {key} \thepage}}" + "\n" + body)
        if key == "tx60_cal":
            from derive.ik.near import EXACT_TOL  # the note states the tolerance the generated code checks
            from derive.printers.latex_ik import fmt_number
            assert "near-ideal" in body and rf"\le {fmt_number(EXACT_TOL)}$~m" in body
    text = first.replace(r"\end{document}", "\n".join(parts) + "\n\\clearpage\\typeout{ARM end \\thepage}\n"
                         "\\end{document}")
    path = tmp_path / "families.tex"
    path.write_text(text)
    pages, log = compile_tex(path)
    assert "Overfull \\hbox" not in log, re.findall(r"Overfull \\hbox.*", log)[:5]
    marks = [(k, int(p)) for k, p in re.findall(r"ARM (\w+) (\d+)", log)]
    assert [k for k, _ in marks] == keys + ["end"]
    for (k, a), (_, b) in zip(marks, marks[1:]):
        assert b - a <= PAGES_FAMILY, (k, b - a)


# ---------------------------------------------------------------------------
# a general 6R arm (derive/printers/latex_general.py): the Jaco-like arm of tests/test_ik_general.py

#: the Jaco-like arm's document (numeric, every FK formulation, the general_6r IK section)
PAGES_GENERAL = 12


@pytest.fixture(scope="module")
def jaco_doc(tmp_path_factory):
    import test_ik_general as tg
    name, text = tg._jaco_like()
    out = tmp_path_factory.mktemp("jaco")
    path = out / f"{name}.yaml"
    path.write_text(text)
    assert main([str(path), "--emit", "latex", "--out", str(out / "gen"), "-q"]) == 0
    from derive.ik.plan import plan_general
    return out / "gen" / name / f"{name}.tex", plan_general(loaders.load(str(path))), ref.load_robot(path)


@pytest.mark.skipif(not HAVE_PDFLATEX, reason="pdflatex not installed (Debian texlive-latex-base)")
def test_general_6r_document_compiles_with_ik_section(jaco_doc):
    tex_path, pl, _ = jaco_doc
    text = tex_path.read_text()
    assert r"\section{Inverse kinematics}" in text and r"\subsection*{The 14 equations}" in text
    assert pl.general.lift == "macaulay" and r"$24 \times 16$ Macaulay lift" in text
    assert rf"x_{{{pl.general.variable}}} = \tan" in text
    # the rows printed are those latex_general builds from equations(pl), the objects checked below
    from derive.printers import latex_general
    for e in latex_general.general_context(pl)["shown"]:
        for row in e["lhs"] + e["rhs"]:
            assert row in text
    pages, log = compile_tex(tex_path)
    assert "Overfull \\hbox" not in log, re.findall(r"Overfull \\hbox.*", log)[:5]
    assert pages <= PAGES_GENERAL


def test_general_6r_equations_vanish_at_generating_q(jaco_doc):
    """The 14 typeset equations P(θ3) X45 = Q(l, w) X12 (the sympy objects, full precision), at
    random q with the line of axis 6 from the reference FK's pose."""
    from derive.printers import latex_general as lg
    _, pl, r = jaco_doc
    P, Q, X45, X12 = lg.equations(pl)
    f = sp.lambdify(lg.C + lg.S + lg.POSE, P * X45 - Q * X12, "numpy")
    worst = 0.0
    for q in np.random.default_rng(3).uniform(-math.pi, math.pi, (5, 6)):
        l, w = lg.pose_line(pl, r.fk_matrix(q))
        res = np.asarray(f(*np.cos(q), *np.sin(q), *l, *w), float)
        worst = max(worst, float(np.max(np.abs(res))))
    assert worst <= 1e-9, worst
    # and they are not identities: θ3 off by 0.3 rad breaks them
    wrong = q + np.array([0, 0, 0.3, 0, 0, 0])
    l, w = lg.pose_line(pl, r.fk_matrix(q))
    assert np.max(np.abs(np.asarray(f(*np.cos(wrong), *np.sin(wrong), *l, *w), float))) > 1e-3


def test_general_ik_section_follows_the_method(tmp_path):
    """The document's IK section is that of the IK generated: the general one for --method
    general forced on an arm with a closed form (UR5), none with --no-ik on a general arm."""
    import test_ik_general as tg
    assert main(["ur5", "--method", "general", "--forms", "poe", "--emit", "latex", "--out",
                 str(tmp_path / "forced"), "-q"]) == 0
    text = (tmp_path / "forced" / "ur5" / "ur5.tex").read_text()
    assert r"\section{Inverse kinematics}" in text and r"\subsection*{The 14 equations}" in text
    name, yaml_text = tg._jaco_like()
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml_text)
    assert main([str(path), "--no-ik", "--forms", "poe", "--emit", "latex", "--out", str(tmp_path / "noik"), "-q"]) == 0
    text = (tmp_path / "noik" / name / f"{name}.tex").read_text()
    assert r"\section{Inverse kinematics}" not in text and "14 equations" not in text

"""The LaTeX document of a derivation (``--emit latex``): the model, the forward
kinematics of each formulation as equations (:mod:`.latex_fk`), the inverse
kinematics step by step from the plan (:mod:`.latex_ik`), the operation counts,
and the program listing only as an optional appendix.

Entry points: :func:`fk_document` / :func:`ik_document` (LaTeX fragments of one
formulation, for the library API) and :func:`document` (the whole file).
Layout lives in ``templates/latex/``; this module writes the math.
"""
from __future__ import annotations

import functools
import re

import sympy as sp

from . import latex_fk as lf
from .latex_eq import LINE, _round, eq_lines, pack, tex, width  # noqa: F401 (re-exported)
from . import latex_ik as li
from . import latex_ik_formulas as lfm
from . import text as tx


FORM_TITLES = {"dh": "Denavit--Hartenberg matrices", "poe": "product of exponentials",
               "quaternion": "quaternions", "dualquat": "dual quaternions"}


def _env():
    """The templates (``templates/latex/``), found as :func:`derive.emit.template_dir`
    finds them (not imported from there: emit calls this module)."""
    from pathlib import Path

    import jinja2
    here = Path(__file__).resolve().parent.parent
    for cand in (here / "templates", here.parent / "templates"):
        if (cand / "latex" / "document.tex.j2").exists():
            return jinja2.Environment(loader=jinja2.FileSystemLoader(str(cand)), keep_trailing_newline=True,
                                      trim_blocks=True, lstrip_blocks=True, undefined=jinja2.StrictUndefined)
    raise FileNotFoundError("derive templates not found (neither in the package nor the checkout)")


# ---------------------------------------------------------------------------
# expressions to lines

def param_names(robot):
    from .latex import symbol_names
    return symbol_names([s for s, _ in robot.parameters])


def vec(v, names) -> str:
    return r"\left(" + ", ".join(tex(x, names) for x in v) + r"\right)"


def matrix(M, names) -> str:
    M = sp.Matrix(M)
    return (r"\begin{bmatrix}" + r" \\ ".join(" & ".join(tex(M[i, j], names) for j in range(M.cols))
                                              for i in range(M.rows)) + r"\end{bmatrix}")


def matrix_fits(M, names, lhs="") -> bool:
    M = sp.Matrix(M)
    cols = [max(width(tex(M[i, j], names)) for i in range(M.rows)) for j in range(M.cols)]
    return sum(cols) + 3 * M.cols + width(lhs) <= LINE


# ---------------------------------------------------------------------------
# the model

def model(robot, names):
    """Rows of the table of axes, points and moments, and the home pose."""
    rows = []
    for i, j in enumerate(robot.joints, 1):
        m = lf.moment(j.point, j.axis)
        rows.append(dict(i=i, type=j.type, d=vec(j.axis, names), p=vec(j.point, names),
                         m=vec(m, names) if j.revolute else "--"))
    home = (vec(robot.home_position, names), vec(robot.home_orientation, names))
    return rows, home


def model_fits(rows) -> bool:
    """The axes table fits the page (else the template lists the joints one per line)."""
    return all(width(r["d"] + r["p"] + r["m"]) <= LINE - 12 for r in rows)


def dh_rows(robot, names):
    if robot.dh is None:
        return None
    out = []
    for i, r in enumerate(robot.dh.rows, 1):
        var = rf"\theta_{{{i}}}" if r.type == "revolute" else rf"d_{{{i}}}"
        sign = "" if r.sign == 1 else "-"
        off = "" if r.offset == 0 else " + " + tex(r.offset, names)
        theta = (sign + var + off) if r.type == "revolute" else tex(r.theta, names)
        d = tex(r.d, names) if r.type == "revolute" else (sign + var + off + (" + " + tex(r.d, names)
                                                                             if r.d != 0 else ""))
        out.append(dict(i=i, theta=theta, d=d, a=tex(r.a, names), alpha=tex(r.alpha, names)))
    return dict(convention=robot.dh.convention, derived=robot.dh.derived, rows=out,
                base=None if robot.dh.base is None else matrix(robot.dh.base, names),
                tool=None if robot.dh.tool is None else matrix(robot.dh.tool, names))


# ---------------------------------------------------------------------------
# forward kinematics

def _vector_rows(lhs, v, names, comps="xyz", lead="&\\quad "):
    """``lhs = (a, b, c)`` as one row if it fits, else one component per row."""
    one = f"{lhs} = {vec(v, names)}"
    if width(one) <= LINE - 8:
        return [lead + one]
    rows = []
    base = f"({lhs})" if ("_" in lhs or "^" in lhs) else lhs
    for c, e in zip(comps, v):
        sub = eq_lines(f"{base}_{{{c}}}", e, names)
        rows.append(lead + sub[0].replace("&=", "=", 1))
        rows += [lead + r.replace("&\\quad", "\\quad", 1) for r in sub[1:]]
    return rows


def _matrix_rows(lhs, M, names):
    if matrix_fits(M, names, lhs):
        return [f"{lhs} = {matrix(M, names)}"]
    M = sp.Matrix(M)
    return pack([f"{lhs}_{{{i + 1}{j + 1}}} = {tex(M[i, j], names)}" for i in range(3) for j in range(3)])


def _factor_rows(eqs, names):
    rows = []
    for f in eqs.factors:
        if eqs.form in ("poe", "dh"):
            R, t = f.rhs
            one = f"{f.lhs} &: R = {matrix(R, names)}, \\quad t = {vec(t, names)}"
            if width(one) <= LINE and matrix_fits(R, names, f.lhs + " t = " + vec(t, names)):
                rows.append(one)
            else:
                mr = _matrix_rows("R", R, names)
                rows.append(f"{f.lhs} &: {mr[0]}")
                rows += [rf"&\quad {r}" for r in mr[1:]]
                rows += _vector_rows("t", t, names)
        elif eqs.form == "quaternion":
            vr = _vector_rows(f.lhs, f.rhs, names, "wxyz", lead="")
            rows += [vr[0].replace(" = ", " &= ", 1)] + ["&" + r for r in vr[1:]]
        else:
            r, d = f.rhs
            one = f"{f.lhs} &= {vec(r, names)} + \\varepsilon\\, {vec(d, names)}"
            if width(one) <= LINE:
                rows.append(one)
            else:
                rows.append(f"{f.lhs} &= {vec(r, names)} + \\varepsilon\\, {f.lhs}^0")
                rows += _vector_rows(f"{f.lhs}^0", d, names, "wxyz")
    return rows


def _part_blocks(eqs, names):
    """[(heading LaTeX, rows)] for the named partial products."""
    blocks = []
    for p in eqs.parts:
        if isinstance(p.rhs, sp.MatrixBase):
            base = names[p.syms[0]].split("_")[0]
            lhs = f"{p.lhs} = ({base}_{{ij}})"
            if matrix_fits(p.rhs, names, lhs):
                blocks.append((None, [f"{lhs} &= {matrix(p.rhs, names)}"]))
                continue
            rows = []
            items = []
            for s, e in zip(p.syms, list(p.rhs)):
                one = f"{names[s]} = {tex(e, names)}"
                if width(one) <= LINE // 2 - 4:
                    items.append(one)
                else:
                    if items:
                        rows += ["&" + r for r in pack(items)]
                        items = []
                    rows += eq_lines(names[s], e, names)
            if items:
                rows += ["&" + r for r in pack(items)]
            blocks.append((f"${lhs}$:", rows))
        else:
            rows = []
            items = []
            for s, e in zip(p.syms, p.rhs):
                one = f"{names[s]} = {tex(e, names)}"
                if width(one) <= LINE // 2 - 4:
                    items.append(one)
                else:
                    if items:
                        rows += ["&" + r for r in pack(items)]
                        items = []
                    rows += eq_lines(names[s], e, names)
            if items:
                rows += ["&" + r for r in pack(items)]
            blocks.append(((f"${p.lhs}$:" if p.lhs else None), rows))
    return blocks


SHEPPERD = (r"The quaternion of $R = (r_{ij})$ (Shepperd's method, as the generated code): if "
            r"$r_{11} + r_{22} + r_{33} > 0$, $q_w = \tfrac12\sqrt{1 + r_{11} + r_{22} + r_{33}}$, "
            r"$q_x = (r_{32} - r_{23})/(4 q_w)$, $q_y = (r_{13} - r_{31})/(4 q_w)$, "
            r"$q_z = (r_{21} - r_{12})/(4 q_w)$; otherwise from the largest diagonal entry $r_{ii}$, "
            r"$q_i = \tfrac12\sqrt{1 + 2 r_{ii} - r_{11} - r_{22} - r_{33}}$ and the other components "
            r"divided by $4 q_i$; finally $q \to -q$ where $q_w < 0$.")


def _flatten(x):
    if x is None:
        return []
    if isinstance(x, (tuple, list)):
        return [y for e in x for y in _flatten(e)]
    if isinstance(x, sp.MatrixBase):
        return list(x)
    return [x]


def fk_context(robot, form, symbolic):
    """The template context of one formulation's FK section."""
    r = robot if symbolic else robot.numeric()
    eqs = lf.fk_equations(r, form)
    names = dict(param_names(robot))
    names.update(eqs.angles.tex)
    used = set()
    for e in _flatten([f.rhs for f in eqs.factors] + [p.rhs for p in eqs.parts] + [e.rhs for e in eqs.pose]
                      + list(eqs.position)):
        used |= sp.sympify(e).free_symbols
    inv = {v: k for k, v in eqs.angles.tex.items()}
    legend = [f"{a} = {b}" for a, b in eqs.angles.definitions(False) + eqs.angles.definitions(True)
              if re.search(r"_\{\d+[+\-]?\d", a) and inv.get(a) in used]
    pose = []
    for e in eqs.pose:
        if e.rhs is None:
            continue
        if isinstance(e.rhs, sp.MatrixBase):
            if matrix_fits(e.rhs, names, "R"):
                pose.append(f"R &= {matrix(e.rhs, names)}")
            else:
                for i in range(3):
                    for j in range(3):
                        pose += eq_lines(f"r_{{{i + 1}{j + 1}}}", e.rhs[i, j], names)
            continue
        pose += eq_lines(e.lhs, e.rhs, names)
    quat_note = SHEPPERD if form in ("poe", "dh") else (
        r"The components $(q_w, q_x, q_y, q_z)$ are those of the product, negated where $q_w < 0$.")
    return dict(form=form, title=FORM_TITLES[form], chain=eqs.chain, note=eqs.factor_note,
                factors=_factor_rows(eqs, names), parts=_part_blocks(eqs, names),
                rotation_note=eqs.rotation_note, pose=pose, quat_note=quat_note,
                legend=pack(legend))


def fk_document(robot, form, symbolic=False) -> str:
    """LaTeX (a section, no preamble) of the forward kinematics of ``robot`` in
    formulation ``form``: the chain, its factors, the named parts, the pose."""
    return _env().get_template("latex/fk.tex.j2").render(f=fk_context(robot, form, symbolic))


# ---------------------------------------------------------------------------
# inverse kinematics

IK_FORM_NOTES = {
    "poe": (r"Rotations are $3 \times 3$ matrices: $R(k, \theta)\,v = (k^T v)\,k + c\,(v - (k^T v)\,k) "
            r"+ s\,(k \times v)$ from the pair $(c, s) = (\cos\theta, \sin\theta)$ a subproblem returns; "
            r"$R(g_1)$ is formed once from the pose quaternion."),
    "quaternion": (r"Rotations are unit quaternions: $R(k, \theta)\,v = q \otimes v \otimes q^*$ with "
                   r"$q = (\cos\tfrac{\theta}{2}, \sin\tfrac{\theta}{2}\, k)$, the half angle from the "
                   r"subproblem's pair by $\cos\tfrac{\theta}{2} = \sqrt{(1 + \cos\theta)/2}$ (or "
                   r"$\sin\tfrac{\theta}{2}$ from $|{\sin\theta}|$, whichever is larger); the target rotation "
                   r"is the pose quaternion itself, no matrix is formed."),
    "dualquat": (r"Rigid motions are unit dual quaternions: the wrist centre of the target is the "
                 r"intersection of the wrist axes moved as Pl\"ucker lines by $\hat q_T \odot \hat q_M^{-1}$ "
                 r"(seed appendix C.3), and a point moved by joint $i$ is "
                 r"$\hat q_i \odot (1 + \varepsilon\, p) \odot \bar{\hat q}_i$ with the joint's screw "
                 r"(moment $m_i = p_i \times k_i$); rotations of directions as for quaternions."),
}

#: the ``dh`` note by the family whose code reads the D-H rotation (the reversed
#: chain's family for a reversed plan): what is read off it
DH_NOTES = {
    "three_parallel_two_intersecting": (
        r"As \texttt{poe} for $\theta_1$, the position and the plane; the wrist rotation is read off the "
        r"D-H rotation $R_z(\varphi) R_x(\alpha_4) R_z(\theta_5) R_x(\alpha_5) R_z(\theta_6)$ like a spherical "
        r"wrist, $\varphi = \theta_2 + \theta_3 + \theta_4$ in D-H angles."),
    "first_three_parallel_two_intersecting": (
        r"As \texttt{poe} for $\theta_4$; the rows of axes 1, 2, 3 ($\alpha = 0$ or $\pi$) are folded into "
        r"$R_z(\varphi_{DH}) R_x(\alpha_1 + \alpha_2 + \alpha_3)$; $\theta_6$ by SP4 on the third rows of the "
        r"D-H rotation, $\theta_5$ by an SP1 pair, $\varphi$ by the \texttt{poe} form's two SP1 pairs in D-H "
        r"coordinates."),
    "three_parallel": (
        r"As \texttt{poe} for SP6 ($\theta_1$, $\theta_5$); the rows of axes 2, 3, 4 are folded into "
        r"$R_z(\varphi_{DH}) R_x(\alpha_2 + \alpha_3 + \alpha_4)$; $\theta_6$ by an SP1 pair on the third rows "
        r"of the D-H rotation, $\varphi$ by the \texttt{poe} form's two SP1 pairs in D-H coordinates."),
}
#: the ``dh`` note of the spherical-wrist families
DH_WRIST_NOTE = (r"As \texttt{poe} for the arm; the wrist is read off the D-H rotation "
                 r"$R_{36} = (R_{01} R_{12} R_{23})^T R\, R_E^T$ like Euler angles: "
                 r"$\sin\theta_5 = \sqrt{r_{13}^2 + r_{23}^2}$, $\cos\theta_5 = \pm r_{33}$, "
                 r"$(\cos\theta_4, \sin\theta_4) = \pm(r_{13}, r_{23})/\sin\theta_5$, $\theta_6$ from "
                 r"what $\theta_4, \theta_5$ leave, and the flip $(\theta_4 + \pi, -\theta_5, \theta_6 + \pi)$.")


def ik_form_note(form: str, family: str) -> str:
    """The IK section's note on formulation ``form`` for the plan's (inner) ``family``."""
    if form == "dh":
        return DH_NOTES.get(family, DH_WRIST_NOTE)
    return IK_FORM_NOTES.get(form, "")



def ik_context(robot, symbolic, family=None):
    """The template context of the IK section (shared by every formulation), or None;
    ``family`` forces one (``derive.ik.plan.plan``)."""
    from ..ik.plan import plan as make_plan
    from ..robot import RobotError
    try:
        pl = make_plan(robot, family)
    except RobotError:
        return None
    r = robot if symbolic else robot.numeric()
    values = robot.parameter_values if symbolic else {}
    names = dict(param_names(robot))
    F = lfm.formulas(pl, r)
    names.update(F.names)
    closed = {fs.name: fs for fs in F.steps}
    # a reversed plan's steps are the reversed chain's, a near-ideal plan's the ideal arm's
    doc_plan, doc_robot = (pl.inner, _reversed(r)) if pl.inner is not None else (pl, r)
    if pl.idealisation is not None:
        doc_robot = pl.idealisation.robot
    steps = []
    for d, st in zip(li.step_docs(doc_plan, doc_robot, values), doc_plan.steps):
        eq_rows = [x.strip() for x in re.split(r",\\ |;\\ ", d.equation) if x.strip()]
        eq_rows = [_fit_text_eq(x) for x in eq_rows]
        consts = []
        items = []
        for c in d.constants:
            if c.value is None:
                val = li.fmt_value(c.numeric)
                note = r"\ \text{(number)}" if symbolic else ""
            elif isinstance(c.value, sp.MatrixBase):
                val = matrix(c.value, names)
                note = ""
            elif isinstance(c.value, tuple):
                val = vec(c.value, names)
                note = ""
            else:
                val = tex(c.value, names)
                note = ""
            items.append(f"{c.tex} = {val}{note}")
        for it in items:
            if width(it) > LINE // 2 - 4:
                consts.append(it)
            else:
                consts.append(it)
        consts = pack(consts)
        reduced = []
        for lhs, v in d.reduced:
            reduced.append(f"{lhs} = {v if isinstance(v, str) else tex(v, names)}")
        fs = closed.get(st.name)
        intro = li.INTRO.get(d.subproblem, "")
        if fs is not None and intro:  # the subproblem's name and equation, then the closed form's text
            intro = re.match(r"Subproblem \d \([^)]*\), \$[^$]*\$", intro).group(0) + ", with"
        steps.append(dict(title=d.title, intro=intro, equation=eq_rows,
                          constants=consts, reduced=pack(reduced), solution=d.solution,
                          degenerate=d.degenerate, branches=d.branches,
                          closed=formula_rows(fs, F, names) if fs is not None else None,
                          closed_text=fs.text if fs is not None else ""))
    heads, rows = li.branch_table(doc_plan)
    if pl.inner is not None:
        heads = [re.sub(r"\\theta_\{(\d)\}", r"\\theta_{\1'}", h) for h in heads]
    return dict(family=pl.family.replace("_", r"\_\allowbreak{}"), steps=steps, max_solutions=pl.max_solutions,
                branch_heads=heads, branch_rows=rows,
                family_note=li.FAMILY_NOTES.get(doc_plan.family, ""), doc_family=doc_plan.family,
                reversed=pl.inner is not None, near=_near_note(pl), symbolic=symbolic)


def _reversed(r):
    from ..ik.reverse import reversed_robot
    return reversed_robot(r)


def _near_note(pl):
    """The sentence on a near-ideal arm's polishing and its residual condition ('' otherwise)."""
    if pl.idealisation is None:
        return ""
    from ..ik.near import EXACT_TOL, NEWTON_STEPS
    idl = pl.idealisation
    changes = "; ".join(tx.latex_text(t) for t, *_ in idl.changes)
    return (rf"The arm is near-ideal: no family holds within the exact tolerances, family "
            rf"\texttt{{{idl.family.replace('_', chr(92) + '_')}}} holds within {idl.angle_tol:g}~rad and "
            rf"{idl.distance_tol:.3g}~m. The steps below solve the ideal arm ({changes}), no branch "
            r"dropped: where $A \cos\theta + B \sin\theta = E$ has no real root ($|E| > \rho$), its two "
            r"branches start at $\theta_0 \pm \delta$, $\cos\delta = \rho / |E|$; each solution "
            rf"$q$ is then polished by {NEWTON_STEPS} damped Newton steps "
            r"$(J^T J + \lambda I)\,\Delta q = J^T e$ on the true arm (its forward kinematics and "
            r"$6 \times 6$ Jacobian $J$, the pose error $e$) and flagged exact only when "
            rf"$\|p_{{\mathrm{{FK}}}}(q) - p\| \le {li.fmt_number(EXACT_TOL)}$~m and the rotation "
            rf"from $R_{{\mathrm{{FK}}}}(q)$ to $R$ is at most ${li.fmt_number(EXACT_TOL)}$~rad.")


def _pm(b, names):
    """``± b`` (``∓ (−b)`` when b is negative)."""
    if b.could_extract_minus_sign():
        b, op = -b, r"\mp "
    else:
        op = r"\pm "
    t = tex(b, names)
    return op + (rf"\left({t}\right)" if b.is_Add else t)


def formula_rows(fs, F, names):
    """align* rows of one step's closed form (:mod:`.latex_ik_formulas`): its
    definitions (short ones side by side), then the angles; ``±`` is the
    step's branch sign."""
    rows, items = [], []

    def flush():
        rows.extend("&" + r for r in pack(items))
        items.clear()

    def put(lhs, e):
        e = sp.expand(e)
        a, b = e, None
        if fs.sign is not None and fs.sign in e.free_symbols:
            a, b = e.subs(fs.sign, 0), e.coeff(fs.sign)
        one = f"{lhs} = {tex(a, names)}" + ("" if b is None else " " + _pm(b, names))
        if width(one) <= LINE // 2 - 4:
            items.append(one)
            return
        flush()
        rows.extend(eq_lines(lhs, a, names))
        if b is not None:
            rows.append(r"&\quad " + _pm(b, names))

    for d in fs.defs:
        put(names[d.symbol], d.expr)
    flush()
    for a in fs.angles:
        lhs = names[F.angle_symbols[a.joint][0]]
        if a.parts is not None:
            base, dev = a.parts
            head = "" if base == 0 else tex(base, names) + " "
            rows.append(f"{lhs} &= {head}\\pm {tex(dev, names)}")
        elif isinstance(a.expr, sp.atan2) and width(tex(a.expr, names)) > LINE - width(lhs) - 4:
            rows.append(rf"{lhs} &= \operatorname{{atan2}}(S, C)")
            rows.extend(eq_lines("S", a.expr.args[0], names))
            rows.extend(eq_lines("C", a.expr.args[1], names))
        else:
            rows.extend(eq_lines(lhs, a.expr, names))
    return rows


def _fit_text_eq(s):
    """A long step equation broken at its top-level ``=`` into two rows."""
    if width(s) <= LINE:
        return s.replace("=", "&=", 1) if "=" in s else "&" + s
    depth, cut = 0, None
    for i, ch in enumerate(s):
        if ch in "({[":
            depth += 1
        elif ch in ")}]":
            depth -= 1
        elif ch == "=" and depth == 0 and cut is None:
            cut = i
    if cut is None:
        return "&" + s
    return s[:cut] + r"&= " + s[cut + 1:].replace(r"\ (", r" \\ &\quad (", 1)


def ik_document(robot, form, symbolic=False, program=None, family=None) -> str:
    """LaTeX (sections, no preamble) of the IK of ``robot``: the plan's steps and
    the note on formulation ``form``; '' when the arm has no IK plan.  ``family``
    forces one of the families that apply (``derive.ik.plan.plan``)."""
    ctx = ik_context(robot, symbolic, family)
    if ctx is None:
        return ""
    ops = _counts(program) if program is not None else None
    return _env().get_template("latex/ik.tex.j2").render(ik=ctx, forms=[dict(
        form=form, note=ik_form_note(form, ctx["doc_family"]), ops=ops)])


# ---------------------------------------------------------------------------
# op counts, seed tables, listing

def _counts(prog):
    from ..opcount import count_program
    c = count_program(prog)
    return dict(mul=c.mul, add=c.add, neg=c.neg, div=c.div, sqrt=c.sqrt, trig=c.trig, cmp=c.cmp,
                line=c.line())


@functools.lru_cache(maxsize=1)
def seed_tables():
    """The seed's tables 6.2 and 6.3 beside the literal counts of the same
    products: the rows ``derive tables`` prints (:func:`derive.seed_tables.product_rows`),
    with the totals."""
    from ..seed_tables import product_rows
    return tuple(dict(r, seed_total=r["seed_mul"] + r["seed_add"], total=r["mul"] + r["add"])
                 for r in product_rows())


def listing(programs, ik_programs):
    """Inline-math paragraphs of every statement of the programs (appendix)."""
    from . import latex as lx
    from ..program import Assign, Branch
    out = []
    for title, prog in [(f"FK {f}", p) for f, p in programs.items()] + \
                       [(f"IK {f}", p) for f, p in (ik_programs or {}).items()]:
        exprs = []
        for st in prog.statements:
            if isinstance(st, Assign):
                exprs += [st.symbol, st.expr]
        names = lx.symbol_names(exprs + [e for o in prog.outputs for e in o.exprs])
        lines = []

        def assign(depth, lhs, expr):
            expr = _round(expr)
            if isinstance(expr, sp.Piecewise):
                # one line per case: inline math breaks at the operators, a cases block does not
                for k, (val, cond) in enumerate(expr.args):
                    head = f"{lhs} = " if k == 0 else r"\quad"
                    tail = (r"\ \text{otherwise}" if cond is sp.true
                            else r"\ \text{if } " + lx.latex(cond, names))
                    lines.append((depth, f"{head} {lx.latex(val, names)}{tail}"))
            else:
                lines.append((depth, f"{lhs} = {lx.latex(expr, names)}"))

        def walk(stmts, depth):
            for st in stmts:
                if isinstance(st, Assign):
                    assign(depth, lx.latex(st.symbol, names), st.expr)
                elif isinstance(st, Branch):
                    for cond, body in st.cases:
                        head = r"\text{otherwise}" if cond is None else r"\text{if } " + lx.latex(cond, names)
                        lines.append((depth, head))
                        walk(body, depth + 1)
        walk(prog.statements, 0)
        for o in prog.outputs:
            for i, e in enumerate(o.exprs):
                assign(0, rf"\mathrm{{{o.name}}}_{{{i}}}", e)
        out.append(dict(title=title, lines=lines))
    return out


# ---------------------------------------------------------------------------
# the document

def _breakable(text):
    """Escaped text that may break after a slash, dot or underscore (long paths)."""
    return re.sub(r"(/|\\_|\.)", lambda m: m.group(1) + r"\allowbreak{}", text)


def document(robot, programs: dict, ik_programs=None, symbolic=False, listing_appendix=False,
             banner="", version="", general=None) -> str:
    """The whole LaTeX file; its IK section is that of ``ik_programs`` (a closed-form
    family) or of ``general`` (a general_6r plan: the arm's IK is the general
    method), none without either (--no-ik, an arm without IK)."""
    from ..fk import FORMS
    r = robot if symbolic else robot.numeric()
    names = dict(param_names(robot))
    mrows, home = model(r, names)
    forms = [f for f in FORMS if f in programs]
    fk_sections = [_env().get_template("latex/fk.tex.j2").render(f=fk_context(robot, f, symbolic))
                   for f in forms]
    if ik_programs:
        ik = ik_context(robot, symbolic)
    elif general is not None:
        from . import latex_general
        ik = latex_general.general_context(general)
    else:
        ik = None
    ik_forms = [dict(form=f, note=ik_form_note(f, ik["doc_family"]), ops=_counts(p) if p is not None else None)
                for f, p in ik_programs.items()] if ik_programs else []
    ik_section = (_env().get_template("latex/ik.tex.j2").render(ik=ik, forms=ik_forms)
                  if ik is not None else "")
    ops = [dict(name=f"fk\\_{f}", **_counts(programs[f])) for f in forms if programs[f] is not None]
    ops += [dict(name=f"ik\\_{d['form']}", **d["ops"]) for d in ik_forms if d["ops"] is not None]
    params = [f"{tex(s, names)} = {li.fmt_number(v)}" for s, v in robot.parameters] if symbolic else []
    return _env().get_template("latex/document.tex.j2").render(
        banner=banner, title=tx.latex_text(robot.name), version=version,
        origin=_breakable(tx.latex_text(robot.origin.rsplit("/", 1)[-1] if robot.origin else robot.name)),
        source=_breakable(tx.latex_text(robot.source or "")), parameters=", ".join(params), model=mrows,
        model_table=model_fits(mrows), home=home,
        n=robot.n, dh=dh_rows(r, names), fk_sections=fk_sections, ik_section=ik_section, ops=ops,
        seed_tables=seed_tables(),
        listing=listing(programs, ik_programs) if listing_appendix else None,
        has_ik=bool(ik_programs), symbolic=symbolic)

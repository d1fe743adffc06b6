"""The inverse kinematics as the plan's steps to read (derive/ik/plan.py): for
each step the equation it solves, its constants in the arm's symbols where they
can be named (checked against the plan's numbers, else the numbers), the
closed-form solution of its subproblem with the discriminant and the ``±`` of
its branches, and the degenerate cases with the representative the solver
returns.  Works from the steps alone, so a family added to the plan typesets
as far as its subproblems are known here (SP1-SP4; others: the equation and
the constants).

The constants of SP3 and SP4 steps (``A cos θ + B sin θ = E``) are derived
here as sympy expressions (:func:`sp3_constants`, :func:`sp4_constants`), the
same objects the document prints and tests evaluate.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import sympy as sp

from ..fk import _meet


def dot(a, b):
    return sp.expand(sum(x * y for x, y in zip(a, b)))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def sub(a, b):
    return tuple(sp.expand(x - y) for x, y in zip(a, b))


def perp(k, v):
    kv = dot(k, v)
    return tuple(sp.expand(x - kv * y) for x, y in zip(v, k))


def sp3_constants(k, u, v):
    """‖R(k, θ) u − v‖ = δ  ⇔  A cos θ + B sin θ = E, E = (‖u‖² + ‖v‖² − δ²)/2 − C:
    returns (A, B, C, ‖u‖² + ‖v‖²) with A = u⊥·v⊥, B = vᵀ(k × u), C = (kᵀu)(kᵀv)."""
    A = sp.factor(dot(perp(k, u), perp(k, v)))
    B = sp.factor(dot(v, cross(k, u)))
    C = sp.factor(dot(k, u) * dot(k, v))
    return A, B, C, sp.factor(dot(u, u) + dot(v, v))


def sp4_constants(h, k, p):
    """hᵀ R(k, θ) p = d  ⇔  A cos θ + B sin θ = d − C: (A, B, C) with
    A = hᵀp − (hᵀk)(kᵀp), B = hᵀ(k × p), C = (hᵀk)(kᵀp)."""
    C = sp.factor(dot(h, k) * dot(k, p))
    return sp.factor(dot(h, p) - C), sp.factor(dot(h, cross(k, p))), C


# ---------------------------------------------------------------------------
# the step's text equation in LaTeX

_UNI = {"θ": r"\theta", "φ": r"\varphi", "σ": r"\sigma", "‖": r"\|", "−": "-", "ᵀ": "^{T}",
        "⁻¹": "^{-1}", "⟂": r"\perp ", "∥": r"\parallel ", "·": r"\cdot ", "×": r"\times ",
        "≤": r"\le ", "≥": r"\ge ", "→": r"\to ", "±": r"\pm ", "π": r"\pi ", "²": "^{2}",
        "ε": r"\varepsilon ", "⊗": r"\otimes ", "∗": "^*", "≠": r"\ne ", "≈": r"\approx "}
_TOKEN = re.compile(r"⁻¹|[A-Za-z]+\d*(?:_[A-Za-z0-9]+)?|\d+(?:\.\d+)?|\s+|.", re.S)
#: identifiers typeset as math (letters then an optional index); longer words are text
_MATH_WORDS = {"atan", "cos", "sin"}


_TEXT_SMALL = {"of", "in", "on", "to", "at", "is", "by", "or", "if", "as", "be"}


def text_to_latex(text: str) -> str:
    """An equation of a plan step (plain text with Unicode symbols, e.g.
    ``‖R(k3, θ3) (p_w − p3) − (p_b − p3)‖ = ‖w − p_b‖``) as LaTeX math; runs of
    words (three letters or more, and the small words between them) become one
    \\text{…}; characters it does not know are dropped."""
    out = []
    words = []  # a pending run of text

    def flush():
        if words:
            out.append(r"\text{" + "".join(words).replace("_", r"\_") + "}")
            words.clear()

    toks = _TOKEN.findall(text)
    for n, tok in enumerate(toks):
        word = re.fullmatch(r"[A-Za-z]+", tok) is not None and (
            (len(tok) >= 3 and tok not in _MATH_WORDS) or (tok in _TEXT_SMALL and bool(words)))
        if word:
            if not words and n and toks[n - 1].isspace() and out and out[-1] in (" ", r"\ "):
                out.pop()
                words.append(" ")
            words.append(tok)
            continue
        if tok.isspace() and words:
            words.append(" ")
            continue
        flush()
        if tok.isspace():
            out.append(r"\ " if len(tok) > 1 else " ")
        elif tok in _UNI:
            out.append(_UNI[tok])
        elif re.fullmatch(r"[A-Za-z]+\d*(?:_[A-Za-z0-9]+)?", tok):
            head, num, tail = re.fullmatch(r"([A-Za-z]+)(\d*)(?:_([A-Za-z0-9]+))?", tok).groups()
            if head in _MATH_WORDS:
                head = "\\" + head + " "
            elif len(head) >= 3:
                head = r"\mathrm{" + head + "}"
            idx = num + (tail or "")
            out.append(head + (f"_{{{idx}}}" if idx else ""))
        elif re.fullmatch(r"\d+(?:\.\d+)?", tok) or tok in "()[]=+-,;:/<>|!'.":
            out.append(tok)
        elif tok == "*":
            out.append(r"\ast ")
    flush()
    s = "".join(out)
    s = re.sub(r"\\(theta|varphi|sigma)\s*(\d+)", r"\\\1_{\2}", s)
    return s


def _theta_fix(s):
    return re.sub(r"\\theta_\{(\d+)\}", r"\\theta_{\1}", s)


# ---------------------------------------------------------------------------
# naming the step's constants

@dataclass
class Named:
    tex: str  # how the constant is written (k_3, p_w - p_3, …)
    value: object  # sympy tuple / scalar / matrix in the arm's symbols, or None
    numeric: object  # the plan's float value


@dataclass
class StepDoc:
    title: str
    subproblem: str
    joints: tuple
    branches: int
    equation: str  # LaTeX
    constants: list = field(default_factory=list)  # [Named]
    solution: list = field(default_factory=list)  # LaTeX lines of an align*
    reduced: list = field(default_factory=list)  # [(lhs, sympy expr)] step constants (A, B, C …)
    degenerate: str = ""  # LaTeX paragraph


def _known_points(robot):
    """{name: exact vector} of the points and axes a plan may refer to."""
    L = robot.length_scale()
    names = {}
    for i, j in enumerate(robot.joints, 1):
        names[f"k{i}"] = tuple(sp.sympify(x) for x in j.axis)
        names[f"p{i}"] = tuple(sp.sympify(x) for x in j.point)
    for (a, b), name in (((3, 4), "p_w"), ((0, 1), "p_b"), ((4, 5), "p_56")):
        if robot.n > max(a, b):
            try:
                m = _meet(robot, a, b, L)
            except Exception:  # numeric trouble: that name is simply not known
                m = None
            if m is not None:
                names[name] = tuple(m)
    return names


_TEXNAME = {"p_w": "p_w", "p_b": "p_b", "p_56": "p_{56}", "M_inv": "M^{-1}", "d_mid": r"d_{\mathrm{mid}}"}


def _key_tex(key):
    if key in _TEXNAME:
        return _TEXNAME[key]
    m = re.fullmatch(r"P_(.+)", key)
    if m:
        return rf"P\,({_key_tex(m.group(1))})"
    if "_minus_" in key:
        a, b = key.split("_minus_", 1)
        return f"{_key_tex(a)} - {_key_tex(b)}"
    m = re.fullmatch(r"([a-z]+)(\d+)", key)
    if m:
        head = {"sigma": r"\sigma"}.get(m.group(1), m.group(1))
        return f"{head}_{{{m.group(2)}}}"
    if re.fullmatch(r"[A-Za-z]", key):
        return key
    return r"\mathrm{" + key.replace("_", r"\_") + "}"


def _resolve(key, known, proj_axis):
    """The exact value of a plan constant named ``key``, or None."""
    if key in known:
        return known[key]
    m = re.fullmatch(r"P_(.+)", key)
    if m and proj_axis is not None:
        v = _resolve(m.group(1), known, proj_axis)
        return None if v is None else perp(proj_axis, v)
    if "_minus_" in key:
        a, b = key.split("_minus_", 1)
        va, vb = _resolve(a, known, proj_axis), _resolve(b, known, proj_axis)
        if va is None or vb is None:
            return None
        return sub(va, vb)
    return None


def _matches(value, numeric, values, tol):
    try:
        if isinstance(numeric, tuple) and numeric and isinstance(numeric[0], tuple):
            return False
        if isinstance(numeric, tuple):
            got = [float(sp.sympify(x).subs(values)) for x in value]
            return len(got) == len(numeric) and all(abs(a - b) <= tol for a, b in zip(got, numeric))
        return abs(float(sp.sympify(value).subs(values)) - float(numeric)) <= tol
    except (TypeError, ValueError):
        return False


def _signed_axis(numeric, known, values, tol, prefer=()):
    """'k_i' or '-k_i' when a unit constant is one of the axes (those in
    ``prefer`` first: the axes the step's equation names)."""
    if not (isinstance(numeric, tuple) and len(numeric) == 3):
        return None
    order = list(dict.fromkeys(list(prefer) + list(range(1, 10))))
    for i in order:
        k = known.get(f"k{i}")
        if k is None:
            continue
        for sg, tx in ((1, f"k_{{{i}}}"), (-1, f"-k_{{{i}}}")):
            if _matches(tuple(sg * x for x in k), numeric, values, tol):
                return tx, tuple(sg * x for x in k)
    return None


def constants(step, robot, values, L):
    """The step's constants, named in the arm's symbols where they can be."""
    known = _known_points(robot)
    proj = known.get("k2")
    out = []
    tol = 1e-9 * max(L, 1.0)
    for key, num in step.data.items():
        if key == "M_inv":
            Minv = _home_inverse(robot)
            out.append(Named("M^{-1}", Minv, num))
            continue
        v = _resolve(key, known, proj)
        if v is not None and _matches(v, num, values, tol):
            out.append(Named(_key_tex(key), v, num))
            continue
        prefer = [int(m) for m in re.findall(r"k(\d)", step.equation)]
        ax = _signed_axis(num, known, values, tol, prefer)
        if ax is not None:
            out.append(Named(f"{_key_tex(key)} = {ax[0]}", ax[1], num))
            continue
        out.append(Named(_key_tex(key), None, num))
    return out


def _home_inverse(robot):
    from ..algebra.quaternion import to_matrix
    R = to_matrix(robot.home_orientation).applyfunc(sp.expand)
    p = sp.Matrix(robot.home_position)
    T = sp.eye(4)
    T[:3, :3] = R.T
    T[:3, 3] = (-R.T * p).applyfunc(sp.expand)
    return T


# ---------------------------------------------------------------------------
# solutions of the subproblems

SOLUTIONS = {
    "SP1": [r"\theta &= \operatorname{atan2}\bigl(k^T (x \times z),\ x^T z - (k^T x)(k^T z)\bigr)"],
    "SP2": [r"z &= \alpha\, k_a + \beta\, k_b \pm \gamma\, (k_a \times k_b), \qquad \kappa = k_a^T k_b",
            r"\alpha &= \frac{\kappa\, k_b^T x - k_a^T y}{\kappa^2 - 1}, \quad "
            r"\beta = \frac{\kappa\, k_a^T y - k_b^T x}{\kappa^2 - 1}, \quad "
            r"\gamma^2 = \frac{\|x\|^2 - \alpha^2 - \beta^2 - 2\kappa\alpha\beta}{\|k_a \times k_b\|^2}",
            r"\theta_b &= \operatorname{SP1}(k_b, x, z), \qquad \theta_a = \operatorname{SP1}(k_a, z, y)"],
    "SP3": [r"A \cos\theta + B \sin\theta &= E, \qquad \rho^2 = A^2 + B^2, \qquad \Delta = \rho^2 - E^2",
            r"\theta &= \operatorname{atan2}(B, A) \pm \operatorname{atan2}\bigl(\sqrt{\Delta},\ E\bigr)"],
}
SOLUTIONS["SP4"] = SOLUTIONS["SP3"]

INTRO = {
    "SP1": r"Subproblem 1 (rotation of a point about an axis), $R(k, \theta)\,x = z$:",
    "SP2": (r"Subproblem 2 (two rotations), $R(k_a, \theta_a)\,R(k_b, \theta_b)\,x = y$: "
            r"$z = R(k_b, \theta_b)\,x = R(k_a, -\theta_a)\,y$ keeps $k_a^T z = k_a^T y$, "
            r"$k_b^T z = k_b^T x$ and $\|z\| = \|x\|$:"),
    "SP3": (r"Subproblem 3 (rotation to a distance), $\|R(k, \theta)\,u - v\| = \delta$; with "
            r"$u_\perp = u - (k^T u) k$ it reads"),
    "SP4": (r"Subproblem 4 (rotation to a plane), $h^T R(k, \theta)\, p = d$; with "
            r"$p_\perp = p - (k^T p) k$ it reads"),
}

DEGENERATE = {
    "SP1": (r"Singular when $x$ or $z$ lies on the axis ($x_\perp = 0$ or $z_\perp = 0$): every "
            r"$\theta$ solves it; the representative $\theta = 0$ is returned, flagged singular. "
            r"Otherwise, if $\|x_\perp\| \ne \|z_\perp\|$, the angle is the least-squares one."),
    "SP2": (r"Two solutions ($\pm\gamma$); $\gamma^2 = 0$: one (returned once, flagged singular); "
            r"$\gamma^2 < 0$: no exact solution, $\gamma = 0$ gives the least-squares one."),
    "SP3": (r"Two solutions ($\pm$); $\Delta = 0$: one double root (returned once, flagged singular); "
            r"$\Delta < 0$: unreachable, $E$ is clamped to $\pm\rho$ and the branch is least-squares."),
}
DEGENERATE["SP4"] = DEGENERATE["SP3"]

#: the representatives of the families' singular configurations (plan.py)
FAMILY_NOTES = {
    "spherical_two_intersecting": (
        r"Singular configurations and the representative returned: the wrist at $\theta_5 = 0$ "
        r"(axes 4 and 6 aligned): only $\theta_4 + \theta_6$ is fixed, $\theta_4 = 0$ and $\theta_6$ "
        r"takes the sum; the wrist centre on axis 1: $\theta_1 = 0$; the elbow stretched or folded "
        r"($\Delta = 0$ in the $\theta_3$ step): the double root once."),
    "spherical_two_parallel": (
        r"Singular configurations and the representative returned: $\theta_5 = 0$: $\theta_4 = 0$, "
        r"$\theta_6$ takes $\theta_4 + \theta_6$; the wrist centre at the shoulder offset from axis 1 "
        r"($\Delta = 0$ in the $\theta_1$ step) and the elbow stretched or folded ($\theta_3$): the "
        r"double root once."),
    "three_parallel_two_intersecting": (
        r"Singular configurations and the representative returned: axis 6 parallel to axes 2, 3, 4 "
        r"($\theta_5$ double root): only $\varphi + \sigma_6\theta_6$ is fixed; $\varphi$ is chosen so "
        r"that the point of axis 4 lies at the distance from axis 2 nearest the middle of its reachable "
        r"annulus, and $\theta_6$ takes the rest; the point $p_{56}$ of the target on axis 1: "
        r"$\theta_1 = 0$; the elbow stretched or folded: the double root once."),
}


def step_docs(plan, robot, values):
    """[StepDoc] for every step of ``plan``; ``robot`` symbolic or numeric as the
    document is, ``values`` the parameter values ({} for a numeric robot)."""
    L = plan.length_scale
    out = []
    for n, st in enumerate(plan.steps, 1):
        joints = ", ".join(rf"\theta_{{{j}}}" for j in st.joints)
        title = (f"Step {n}: " + ("set-up" if st.subproblem == "setup" else
                                  (f"{st.subproblem} for ${joints}$" if joints else
                                   f"{st.subproblem} for ${_GREEK.get(st.name, text_to_latex(st.name))}$")))
        doc = StepDoc(title=title, subproblem=st.subproblem, joints=st.joints, branches=st.branches,
                      equation=text_to_latex(st.equation))
        doc.constants = constants(st, robot, values, L)
        doc.solution = list(SOLUTIONS.get(st.subproblem, []))
        doc.degenerate = DEGENERATE.get(st.subproblem, "")
        named = {c.tex.split(" = ")[0]: c for c in doc.constants}
        if st.subproblem == "SP3":
            keys = [c for c in doc.constants if " - " in c.tex]
            kk = next((c for c in doc.constants if re.fullmatch(r"k_\{\d\}", c.tex)), None)
            if len(keys) >= 2 and kk is not None and all(c.value is not None for c in (*keys[:2], kk)):
                A, B, C, uv = sp3_constants(kk.value, keys[0].value, keys[1].value)
                doc.reduced = [("u", keys[0].tex), ("v", keys[1].tex), ("k", kk.tex),
                               ("A", A), ("B", B), ("C", C),
                               ("E", (uv - sp.Symbol("delta") ** 2) / 2 - sp.Symbol("C"))]
        if st.subproblem == "SP2":
            m = re.match(r"R\((k\d), θ(\d)\) (.+?) = R\((k\d), −θ(\d)\) (.+?)(?:,|$)", st.equation)
            if m:
                kb, jb, x, ka, ja, y = m.groups()
                doc.reduced = [("k_a", text_to_latex(ka)), (r"\theta_a", rf"\theta_{{{ja}}}"),
                               ("k_b", text_to_latex(kb)), (r"\theta_b", rf"\theta_{{{jb}}}"),
                               ("x", text_to_latex(x)), ("y", text_to_latex(y))]
        if st.subproblem == "SP4":
            h, k, p = named.get("h"), named.get("k"), named.get("p")
            if h is not None and k is not None and p is not None and None not in (h.value, k.value, p.value):
                A, B, C = sp4_constants(h.value, k.value, p.value)
                doc.reduced = [("A", A), ("B", B), ("C", C), ("E", sp.Symbol("d") - sp.Symbol("C"))]
        out.append(doc)
    return out


_GREEK = {"phi": r"\varphi", "psi": r"\psi", "alpha": r"\alpha", "beta": r"\beta"}


def _tex_plain(e):
    return sp.latex(e)


def branch_table(plan):
    """Rows (solution number, [± per branching step]) and the branching steps'
    titles: which solutions share which angles."""
    branching = [s for s in plan.steps if s.branches > 1]
    rows = []
    total = 1
    for s in branching:
        total *= s.branches
    for k in range(total):
        signs, rest = [], k
        for s in reversed(branching):
            signs.append("+" if rest % s.branches == 0 else "-")
            rest //= s.branches
        rows.append((k + 1, list(reversed(signs))))
    heads = [", ".join(rf"$\theta_{{{j}}}$" for j in s.joints) or s.name for s in branching]
    return heads, rows


def check_numbers(c: Named, values) -> bool:
    """True when the named value equals the plan's number (the document's check)."""
    if c.value is None:
        return True
    if isinstance(c.value, sp.MatrixBase):
        got = [[float(sp.sympify(x).subs(values)) for x in row] for row in c.value.tolist()]
        return all(abs(a - b) <= 1e-9 for ra, rb in zip(got, c.numeric) for a, b in zip(ra, rb))
    return _matches(c.value, c.numeric, values, 1e-9)


def fmt_number(x) -> str:
    x = float(x) + 0.0
    if x == int(x) and abs(x) < 1e6:
        return str(int(x))
    s = f"{x:.10g}"
    if "e" in s:
        m, e = s.split("e")
        return rf"{m} \cdot 10^{{{int(e)}}}"
    return s


def fmt_value(v) -> str:
    if isinstance(v, tuple) and v and isinstance(v[0], tuple):
        return r"\begin{bmatrix}" + r" \\ ".join(" & ".join(fmt_number(x) for x in row) for row in v) + \
            r"\end{bmatrix}"
    if isinstance(v, tuple):
        return "(" + ", ".join(fmt_number(x) for x in v) + ")"
    return fmt_number(v)


__all__ = ["step_docs", "branch_table", "sp3_constants", "sp4_constants", "text_to_latex", "FAMILY_NOTES",
           "INTRO", "math"]

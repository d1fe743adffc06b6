"""What the API returns (:mod:`derive.pipeline`): a derivation of FK or IK in
one formulation, and the files :func:`derive.generate` wrote."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from .counts import Counts
from .program import Assign, Branch, Program
from .robot import Robot, printable

__all__ = ["Derivation", "IKDerivation", "GeneratedFiles", "inline"]


def inline(program: Program) -> list:
    """The program's outputs as single sympy expressions in its inputs: every
    assignment substituted, every branch a ``Piecewise`` over its cases."""
    sub = {}

    def run(stmts, env):
        for st in stmts:
            if isinstance(st, Assign):
                env[st.symbol] = st.expr.xreplace(env)
            elif isinstance(st, Branch):
                cases = []
                for cond, body in st.cases:
                    inner = dict(env)
                    run(body, inner)
                    cases.append((sp.true if cond is None else cond.xreplace(env), inner))
                for phi in st.phis:
                    env[phi] = sp.Piecewise(*[(e[phi], c) for c, e in cases])
            else:
                raise TypeError(st)

    run(program.statements, sub)
    return [e.xreplace(sub) for o in program.outputs for e in o.exprs]


def _latex_block(lines) -> str:
    return "\\begin{align*}\n" + "".join(f"{line} \\\\\n" for line in lines) + "\\end{align*}\n"


@dataclass(eq=False)
class Derivation:
    """The forward kinematics of one robot in one formulation (from :func:`fk`).

    Attributes:
        robot: the robot it was derived for.
        form: the formulation (``dh``, ``poe``, ``quaternion``, ``dualquat``).
        symbolic: whether the robot's parameters were kept as symbols.
        angle_sums: whether products of two joints' cosines and sines were
            rewritten as the cosine or sine of their sum.
        program: the program the generated code is printed from: single
            assignments after common-subexpression elimination, then the
            output pose (a :class:`~derive.program.Program`).
    """

    robot: Robot
    form: str
    symbolic: bool
    angle_sums: bool
    program: Program

    @property
    def q(self) -> tuple:
        """The joint variables ``(q1, ..., qn)``, sympy symbols (real)."""
        return tuple(self.program.inputs[0][1])

    @property
    def parameters(self) -> tuple:
        """The robot's parameter symbols (link lengths) when ``symbolic``, else ``()``."""
        return tuple(s for s, _ in self.robot.parameters) if self.symbolic else ()

    @property
    def parameter_values(self) -> dict:
        """``{parameter symbol: its value in the robot file}`` (empty unless ``symbolic``):
        ``pose[i].subs(d.parameter_values)`` is the numeric robot's pose."""
        return {s: v for s, v in self.robot.parameters} if self.symbolic else {}

    @property
    def pose(self) -> tuple:
        """The pose ``(x, y, z, qw, qx, qy, qz)`` as seven sympy expressions in
        :attr:`q` (and :attr:`parameters`): the program with every intermediate
        substituted.  Branches of the program (choosing how to read a
        quaternion off a rotation matrix, and its sign so that ``qw >= 0``)
        are ``Piecewise`` expressions."""
        if not hasattr(self, "_pose"):
            self._pose = tuple(inline(self.program))
        return self._pose

    @property
    def matrix(self) -> sp.Matrix:
        """The 4x4 homogeneous transform of :attr:`pose` (rotation from the unit
        quaternion, translation, last row ``0 0 0 1``)."""
        from .algebra.quaternion import to_matrix
        p = self.pose
        T = sp.eye(4)
        T[:3, :3] = to_matrix(p[3:])
        T[:3, 3] = sp.Matrix(p[:3])
        return T

    @property
    def counts(self) -> Counts:
        """Operation counts of the generated function (mul, add, neg, div, sqrt,
        trig, cmp; ``counts.trig_by_name`` per function)."""
        from .opcount import count_program
        return count_program(self.program)

    def latex(self) -> str:
        """The forward kinematics as a reader wants it (what ``--emit latex``
        typesets for this formulation): the chain, each factor in ``c_i, s_i``
        or half angles, the named partial products and the pose in closed form;
        a LaTeX section without preamble (needs amsmath).  The generated
        program itself is :meth:`listing`."""
        from .printers.latex_doc import fk_document
        return fk_document(self.robot, self.form, self.symbolic)

    def listing(self) -> str:
        """The generated program as LaTeX: an ``align*`` environment, one line
        per assignment and per output."""
        from .printers import latex as lx
        return _latex_block(lx.statement_lines(self.program.statements) + lx.outputs_lines(self.program))


@dataclass(eq=False)
class IKDerivation:
    """The inverse kinematics of one robot in one formulation (from :func:`ik`).

    Attributes:
        robot: the robot it was derived for.
        form: the formulation of the rotations (``dh``, ``poe``, ``quaternion``,
            ``dualquat``).
        symbolic: whether the robot's parameters were kept as symbols.
        plan: the IK plan (:class:`~derive.ik.plan.Plan`): the family and the
            subproblem sequence; ``print(d.plan)`` prints it as
            ``derive ROBOT --explain`` does.
        program: the generated program: input the pose ``(x, y, z, qw, qx,
            qy, qz)``; outputs every solution's joints (``qs``, 8 x n), flags
            (``fl``), validity (``ok``) and the rejected-pose flag (``bad``).
    """

    robot: Robot
    form: str
    symbolic: bool
    plan: object
    program: Program

    @property
    def pose(self) -> tuple:
        """The input symbols ``(px, py, pz, qw, qx, qy, qz)``."""
        return tuple(self.program.inputs[0][1])

    @property
    def counts(self) -> Counts:
        """Operation counts of the program (what ``derive ROBOT`` prints and the
        NumPy ``ops:`` line says; the C function adds ``1 + 8`` comparisons
        that pack the valid solutions)."""
        from .opcount import count_program
        return count_program(self.program)

    def explain(self) -> str:
        """What ``derive ROBOT --explain`` prints: the axis structure, the
        plan, and the tolerances of the generated code."""
        from .ik.derive_ik import explain_generated
        return self.plan.explain() + "\n" + explain_generated()

    def latex(self) -> str:
        """The inverse kinematics step by step as a reader wants it (what
        ``--emit latex`` typesets): each subproblem's equation with its
        parameters, the closed-form solution and its branches, the singular
        cases; a LaTeX section without preamble.  The generated program's
        steps are :meth:`listing`."""
        from .printers.latex_doc import ik_document
        return ik_document(self.robot, self.form, self.symbolic, self.program)

    def listing(self) -> str:
        """The generated program step by step as LaTeX: per step a
        ``\\subsection*`` title and an ``align*`` environment of its
        statements (before CSE)."""
        from .printers import latex as lx
        out = []
        for title, stmts in getattr(self.program, "steps", []):
            out.append(f"\\subsection*{{{title}}}\n" + _latex_block(lx.statement_lines(stmts)))
        return "\n".join(out)


class GeneratedFiles(list):
    """The paths :func:`generate` wrote (a list of :class:`~pathlib.Path`), with
    what was generated:

    Attributes:
        robot: the robot.
        directory: ``<out>/<robot name>``.
        fk_forms: the FK formulations generated.
        ik_forms: the IK formulations generated (empty without IK).
        ik_note: why there is no IK, or ``""``.
        counts: ``{function name: Counts}`` for ``fk_<form>`` and ``ik_<form>``.
    """

    def __init__(self, paths=(), **info):
        super().__init__(paths)
        self.robot = info.get("robot")
        self.directory = info.get("directory")
        self.fk_forms = tuple(info.get("fk_forms", ()))
        self.ik_forms = tuple(info.get("ik_forms", ()))
        self.ik_note = info.get("ik_note", "")
        self.counts = dict(info.get("counts", {}))

    def file(self, suffix: str) -> Path:
        """The written file ending in ``suffix`` (``".py"``, ``".h"``, ``".c"``, ``".tex"``)."""
        for p in self:
            if p.name.endswith(suffix):
                return p
        raise KeyError(f"no {suffix} file was generated")

    def counts_table(self) -> str:
        """The op-count table ``derive ROBOT`` prints."""
        lines = [f"{printable(self.robot.name, 80)}: operation counts of the generated functions",
                 f"  {'function':<16} {'mul':>5} {'add':>5} {'neg':>5} {'div':>5} {'sqrt':>5} "
                 f"{'trig':>5} {'cmp':>5}"]
        for name, c in self.counts.items():
            lines.append(f"  {name:<16} {c.mul:>5} {c.add:>5} {c.neg:>5} {c.div:>5} {c.sqrt:>5} "
                         f"{c.trig:>5} {c.cmp:>5}")
        return "\n".join(lines) + "\n"

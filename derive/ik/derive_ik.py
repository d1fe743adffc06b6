"""Closed-form IK of 6R spherical-wrist arms, derived into a program.

The plan (``plan.py``) names the family and the subproblems; this module writes
them out symbolically, specialised to the robot's axes, as one straight-line
program that computes every branch (up to 8) at once, each angle carried as its
(cos, sin) pair until the final atan2.  Degenerate cases are guarded by
selections (``cond ? a : b``), never by a division that can fail:

- SP3/SP4 (θ3, and θ1 of the parallel family): ``A cos θ + B sin θ = E`` with
  E clamped to [-ρ, ρ]; beyond CLAMP_TOL the branch is least-squares; at a
  double root (``ρ² − E² <= CLAMP_TOL ρ²``) the "−" branch is dropped (it is
  the same solution);
- SP2 (θ1, θ2 of the intersecting family; θ4, θ5): ``γ² < 0`` is clamped
  (least-squares beyond CLAMP_TOL), ``γ² <= CLAMP_TOL`` drops the "−" branch;
- SP1: when the point is on the axis (wrist centre on axis 1: shoulder
  singularity; θ5 = 0 for θ4: wrist singularity) the angle is free: the
  representative θ = 0 is returned, flagged singular (for the wrist, θ4 = 0
  and θ6 takes the sum θ4 + θ6).

With axes 4 ∥ 6 at q = 0 and 5 ⟂ 4, the second wrist solution is the flip
(θ4 + π, −θ5, θ6 + π) and costs no trig call.

Flags per solution: bit 0 exact, bit 1 least-squares, bit 2 singular.

Layout: this module chains the pieces (derive_ik(), the forms that apply, the
explain text and the constants emit.py reads); the formulations' algebras are
in algebras.py, the symbolic subproblems in symbolic_subproblems.py, their
tolerances in tolerances.py, and each family's program builder in
programs/<family>.py.
"""
from __future__ import annotations

import sympy as sp

from ..fk import _meet
from ..program import Builder, Names, Output, Program, cse
from ..robot import Robot, RobotError
from .algebras import ALGEBRAS, DHParallel, DHWrist
from .free_target import free_target
from .near import EXACT_TOL
from .plan import FAMILY_FIRST_THREE_PARALLEL, FAMILY_SPHERICAL, FAMILY_THREE_PARALLEL, \
    FAMILY_THREE_PARALLEL_SKEW, PARALLEL_56_FAMILIES, plan as make_plan
from .programs.first_three_parallel import first_three_parallel
from .programs.spherical import spherical
from .programs.three_parallel import three_parallel
from .programs.three_parallel_general import three_parallel_skew
from .tolerances import (CLAMP_TOL, DUP_TOL, FREE3_RESIDUAL_TOL, FREE_TOL, NEAR_TOL, SING_TOL,
                         WRIST3_FREE_TOL, WRIST_FREE_TOL, WRIST_SING_TOL)
from .lattice import Max

#: C and NumPy reject poses whose quaternion norm² is off 1 by more than this.
QUAT_NORM2_TOL = 2e-6
#: Positions with |x| + |y| + |z| >= POSITION_LIMIT · L (L = robot.length_scale(),
#: from the robot file's values) are rejected like NaN/inf: far beyond any reach
#: (every pose there is least-squares), and it keeps every intermediate of the
#: program finite (the SP1 tests form fourth powers of coordinates, which
#: overflow from about 1e77 m).
POSITION_LIMIT = 1e6
#: POSITION_LIMIT as written in comments and messages
POSITION_LIMIT_TEXT = "1e6"


def position_limit(robot: Robot) -> float:
    """The rejected-position bound of the generated IK: POSITION_LIMIT · L, in metres."""
    return POSITION_LIMIT * robot.length_scale()

MAX_SOLUTIONS = 8
IK_FORMS = ("dh", "poe", "quaternion", "dualquat")
#: <name>_ik and ik(form=None) use the formulation with the fewest operations:
#: the quaternion forms pay a square root and a division per joint angle to get
#: its half angle from the (cos, sin) pair the subproblems produce.
DEFAULT_IK_FORM = "poe"


def available_ik_forms(robot: Robot, symbolic: bool = False):
    """The IK formulations that apply: ``dh`` needs a D-H table whose wrist is in
    the Euler form (given, or derived from the axes; a derived one is numeric,
    so not with ``symbolic``)."""
    if not has_program(make_plan(robot)):
        return ()
    return tuple(f for f in IK_FORMS if f != "dh" or dh_reason(robot, symbolic) is None)


def dh_reason(robot: Robot, symbolic: bool = False):
    """None if the generated IK has a ``dh`` formulation, else why not (a sentence)."""
    pl = make_plan(robot)
    arm = robot if pl.idealisation is None else pl.idealisation.robot
    if pl.reversed:  # the reversed chain's D-H table, derived from its axes
        from .reverse import with_reversed_dh
        arm, pl = with_reversed_dh(arm), pl.inner
    if arm.dh is None:
        return "the arm has no D-H table"
    if symbolic and arm.dh.derived:
        return "the D-H table is derived from the axes (numeric), not with --symbolic"
    try:
        dh_model(arm, pl.family)
    except RobotError as e:
        if pl.family in DH_PARALLEL_FIRST:
            return f"the D-H table does not have the parallel axes in D-H form ({e.where}: {e.problem})"
        return f"the D-H wrist is not in Euler form ({e.where}: {e.problem})"
    return None


#: the families whose dh form folds three parallel rows (algebras.DHParallel): the
#: index of the first of those rows
DH_PARALLEL_FIRST = {FAMILY_FIRST_THREE_PARALLEL: 0, FAMILY_THREE_PARALLEL_SKEW: 1}


def dh_model(robot: Robot, family: str):
    """The D-H rotations the ``dh`` form of ``family`` reads (algebras.py): the
    Euler wrist (spherical and UR families) or the folded parallel rows
    (DH_PARALLEL_FIRST); RobotError where the table does not fit."""
    if family in DH_PARALLEL_FIRST:
        return DHParallel(robot, DH_PARALLEL_FIRST[family])
    return DHWrist(robot, three_parallel=family == FAMILY_THREE_PARALLEL)


def explain_forms(robot: Robot) -> str:
    """The generated IK's formulations and, where ``dh`` is not one, why (for --explain)."""
    forms = available_ik_forms(robot)
    if not forms:
        return "generated IK formulations: none"
    why = None if "dh" in forms else dh_reason(robot)
    return f"generated IK formulations: {', '.join(forms)}" + (f"; no dh: {why}" if why else "")


#: the families whose plan has a generated program (programs/); the others are solved by
#: the numeric reference (plan.solve) only
PROGRAM_FAMILIES = ("spherical_two_intersecting", "spherical_two_parallel", FAMILY_THREE_PARALLEL,
                    FAMILY_FIRST_THREE_PARALLEL, FAMILY_THREE_PARALLEL_SKEW, FAMILY_SPHERICAL)


def has_program(pl) -> bool:
    """Whether the plan's family (of the reversed chain for reversed_<family>) has a generated IK
    (family spherical's SP5: where circle 3's height and norm terms are independent)."""
    pl = pl.inner if pl.reversed else pl
    if pl.family == FAMILY_SPHERICAL and pl.steps[1].subproblem == "SP5":
        return sp5_constant_circle_regular(pl.steps[1].data)
    return pl.family in PROGRAM_FAMILIES


def sp5_constant_circle_regular(d) -> bool:
    """Whether the generated SP5 (symbolic_subproblems._sp5) applies to the plan step's data:
    the 2x2 of circle 3 (its height along k2 and its norm, in (cos θ3, sin θ3)) is regular."""
    import numpy as np
    k2, k3, c0, p = (np.array(d[n]) for n in ("k2", "k3", "p3_minus_p2", "p_w_minus_p3"))
    c, a, b = c0 + k3 * (k3 @ p), p - k3 * (k3 @ p), np.cross(k3, p)
    B = np.array([[k2 @ a, k2 @ b], [2 * c @ a, 2 * c @ b]])
    return abs(float(np.linalg.det(B))) > 1e-12 * float(np.max(np.abs(B))) ** 2


def explain_generated() -> str:
    """The tolerances and choices of the generated IK code (for --explain)."""
    return ("generated IK code: every branch computed at once, angles carried as (cos, sin) pairs; "
            f"discriminants below -{CLAMP_TOL:g} (relative) are least-squares, below {NEAR_TOL:g} flag "
            f"the solution singular, below {DUP_TOL:g} drop the repeated root; SP1 is singular (θ = 0 "
            f"returned) when |x⊥||z⊥| <= {FREE_TOL ** 0.5:g} L², flagged singular below "
            f"{SING_TOL ** 0.5:g} L²; the wrist is singular when sin θ5 <= {WRIST_SING_TOL:g} "
            f"(θ4 = 0 below {WRIST_FREE_TOL:g}); poses with |q|² off 1 by more than "
            f"{QUAT_NORM2_TOL:g}, non-finite, or with |x| + |y| + |z| >= {POSITION_LIMIT_TEXT} L are "
            "rejected; wrist singularity: θ4 = 0 and θ6 takes "
            "the sum; with axes 4 ∥ 6 and 5 ⟂ 4 the second wrist solution is the flip "
            "(θ4 + π, −θ5, θ6 + π); three-parallel family: θ5's discriminant from |k2 × R_w k6|² "
            "(no cancellation) where k5 ⟂ k2 and k5 ⟂ k6, the angle sum φ = θ2 + θ3 + θ4 from two SP1 "
            "pairs summed (never vanishing), and where the θ6 pair |x⊥|²|z⊥|² is below "
            f"{WRIST3_FREE_TOL:g} (axis 6 ∥ 2, 3, 4) φ is chosen so that the point of axis 4 lies at the "
            "distance from axis 2 nearest the middle of its reachable annulus, θ6 taking the rest; "
            "dh: (φ, θ5, θ6) read off the D-H rotation Rz(φ_DH) Rx(α2 + α3 + α4) Rz(θ5) Rx(α5) Rz(θ6) "
            "(α2, α3 = 0 or π, φ_DH = θ2 + ε2 θ3 + ε2 ε3 θ4, ε = cos α) like a spherical wrist; first-three-parallel family: θ6 free where ρ² of its SP4 "
            "(|R_gᵀ k1 × k6|² |k6 × k5|²) <= "
            f"{WRIST3_FREE_TOL ** 0.5:g} (φ from the position as in the UR family; the branch is "
            f"least squares if its θ6 equation is off by more than {FREE3_RESIDUAL_TOL:g}); its dh: the rows "
            "of axes 1, 2, 3 (α = 0 or π) folded into Rz(φ_DH) Rx(α1 + α2 + α3), θ6 by SP4 on the third rows "
            "of the D-H rotation once θ4 is known, θ5 by an SP1 pair, φ by the poe form's two SP1 pairs (axis 6 "
            "and k6 × k5) in D-H coordinates (so the least-squares angles are the poe form's too); "
            "three_parallel (axes 5, 6 skew): SP6 for (θ1, θ5) as a quartic in tan((θ1 − φ0)/2) (φ0 = 0 or π/2, "
            "the larger leading coefficient), Ferrari's method straight-line (cbrt or the trigonometric "
            "form for the resolvent), 2 Newton steps per root, a slot whose factor's discriminant is below "
            "-1e-9 (relative) is no root; none real: the first slot clamped, least squares; then as the UR family "
            "(its dh: the rows of axes 2, 3, 4 folded likewise, θ6 by an SP1 pair of the third rows of the D-H "
            "rotation, φ as in the first-three-parallel dh); "
            f"each solution checked by FK of the arm: least squares unless it reproduces the pose to {EXACT_TOL:g} "
            "m and rad (near θ5 = 0 or π SP6's roots can miss it); "
            "spherical (axes 1, 2, 3 general): SP5 as SP6 in (θ1, θ3) on the height along k2 and the norm of "
            "the common point (circle 3 constant), SP1 θ2; θ1 = 0 (singular) where the wrist centre is within "
            "1e-12 L of axis 1; axes 2, 3 meeting: SP3 θ1, SP2 (θ2, θ3); "
            "reversed_<family>: the family's code for the reversed chain on T⁻¹ = (−Rᵀ p, q*), the "
            "angles read backwards")


def derive_ik(robot: Robot, form: str = "poe", symbolic: bool = False, keep_branches: bool = False,
              free=None, fallback: bool = False) -> Program:
    """The IK program: input pose (x, y, z, qw, qx, qy, qz); outputs q (8 x 6,
    row major), flags (8), valid (8), bad (1: the pose was rejected).  A
    ``reversed_<family>`` plan is derived for the reversed chain (reverse.py)
    on the target T⁻¹ = (−Rᵀ p, q*), its angles read backwards.  With
    ``keep_branches`` (the ideal arm of a near-ideal one, whose solutions start
    the polish) no branch is dropped and a clamped root's sibling starts
    beyond the fold (symbolic_subproblems.keeps_branches).

    ``free`` (a :class:`~derive.ik.free.FreeChain` of a 7-joint ``robot``):
    the IK of the 6R chain that remains with that joint free, with a second
    input ``free`` (its angle θ) and 7 angles per solution (θ in the free
    joint's column); see :func:`derive_free_ik`.

    ``fallback`` (an exact-geometry ``three_parallel`` arm with the per-pose
    fallback to the general 6R method): flag bit 8 on a solution whose SP6 root
    is real and whose SP3 is reachable but which fails the FK check (the
    fallback's test, never returned)."""
    if free is not None:
        return derive_free_ik(free, form)
    pl = make_plan(robot)
    if not has_program(pl):
        raise RobotError(robot.origin or robot.name, "IK", f"family {pl.family} has no generated IK yet "
                         "(the numeric plan derive.ik.plan.solve solves it)")
    if pl.idealisation is not None:  # near-ideal: the ideal arm's IK, polished on this one
        if symbolic:
            raise RobotError(robot.origin or robot.name, "axes", "a near-ideal arm has no symbolic IK")
        from .near import polish
        return polish(derive_ik(pl.idealisation.robot, form, keep_branches=True), robot, form,
                      fallback_sigma=pl.idealisation.fallback_sigma)
    b = Builder()
    b.keep_branches = keep_branches
    b.fallback = fallback
    pose = [sp.Symbol(n, real=True) for n in ("px", "py", "pz", "qw", "qx", "qy", "qz")]
    qout, flags, valids, n2 = _derive_target(b, robot, pl, form, pose, symbolic)
    bad = _rejected(robot, pose, n2)
    return _program(b, form, pl, pose, qout, flags, valids, bad)


def _rejected(robot, pose, n2):
    px, py, pz = pose[:3]
    return sp.Piecewise((0, sp.And(sp.LessThan(sp.Abs(n2 - 1), QUAT_NORM2_TOL),
                                   sp.StrictLessThan(sp.Abs(px) + sp.Abs(py) + sp.Abs(pz),
                                                     sp.Float(position_limit(robot), 17)))),
                        (1, True))


def _derive_target(b, robot: Robot, pl, form: str, target, symbolic: bool):
    """Every branch of plan ``pl`` of the 6R ``robot`` for ``target`` (7
    expressions x, y, z, qw, qx, qy, qz): (q expressions, flags, valid
    indicators, the target quaternion's norm²)."""
    px, py, pz, qw, qx, qy, qz = target
    if pl.reversed:
        from ..algebra.quaternion import qrotate
        from .reverse import reversed_robot, with_reversed_dh
        inner = with_reversed_dh(robot) if form == "dh" else reversed_robot(robot)
        b.section(r"the reversed chain's target $T^{-1} = (-R^T p, q^*)$ (joint $i'$ is joint $7 - i$)")
        conj = (qw, -qx, -qy, -qz)
        inv_n2 = b.s(1 / Max(qw * qw + qx * qx + qy * qy + qz * qz, sp.Rational(1, 2)))
        pr = b.vec(tuple(-inv_n2 * x for x in qrotate(conj, (px, py, pz))))
        qout, flags, valids, n2 = _derive_body(b, inner, pl.inner, form, list(pr) + list(conj), symbolic)
        qout = [x for i in range(0, len(qout), 6) for x in reversed(qout[i:i + 6])]
        return qout, flags, valids, n2
    return _derive_body(b, robot, pl, form, list(target), symbolic)


def derive_free_ik(fc, form: str = "poe") -> Program:
    """The IK program of a 7-joint arm with joint ``fc.index`` free (free.py).

    Inputs ``pose`` and ``free`` = (θ,); ĉ, ŝ = cos(θ/2), sin(θ/2) are its first
    statements.  The free joint at either end leaves the chain's axes fixed
    and moves the target: tool side, ``T' = T M⁻¹ e^{−ξθ} M`` for the chain of
    joints 1–6 with home M; base side, ``T' = e^{−ξθ} T`` for joints 2–7.
    Inside the chain the axes after it move with θ: the chain is derived with
    ĉ, ŝ as symbols (as link lengths with ``--symbolic``).  Outputs as
    :func:`derive_ik`'s, with 7 angles per solution."""
    robot, i = fc.robot, fc.index
    b = Builder()
    pose = [sp.Symbol(n, real=True) for n in ("px", "py", "pz", "qw", "qx", "qy", "qz")]
    theta, target = free_target(b, robot, i, pose, fc.symbols)
    end = i in (0, robot.n - 1)
    chain = fc.at(0.0) if end else fc.chain
    pl = make_plan(fc.at(0.0) if end else fc.at(fc.samples[1][0]))
    qout, flags, valids, n2 = _derive_target(b, chain, pl, form, target, not end)
    rows = [qout[j:j + 6] for j in range(0, len(qout), 6)]
    qout = [x for row in rows for x in (list(row[:i]) + [theta] + list(row[i:]))]
    bad = _rejected(robot, pose, n2)
    prog = _program(b, form, pl, pose, qout, flags, valids, bad, extra_inputs=[("free", [theta])])
    prog.doc = (f"inverse kinematics with joint {i + 1} free (free[0] = its angle), {form} formulation, "
                f"family {pl.family} of the 6R chain of the other joints: every branch")
    return prog


def _derive_body(b, robot: Robot, pl, form: str, pose, symbolic: bool):
    """Every branch of a direct family's plan ``pl`` of ``robot`` for the target
    ``pose`` (7 expressions): (q expressions, flags, valid indicators, |q|²)."""
    r = robot if symbolic else robot.numeric()
    k = [tuple(j.axis) for j in r.joints]
    p = [tuple(j.point) for j in r.joints]
    L = sp.nsimplify(robot.length_scale())
    L2, L4 = L * L, L ** 4
    if pl.family not in PARALLEL_56_FAMILIES + (FAMILY_THREE_PARALLEL_SKEW,):
        pw = _meet(r, 3, 4, robot.length_scale())
        if pw is None:
            raise RobotError(robot.origin or robot.name, "axes 4, 5", "do not meet")
    from ..algebra.quaternion import to_matrix
    MR = to_matrix(r.home_orientation).applyfunc(sp.nsimplify)
    Mt = tuple(r.home_position)
    MRt = MR.T
    rot = ALGEBRAS[form](b, pose)
    dhw = dh_model(robot, pl.family) if form == "dh" else None
    b.section(r"target: rotation of the pose and the wrist centre $w = T M^{-1} p_w$")
    n2 = rot.n2
    if pl.family == FAMILY_THREE_PARALLEL:
        qout, flags, valids = three_parallel(b, rot, dhw, robot, r, k, p, MRt, Mt, L4)
        return qout, flags, valids, n2
    if pl.family == FAMILY_THREE_PARALLEL_SKEW:
        qout, flags, valids = three_parallel_skew(b, rot, dhw, robot, r, k, p, MRt, Mt, L4, pose)
        return qout, flags, valids, n2
    if pl.family == FAMILY_FIRST_THREE_PARALLEL:
        qout, flags, valids = first_three_parallel(b, rot, dhw, robot, r, k, p, MRt, Mt, L4)
        return qout, flags, valids, n2
    qout, flags, valids = spherical(b, rot, dhw, robot, r, form, pl.family, k, p, pw, MRt, Mt, L2, L4)
    return qout, flags, valids, n2


def _program(b, form, pl, pose, qout, flags, valids, bad, extra_inputs=()):
    outs = [Output(n, [sp.sympify(e) for e in es])
            for n, es in (("qs", qout), ("fl", flags), ("ok", valids), ("bad", [bad]))]
    prog = Program(name=f"ik_{form}", inputs=[("pose", pose), *extra_inputs], statements=b.stmts, outputs=outs,
                   doc=f"inverse kinematics, {form} formulation, family {pl.family}: every branch")
    steps = b.steps()
    out = cse(prog, Names("t"))
    out.steps = steps  # the statements as derived (before CSE), step by step
    return out

"""IK plans for 6R arms of the closed-form families, and their numeric execution.

A :class:`Plan` is data: an ordered list of :class:`Step` s, each naming the
subproblem it solves, the joints it determines, the equation (in the plan's
symbols) and the constant vectors it needs as plain floats.  :func:`solve`
executes a plan for one target pose; code generators read the same steps.

Conventions (shared/CONVENTIONS.md): the target is ``T = exp(ξ1 q1) … exp(ξ6 q6) M``
in the space frame; ``R(k, θ)`` is the rotation part of ``exp(ξ θ)`` for a
revolute joint with unit direction ``k``; ``p_i`` is the point of axis i,
``p_w`` the wrist centre (where axes 4, 5, 6 meet) at q = 0,
``g1 = T M⁻¹`` and ``w = g1 p_w`` the wrist centre of the target.

Families (IK-Geo names), one module each in ``families/`` (planner, the
reasons it applies or not, numeric candidates and singularity measures;
the plan's steps are described there): ``spherical_two_intersecting`` and
``spherical_two_parallel`` (families/spherical.py),
``three_parallel_two_intersecting`` (families/three_parallel.py),
``first_three_parallel_two_intersecting`` (families/first_three_parallel.py); and

``reversed_<family>``
    any of the above for the reversed chain (reverse.py: joint i' = joint
    7 − i, base at the tool frame at q = 0): a spherical shoulder (axes 1, 2,
    3 meet), axes 3 ∥ 4 ∥ 5 with 1, 2 meeting, axes 4 ∥ 5 ∥ 6 with 1, 2
    meeting.  The plan wraps the reversed chain's plan (``inner``); solve()
    solves it for T⁻¹ and reads the angles backwards.

When both spherical families apply (TX60, PUMA 560, the seed's arm) the
intersecting one is chosen; ``plan(robot, family=…)`` forces the other.  The
spherical-wrist families are tried before the three-parallel ones, the
arm's own chain before the reversed one.

Solutions and flags (:func:`solve`): up to 8; each is checked by forward
kinematics and flagged

- ``"exact"``: FK reproduces T: ``max |ΔR| <= POSE_TOL`` and
  ``max |Δp| <= POSE_TOL * length_scale``;
- ``"singular"``: as exact, at a singular configuration: a subproblem
  reported a continuum or a double root (or had to clamp beyond round-off
  and still reproduces T: the boundary of the workspace), or the solution's
  wrist or arm measure (:func:`singularity`) is at most SINGULAR_TOL.
  Representatives, where the degeneracy is exact to round-off (ZERO_TOL of
  the subproblems): wrist (θ5 = 0, axes 4 and 6 aligned): θ4 = 0 and θ6
  takes θ4 + θ6; wrist centre on axis 1 (no shoulder offset): θ1 = 0;
  stretched or folded elbow (θ3 double root) and, with a shoulder offset,
  the wrist centre at the offset from axis 1 (θ1 double root): the merged
  root, returned once.  Nearer to the singularity than SINGULAR_TOL but not
  to round-off, the subproblems return their two nearby exact roots (e.g.
  θ5 = ±ε with θ4, θ4 + π), each flagged singular;
- ``"least_squares"``: FK does not reproduce T (unreachable pose, or an
  unreachable branch of a reachable one): the angles minimise each
  subproblem's residual in turn.  Never NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from ..robot import RobotError
from . import subproblems as spm
from .families import (first_three_parallel, general_6r, spherical, spherical_general, three_parallel,
                       three_parallel_general)
from .families.base import (  # re-exported: the names other modules and tests import from here
    DIRECT_FAMILIES, DUPLICATE_TOL, FAMILIES, FAMILY_FIRST_THREE_PARALLEL, FAMILY_INTERSECTING, FAMILY_PARALLEL,
    FAMILY_SPHERICAL, FAMILY_THREE_PARALLEL, FAMILY_THREE_PARALLEL_SKEW, PARALLEL_56_FAMILIES, POSE_TOL, REVERSED_FAMILIES, REVERSED_PREFIX, REVERSED_SHAPES,
    SINGULAR_TOL, SPHERICAL_FAMILIES, Step, _t)
from .families.first_three_parallel import first_three_parallel_reason
from .families.spherical import spherical_reasons
from .families.three_parallel import three_parallel_reason
from .structure import Structure, analyse
from .subproblems import EXACT, LEAST_SQUARES, SINGULAR, rot

#: the family registry: each direct family's module (planner, reasons, candidates, singularity, flags)
_FAMILY_MODULES = {FAMILY_INTERSECTING: spherical, FAMILY_PARALLEL: spherical,
                   FAMILY_THREE_PARALLEL: three_parallel, FAMILY_FIRST_THREE_PARALLEL: first_three_parallel,
                   FAMILY_SPHERICAL: spherical_general, FAMILY_THREE_PARALLEL_SKEW: three_parallel_general,
                   general_6r.FAMILY_GENERAL: general_6r}
FAMILY_GENERAL = general_6r.FAMILY_GENERAL


@dataclass(frozen=True, eq=False)
class Plan:
    robot: str
    source: str
    family: str
    steps: tuple
    axes: tuple  # 6 unit directions at q = 0
    points: tuple  # 6 points on the axes
    home: tuple  # M, 4x4 nested tuples
    wrist_centre: tuple
    length_scale: float
    pose_tol: float
    structure: Structure
    idealisation: object = None  # near.Idealisation: planned for the nearest ideal arm
    #: for a reversed_<family> plan: the plan of the reversed chain (reverse.py),
    #: whose steps and data are in that chain's joint numbers and frame
    inner: "Plan" = None
    #: {family: None if it applies, else why not} over FAMILIES (None: the
    #: direct families only, from the structure)
    reasons: dict = None
    #: for a general_6r plan: its elimination (families/general_6r.py)
    general: object = None

    @property
    def reversed(self) -> bool:
        return self.inner is not None

    @cached_property
    def arrays(self):
        """(axes 6x3, points 6x3, M 4x4) as NumPy arrays."""
        return np.array(self.axes), np.array(self.points), np.array(self.home)

    def step(self, name: str) -> Step:
        for s in self.steps:
            if s.name == name:
                return s
        raise KeyError(name)

    @property
    def max_solutions(self) -> int:
        n = 1
        for s in self.steps:
            n *= s.branches
        return n

    def __str__(self) -> str:
        return self.explain()

    def explain(self) -> str:
        if self.family == FAMILY_GENERAL:
            return general_6r.explain(self)
        if self.reversed:
            return self._explain_reversed()
        return "\n".join(self._explain_head() + ["other families:"] + self._explain_others()
                         + self._explain_steps() + [self._explain_flags()])

    def _sequence(self, number=lambda j: j) -> str:
        return " → ".join(f"{s.subproblem} {','.join(f'θ{number(j)}' for j in s.joints) or 'φ'}"
                          for s in self.steps if s.subproblem != "setup")

    def _explain_head(self) -> list:
        st = self.structure
        return [f"IK plan for {self.robot} ({self.source})",
                *([self.idealisation.explain()] if self.idealisation is not None else []),
                f"family: {self.family} ("
                + (f"axes 5, 6 meet at {_fmt(self.wrist_centre)}" if self.family in PARALLEL_56_FAMILIES
                   else f"axes 5, 6 skew, p6 at {_fmt(self.wrist_centre)}" if self.family == FAMILY_THREE_PARALLEL_SKEW
                   else f"spherical wrist at {_fmt(self.wrist_centre)}")
                + f"), up to {self.max_solutions} solutions; subproblem sequence " + self._sequence(),
                self._explain_tolerances(), st.describe()]

    def _explain_tolerances(self) -> str:
        st = self.structure
        return (f"tolerances: axes parallel if angle <= {st.angle_tol:g} rad, intersecting if distance <= "
                f"{st.distance_tol:.3g} m (1e-9 x length scale {self.length_scale:.6g} m); "
                f"subproblems: zero {spm.ZERO_TOL:g}, clamp {spm.CLAMP_TOL:g}, residual {spm.RESIDUAL_TOL:g} "
                f"(relative); a solution is exact if FK reproduces T to {self.pose_tol:g} "
                f"(rotation entries; translation / length scale); singular measure {SINGULAR_TOL:g}")

    def _explain_others(self) -> list:
        out = []
        reasons = self.reasons if self.reasons is not None else family_reasons(self.structure)
        for fam, why in reasons.items():
            if fam == self.family:
                continue
            if why is not None:
                out.append(f"  {fam}: does not apply: {why}")
                continue
            if fam in REVERSED_FAMILIES and self.family in DIRECT_FAMILIES:
                pref = "a family of the arm's own chain comes first"
            else:
                inner = fam[len(REVERSED_PREFIX):] if fam in REVERSED_FAMILIES else fam
                chosen = (self.family[len(REVERSED_PREFIX):] if self.family in REVERSED_FAMILIES
                          else self.family)
                pref = ("axes 1, 2 intersect, the intersecting family is preferred" if inner == FAMILY_PARALLEL
                        else "the spherical-wrist families come first"
                        if inner in PARALLEL_56_FAMILIES and chosen in SPHERICAL_FAMILIES
                        else "forced by family=")
            out.append(f"  {fam}: applies too (not chosen: {pref})")
        return out

    def _explain_steps(self, number=lambda j: j) -> list:
        out = ["steps:"]
        for n, s in enumerate(self.steps, 1):
            joints = ", ".join(f"θ{number(j)}" for j in s.joints) or "-"
            out.append(f"  {n}. {s.name} [{s.subproblem}] solves {joints} (x{s.branches}): {s.equation}")
            for key, v in s.data.items():
                out.append(f"       {key} = {_fmt(v) if isinstance(v, tuple) else f'{v:.17g}'}")
        return out

    def _explain_flags(self) -> str:
        return _FAMILY_MODULES[self.family].flags_text()

    def _explain_reversed(self) -> str:
        inner = self.inner
        arm = lambda j: 7 - j  # noqa: E731  joint j of the reversed chain is joint 7 − j of the arm
        what = "axes 1, 2 meet at" if inner.family in PARALLEL_56_FAMILIES else "axes 1, 2, 3 meet at"
        out = [f"IK plan for {self.robot} ({self.source})",
               f"family: {self.family} ({REVERSED_SHAPES[inner.family]}; {what} {_fmt(self.wrist_centre)}): "
               f"solved through the reversed chain (joint i' = joint 7 − i, base at the tool frame at "
               f"q = 0, target T⁻¹, directions −R_Mᵀ k, points R_Mᵀ (p − t_M)) as family {inner.family}, "
               f"then the angles read backwards; up to {self.max_solutions} solutions; subproblem "
               "sequence (the arm's joint numbers) " + inner._sequence(arm),
               inner._explain_tolerances(), self.structure.describe(), "other families:"]
        out += self._explain_others()
        out += ["reversed chain " + inner.structure.describe().replace("\n", "\n  "),
                "steps (of the reversed chain, in its joint numbers θi' and frame; θi' = θ(7 − i)):"]
        out += inner._explain_steps()[1:]
        out.append(inner._explain_flags().replace("flags:", "flags (in the reversed chain's joint numbers):", 1))
        return "\n".join(out)


def _fmt(v) -> str:
    if isinstance(v, tuple) and v and isinstance(v[0], tuple):
        return "[" + "; ".join(_fmt(r) for r in v) + "]"
    return "(" + ", ".join(f"{x:.17g}" for x in v) + ")"


# ---------------------------------------------------------------------------
# planning

def family_reasons(st: Structure) -> dict:
    """{family: None if it applies to the arm, else why not}, every family."""
    out = spherical_reasons(st)
    out[FAMILY_THREE_PARALLEL] = three_parallel_reason(st)
    out[FAMILY_FIRST_THREE_PARALLEL] = first_three_parallel_reason(st)
    out[FAMILY_SPHERICAL] = spherical_general.reason(st)
    out[FAMILY_THREE_PARALLEL_SKEW] = three_parallel_general.reason(st)
    return out


def all_reasons(robot, st: Structure = None, reversed_st: Structure = None) -> dict:
    """{family: None if it applies, else why not} over FAMILIES: the direct
    families from the arm's axes, the reversed ones from the reversed chain's."""
    from .reverse import reversed_robot
    out = family_reasons(st if st is not None else analyse(robot))
    rst = reversed_st if reversed_st is not None else analyse(reversed_robot(robot))
    for fam, why in family_reasons(rst).items():
        out[REVERSED_PREFIX + fam] = None if why is None else (
            f"in the reversed chain (joint i' = joint 7 − i): {why}")
    return out


def plan(robot, family: str = None) -> Plan:
    """The IK plan of a 6R ``robot`` (:func:`plan_exact`); an arm of no family
    within the exact tolerances but of one within the near-ideal tolerances
    (``near.py``) gets the plan of its nearest ideal arm, with the
    idealisation on ``Plan.idealisation``."""
    try:
        return plan_exact(robot, family)
    except RobotError:
        if family is not None:
            raise
        from dataclasses import replace
        from .near import idealisation
        found = idealisation(robot, plan_exact)
        if found is None:
            raise
        idl, pl = found
        return replace(pl, idealisation=idl)


def plan_general(robot, progress=None) -> Plan:
    """The general_6r plan of any 6R ``robot`` (families/general_6r.py): the
    Raghavan–Roth elimination derived for this arm (seconds, with ``progress``
    lines), solved by an eigenproblem at run time."""
    src = robot.origin or robot.name
    st = analyse(robot)
    steps, el = general_6r.plan_steps(st, src, progress)
    return replace(_make(robot, st, src, FAMILY_GENERAL, steps, st.points[5]), general=el)


def plan_or_general(robot, progress=None) -> Plan:
    """:func:`plan` if a closed-form family applies, else :func:`plan_general`."""
    try:
        return plan(robot)
    except RobotError:
        return plan_general(robot, progress)


def plan_exact(robot, family: str = None) -> Plan:
    """The IK plan of a 6R ``robot``; ``family`` forces one of :data:`FAMILIES`
    (default: a spherical-wrist family if the arm has a spherical wrist — the
    intersecting one if axes 1, 2 meet, else the parallel one — otherwise
    three_parallel_two_intersecting; if none applies, the same families of
    the reversed chain, as ``reversed_<family>``).  Raises RobotError naming
    the axes when the arm is outside the supported families."""
    src = robot.origin or robot.name
    st = analyse(robot)
    if st.n != 6:
        raise RobotError(src, "joints", f"{st.n} joints: IK plans cover 6-joint arms only")
    for i, rv in enumerate(st.revolute, 1):
        if not rv:
            raise RobotError(src, f"joint {i}", "prismatic: IK plans cover 6R arms only")
    if family == FAMILY_GENERAL:
        return plan_general(robot)
    if family is not None and family not in FAMILIES:
        raise ValueError(f"unknown IK family {family!r} (expected one of {', '.join(FAMILIES)})")
    if family in REVERSED_FAMILIES:
        return _plan_reversed(robot, st, src, family[len(REVERSED_PREFIX):])
    if family is not None:
        return _plan_direct(robot, st, src, family)
    try:
        pl = _plan_direct(robot, st, src, None)
    except RobotError as e:
        try:
            return _plan_reversed(robot, st, src, None)
        except RobotError as e2:
            raise RobotError(src, e.where, f"{e.problem}; in the reversed chain (joint i' = joint 7 − i): "
                             f"{e2.where} {e2.problem}") from None
    return replace(pl, reasons=all_reasons(robot, st))


def _plan_reversed(robot, st: Structure, src: str, family) -> Plan:
    """reversed_<family>: the plan of the reversed chain (reverse.py) wrapped."""
    from .reverse import reversed_robot
    rev = reversed_robot(robot)
    rst = analyse(rev)
    inner = _plan_direct(rev, rst, src, family)
    M = np.array(st.home)
    wc = M[:3, :3] @ np.array(inner.wrist_centre) + M[:3, 3]
    return Plan(robot=robot.name, source=src, family=REVERSED_PREFIX + inner.family, steps=inner.steps,
                axes=st.axes, points=st.points, home=st.home, wrist_centre=_t(wc),
                length_scale=st.length_scale, pose_tol=POSE_TOL, structure=st, inner=inner,
                reasons=all_reasons(robot, st, rst))


def _plan_direct(robot, st: Structure, src: str, family) -> Plan:
    """A family of the arm's own chain (``family`` one of DIRECT_FAMILIES or None)."""
    why3 = three_parallel_reason(st)
    if family == FAMILY_THREE_PARALLEL or (family is None and not st.spherical_wrist and why3 is None):
        if why3 is not None:
            raise RobotError(src, "axes 2-6", f"{why3}: family {FAMILY_THREE_PARALLEL} does not apply")
        return _make(robot, st, src, FAMILY_THREE_PARALLEL, *three_parallel.plan_steps(st, src))
    whyf = first_three_parallel_reason(st)
    if family == FAMILY_FIRST_THREE_PARALLEL or (family is None and not st.spherical_wrist and whyf is None):
        if whyf is not None:
            raise RobotError(src, "axes 1-6", f"{whyf}: family {FAMILY_FIRST_THREE_PARALLEL} does not apply")
        return _make(robot, st, src, FAMILY_FIRST_THREE_PARALLEL,
                     *first_three_parallel.plan_steps(st, src))
    for fam, mod in ((FAMILY_SPHERICAL, spherical_general), (FAMILY_THREE_PARALLEL_SKEW, three_parallel_general)):
        if family == fam or (family is None and mod.reason(st) is None
                             and not (st.spherical_wrist and (st.axes_12_intersect or st.axes_23_parallel))):
            return _make(robot, st, src, fam, *mod.plan_steps(st, src))
    try:
        spherical.check_wrist(st, src)
    except RobotError as e:
        if family is None:
            raise RobotError(src, e.where, f"{e.problem}; and family {FAMILY_THREE_PARALLEL} does not "
                             f"apply: {why3}; and family {FAMILY_FIRST_THREE_PARALLEL} does not apply: "
                             f"{whyf}; and family {FAMILY_THREE_PARALLEL_SKEW} does not apply: "
                             f"{three_parallel_general.reason(st)}") from None
        raise
    return _make(robot, st, src, *spherical.plan_steps(st, src, family))


def _make(robot, st: Structure, src: str, family: str, steps: tuple, wrist_centre: tuple) -> Plan:
    return Plan(robot=robot.name, source=src, family=family, steps=steps,
                axes=st.axes, points=st.points, home=st.home, wrist_centre=wrist_centre,
                length_scale=st.length_scale, pose_tol=POSE_TOL, structure=st)


# ---------------------------------------------------------------------------
# execution

def forward(plan: Plan, q) -> np.ndarray:
    """T(q) = exp(ξ1 q1) … exp(ξ6 q6) M (4x4) from the plan's axes."""
    K, P, M = plan.arrays
    R, t = np.eye(3), np.zeros(3)
    for k, p, th in zip(K, P, q):
        Ri = rot(k, float(th))
        t = t + R @ (p - Ri @ p)  # exp(ξθ) = [Ri, (I − Ri) p]
        R = R @ Ri
    T = np.eye(4)
    T[:3, :3] = R @ M[:3, :3]
    T[:3, 3] = R @ M[:3, 3] + t
    return T


def pose_error(plan: Plan, q, T) -> float:
    """max(max |ΔR|, max |Δp| / length_scale) between FK(q) and T."""
    F = forward(plan, q)
    return max(float(np.max(np.abs(F[:3, :3] - T[:3, :3]))),
               float(np.max(np.abs(F[:3, 3] - T[:3, 3]))) / plan.length_scale)


def singularity(plan: Plan, q) -> tuple:
    """(wrist, arm) measures of how singular configuration ``q`` is, both
    dimensionless and 0 at a singularity; each family defines its own (its
    module's ``singularity``: for the spherical wrist ``|det[k4, k5, R(k5, q5) k6]|``
    and ``|det J_wc| / L³``; for the parallel-axes families the wrist measure and
    ``|det J| / L³`` of the 6x6 space Jacobian)."""
    if plan.reversed:
        return singularity(plan.inner, np.asarray(q)[::-1])
    return _FAMILY_MODULES[plan.family].singularity(plan, q)


def _angle_dist(a, b) -> float:
    d = np.mod(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi
    return float(np.max(np.abs(d)))


def solve(plan: Plan, T) -> list:
    """All IK solutions of ``plan`` for the 4x4 target ``T`` (space frame,
    ``T = exp(ξ1 q1) … exp(ξ6 q6) M``): a list of ``(q, flag)`` with ``q`` a
    float array of 6 angles in [-π, π] and ``flag`` one of "exact",
    "singular", "least_squares" (module doc), in branch order (θ3 or θ1
    branch, then shoulder, then wrist), duplicates removed.  Up to 8.  A
    near-ideal plan (``plan.idealisation``) polishes each solution of the
    ideal arm on the true geometry, as the generated code does."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError("solve: T must be a finite 4x4 matrix")
    if plan.idealisation is not None:
        return _solve_polished(plan, T)
    if plan.reversed:
        # the reversed chain's solutions for T⁻¹, read backwards; re-checked on the arm
        Ti = np.eye(4)
        Ti[:3, :3] = T[:3, :3].T
        Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
        out = []
        for q, flag in solve(plan.inner, Ti):
            q = q[::-1].copy()
            if flag != LEAST_SQUARES and pose_error(plan, q, T) > plan.pose_tol:
                flag = LEAST_SQUARES
            out.append((q, flag))
        return out
    sols = []
    for q, flags in _FAMILY_MODULES[plan.family].candidates(plan, T):
        if pose_error(plan, q, T) > plan.pose_tol:
            flag = LEAST_SQUARES
        elif flags == {EXACT} and min(singularity(plan, q)) > SINGULAR_TOL:
            flag = EXACT
        else:  # a continuum, a double root, a clamp at the workspace boundary,
            flag = SINGULAR  # or a configuration within SINGULAR_TOL of one
        if not any(_angle_dist(q, q2) <= DUPLICATE_TOL for q2, _ in sols):
            sols.append((q, flag))
    return sols


def _solve_polished(plan: Plan, T) -> list:
    """A near-ideal arm (``plan.idealisation``): the ideal arm's solutions,
    each polished on the true geometry as the generated code does
    (near.polish_numeric) and flagged by it: exact when FK of the true arm
    reproduces T to near.EXACT_TOL (m and rad), singular by the Jacobian's
    smallest singular value (near.SINGULAR_TOL), least squares otherwise; duplicates removed."""
    from .near import polish_numeric
    from .subproblems import keeping_branches
    true = plan.idealisation.true
    sols = []
    with keeping_branches():  # every branch starts a polish, as in the generated code
        starts = solve(replace(plan, idealisation=None), T)
    for q, _ in starts:
        q, exact, singular = polish_numeric(true, q, T)
        flag = LEAST_SQUARES if not exact else SINGULAR if singular else EXACT
        if not any(_angle_dist(q, q2) <= DUPLICATE_TOL for q2, _ in sols):
            sols.append((q, flag))
    return sols

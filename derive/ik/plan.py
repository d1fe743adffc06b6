"""IK plans for 6R arms with a spherical wrist, and their numeric execution.

A :class:`Plan` is data: an ordered list of :class:`Step` s, each naming the
subproblem it solves, the joints it determines, the equation (in the plan's
symbols) and the constant vectors it needs as plain floats.  :func:`solve`
executes a plan for one target pose; code generators read the same steps.

Conventions (shared/CONVENTIONS.md): the target is ``T = exp(ξ1 q1) … exp(ξ6 q6) M``
in the space frame; ``R(k, θ)`` is the rotation part of ``exp(ξ θ)`` for a
revolute joint with unit direction ``k``; ``p_i`` is the point of axis i,
``p_w`` the wrist centre (where axes 4, 5, 6 meet) at q = 0,
``g1 = T M⁻¹`` and ``w = g1 p_w`` the wrist centre of the target.

Families (IK-Geo names):

``spherical_two_intersecting``
    axes 1, 2 meet in ``p_b`` (the seed's section 4.4.2, Paden–Kahan): SP3 for
    θ3 from ``‖exp(ξ3θ3) p_w − p_b‖ = ‖w − p_b‖``, SP2 for (θ1, θ2), then the wrist.
    Axis 3 may be any line not through ``p_b`` (parallel to 2 or not).
``spherical_two_parallel``
    axes 2 ∥ 3 (KUKA/ABB type: axis 1 may miss axis 2, offset a1): SP4 for θ1
    (the component of the wrist centre along axis 2 is fixed), SP3 for θ3,
    SP1 for θ2, then the wrist.

Both end with the wrist: SP2 for (θ4, θ5) from ``R4 R5 k6 = R_w k6`` and SP1
for θ6, with ``R_w = (R1 R2 R3)ᵀ R(g1)``.

``three_parallel_two_intersecting``
    axes 2 ∥ 3 ∥ 4 (direction k2, up to sign), axis 1 not parallel to them,
    axes 5, 6 meeting in ``p_56`` (Universal Robots type): rotations about
    2, 3, 4 keep the k2 component of a point and of a direction, and e5, e6
    fix ``p_56``, so SP4 gives θ1 from ``w = g1 p_56``, SP4 θ5 from the k2
    component of ``R(g1) k6``, SP1 θ6 from ``R(k6, θ6) R_wᵀ k2 = R5ᵀ k2``
    (``R_w = R1ᵀ R(g1)``), SP1 the angle sum ``φ = θ2 + σ3 θ3 +
    σ4 θ4`` of ``R(k2, φ) = R_w R6ᵀ R5ᵀ`` (σi = k2ᵀki = ±1), then in the plane
    SP3 θ3 and SP1 θ2 for the point ``e2 e3 p4 = e1⁻¹ w − R(k2, φ)(p_56 − p4)``
    of axis 4, and ``θ4 = σ4 (φ − θ2 − σ3 θ3)``.  Singular representatives:
    axis 6 ∥ 2, 3, 4 (θ5 double root, R5 k6 = σ6 k2): only φ + σ6 θ6 is
    fixed by the rotation; φ is chosen (SP4) so that the point e2 e3 p4 is at
    the distance from axis 2 nearest the middle of the reachable annulus
    (``d_mid`` = the longer in-plane link), and θ6 takes the rest.

When both spherical families apply (TX60, PUMA 560, the seed's arm) the
intersecting one is chosen; ``plan(robot, family=…)`` forces the other.  The
spherical-wrist families are tried before the three-parallel one.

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
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..robot import RobotError
from . import subproblems as spm
from .structure import Structure, analyse
from .subproblems import EXACT, LEAST_SQUARES, SINGULAR, rot, wrap

FAMILY_INTERSECTING = "spherical_two_intersecting"
FAMILY_PARALLEL = "spherical_two_parallel"
FAMILY_THREE_PARALLEL = "three_parallel_two_intersecting"
FAMILIES = (FAMILY_INTERSECTING, FAMILY_PARALLEL, FAMILY_THREE_PARALLEL)
SPHERICAL_FAMILIES = (FAMILY_INTERSECTING, FAMILY_PARALLEL)

#: A solution is exact when FK reproduces the target to this: rotation entries
#: (dimensionless) and translation relative to the arm's length scale.
POSE_TOL = 1e-9
#: A configuration whose wrist or arm measure (:func:`singularity`) is at or
#: below this is singular (dimensionless: a sine, or det J / length_scale³).
SINGULAR_TOL = 1e-9
#: Two solutions closer than this in every joint (rad, mod 2π) are one.
DUPLICATE_TOL = 1e-9


@dataclass(frozen=True)
class Step:
    name: str
    subproblem: str  # "setup", "SP1", "SP2", "SP3", "SP4"
    joints: tuple  # 1-based joints this step determines
    equation: str
    data: dict = field(default_factory=dict)  # name -> float or tuple of floats
    branches: int = 1  # most solutions this step can add per incoming branch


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
        st = self.structure
        out = [f"IK plan for {self.robot} ({self.source})",
               f"family: {self.family} ("
               + (f"axes 5, 6 meet at {_fmt(self.wrist_centre)}" if self.family == FAMILY_THREE_PARALLEL
                  else f"spherical wrist at {_fmt(self.wrist_centre)}")
               + f"), up to {self.max_solutions} solutions; subproblem sequence "
               + " → ".join(f"{s.subproblem} {','.join(f'θ{j}' for j in s.joints) or 'φ'}"
                            for s in self.steps if s.subproblem != "setup"),
               f"tolerances: axes parallel if angle <= {st.angle_tol:g} rad, intersecting if distance <= "
               f"{st.distance_tol:.3g} m (1e-9 x length scale {self.length_scale:.6g} m); "
               f"subproblems: zero {spm.ZERO_TOL:g}, clamp {spm.CLAMP_TOL:g}, residual {spm.RESIDUAL_TOL:g} "
               f"(relative); a solution is exact if FK reproduces T to {self.pose_tol:g} "
               f"(rotation entries; translation / length scale); singular measure {SINGULAR_TOL:g}",
               st.describe(), "other families:"]
        for fam, why in family_reasons(st).items():
            if fam != self.family:
                out.append(f"  {fam}: " + ("applies too (not chosen: " + (
                    "axes 1, 2 intersect, the intersecting family is preferred)" if fam == FAMILY_PARALLEL
                    else "the spherical-wrist families come first)" if fam == FAMILY_THREE_PARALLEL
                    else "forced by family=)") if why is None else f"does not apply: {why}"))
        out.append("steps:")
        for n, s in enumerate(self.steps, 1):
            joints = ", ".join(f"θ{j}" for j in s.joints) or "-"
            out.append(f"  {n}. {s.name} [{s.subproblem}] solves {joints} (x{s.branches}): {s.equation}")
            for key, v in s.data.items():
                out.append(f"       {key} = {_fmt(v) if isinstance(v, tuple) else f'{v:.17g}'}")
        if self.family == FAMILY_THREE_PARALLEL:
            out.append(f"flags: exact = FK reproduces T; singular = exact at a configuration whose wrist "
                       f"measure |k2 × R5 k6| or arm measure |det J|/L³ (6x6 space Jacobian) is <= "
                       f"{SINGULAR_TOL:g}, or where a subproblem met a continuum or double root: θ5 "
                       "double root (axis 6 ∥ 2, 3, 4): φ chosen so that the point of axis 4 is at the distance from axis 2 nearest the middle of its reachable annulus, θ6 takes the rest; point p_56 of the "
                       "target on axis 1 (k2ᵀ(p_56 − p1) = 0): θ1 = 0; stretched/folded elbow: the double "
                       "root once; least_squares = FK does not reproduce T (unreachable pose or branch), "
                       "angles minimise each subproblem's residual.")
            return "\n".join(out)
        out.append(f"flags: exact = FK reproduces T; singular = exact at a configuration whose wrist "
                   f"measure |det[k4, k5, R5 k6]| or arm measure |det J_wc|/L³ is <= {SINGULAR_TOL:g}, or "
                   "where a subproblem met a continuum or double root: θ5 = 0 wrist: θ4 = 0 and θ6 takes "
                   "θ4 + θ6; wrist centre on axis 1: θ1 = 0; stretched/folded elbow and wrist centre at the "
                   "shoulder offset from axis 1: the double root once; least_squares = FK does not "
                   "reproduce T (unreachable pose or branch), angles minimise each subproblem's residual.")
        return "\n".join(out)


def _fmt(v) -> str:
    if isinstance(v, tuple) and v and isinstance(v[0], tuple):
        return "[" + "; ".join(_fmt(r) for r in v) + "]"
    return "(" + ", ".join(f"{x:.17g}" for x in v) + ")"


def _t(v) -> tuple:
    return tuple(float(x) + 0.0 for x in np.asarray(v, dtype=float).ravel())  # + 0.0: no -0


def _unit(v):
    return v / np.linalg.norm(v)


# ---------------------------------------------------------------------------
# planning

def three_parallel_reason(st: Structure):
    """None if axes 2 ∥ 3 ∥ 4 (none coincident), axis 1 ∦ 2, and axes 5, 6
    meet in a point not on axis 4, with axis 5 ∦ 4 (the family
    three_parallel_two_intersecting); otherwise why not (a sentence)."""
    for i, j in ((2, 3), (3, 4)):
        r = st.relation(i, j)
        if r.coincident:
            return f"axes {i}, {j} coincide"
        if not r.parallel:
            return f"axes {i}, {j} are not parallel (angle {r.angle:.6g} rad > {st.angle_tol:g} rad)"
    if st.relation(1, 2).parallel:
        return "axes 1, 2 are parallel (four parallel axes: θ1 is not determined by the k2 components)"
    if st.relation(4, 5).parallel:
        return "axes 4, 5 are parallel (four parallel axes)"
    r56 = st.relation(5, 6)
    if r56.parallel:
        return "axes 5, 6 are parallel"
    if not r56.intersecting:
        return (f"axes 5, 6 do not intersect (distance {r56.distance:.6g} m > {st.distance_tol:.3g} m): "
                "θ1 would need SP6")
    return None


def spherical_reasons(st: Structure) -> dict:
    """{family: None if it applies, else why not} for the spherical-wrist families."""
    try:
        _check_wrist(st, st.source)
    except RobotError as e:
        why = f"{e.where} {e.problem}"
        return {f: why for f in SPHERICAL_FAMILIES}
    r12, r23 = st.relation(1, 2), st.relation(2, 3)
    return {FAMILY_INTERSECTING: None if st.axes_12_intersect else (
                "axes 1, 2 coincide" if r12.coincident else
                f"axes 1, 2 do not intersect (distance {r12.distance:.6g} m > {st.distance_tol:.3g} m)"),
            FAMILY_PARALLEL: None if (st.axes_23_parallel and not r12.parallel) else (
                "axes 2, 3 coincide" if r23.coincident else "axes 1, 2 are parallel" if r12.parallel
                else f"axes 2, 3 are not parallel (angle {r23.angle:.6g} rad > {st.angle_tol:g} rad)")}


def family_reasons(st: Structure) -> dict:
    """{family: None if it applies to the arm, else why not}, every family."""
    out = spherical_reasons(st)
    out[FAMILY_THREE_PARALLEL] = three_parallel_reason(st)
    return out


def plan(robot, family: str = None) -> Plan:
    """The IK plan of a 6R ``robot``; ``family`` forces one of :data:`FAMILIES`
    (default: a spherical-wrist family if the arm has a spherical wrist — the
    intersecting one if axes 1, 2 meet, else the parallel one — otherwise
    three_parallel_two_intersecting).  Raises RobotError naming the axes when
    the arm is outside the supported families."""
    src = robot.origin or robot.name
    st = analyse(robot)
    if st.n != 6:
        raise RobotError(src, "joints", f"{st.n} joints: IK plans cover 6-joint arms only")
    for i, rv in enumerate(st.revolute, 1):
        if not rv:
            raise RobotError(src, f"joint {i}", "prismatic: IK plans cover 6R arms only")
    if family is not None and family not in FAMILIES:
        raise ValueError(f"unknown IK family {family!r} (expected one of {', '.join(FAMILIES)})")
    why3 = three_parallel_reason(st)
    if family == FAMILY_THREE_PARALLEL or (family is None and not st.spherical_wrist and why3 is None):
        if why3 is not None:
            raise RobotError(src, "axes 2-6", f"{why3}: family {FAMILY_THREE_PARALLEL} does not apply")
        return _plan_three_parallel(robot, st, src)
    try:
        _check_wrist(st, src)
    except RobotError as e:
        if family is None:
            raise RobotError(src, e.where, f"{e.problem}; and family {FAMILY_THREE_PARALLEL} does not "
                             f"apply: {why3}") from None
        raise
    ok12 = st.axes_12_intersect
    ok23 = st.axes_23_parallel
    if family is None:
        if ok12:
            family = FAMILY_INTERSECTING
        elif ok23:
            family = FAMILY_PARALLEL
        else:
            r12, r23 = st.relation(1, 2), st.relation(2, 3)
            why12 = ("coincide" if r12.coincident else
                     f"do not intersect (distance {r12.distance:.6g} m > {st.distance_tol:.3g} m)")
            why23 = ("coincide" if r23.coincident else
                     f"are not parallel (angle {r23.angle:.6g} rad > {st.angle_tol:g} rad)")
            raise RobotError(src, "axes 1, 2, 3",
                             f"axes 1, 2 {why12} and axes 2, 3 {why23}: no closed-form family "
                             "(spherical wrist needs axes 1, 2 intersecting or axes 2, 3 parallel)")
    if family == FAMILY_INTERSECTING and not ok12:
        r = st.relation(1, 2)
        raise RobotError(src, "axes 1, 2", "coincide" if r.coincident else
                         f"do not intersect (distance {r.distance:.6g} m > {st.distance_tol:.3g} m): "
                         f"family {FAMILY_INTERSECTING} does not apply")
    if family == FAMILY_PARALLEL and not ok23:
        r = st.relation(2, 3)
        raise RobotError(src, "axes 2, 3", "coincide" if r.coincident else
                         f"are not parallel (angle {r.angle:.6g} rad > {st.angle_tol:g} rad): "
                         f"family {FAMILY_PARALLEL} does not apply")

    k = [np.array(a) for a in st.axes]
    p = [np.array(x) for x in st.points]
    pw = np.array(st.wrist_centre)
    M = np.array(st.home)
    Minv = np.linalg.inv(M)
    L = st.length_scale
    tol = st.distance_tol

    def dist_to_axis(x, i):
        v = x - p[i]
        return float(np.linalg.norm(v - k[i] * (k[i] @ v)))

    if dist_to_axis(pw, 2) <= tol:
        raise RobotError(src, "axes 3, 4", "axis 3 passes through the wrist centre (axes 4, 5, 6): "
                         "θ3 does not move it")
    steps = [Step("target", "setup", (), "g1 = T · M⁻¹;  w = g1 · p_w (wrist centre of the target)",
                  {"M_inv": tuple(_t(r) for r in Minv), "p_w": _t(pw)})]
    if family == FAMILY_INTERSECTING:
        pb = np.array(st.point_12)
        if dist_to_axis(pb, 2) <= tol:
            raise RobotError(src, "axes 1, 2, 3", "meet in one point: θ3 cannot change the reach")
        steps += [
            Step("theta3", "SP3", (3,),
                 "‖R(k3, θ3) (p_w − p3) − (p_b − p3)‖ = ‖w − p_b‖",
                 {"k3": _t(k[2]), "p_w_minus_p3": _t(pw - p[2]), "p_b_minus_p3": _t(pb - p[2]),
                  "p_b": _t(pb)}, 2),
            Step("theta1_theta2", "SP2", (1, 2),
                 "R(k2, θ2) u = R(k1, −θ1) t,  u = (p3 − p_b) + R(k3, θ3)(p_w − p3),  t = w − p_b",
                 {"k1": _t(k[0]), "k2": _t(k[1]), "k3": _t(k[2]), "p3_minus_p_b": _t(p[2] - pb),
                  "p_w_minus_p3": _t(pw - p[2]), "p_b": _t(pb)}, 2),
        ]
    else:
        if st.relation(1, 2).parallel:
            raise RobotError(src, "axes 1, 2", "are parallel: θ1 is not determined by the wrist centre")
        proj = np.eye(3) - np.outer(k[1], k[1])
        steps += [
            Step("theta1", "SP4", (1,),
                 "k2ᵀ R(−k1, θ1) (w − p1) = k2ᵀ (p_w − p1)   (rotations about 2 ∥ 3 keep the k2 component)",
                 {"h": _t(k[1]), "k": _t(-k[0]), "p1": _t(p[0]), "d": float(k[1] @ (pw - p[0]))}, 2),
            Step("theta3", "SP3", (3,),
                 "‖R(k3, θ3) P(p_w − p3) − P(p2 − p3)‖ = ‖P(a − p2)‖,  a = p1 + R(k1, −θ1)(w − p1),  "
                 "P = I − k2 k2ᵀ (in the plane of the arm: R(k3, ·) commutes with P)",
                 {"k1": _t(k[0]), "p1": _t(p[0]), "k2": _t(k[1]), "k3": _t(k[2]),
                  "P_p_w_minus_p3": _t(proj @ (pw - p[2])), "P_p2_minus_p3": _t(proj @ (p[1] - p[2])),
                  "p2": _t(p[1])}, 2),
            Step("theta2", "SP1", (2,),
                 "R(k2, θ2) (b − p2) = a − p2,  b = p3 + R(k3, θ3)(p_w − p3)",
                 {"k2": _t(k[1]), "p2": _t(p[1]), "p3": _t(p[2]), "k3": _t(k[2]),
                  "p_w_minus_p3": _t(pw - p[2])}, 1),
        ]
    v6 = _unit(np.cross(k[5], k[4]))
    steps += [
        Step("theta4_theta5", "SP2", (4, 5),
             "R(k5, θ5) k6 = R(k4, −θ4) R_w k6,  R_w = (R(k1,θ1) R(k2,θ2) R(k3,θ3))ᵀ R(g1)",
             {"k4": _t(k[3]), "k5": _t(k[4]), "k6": _t(k[5])}, 2),
        Step("theta6", "SP1", (6,),
             "R(k6, θ6) v = (R(k4,θ4) R(k5,θ5))ᵀ R_w v,  v ⟂ k6",
             {"k6": _t(k[5]), "v": _t(v6)}, 1),
    ]
    return Plan(robot=robot.name, source=src, family=family, steps=tuple(steps),
                axes=st.axes, points=st.points, home=st.home, wrist_centre=st.wrist_centre,
                length_scale=L, pose_tol=POSE_TOL, structure=st)


def _plan_three_parallel(robot, st: Structure, src: str) -> Plan:
    k = [np.array(a) for a in st.axes]
    p = [np.array(x) for x in st.points]
    M = np.array(st.home)
    Minv = np.linalg.inv(M)
    p56 = np.array(st.relation(5, 6).point)
    k2 = k[1]
    s3, s4 = float(np.sign(k2 @ k[2])), float(np.sign(k2 @ k[3]))
    # the point of axis 4 nearest p_56 (any point of axis 4 would do)
    p4 = p[3] + k[3] * float(k[3] @ (p56 - p[3]))
    proj = np.eye(3) - np.outer(k2, k2)
    tol = st.distance_tol
    if np.linalg.norm(proj @ (p4 - p[2])) <= tol or np.linalg.norm(proj @ (p[2] - p[1])) <= tol:
        raise RobotError(src, "axes 2, 3, 4", "two of the parallel axes coincide")
    v6 = _unit(np.cross(k[5], k[4]))
    u6 = np.cross(k[5], v6)
    e2 = _unit(np.cross(k2, k[0]))  # ⟂ k2, for the angle sum φ
    steps = (
        Step("target", "setup", (), "g1 = T · M⁻¹;  w = g1 · p_56 (where axes 5, 6 meet, in the target)",
             {"M_inv": tuple(_t(r) for r in Minv), "p_56": _t(p56)}),
        Step("theta1", "SP4", (1,),
             "k2ᵀ R(−k1, θ1) (w − p1) = k2ᵀ (p_56 − p1)   (rotations about 2 ∥ 3 ∥ 4 keep the k2 "
             "component, e5 and e6 fix p_56)",
             {"h": _t(k2), "k": _t(-k[0]), "p1": _t(p[0]), "d": float(k2 @ (p56 - p[0]))}, 2),
        Step("theta5", "SP4", (5,),
             "k2ᵀ R(k5, θ5) k6 = k2ᵀ R_w k6,  R_w = R(k1, θ1)ᵀ R(g1)",
             {"h": _t(k2), "k": _t(k[4]), "p": _t(k[5])}, 2),
        Step("theta6", "SP1", (6,), "R(k6, θ6) R_wᵀ k2 = R(k5, θ5)ᵀ k2",
             {"k6": _t(k[5]), "v": _t(v6), "u": _t(u6)}, 1),
        Step("phi", "SP1", (),
             "R(k2, φ) e = R_w R(k6, θ6)ᵀ R(k5, θ5)ᵀ e,  φ = θ2 + σ3 θ3 + σ4 θ4,  e ⟂ k2",
             {"k2": _t(k2), "e": _t(e2), "sigma3": s3, "sigma4": s4}, 1),
        Step("theta3", "SP3", (3,),
             "‖R(k3, θ3) P(p4 − p3) − P(p2 − p3)‖ = ‖P(a4 − p2)‖,  a4 = p1 + R(k1, −θ1)(w − p1) − "
             "R(k2, φ)(p_56 − p4) (= e2 e3 p4),  P = I − k2 k2ᵀ",
             {"k3": _t(k[2]), "P_p4_minus_p3": _t(proj @ (p4 - p[2])),
              "P_p2_minus_p3": _t(proj @ (p[1] - p[2])), "p56_minus_p4": _t(p56 - p4), "p2": _t(p[1]),
              "d_mid": float(max(np.linalg.norm(proj @ (p4 - p[2])), np.linalg.norm(proj @ (p[2] - p[1]))))},
             2),
        Step("theta2", "SP1", (2,), "R(k2, θ2) (b − p2) = a4 − p2,  b = p3 + R(k3, θ3)(p4 − p3)",
             {"k2": _t(k2), "p2": _t(p[1]), "p3": _t(p[2]), "p4": _t(p4)}, 1),
        Step("theta4", "difference", (4,), "θ4 = σ4 (φ − θ2 − σ3 θ3)", {}, 1),
    )
    return Plan(robot=robot.name, source=src, family=FAMILY_THREE_PARALLEL, steps=steps,
                axes=st.axes, points=st.points, home=st.home, wrist_centre=_t(p56),
                length_scale=st.length_scale, pose_tol=POSE_TOL, structure=st)


def _check_wrist(st: Structure, src: str):
    if st.spherical_wrist:
        return
    for i, j in ((4, 5), (5, 6)):
        r = st.relation(i, j)
        if r.parallel:
            raise RobotError(src, f"axes {i}, {j}", "are parallel: not a spherical wrist")
    for i, j in ((4, 5), (5, 6), (4, 6)):
        r = st.relation(i, j)
        if not r.intersecting:
            raise RobotError(src, f"axes {i}, {j}",
                             f"do not intersect (distance {r.distance:.6g} m > {st.distance_tol:.3g} m): "
                             "no spherical wrist (supported: 6R arms whose axes 4, 5, 6 meet in a point)")
    raise RobotError(src, "axes 4, 5, 6", f"do not meet in one point (residual {st.wrist_residual:.6g} m): "
                     "no spherical wrist")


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


def _arm_intersecting(plan: Plan, w: np.ndarray):
    s3, s12 = plan.step("theta3").data, plan.step("theta1_theta2").data
    k1, k2, k3 = (np.array(s12[n]) for n in ("k1", "k2", "k3"))
    pb = np.array(s12["p_b"])
    t = w - pb
    out = []
    for th3, f3 in spm.sp3(k3, s3["p_w_minus_p3"], s3["p_b_minus_p3"], float(np.linalg.norm(t))):
        u = np.array(s12["p3_minus_p_b"]) + rot(k3, th3) @ np.array(s12["p_w_minus_p3"])
        for (th2, m1), f12 in spm.sp2(k2, k1, u, t):
            out.append(((wrap(-m1), th2, th3), (f3, f12)))
    return out


def _arm_parallel(plan: Plan, w: np.ndarray):
    s1, s3, s2 = plan.step("theta1").data, plan.step("theta3").data, plan.step("theta2").data
    p1 = np.array(s3["p1"])
    k1, k2, k3 = np.array(s3["k1"]), np.array(s2["k2"]), np.array(s2["k3"])
    p2, p3 = np.array(s2["p2"]), np.array(s2["p3"])
    out = []
    for th1, f1 in spm.sp4(s1["h"], s1["k"], w - p1, s1["d"]):
        a = p1 + rot(k1, -th1) @ (w - p1)
        ap = a - p2
        ap = ap - k2 * (k2 @ ap)  # P(a − p2)
        for th3, f3 in spm.sp3(k3, s3["P_p_w_minus_p3"], s3["P_p2_minus_p3"], float(np.linalg.norm(ap))):
            b = p3 + rot(k3, th3) @ np.array(s2["p_w_minus_p3"])
            (th2, f2), = spm.sp1(k2, b - p2, a - p2)
            out.append(((th1, th2, th3), (f1, f3, f2)))
    return out


def singularity(plan: Plan, q) -> tuple:
    """(wrist, arm) measures of how singular configuration ``q`` is, both
    dimensionless and 0 at a singularity: ``|det[k4, k5, R(k5, q5) k6]|`` (axes
    4, 5, 6 coplanar: for an orthogonal wrist ``|sin q5|``) and ``|det J| / L³``
    with J the 3x3 Jacobian of the wrist centre w.r.t. q1, q2, q3 (stretched or
    folded elbow, wrist centre on axis 1 or at the shoulder offset from it)."""
    K, P, _ = plan.arrays
    if plan.family == FAMILY_THREE_PARALLEL:
        return _singularity_three_parallel(plan, q)
    wrist = abs(_triple(K[3], K[4], rot(K[4], float(q[4])) @ K[5]))
    R, t = np.eye(3), np.zeros(3)
    ks, ps = [], []
    for i in range(3):
        ks.append(R @ K[i])
        ps.append(R @ P[i] + t)
        Ri = rot(K[i], float(q[i]))
        t = t + R @ (P[i] - Ri @ P[i])
        R = R @ Ri
    w = R @ np.array(plan.wrist_centre) + t
    J = [spm._cross(k, w - p) for k, p in zip(ks, ps)]
    return wrist, abs(_triple(*J)) / plan.length_scale ** 3


def _singularity_three_parallel(plan: Plan, q) -> tuple:
    """(wrist, arm) for the three-parallel family: ``|k2 × R5 k6|`` (axis 6
    parallel to 2, 3, 4: θ6 and φ only as a sum) and ``|det J| / L³`` of the
    6x6 space Jacobian (every singularity: elbow, shoulder, wrist)."""
    K, P, _ = plan.arrays
    wrist = float(np.linalg.norm(np.cross(K[1], rot(K[4], float(q[4])) @ K[5])))
    R, t = np.eye(3), np.zeros(3)
    J = np.zeros((6, 6))
    for i in range(6):
        k, pt = R @ K[i], R @ P[i] + t
        J[:3, i], J[3:, i] = -np.cross(k, pt), k
        Ri = rot(K[i], float(q[i]))
        t = t + R @ (P[i] - Ri @ P[i])
        R = R @ Ri
    return wrist, abs(float(np.linalg.det(J))) / plan.length_scale ** 3


def _triple(a, b, c) -> float:
    """det[a, b, c] = a · (b × c)."""
    return float(a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2])
                 + a[2] * (b[0] * c[1] - b[1] * c[0]))


def _angle_dist(a, b) -> float:
    d = np.mod(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi
    return float(np.max(np.abs(d)))


def _candidates_spherical(plan: Plan, T):
    setup = plan.step("target").data
    g1 = T @ np.array(setup["M_inv"])
    Rg = g1[:3, :3]
    w = Rg @ np.array(setup["p_w"]) + g1[:3, 3]
    if plan.family == FAMILY_INTERSECTING:
        arms = _arm_intersecting(plan, w)
    else:
        arms = _arm_parallel(plan, w)
    s45, s6 = plan.step("theta4_theta5").data, plan.step("theta6").data
    k = [np.array(a) for a in plan.axes]
    k6, v6 = np.array(s45["k6"]), np.array(s6["v"])
    for (th1, th2, th3), farm in arms:
        Rw = (rot(k[0], th1) @ rot(k[1], th2) @ rot(k[2], th3)).T @ Rg
        for (th5, m4), f45 in spm.sp2(k[4], k[3], k6, Rw @ k6):
            th4 = wrap(-m4)
            R45 = rot(k[3], th4) @ rot(k[4], th5)
            (th6, f6), = spm.sp1(k[5], v6, R45.T @ Rw @ v6)
            yield np.array([th1, th2, th3, th4, th5, th6]), set(farm) | {f45, f6}


def _theta5(plan: Plan, k2, k5, k6, z):
    """θ5 with k2ᵀ R(k5, θ5) k6 = k2ᵀ z (z = R_w k6, a unit vector).  With
    k5 ⟂ k2 and k5 ⟂ k6 (UR) this is cos(θ5 − φ5) = k2ᵀz and the sine is
    |k2 × z|, formed without cancellation: θ5 = φ5 ± atan2(|k2 × z|, k2ᵀz),
    one root (singular) when |k2 × z| <= ZERO_TOL.  Otherwise SP4."""
    if abs(k5 @ k2) > 1e-15 or abs(k5 @ k6) > 1e-15:
        return spm.sp4(k2, k5, k6, float(k2 @ z))
    A, B = float(k2 @ k6), float(k2 @ np.cross(k5, k6))
    phi5 = math.atan2(B, A)
    alpha = math.atan2(float(np.linalg.norm(np.cross(k2, z))), float(k2 @ z))
    if float(np.linalg.norm(np.cross(k2, z))) <= spm.ZERO_TOL:
        return [(wrap(phi5 + alpha), SINGULAR)]
    return [(wrap(phi5 - alpha), EXACT), (wrap(phi5 + alpha), EXACT)]


def _candidates_three_parallel(plan: Plan, T):
    setup = plan.step("target").data
    g1 = T @ np.array(setup["M_inv"])
    Rg = g1[:3, :3]
    p56 = np.array(setup["p_56"])
    w = Rg @ p56 + g1[:3, 3]
    s1 = plan.step("theta1").data
    sphi, s3, s2 = plan.step("phi").data, plan.step("theta3").data, plan.step("theta2").data
    k = [np.array(a) for a in plan.axes]
    k2, e = np.array(sphi["k2"]), np.array(sphi["e"])
    p1, p2, p3, p4 = (np.array(x) for x in (s1["p1"], s2["p2"], s2["p3"], s2["p4"]))
    sig3, sig4 = sphi["sigma3"], sphi["sigma4"]
    for th1, f1 in spm.sp4(s1["h"], s1["k"], w - p1, s1["d"]):
        R1 = rot(k[0], th1)
        Rw = R1.T @ Rg
        a = p1 + R1.T @ (w - p1)
        for th5, f5 in _theta5(plan, k2, k[4], k[5], Rw @ k[5]):
            R5 = rot(k[4], th5)
            (th6, f6), = spm.sp1(k[5], Rw.T @ k2, R5.T @ k2)
            R234 = Rw @ rot(k[5], th6).T @ R5.T
            (phi, fphi), = spm.sp1(k2, e, R234 @ e)
            off = np.array(s3["p56_minus_p4"])
            if f6 != EXACT:
                # axis 6 ∥ 2, 3, 4 (R5 k6 = σ6 k2): only Φ = φ + σ6 θ6 is fixed by the
                # rotation; φ is chosen so that e2 e3 p4 = a − R(k2, φ) off is at the
                # distance d* from axis 2 nearest the middle of the reachable annulus
                sig6 = float(np.sign(k2 @ R5 @ k[5]))
                total = phi + sig6 * th6
                h = a - p2
                h = h - k2 * (k2 @ h)
                nh, r = float(np.linalg.norm(h)), float(np.linalg.norm(off))
                dstar = min(max(s3["d_mid"], abs(nh - r)), nh + r)
                (phi, fphi), *_ = spm.sp4(h, k2, off, 0.5 * (nh * nh + r * r - dstar * dstar))
                th6 = wrap(sig6 * (total - phi))
            a4 = a - rot(k2, phi) @ off
            ap = a4 - p2
            ap = ap - k2 * (k2 @ ap)
            for th3, f3 in spm.sp3(s3["k3"], s3["P_p4_minus_p3"], s3["P_p2_minus_p3"],
                                   float(np.linalg.norm(ap))):
                b = p3 + rot(k[2], th3) @ (p4 - p3)
                (th2, f2), = spm.sp1(k2, b - p2, a4 - p2)
                th4 = wrap(sig4 * (phi - th2 - sig3 * th3))
                yield (np.array([th1, th2, th3, th4, th5, th6]), {f1, f5, f6, fphi, f3, f2})


def solve(plan: Plan, T) -> list:
    """All IK solutions of ``plan`` for the 4x4 target ``T`` (space frame,
    ``T = exp(ξ1 q1) … exp(ξ6 q6) M``): a list of ``(q, flag)`` with ``q`` a
    float array of 6 angles in [-π, π] and ``flag`` one of "exact",
    "singular", "least_squares" (module doc), in branch order (θ3 or θ1
    branch, then shoulder, then wrist), duplicates removed.  Up to 8."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError("solve: T must be a finite 4x4 matrix")
    sols = []
    for q, flags in (_candidates_three_parallel(plan, T) if plan.family == FAMILY_THREE_PARALLEL
                     else _candidates_spherical(plan, T)):
        if pose_error(plan, q, T) > plan.pose_tol:
            flag = LEAST_SQUARES
        elif flags == {EXACT} and min(singularity(plan, q)) > SINGULAR_TOL:
            flag = EXACT
        else:  # a continuum, a double root, a clamp at the workspace boundary,
            flag = SINGULAR  # or a configuration within SINGULAR_TOL of one
        if not any(_angle_dist(q, q2) <= DUPLICATE_TOL for q2, _ in sols):
            sols.append((q, flag))
    return sols

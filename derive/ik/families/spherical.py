"""The spherical-wrist families (axes 4, 5, 6 meet in the wrist centre ``p_w``).

Conventions as in plan.py (shared/CONVENTIONS.md): the target is
``T = exp(ξ1 q1) … exp(ξ6 q6) M``, ``g1 = T M⁻¹``.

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
"""
from __future__ import annotations

import numpy as np

from ...robot import RobotError
from .. import subproblems as spm
from ..structure import Structure
from ..subproblems import rot, wrap
from .base import FAMILY_INTERSECTING, FAMILY_PARALLEL, SINGULAR_TOL, SPHERICAL_FAMILIES, Step, _t, _unit


def spherical_reasons(st: Structure) -> dict:
    """{family: None if it applies, else why not} for the spherical-wrist families."""
    try:
        check_wrist(st, st.source)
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


def check_wrist(st: Structure, src: str):
    """Raise RobotError naming the axes unless axes 4, 5, 6 meet in one point."""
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


def plan_steps(st: Structure, src: str, family) -> tuple:
    """(family, steps, wrist centre) of the spherical-wrist plan (``family`` one of
    SPHERICAL_FAMILIES, or None: the intersecting one if axes 1, 2 meet, else the parallel one)."""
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
    steps += wrist_steps(k)
    return family, tuple(steps), st.wrist_centre


def wrist_steps(k) -> list:
    """The steps theta4_theta5 (SP2) and theta6 (SP1) of a spherical wrist (axes ``k``)."""
    v6 = _unit(np.cross(k[5], k[4]))
    return [
        Step("theta4_theta5", "SP2", (4, 5),
             "R(k5, θ5) k6 = R(k4, −θ4) R_w k6,  R_w = (R(k1,θ1) R(k2,θ2) R(k3,θ3))ᵀ R(g1)",
             {"k4": _t(k[3]), "k5": _t(k[4]), "k6": _t(k[5])}, 2),
        Step("theta6", "SP1", (6,),
             "R(k6, θ6) v = (R(k4,θ4) R(k5,θ5))ᵀ R_w v,  v ⟂ k6",
             {"k6": _t(k[5]), "v": _t(v6)}, 1),
    ]


def _arm_intersecting(plan, w: np.ndarray):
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


def _arm_parallel(plan, w: np.ndarray):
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


def candidates(plan, T):
    setup = plan.step("target").data
    g1 = T @ np.array(setup["M_inv"])
    Rg = g1[:3, :3]
    w = Rg @ np.array(setup["p_w"]) + g1[:3, 3]
    if plan.family == FAMILY_INTERSECTING:
        arms = _arm_intersecting(plan, w)
    else:
        arms = _arm_parallel(plan, w)
    return wrist_candidates(plan, Rg, arms)


def wrist_candidates(plan, Rg, arms):
    """The candidates of a spherical-wrist plan from its arm solutions ``arms``
    [((θ1, θ2, θ3), flags)]: SP2 (θ4, θ5) and SP1 θ6 (steps theta4_theta5, theta6)."""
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


def singularity(plan, q) -> tuple:
    """(wrist, arm) measures of how singular configuration ``q`` is, both
    dimensionless and 0 at a singularity: ``|det[k4, k5, R(k5, q5) k6]|`` (axes
    4, 5, 6 coplanar: for an orthogonal wrist ``|sin q5|``) and ``|det J| / L³``
    with J the 3x3 Jacobian of the wrist centre w.r.t. q1, q2, q3 (stretched or
    folded elbow, wrist centre on axis 1 or at the shoulder offset from it)."""
    K, P, _ = plan.arrays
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


def _triple(a, b, c) -> float:
    """det[a, b, c] = a · (b × c)."""
    return float(a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2])
                 + a[2] * (b[0] * c[1] - b[1] * c[0]))


def flags_text() -> str:
    """The flags line of Plan.explain() for this family."""
    return (f"flags: exact = FK reproduces T; singular = exact at a configuration whose wrist "
            f"measure |det[k4, k5, R5 k6]| or arm measure |det J_wc|/L³ is <= {SINGULAR_TOL:g}, or "
            "where a subproblem met a continuum or double root: θ5 = 0 wrist: θ4 = 0 and θ6 takes "
            "θ4 + θ6; wrist centre on axis 1: θ1 = 0; stretched/folded elbow and wrist centre at the "
            "shoulder offset from axis 1: the double root once; least_squares = FK does not "
            "reproduce T (unreachable pose or branch), angles minimise each subproblem's residual.")

"""IK-Geo's ``spherical`` family: a spherical wrist, axes 1, 2, 3 in general position.

Conventions as in plan.py (shared/CONVENTIONS.md): the target is
``T = exp(ξ1 q1) … exp(ξ6 q6) M``, ``g1 = T M⁻¹``, ``w = g1 p_w``.

``spherical``
    axes 4, 5, 6 meet in ``p_w``; axes 1, 2 neither meet nor are parallel
    (else spherical_two_intersecting / spherical_two_parallel apply), axis 3
    not parallel to 2: the wrist centre satisfies
    ``e2 e3 p_w = e1⁻¹ w``, i.e. SP5

        ``(p1 − p2) + R(−k1, θ1)(w − p1) = R(k2, θ2)((p3 − p2) + R(k3, θ3)(p_w − p3))``

    (up to 4 (θ1, θ2, θ3)); where axes 2, 3 meet in ``p23`` (iCub's shoulder),
    SP3 θ1 from ``‖e1⁻¹ w − p23‖ = ‖p_w − p23‖`` and SP2 (θ2, θ3) instead (SP5's
    quartic has double roots there: two solutions per θ1); then the wrist as in the other spherical
    families: SP2 (θ4, θ5), SP1 θ6.  Up to 8 solutions.  Where the target's
    wrist centre is on axis 1 (θ1 free): θ1 = 0 and θ3 by SP3 on the norm,
    θ2 by SP1, flagged singular.  Where SP5 has no real root (unreachable):
    θ1 from a fixed grid of LS_GRID angles, θ3 by SP3 on the norm and θ2 by
    SP1, the combination with the smallest residual (least squares, an
    approximate minimiser).
"""
from __future__ import annotations

import math

import numpy as np

from ...robot import RobotError
from .. import subproblems as spm
from ..structure import Structure
from ..subproblems import LEAST_SQUARES, SINGULAR, rot
from .base import SINGULAR_TOL, Step, _t
from . import spherical

#: θ1 values tried for the least-squares solution when SP5 has no real root
LS_GRID = 32


def reason(st: Structure):
    """None if the family applies, else why not (a sentence)."""
    try:
        spherical.check_wrist(st, st.source)
    except RobotError as e:
        return f"{e.where} {e.problem}"
    r12, r23 = st.relation(1, 2), st.relation(2, 3)
    if r12.parallel:
        return "axes 1, 2 are parallel (the wrist centre's circle about axis 1 keeps its height along axis 2)"
    if r23.parallel:
        return "axes 2, 3 are parallel (family spherical_two_parallel)"
    if r12.intersecting:
        return "axes 1, 2 intersect (family spherical_two_intersecting)"
    k3, p3, pw = (np.array(v) for v in (st.axes[2], st.points[2], st.wrist_centre))
    v = pw - p3
    if np.linalg.norm(v - k3 * (k3 @ v)) <= st.distance_tol:
        return "axis 3 passes through the wrist centre: θ3 does not move it"
    return None


def plan_steps(st: Structure, src: str) -> tuple:
    why = reason(st)
    if why is not None:
        raise RobotError(src, "axes 1-6", f"{why}: family spherical does not apply")
    k = [np.array(a) for a in st.axes]
    p = [np.array(x) for x in st.points]
    pw = np.array(st.wrist_centre)
    Minv = np.linalg.inv(np.array(st.home))
    steps = [Step("target", "setup", (), "g1 = T · M⁻¹;  w = g1 · p_w (wrist centre of the target)",
                  {"M_inv": tuple(_t(r) for r in Minv), "p_w": _t(pw)})]
    r23 = st.relation(2, 3)
    if r23.intersecting:
        # e2, e3 fix p23: SP3 θ1 on the distance from p23, then SP2 (θ2, θ3)
        p23 = np.array(r23.point)
        if np.linalg.norm(pw - p23) <= st.distance_tol:
            raise RobotError(src, "axes 2, 3", "meet at the wrist centre: θ1 does not change its distance")
        steps += [Step("theta1", "SP3", (1,), "‖R(−k1, θ1)(w − p1) − (p23 − p1)‖ = ‖p_w − p23‖   "
                       "(axes 2, 3 meet in p23; e2, e3 fix it)",
                       {"k1": _t(k[0]), "p1": _t(p[0]), "p23_minus_p1": _t(p23 - p[0]),
                        "d": float(np.linalg.norm(pw - p23))}, 2),
                  Step("theta2_theta3", "SP2", (2, 3), "R(k3, θ3)(p_w − p23) = R(−k2, θ2) t,  "
                       "t = p1 + R(−k1, θ1)(w − p1) − p23",
                       {"k2": _t(k[1]), "k3": _t(k[2]), "p23": _t(p23), "p_w_minus_p23": _t(pw - p23)}, 2)]
        steps += spherical.wrist_steps(k)
        return tuple(steps), st.wrist_centre
    steps += [Step("theta1_theta2_theta3", "SP5", (1, 2, 3),
                  "(p1 − p2) + R(−k1, θ1)(w − p1) = R(k2, θ2)((p3 − p2) + R(k3, θ3)(p_w − p3))   "
                  "(e2 e3 p_w = e1⁻¹ w)",
                  {"k1": _t(k[0]), "k2": _t(k[1]), "k3": _t(k[2]), "p1": _t(p[0]),
                   "p1_minus_p2": _t(p[0] - p[1]), "p3_minus_p2": _t(p[2] - p[1]),
                   "p_w_minus_p3": _t(pw - p[2]), "p2": _t(p[1])}, 4)]
    steps += spherical.wrist_steps(k)
    return tuple(steps), st.wrist_centre


def _fixed_theta1(d, w, th1, flag):
    """θ1 given: θ3 by SP3 on the norm, θ2 by SP1: [((θ1, θ2, θ3), flags, residual)]."""
    k1, k2, k3 = (np.array(d[n]) for n in ("k1", "k2", "k3"))
    x = np.array(d["p1_minus_p2"]) + rot(k1, -th1) @ (w - np.array(d["p1"]))
    a, b = np.array(d["p3_minus_p2"]), np.array(d["p_w_minus_p3"])
    out = []
    for th3, f3 in spm.sp3(k3, b, -a, float(np.linalg.norm(x))):
        y = a + rot(k3, th3) @ b
        (th2, f2), = spm.sp1(k2, y, x)
        out.append(((th1, th2, th3), (flag, f3, f2), float(np.linalg.norm(rot(k2, th2) @ y - x))))
    return out


def _arm_23(plan, w):
    d1, d23 = plan.step("theta1").data, plan.step("theta2_theta3").data
    k1, p1 = np.array(d1["k1"]), np.array(d1["p1"])
    k2, k3, p23 = (np.array(d23[n]) for n in ("k2", "k3", "p23"))
    out = []
    for th1, f1 in spm.sp3(-k1, w - p1, d1["p23_minus_p1"], d1["d"]):
        t = p1 + rot(k1, -th1) @ (w - p1) - p23
        for (th3, th2), f23 in spm.sp2(k3, -k2, d23["p_w_minus_p23"], t):
            out.append(((th1, th2, th3), (f1, f23)))
    return out


def arm_solutions(plan, w):
    if plan.steps[1].name == "theta1":
        return _arm_23(plan, w)
    d = plan.step("theta1_theta2_theta3").data
    k1, k2, k3 = (np.array(d[n]) for n in ("k1", "k2", "k3"))
    y1 = w - np.array(d["p1"])
    if np.linalg.norm(y1 - k1 * (k1 @ y1)) <= spm.ZERO_TOL * max(1.0, float(np.linalg.norm(y1))):
        # the wrist centre on axis 1: θ1 is free, the representative θ1 = 0
        return [(q, f) for q, f, _ in _fixed_theta1(d, w, 0.0, SINGULAR)]
    try:
        sols = spm.sp5(d["p1_minus_p2"], y1, d["p3_minus_p2"], d["p_w_minus_p3"], -k1, k2, k3)
    except ValueError:
        sols = []
    out = [((t1, t2, t3), (f,)) for (t1, t2, t3), f in sols if f != LEAST_SQUARES]
    if out:
        return out
    grid = [2.0 * math.pi * i / LS_GRID for i in range(LS_GRID)]
    best = min((c for th in grid for c in _fixed_theta1(d, w, th, LEAST_SQUARES)), key=lambda c: c[2])
    return [(best[0], best[1])]


def candidates(plan, T):
    setup = plan.step("target").data
    g1 = T @ np.array(setup["M_inv"])
    Rg = g1[:3, :3]
    w = Rg @ np.array(setup["p_w"]) + g1[:3, 3]
    return spherical.wrist_candidates(plan, Rg, arm_solutions(plan, w))


singularity = spherical.singularity


def flags_text() -> str:
    return (f"flags: exact = FK reproduces T; singular = exact at a configuration whose wrist "
            f"measure |det[k4, k5, R5 k6]| or arm measure |det J_wc|/L³ is <= {SINGULAR_TOL:g}, or "
            "where a subproblem met a continuum or double root: θ5 = 0 wrist: θ4 = 0 and θ6 takes "
            "θ4 + θ6; wrist centre on axis 1: θ1 = 0; a double root of SP5's quartic: once; "
            f"least_squares = FK does not reproduce T; where SP5 has no real root θ1 is the best of "
            f"{LS_GRID} fixed angles (θ3 by SP3 on the norm, θ2 by SP1).")


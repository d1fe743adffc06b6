"""The UR family: axes 2 ∥ 3 ∥ 4, axes 5, 6 meeting.

Conventions as in plan.py (shared/CONVENTIONS.md): the target is
``T = exp(ξ1 q1) … exp(ξ6 q6) M``, ``g1 = T M⁻¹``.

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
"""
from __future__ import annotations

import math

import numpy as np

from ...robot import RobotError
from .. import subproblems as spm
from ..structure import Structure
from ..subproblems import EXACT, SINGULAR, rot, wrap
from .base import FAMILY_FIRST_THREE_PARALLEL, SINGULAR_TOL, Step, _t, _unit


def three_parallel_reason(st: Structure):
    """None if axes 2 ∥ 3 ∥ 4 (none coincident), axis 1 ∦ 2, and axes 5, 6
    meet in a point not on axis 4, with axis 5 ∦ 4 (the family
    three_parallel_two_intersecting); otherwise why not (a sentence)."""
    why = parallel_234_reason(st)
    if why is not None:
        return why
    r56 = st.relation(5, 6)
    if not r56.intersecting:
        return (f"axes 5, 6 do not intersect (distance {r56.distance:.6g} m > {st.distance_tol:.3g} m): "
                "θ1 would need SP6")
    return None


def parallel_234_reason(st: Structure):
    """None if axes 2 ∥ 3 ∥ 4 (none coincident), axes 1 and 5 not parallel to them
    and axes 5, 6 not parallel (what both three-parallel families need); else why not."""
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
    if st.relation(5, 6).parallel:
        return "axes 5, 6 are parallel"
    return None


def plan_steps(st: Structure, src: str) -> tuple:
    """(steps, wrist centre) of the three_parallel_two_intersecting plan of the arm with structure ``st``."""
    k = [np.array(a) for a in st.axes]
    p = [np.array(x) for x in st.points]
    M = np.array(st.home)
    Minv = np.linalg.inv(M)
    p56 = np.array(st.relation(5, 6).point)
    k2 = k[1]
    # the point of axis 4 nearest p_56 (any point of axis 4 would do)
    p4 = p[3] + k[3] * float(k[3] @ (p56 - p[3]))
    proj = np.eye(3) - np.outer(k2, k2)
    tol = st.distance_tol
    if np.linalg.norm(proj @ (p4 - p[2])) <= tol or np.linalg.norm(proj @ (p[2] - p[1])) <= tol:
        raise RobotError(src, "axes 2, 3, 4", "two of the parallel axes coincide")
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
    ) + end_steps(k, p, p4, "w", "p_56 − p4", "p56_minus_p4", p56 - p4)
    return steps, _t(p56)


def end_steps(k, p, p4, target, off_text, off_key, off) -> tuple:
    """The steps from θ6 on shared by the three-parallel families (2 ∥ 3 ∥ 4): SP1 θ6,
    SP1 φ, SP3 θ3 and SP1 θ2 for the point e2 e3 p4 = e1⁻¹ ``target`` − R(k2, φ) off
    of axis 4 (``off`` the offset ``off_text`` from p4, under the data key ``off_key``),
    θ4 the difference."""
    k2 = k[1]
    s3, s4 = float(np.sign(k2 @ k[2])), float(np.sign(k2 @ k[3]))
    proj = np.eye(3) - np.outer(k2, k2)
    v6 = _unit(np.cross(k[5], k[4]))
    u6 = np.cross(k[5], v6)
    e2 = _unit(np.cross(k2, k[0]))  # ⟂ k2, for the angle sum φ
    return (
        Step("theta6", "SP1", (6,), "R(k6, θ6) R_wᵀ k2 = R(k5, θ5)ᵀ k2,  R_w = R(k1, θ1)ᵀ R(g1)",
             {"k6": _t(k[5]), "v": _t(v6), "u": _t(u6)}, 1),
        Step("phi", "SP1", (),
             "R(k2, φ) e = R_w R(k6, θ6)ᵀ R(k5, θ5)ᵀ e,  φ = θ2 + σ3 θ3 + σ4 θ4,  e ⟂ k2",
             {"k2": _t(k2), "e": _t(e2), "sigma3": s3, "sigma4": s4}, 1),
        Step("theta3", "SP3", (3,),
             f"‖R(k3, θ3) P(p4 − p3) − P(p2 − p3)‖ = ‖P(a4 − p2)‖,  a4 = p1 + R(k1, −θ1)({target} − p1) − "
             f"R(k2, φ)({off_text}) (= e2 e3 p4),  P = I − k2 k2ᵀ",
             {"k3": _t(k[2]), "P_p4_minus_p3": _t(proj @ (p4 - p[2])),
              "P_p2_minus_p3": _t(proj @ (p[1] - p[2])), off_key: _t(off), "p2": _t(p[1]),
              "d_mid": float(max(np.linalg.norm(proj @ (p4 - p[2])), np.linalg.norm(proj @ (p[2] - p[1]))))},
             2),
        Step("theta2", "SP1", (2,), "R(k2, θ2) (b − p2) = a4 − p2,  b = p3 + R(k3, θ3)(p4 − p3)",
             {"k2": _t(k2), "p2": _t(p[1]), "p3": _t(p[2]), "p4": _t(p4)}, 1),
        Step("theta4", "difference", (4,), "θ4 = σ4 (φ − θ2 − σ3 θ3)", {}, 1),
    )


def _theta5(plan, k2, k5, k6, z):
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


def candidates(plan, T):
    setup = plan.step("target").data
    g1 = T @ np.array(setup["M_inv"])
    Rg = g1[:3, :3]
    p56 = np.array(setup["p_56"])
    w = Rg @ p56 + g1[:3, 3]
    s1 = plan.step("theta1").data
    sphi, s3 = plan.step("phi").data, plan.step("theta3").data
    k = [np.array(a) for a in plan.axes]
    k2, e = np.array(sphi["k2"]), np.array(sphi["e"])
    p1 = np.array(s1["p1"])
    for th1, f1 in spm.sp4(s1["h"], s1["k"], w - p1, s1["d"]):
        R1 = rot(k[0], th1)
        Rw = R1.T @ Rg
        a = p1 + R1.T @ (w - p1)
        for th5, f5 in _theta5(plan, k2, k[4], k[5], Rw @ k[5]):
            R5 = rot(k[4], th5)
            (th6, f6), = spm.sp1(k[5], Rw.T @ k2, R5.T @ k2)
            R234 = Rw @ rot(k[5], th6).T @ R5.T
            (phi, fphi), = spm.sp1(k2, e, R234 @ e)
            for th2, th3, th4, th6b, fl in in_plane(plan, R5, phi, fphi, th6, f6, a,
                                                    np.array(s3["p56_minus_p4"])):
                yield (np.array([th1, th2, th3, th4, th5, th6b]), {f1, f5} | fl)


def in_plane(plan, R5, phi, fphi, th6, f6, a, off):
    """The end shared by the three-parallel families: the point e2 e3 p4 = a − R(k2, φ) off
    of axis 4 (a = e1⁻¹ of the target's point, off its offset from p4 rotated by R5)
    solved in the plane (SP3 θ3, SP1 θ2), θ4 the difference.  Where θ6 is free (f6 not
    exact: axis 6 ∥ 2, 3, 4) φ is chosen first.  Yields (θ2, θ3, θ4, θ6, flags)."""
    sphi, s3, s2 = plan.step("phi").data, plan.step("theta3").data, plan.step("theta2").data
    k2 = np.array(sphi["k2"])
    k3, k6 = np.array(plan.axes[2]), np.array(plan.axes[5])
    p2, p3, p4 = (np.array(s2[n]) for n in ("p2", "p3", "p4"))
    sig3, sig4 = sphi["sigma3"], sphi["sigma4"]
    if f6 != EXACT:
        # axis 6 ∥ 2, 3, 4 (R5 k6 = σ6 k2): only Φ = φ + σ6 θ6 is fixed by the
        # rotation; φ is chosen so that e2 e3 p4 = a − R(k2, φ) off is at the
        # distance d* from axis 2 nearest the middle of the reachable annulus
        sig6 = float(np.sign(k2 @ R5 @ k6))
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
    for th3, f3 in spm.sp3(s3["k3"], s3["P_p4_minus_p3"], s3["P_p2_minus_p3"], float(np.linalg.norm(ap))):
        b = p3 + rot(k3, th3) @ (p4 - p3)
        (th2, f2), = spm.sp1(k2, b - p2, a4 - p2)
        th4 = wrap(sig4 * (phi - th2 - sig3 * th3))
        yield th2, th3, th4, th6, {f6, fphi, f3, f2}


def singularity(plan, q) -> tuple:
    """(wrist, arm) for the three-parallel family: ``|k2 × R5 k6|`` (axis 6
    parallel to 2, 3, 4: θ6 and φ only as a sum) and ``|det J| / L³`` of the
    6x6 space Jacobian (every singularity: elbow, shoulder, wrist)."""
    K, P, _ = plan.arrays
    if plan.family == FAMILY_FIRST_THREE_PARALLEL:  # |k1 × R4 R5 k6|
        wrist = float(np.linalg.norm(np.cross(K[0], rot(K[3], float(q[3])) @ rot(K[4], float(q[4])) @ K[5])))
    else:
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


def flags_text() -> str:
    """The flags line of Plan.explain() for this family."""
    return (f"flags: exact = FK reproduces T; singular = exact at a configuration whose wrist "
            f"measure |k2 × R5 k6| or arm measure |det J|/L³ (6x6 space Jacobian) is <= "
            f"{SINGULAR_TOL:g}, or where a subproblem met a continuum or double root: θ5 "
            "double root (axis 6 ∥ 2, 3, 4): φ chosen so that the point of axis 4 is at the distance from axis 2 nearest the middle of its reachable annulus, θ6 takes the rest; point p_56 of the "
            "target on axis 1 (k2ᵀ(p_56 − p1) = 0): θ1 = 0; stretched/folded elbow: the double "
            "root once; least_squares = FK does not reproduce T (unreachable pose or branch), "
            "angles minimise each subproblem's residual.")

"""Axes 1 ∥ 2 ∥ 3 with axes 5, 6 meeting (EAIK's h1 ∥ h2 ∥ h3 case).

Conventions as in plan.py (shared/CONVENTIONS.md): the target is
``T = exp(ξ1 q1) … exp(ξ6 q6) M``, ``g1 = T M⁻¹``.

``first_three_parallel_two_intersecting``
    axes 1 ∥ 2 ∥ 3 (direction k1, up to sign), axis 4 not parallel to them,
    axes 5, 6 meeting in ``p_56`` off axis 4 (EAIK's h1 ∥ h2 ∥ h3 case):
    SP4 θ4 from the k1 component of ``w = g1 p_56``, SP4 θ6 from
    ``k1ᵀ R_g = k1ᵀ R4 R5 R6`` applied to k5, SP1 θ5, SP1 the angle sum
    ``φ = θ1 + σ2 θ2 + σ3 θ3``, then in the plane SP3 θ2 and SP1 θ1 for the
    point ``e1 e2 p3 = w − R(k1, φ)(R4 (p_56 − p4) + p4 − p3)`` of axis 3,
    and ``θ3 = σ3 (φ − θ1 − σ2 θ2)``.  Where axis 6 is parallel to 1, 2, 3 in
    the target only φ + σ6 θ6 is fixed: φ is chosen as in the UR family.
"""
from __future__ import annotations

import numpy as np

from ...robot import RobotError
from .. import subproblems as spm
from ..structure import Structure
from ..subproblems import rot, wrap
from .base import SINGULAR_TOL, Step, _t, _unit
from . import three_parallel


def first_three_parallel_reason(st: Structure):
    """None if axes 1 ∥ 2 ∥ 3 (none coincident), axis 4 not parallel to them,
    and axes 5, 6 meeting in a point off axis 4 (the family
    first_three_parallel_two_intersecting); otherwise why not (a sentence)."""
    for i, j in ((1, 2), (2, 3)):
        r = st.relation(i, j)
        if r.coincident:
            return f"axes {i}, {j} coincide"
        if not r.parallel:
            return f"axes {i}, {j} are not parallel (angle {r.angle:.6g} rad > {st.angle_tol:g} rad)"
    if st.relation(3, 4).parallel:
        return "axes 3, 4 are parallel (four parallel axes)"
    r56 = st.relation(5, 6)
    if r56.parallel:
        return "axes 5, 6 are parallel"
    if not r56.intersecting:
        return f"axes 5, 6 do not intersect (distance {r56.distance:.6g} m > {st.distance_tol:.3g} m)"
    k4, p4, c = (np.array(v) for v in (st.axes[3], st.points[3], r56.point))
    v = c - p4
    if np.linalg.norm(v - k4 * (k4 @ v)) <= st.distance_tol:
        return "the point where axes 5, 6 meet is on axis 4 (θ4 does not move it)"
    return None


def plan_steps(st: Structure, src: str) -> tuple:
    """(steps, wrist centre) of the first_three_parallel_two_intersecting plan of the arm with structure ``st``."""
    k = [np.array(a) for a in st.axes]
    p = [np.array(x) for x in st.points]
    Minv = np.linalg.inv(np.array(st.home))
    p56 = np.array(st.relation(5, 6).point)
    k1 = k[0]
    s2, s3 = float(np.sign(k1 @ k[1])), float(np.sign(k1 @ k[2]))
    # the point of axis 4 nearest p_56
    p4 = p[3] + k[3] * float(k[3] @ (p56 - p[3]))
    proj = np.eye(3) - np.outer(k1, k1)
    tol = st.distance_tol
    if np.linalg.norm(proj @ (p[2] - p[1])) <= tol or np.linalg.norm(proj @ (p[1] - p[0])) <= tol:
        raise RobotError(src, "axes 1, 2, 3", "two of the parallel axes coincide")
    e1 = _unit(np.cross(k1, k[3]))  # ⟂ k1, for the angle sum φ
    steps = (
        Step("target", "setup", (), "g1 = T · M⁻¹;  w = g1 · p_56 (where axes 5, 6 meet, in the target)",
             {"M_inv": tuple(_t(r) for r in Minv), "p_56": _t(p56)}),
        Step("theta4", "SP4", (4,),
             "k1ᵀ R(k4, θ4) (p_56 − p4) = k1ᵀ (w − p4)   (rotations about 1 ∥ 2 ∥ 3 keep the k1 "
             "component, e5 and e6 fix p_56)",
             {"h": _t(k1), "k": _t(k[3]), "p56_minus_p4": _t(p56 - p4), "p4": _t(p4)}, 2),
        Step("theta6", "SP4", (6,),
             "(R_gᵀ k1)ᵀ R(−k6, θ6) k5 = (R(k4, θ4)ᵀ k1)ᵀ k5,  R_g = R(g1) (k1ᵀ R_g = k1ᵀ R4 R5 R6)",
             {"k6": _t(k[5]), "k5": _t(k[4])}, 2),
        Step("theta5", "SP1", (5,), "R(k5, θ5) R(k6, θ6) R_gᵀ k1 = R(k4, θ4)ᵀ k1", {"k5": _t(k[4])}, 1),
        Step("phi", "SP1", (),
             "R(k1, φ) e = R_g R6ᵀ R5ᵀ R4ᵀ e,  φ = θ1 + σ2 θ2 + σ3 θ3,  e ⟂ k1",
             {"k1": _t(k1), "e": _t(e1), "sigma2": s2, "sigma3": s3}, 1),
        Step("theta2", "SP3", (2,),
             "‖R(k2, θ2) P(p3 − p2) − P(p1 − p2)‖ = ‖P(b3 − p1)‖,  b3 = w − R(k1, φ)(R(k4, θ4)(p_56 − p4) "
             "+ p4 − p3) (= e1 e2 p3),  P = I − k1 k1ᵀ",
             {"k2": _t(k[1]), "P_p3_minus_p2": _t(proj @ (p[2] - p[1])),
              "P_p1_minus_p2": _t(proj @ (p[0] - p[1])), "p3": _t(p[2]),
              "d_mid": float(max(np.linalg.norm(proj @ (p[2] - p[1])), np.linalg.norm(proj @ (p[1] - p[0]))))},
             2),
        Step("theta1", "SP1", (1,), "R(k1, θ1) (b − p1) = b3 − p1,  b = p2 + R(k2, θ2)(p3 − p2)",
             {"p1": _t(p[0]), "p2": _t(p[1])}, 1),
        Step("theta3", "difference", (3,), "θ3 = σ3 (φ − θ1 − σ2 θ2)", {}, 1),
    )
    return steps, _t(p56)


def candidates(plan, T):
    setup = plan.step("target").data
    g1 = T @ np.array(setup["M_inv"])
    Rg = g1[:3, :3]
    p56 = np.array(setup["p_56"])
    w = Rg @ p56 + g1[:3, 3]
    s4, sphi, s2, s1 = (plan.step(n).data for n in ("theta4", "phi", "theta2", "theta1"))
    k = [np.array(a) for a in plan.axes]
    k1, e = np.array(sphi["k1"]), np.array(sphi["e"])
    p1, p2, p3, p4 = (np.array(x) for x in (s1["p1"], s1["p2"], s2["p3"], s4["p4"]))
    off56 = np.array(s4["p56_minus_p4"])
    sig2, sig3 = sphi["sigma2"], sphi["sigma3"]
    P = lambda v: v - k1 * (k1 @ v)  # noqa: E731
    hg = Rg.T @ k1
    free6 = float(np.linalg.norm(np.cross(hg, k[5]))) <= spm.ZERO_TOL
    for th4, f4 in spm.sp4(k1, k[3], off56, float(k1 @ (w - p4))):
        R4 = rot(k[3], th4)
        a = R4.T @ k1
        off = R4 @ off56 + p4 - p3
        for th6, f6 in spm.sp4(hg, -k[5], k[4], float(a @ k[4])):
            R6 = rot(k[5], th6)
            (th5, f5), = spm.sp1(k[4], R6 @ hg, a)
            R5 = rot(k[4], th5)
            (phi, fphi), = spm.sp1(k1, e, Rg @ R6.T @ R5.T @ R4.T @ e)
            if free6:
                # axis 6 ∥ 1, 2, 3 in the target: only Φ = φ + σ6 θ6 is fixed by the rotation; φ
                # puts the point e1 e2 p3 = w − R(k1, φ) off at the distance d* from axis 1 nearest
                # the middle of the reachable annulus
                sig6 = float(np.sign(k1 @ R4 @ R5 @ k[5]))
                total = phi + sig6 * th6
                h, po = P(w - p1), P(off)
                nh, r = float(np.linalg.norm(h)), float(np.linalg.norm(po))
                dstar = min(max(s2["d_mid"], abs(nh - r)), nh + r)
                (phi, fphi), *_ = spm.sp4(h, k1, po, 0.5 * (nh * nh + r * r - dstar * dstar))
                th6 = wrap(sig6 * (total - phi))
            b3 = w - rot(k1, phi) @ off
            for th2, f2 in spm.sp3(s2["k2"], s2["P_p3_minus_p2"], s2["P_p1_minus_p2"],
                                   float(np.linalg.norm(P(b3 - p1)))):
                b = p2 + rot(k[1], th2) @ (p3 - p2)
                (th1, f1), = spm.sp1(k1, b - p1, b3 - p1)
                th3 = wrap(sig3 * (phi - th1 - sig2 * th2))
                yield (np.array([th1, th2, th3, th4, th5, th6]), {f4, f6, f5, fphi, f2, f1})


def flags_text() -> str:
    """The flags line of Plan.explain() for this family."""
    return (f"flags: exact = FK reproduces T; singular = exact at a configuration whose wrist "
            f"measure |k1 × R4 R5 k6| or arm measure |det J|/L³ (6x6 space Jacobian) is <= "
            f"{SINGULAR_TOL:g}, or where a subproblem met a continuum or double root: axis 6 ∥ "
            "1, 2, 3 in the target (θ6 free): φ chosen so that the point of axis 3 is at the "
            "distance from axis 1 nearest the middle of its reachable annulus, θ6 takes the rest; "
            "stretched/folded elbow: the double root once; least_squares = FK does not reproduce "
            "T (unreachable pose or branch), angles minimise each subproblem's residual.")


#: (wrist, arm) measures: three_parallel.singularity covers this family too
#: (|k1 × R4 R5 k6| and the 6x6 space Jacobian)
singularity = three_parallel.singularity

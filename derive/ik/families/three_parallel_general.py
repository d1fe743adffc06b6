"""IK-Geo's ``three_parallel`` family: axes 2 ∥ 3 ∥ 4, axes 5, 6 skew.

Conventions as in plan.py (shared/CONVENTIONS.md): the target is
``T = exp(ξ1 q1) … exp(ξ6 q6) M``, ``g1 = T M⁻¹``, ``R_g`` its rotation.

``three_parallel``
    axes 2 ∥ 3 ∥ 4 (direction k2, up to sign), axis 1 and axis 5 not
    parallel to them, axes 5, 6 neither meeting nor parallel (SO-100 type;
    where 5, 6 meet three_parallel_two_intersecting applies).  With ``p5``,
    ``p6`` the feet of the common normal of axes 5, 6 and ``w6 = g1 p6``:
    rotations about 2, 3, 4 keep k2 components of points and directions, so

        ``k2ᵀ R(−k1, θ1)(w6 − p1) − k2ᵀ R(k5, θ5)(p6 − p5) = k2ᵀ(p5 − p1)``
        ``k2ᵀ R(−k1, θ1) R_g k6  − k2ᵀ R(k5, θ5) k6 = 0``

    is SP6 in (θ1, θ5): up to 4 pairs.  Then, as in the UR family, SP1 θ6
    from ``R(k6, θ6) R_wᵀ k2 = R5ᵀ k2`` (``R_w = R1ᵀ R_g``), SP1 the angle sum
    φ, SP3 θ3 and SP1 θ2 for the point ``e2 e3 p4 = e1⁻¹ w6 − R(k2, φ)(R5 (p6 −
    p5) + p5 − p4)`` of axis 4 in the plane, θ4 the difference.  Up to 8
    solutions.  The θ5 terms of the two equations have a constant 2x2
    coefficient matrix B (in (cos θ5, sin θ5)); the family needs it
    invertible.
"""
from __future__ import annotations

import numpy as np

from ...robot import RobotError
from .. import subproblems as spm
from ..structure import Structure
from ..subproblems import rot
from .base import SINGULAR_TOL, Step, _t
from . import three_parallel

#: |det B| / (|B| max entry)² at or below this: the θ5 terms are dependent
DET_TOL = 1e-9


def _feet(st: Structure):
    """(p5, p6): the feet of the common normal of axes 5, 6."""
    k5, p5, k6, p6 = (np.array(v) for v in (st.axes[4], st.points[4], st.axes[5], st.points[5]))
    b = float(k5 @ k6)
    w = p6 - p5
    den = 1.0 - b * b
    s = (float(k5 @ w) - b * float(k6 @ w)) / den
    t = (b * float(k5 @ w) - float(k6 @ w)) / den
    return p5 + s * k5, p6 + t * k6


def b_matrix(k2, k5, k6, v):
    """The θ5 coefficients of the two equations (rows; columns cos θ5, sin θ5)."""
    rows = []
    for p in (-v, -k6):
        a, _ = spm._trig_terms(k2, k5, p)
        rows.append(a)
    return np.array(rows)


def reason(st: Structure):
    """None if the family applies, else why not (a sentence)."""
    why = three_parallel.parallel_234_reason(st)
    if why is not None:
        return why
    if st.relation(5, 6).intersecting:
        return "axes 5, 6 intersect (family three_parallel_two_intersecting)"
    k2, k5, k6 = (np.array(st.axes[i]) for i in (1, 4, 5))
    p5, p6 = _feet(st)
    B = b_matrix(k2, k5, k6, p6 - p5)
    det = abs(float(np.linalg.det(B)))
    if det <= DET_TOL * float(np.max(np.abs(B))) ** 2:
        return f"the θ5 terms of SP6 are dependent (|det B| = {det:.3g})"
    return None


def plan_steps(st: Structure, src: str) -> tuple:
    why = reason(st)
    if why is not None:
        raise RobotError(src, "axes 2-6", f"{why}: family three_parallel does not apply")
    k = [np.array(a) for a in st.axes]
    p = [np.array(x) for x in st.points]
    Minv = np.linalg.inv(np.array(st.home))
    p5, p6 = _feet(st)
    k2 = k[1]
    p4 = p[3] + k[3] * float(k[3] @ (p5 - p[3]))  # the foot of p5 on axis 4
    proj = np.eye(3) - np.outer(k2, k2)
    tol = st.distance_tol
    if np.linalg.norm(proj @ (p4 - p[2])) <= tol or np.linalg.norm(proj @ (p[2] - p[1])) <= tol:
        raise RobotError(src, "axes 2, 3, 4", "two of the parallel axes coincide")
    steps = (
        Step("target", "setup", (), "g1 = T · M⁻¹;  w6 = g1 · p6 (p6 the foot on axis 6 of the common normal "
             "of axes 5, 6, in the target)", {"M_inv": tuple(_t(r) for r in Minv), "p6": _t(p6)}),
        Step("theta1_theta5", "SP6", (1, 5),
             "k2ᵀ R(−k1, θ1)(w6 − p1) − k2ᵀ R(k5, θ5)(p6 − p5) = k2ᵀ(p5 − p1),  "
             "k2ᵀ R(−k1, θ1) R_g k6 − k2ᵀ R(k5, θ5) k6 = 0   (rotations about 2 ∥ 3 ∥ 4 keep k2 components)",
             {"k2": _t(k2), "k1": _t(k[0]), "k5": _t(k[4]), "k6": _t(k[5]), "p1": _t(p[0]),
              "p5": _t(p5), "p6_minus_p5": _t(p6 - p5), "d": float(k2 @ (p5 - p[0]))}, 4),
    ) + three_parallel.end_steps(k, p, p4, "w6", "R(k5, θ5)(p6 − p5) + p5 − p4", "p5_minus_p4", p5 - p4)
    return steps, _t(p6)


def candidates(plan, T):
    setup = plan.step("target").data
    g1 = T @ np.array(setup["M_inv"])
    Rg = g1[:3, :3]
    w6 = Rg @ np.array(setup["p6"]) + g1[:3, 3]
    d = plan.step("theta1_theta5").data
    sphi, s3 = plan.step("phi").data, plan.step("theta3").data
    k2, k1, k5, k6 = (np.array(d[n]) for n in ("k2", "k1", "k5", "k6"))
    p1, v = np.array(d["p1"]), np.array(d["p6_minus_p5"])
    e = np.array(sphi["e"])
    p5m4 = np.array(s3["p5_minus_p4"])
    for (th1, th5), f15 in spm.sp6([k2] * 4, [-k1, k5, -k1, k5], [w6 - p1, -v, Rg @ k6, -k6], [d["d"], 0.0]):
        R1 = rot(k1, th1)
        Rw = R1.T @ Rg
        a = p1 + R1.T @ (w6 - p1)
        R5 = rot(k5, th5)
        (th6, f6), = spm.sp1(k6, Rw.T @ k2, R5.T @ k2)
        (phi, fphi), = spm.sp1(k2, e, Rw @ rot(k6, th6).T @ R5.T @ e)
        for th2, th3, th4, th6b, fl in three_parallel.in_plane(plan, R5, phi, fphi, th6, f6, a, R5 @ v + p5m4):
            yield np.array([th1, th2, th3, th4, th5, th6b]), {f15} | fl


singularity = three_parallel.singularity


def flags_text() -> str:
    return (f"flags: exact = FK reproduces T; singular = exact at a configuration whose wrist "
            f"measure |k2 × R5 k6| or arm measure |det J|/L³ (6x6 space Jacobian) is <= "
            f"{SINGULAR_TOL:g}, or where a subproblem met a continuum or double root: a double root of "
            "SP6 (θ1, θ5): once; axis 6 ∥ 2, 3, 4 (θ6 free): φ chosen so that the point of axis 4 is "
            "at the distance from axis 2 nearest the middle of its reachable annulus, θ6 takes the "
            "rest; stretched/folded elbow: the double root once; least_squares = FK does not "
            "reproduce T, angles minimise each subproblem's residual (SP6: the θ1 of the smallest "
            "residual of its conic).")

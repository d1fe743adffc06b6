"""The generated IK of IK-Geo's three_parallel family (axes 2 ∥ 3 ∥ 4, axes 5, 6
skew; plan.py's families/three_parallel_general.py): SP6 for (θ1, θ5), then
the UR family's program from θ6 on (programs/three_parallel.py)."""
from __future__ import annotations

import sympy as sp

from ...robot import RobotError
from ..near import NEAR_SINGULAR, reproduces, target_frame
from ..symbolic_subproblems import _angle, _sp6, _unit_exact, add, cross, dot, ind, scale, sub
from ..symbolic_subproblems import _pair
from ..tolerances import WRIST3_FREE_TOL
from .three_parallel import _dh_to_q, _tp_override, dh_phi_pair, phi_star, plane_angles, plane_constants, plane_roots, theta6_phi
from ..lattice import Max

#: θ3's discriminant below NEAR3_TOL ρ3² (the two roots within ~2e-5 rad) flags singular
NEAR3_TOL = 1e-10


def _feet(k5, p5, k6, p6):
    """The feet on axes 5, 6 of their common normal (exact)."""
    b = sp.nsimplify(dot(k5, k6))
    w = sub(p6, p5)
    den = 1 - b * b
    s = sp.nsimplify((dot(k5, w) - b * dot(k6, w)) / den)
    t = sp.nsimplify((b * dot(k5, w) - dot(k6, w)) / den)
    return add(p5, scale(s, k5)), add(p6, scale(t, k6))


def _trig_row(h, k, y):
    """(a, c) with hᵀ R(k, θ) y = a · (cos θ, sin θ) + c, for a vector y of expressions."""
    kh = dot(h, k)
    return (dot(sub(h, scale(kh, k)), y), dot(cross(h, k), y)), kh * dot(k, y)


def three_parallel_skew(b, rot, dhw, robot, r, k, p, MRt, Mt, L4, pose):
    """Family three_parallel: every branch, (θ1, θ5) (4, SP6) × θ3 (2).
    ``dhw`` (algebras.DHParallel, the ``dh`` form): θ6 and φ read off the D-H
    rotation (:func:`_dh_theta6_phi`) instead of the two SP1 pairs.  Returns (q expressions, flags, valid indicators).  Each solution is
    checked by FK of the arm against ``pose`` (near θ5 = 0 or π, where axis 6
    is nearly ∥ 2, 3, 4, SP6's roots can miss the pose by ~1e-5): flagged
    least squares when it does not reproduce it."""
    src = robot.origin or robot.name
    k1, k2, k3, k4, k5, k6 = k
    p1, p2, p3 = p[0], p[1], p[2]
    p5, p6 = _feet(k5, p[4], k6, p[5])
    p4 = add(p[3], scale(sp.nsimplify(dot(k4, sub(p5, p[3]))), k4))  # foot of p5 on axis 4
    v = tuple(sp.nsimplify(x) for x in sub(p6, p5))
    nrm = _unit_exact(v) if any(x != 0 for x in v) else None
    if nrm is None:
        raise RobotError(src, "axes 5, 6", "meet: family three_parallel_two_intersecting")
    v6 = _unit_exact(cross(k6, k5))
    u6 = tuple(sp.radsimp(x) for x in cross(k6, v6))
    sig3 = 1 if float(dot(k2, k3)) > 0 else -1
    sig4 = 1 if float(dot(k2, k4)) > 0 else -1
    b.section(r"target: rotation of the pose and $w_6 = T M^{-1} p_6$ ($p_6$ the foot of the common "
              r"normal of axes 5, 6 on axis 6)")
    vt = tuple(sp.expand(x) for x in MRt * sp.Matrix(sub(p6, Mt)))
    lines = []
    for d in (k6, nrm):  # two lines through p6 (the dual-quaternion form intersects them)
        dd = tuple(sp.expand(x) for x in MRt * sp.Matrix(d))
        lines.append((dd, cross(vt, dd)))
    wt = rot.wrist_centre(vt, lines)
    g6 = rot.target_rotate(tuple(MRt * sp.Matrix(k6)))
    gv = rot.target_rotate(tuple(MRt * sp.Matrix(v6)))
    b.section(r"SP6 for $(\theta_1, \theta_5)$: the $k_2$ components of $e_1^{-1} w_6$ and "
              r"$R_1^T R k_6$")
    mk1 = scale(-1, k1)
    y1 = b.vec(sub(wt, p1))
    (a11, a12), c01 = _trig_row(k2, mk1, y1)
    (a21, a22), c02 = _trig_row(k2, mk1, g6)
    (b11, b12), cb1 = _trig_row(k2, k5, scale(-1, v))
    (b21, b22), cb2 = _trig_row(k2, k5, scale(-1, k6))
    Bm = sp.Matrix([[b11, b12], [b21, b22]]).applyfunc(sp.nsimplify)
    if abs(float(Bm.det())) <= 1e-12 * float(max(abs(x) for x in Bm)) ** 2:
        raise RobotError(src, "axes 5, 6", "the θ5 terms of SP6 are dependent")
    Binv = Bm.inv().applyfunc(sp.nsimplify)
    d1 = sp.nsimplify(dot(k2, sub(p5, p1)))
    A = [[b.s(a11), b.s(a12)], [b.s(a21), b.s(a22)]]
    e = [b.s(d1 - c01 - sp.nsimplify(cb1)), b.s(-c02 - sp.nsimplify(cb2))]
    slots = _sp6(b, A, e, [[Binv[0, 0], Binv[0, 1]], [Binv[1, 0], Binv[1, 1]]],
                 [[Bm[0, 0], Bm[0, 1]], [Bm[1, 0], Bm[1, 1]]])
    any_real = b.s(Max(*[sl[4] for sl in slots]))
    plane = plane_constants(src, k2, k3, p2, p3, p4)
    u, a = plane[:2]
    p5m4 = sub(p5, p4)
    P = lambda vv: sub(vv, scale(dot(k2, vv), k2))  # noqa: E731
    dmid = Max(sp.sqrt(sp.nsimplify(dot(u, u))), sp.sqrt(sp.nsimplify(dot(a, a))))
    L2 = sp.nsimplify(robot.length_scale()) ** 2
    target = target_frame(b, pose)
    tail = None if dhw is None else dhw.tail(b, rot.R)
    qout, flags, valids = [], [], []
    for i, (c1, s1, c5, s5, real, near, dup) in enumerate(slots):
        b.section(rf"root {i + 1} of SP6: $\theta_6$, $\varphi = \theta_2 + \theta_3 + \theta_4$, "
                  r"the point $e_2 e_3 p_4$ in the plane (SP3 $\theta_3$, SP1 $\theta_2$)")
        z6 = rot.undo([(k1, c1, s1)], g6)  # R_w k6
        zv = rot.undo([(k1, c1, s1)], gv)  # R_w v6
        zu = b.vec(cross(z6, zv))
        xv, xu = b.s(dot(k2, zv)), b.s(dot(k2, zu))
        apt = rot.rotate_point(k1, p1, c1, -s1, wt)  # e1⁻¹ w6
        off = b.vec(add(rot.rotate(k5, c5, s5, v), p5m4))  # R5 (p6 − p5) + p5 − p4
        roff = b.s(sp.sqrt(dot(off, off)))
        cpf, spf = phi_star(b, k2, P(sub(apt, p2)), off, roff, dmid, L2, f"f_{i}")
        if dhw is None:
            c6, s6, cph, sph, sing6, singph = theta6_phi(b, rot, k, c5, s5, v6, u6, xv, xu, z6, zv, cpf, spf)
        else:
            c6, s6, cph, sph, sing6, singph = _dh_theta6_phi(b, rot, dhw, tail, k, c1, s1, c5, s5, cpf, spf)
        w1, roots3, ls3, near3, dup3, E3 = plane_roots(b, rot, k2, p2, plane, apt, off, cph, sph, f"3_{i}")
        # the SP6 roots carry ~1e-12 relative error, which splits a double root of θ3
        # (stretched or folded elbow) by up to ~1e-6 rad: flagged singular within NEAR3_TOL
        rho3 = plane[5]
        near3 = b.s(Max(near3, ind(sp.LessThan(rho3 - E3 * E3 / rho3, NEAR3_TOL * rho3))))
        t1, t5, t6 = _angle(b, c1, s1), _angle(b, c5, s5), _angle(b, c6, s6)
        # no real root at all (unreachable): the first slot, clamped, is the least-squares one
        ok = b.s(Max(real, 1 - any_real)) if i == 0 else real
        ls = b.s(Max(1 - real, ls3))
        for i3, (c3, s3) in enumerate(roots3):
            t2, t3, t4, sing2 = plane_angles(b, rot, k2, k3, p2, p3, p4, w1, c3, s3, cph, sph, sig3, sig4, L4)
            qout += [t1, t2, t3, t4, t5, t6]
            fits = reproduces(b, robot, target, (t1, t2, t3, t4, t5, t6))
            flag = 1 + b.s(Max(ls, 1 - fits)) + 4 * b.s(Max(near, sing6, singph, near3, sing2))
            if getattr(b, "fallback", False):  # the fallback's bit: a real root off the pose
                flag = flag + NEAR_SINGULAR * b.s((1 - ls) * (1 - fits))
            flags.append(flag)
            valids.append(ok * (1 - dup) * (1 - b.s(Max(dup3, ls3)) if i3 else ok * (1 - dup)))
    return qout, flags, valids



def _dh_theta6_phi(b, rot, wr, tail, k, c1, s1, c5, s5, cpf, spf):
    """``dh``, one SP6 root (θ1, θ5): with α2, α3 = 0 or π the D-H rotation
    W = (R_base Rz(θ1) Rx(α1))ᵀ R R_toolᵀ Rx(α6)ᵀ is Rz(φ_DH) A Rz(θ6), A =
    Rx(α2 + α3 + α4) Rz(θ5) Rx(α5) known.  The third rows give Rz(θ6)ᵀ a = w
    (a, w those of A and W: axis 2 seen from link 6, the vectors the poe form's
    θ6 pair compares), an SP1 pair; then φ_DH by the poe form's two SP1 pairs
    (three_parallel.dh_phi_pair), both in PoE angles; where axis 6 ∥ 2, 3, 4 (the
    θ6 pair below WRIST3_FREE_TOL) φ = φ* as in the poe form.  Returns (c6, s6,
    cφ, sφ, singular indicators of θ6 and φ) as three_parallel.theta6_phi."""
    ct, st = wr.joint_cs(0, c1, s1)
    R01 = (wr.base * wr.rz_rx(wr.rows[0].alpha, ct, st)).applyfunc(b.s)
    W = (R01.T * tail).applyfunc(b.s)
    c5d, s5d = wr.joint_cs(4, c5, s5)
    A = (wr.rz_rx(wr.alpha_fold, 1, 0) * wr.rz_rx(wr.rows[4].alpha, c5d, s5d)).applyfunc(b.s)
    c6p = b.s(A[2, 0] * W[2, 0] + A[2, 1] * W[2, 1])
    s6p = b.s(A[2, 1] * W[2, 0] - A[2, 0] * W[2, 1])
    c6d, s6d, sing6 = _pair(b, c6p, s6p, 1)
    free6 = sp.LessThan(b.s(c6p * c6p + s6p * s6p), WRIST3_FREE_TOL)
    B = (A * wr.rz_rx(0, c6d, s6d)).applyfunc(b.s)
    cphd, sphd, singph = dh_phi_pair(b, wr, B, W)
    c6, s6 = _dh_to_q(b, wr, 5, c6d, s6d)
    cph, sph = _dh_to_q(b, wr, 1, cphd, sphd, offset=wr.phi_offset)
    c6, s6, cph, sph = _tp_override(b, rot, k, c5, s5, c6, s6, cph, sph, free6, cpf, spf)
    return c6, s6, cph, sph, sing6, singph

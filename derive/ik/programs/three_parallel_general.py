"""The generated IK of IK-Geo's three_parallel family (axes 2 ∥ 3 ∥ 4, axes 5, 6
skew; plan.py's families/three_parallel_general.py): SP6 for (θ1, θ5), then
the UR family's program from θ6 on (programs/three_parallel.py)."""
from __future__ import annotations

import sympy as sp

from ...robot import RobotError
from ..near import reproduces, target_frame
from ..symbolic_subproblems import _angle, _sp6, _unit_exact, add, cross, dot, ind, scale, sub
from .three_parallel import phi_star, plane_angles, plane_constants, plane_roots, theta6_phi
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


def three_parallel_skew(b, rot, robot, r, k, p, MRt, Mt, L4, pose):
    """Family three_parallel: every branch, (θ1, θ5) (4, SP6) × θ3 (2).
    Returns (q expressions, flags, valid indicators).  Each solution is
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
        c6, s6, cph, sph, sing6, singph = theta6_phi(b, rot, k, c5, s5, v6, u6, xv, xu, z6, zv, cpf, spf)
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
            flags.append(1 + b.s(Max(ls, 1 - fits)) + 4 * b.s(Max(near, sing6, singph, near3, sing2)))
            valids.append(ok * (1 - dup) * (1 - b.s(Max(dup3, ls3)) if i3 else ok * (1 - dup)))
    return qout, flags, valids


"""The generated IK of the spherical-wrist families (plan.py's
spherical_two_intersecting, spherical_two_parallel and spherical): SP3/SP2,
SP4/SP3/SP1, or SP5 (axes 2, 3 meeting: SP3/SP2) for the arm, then the wrist
(SP2 and SP1, the Euler form, or the D-H form)."""
from __future__ import annotations

import sympy as sp

from ...fk import _meet
from ...robot import RobotError
from ..algebras import _dh_wrist
from ..families.base import FAMILY_INTERSECTING, FAMILY_SPHERICAL
from ..symbolic_subproblems import _angle, _euler_wrist, _sp1, _sp2, _sp4_const, _sp4_var, _sp5, _unit_exact, \
    _wrap_pi, cross, dot, scale, sub
from ..lattice import Max


def spherical(b, rot, dhw, robot, r, form, family, k, p, pw, MRt, Mt, L2, L4):
    """Every branch of a spherical-wrist family (``family``) for the target rotation
    and position in ``rot``: (q expressions, flags, valid indicators)."""
    # wrist centre of the target: w = T M⁻¹ p_w
    v = tuple(sp.expand(x) for x in MRt * sp.Matrix(sub(pw, Mt)))
    # the wrist axes 4 and 5 in the tool frame (for the dual-quaternion form)
    tool_lines = []
    for jj in (3, 4):
        d = tuple(sp.expand(x) for x in MRt * sp.Matrix(k[jj]))
        pt = tuple(sp.expand(x) for x in MRt * sp.Matrix(sub(pw, Mt)))
        tool_lines.append((d, cross(pt, d)))
    wt = rot.wrist_centre(v, tool_lines)
    # constant directions through the wrist, in the tool frame: R_w k6 = R123ᵀ R M_Rᵀ k6
    k6 = k[5]
    v6 = _unit_exact(cross(k6, k[4]))
    g6 = rot.target_rotate(tuple(MRt * sp.Matrix(k6)))
    gv = rot.target_rotate(tuple(MRt * sp.Matrix(v6)))

    arms = []  # (c1, s1, c2, s2, c3, s3, ls, sing, valid)
    if family == FAMILY_SPHERICAL:
        arms = _general_arm(b, rot, robot, r, k, p, pw, wt, L4)
    elif family == FAMILY_INTERSECTING:
        o = _meet(r, 0, 1, robot.length_scale())
        u = sub(pw, p[2])
        a = sub(p[2], o)
        k3 = k[2]
        A = sp.nsimplify(dot(a, sub(u, scale(dot(k3, u), k3))))
        B = sp.nsimplify(dot(a, cross(k3, u)))
        C = sp.nsimplify(dot(a, k3) * dot(k3, u))
        y = b.vec(sub(wt, o))
        d2 = b.s(dot(y, y))
        E = b.s((d2 - dot(u, u) - dot(a, a)) / 2 - C)
        rho2 = sp.nsimplify(A * A + B * B)
        if rho2 == 0:
            raise RobotError(robot.origin or robot.name, "axes 1, 2, 3",
                             "θ3 does not change the distance of the wrist centre from axes 1, 2")
        b.section(r"SP3 for $\theta_3$: $\|R(k_3,\theta_3)(p_w - p_3) + p_3 - o\| = \|w - o\|$, "
                  r"as $A \cos\theta_3 + B \sin\theta_3 = E$")
        roots3, ls3, near3, dup3 = _sp4_const(b, A, B, E, rho2, "3")
        parallel23 = dot(cross(k[1], k3), cross(k[1], k3)) == 0
        for i3, (c3, s3) in enumerate(roots3):
            b.section(rf"SP2 for $\theta_1, \theta_2$ (root {i3 + 1} of $\theta_3$): "
                      r"$R(k_1,\theta_1) R(k_2,\theta_2) x = w - o$, then SP1 for each")
            x = b.vec(sub(rot.rotate_point(k3, p[2], c3, s3, pw), o))
            # with axes 2 ∥ 3, k2·x is the same for both θ3 roots, and |x| = |y| where
            # they are exact: using |y|² makes z, hence θ1, common to both roots
            xx = d2 if parallel23 else b.s(dot(x, x))
            zs, ls12, near12, dup12 = _sp2(b, k[0], k[1], x, y, xx, L2, xx_is_yy=parallel23)
            for i12, z in enumerate(zs):
                c2, s2, sing2 = _sp1(b, k[1], x, z, L4)
                c1, s1, sing1 = _sp1(b, k[0], z, y, L4)
                valid = (1 - dup3 if i3 else 1) * (1 - dup12 if i12 else 1)
                arms.append(((c1, s1), (c2, s2), (c3, s3), [ls3, ls12], [near3, near12, sing1, sing2], valid))
    else:
        k1, k2, k3 = k[0], k[1], k[2]
        kap = sp.nsimplify(dot(k1, k2))
        y = b.vec(sub(wt, p[0]))
        dconst = sp.nsimplify(dot(k2, sub(pw, p[0])))
        A = b.s(dot(sub(k2, scale(kap, k1)), y))
        Bv = b.s(dot(cross(k1, k2), y))
        E = b.s(dconst - kap * dot(k1, y))
        b.section(r"SP4 for $\theta_1$: $k_2^T R(k_1, -\theta_1)(w - p_1) = k_2^T (p_w - p_1)$")
        roots1, ls1, near1, dup1, free1 = _sp4_var(b, A, Bv, E, "1", L2)
        # distances from axis 2, in the plane perpendicular to 2 ∥ 3
        P = lambda vv: sub(vv, scale(dot(k2, vv), k2))
        u = P(sub(pw, p[2]))
        a = P(sub(p[2], p[1]))
        A3 = sp.nsimplify(dot(a, sub(u, scale(dot(k3, u), k3))))
        B3 = sp.nsimplify(dot(a, cross(k3, u)))
        C3 = sp.nsimplify(dot(a, k3) * dot(k3, u))
        rho2 = sp.nsimplify(A3 * A3 + B3 * B3)
        if rho2 == 0:
            raise RobotError(robot.origin or robot.name, "axes 2, 3",
                             "θ3 does not change the distance of the wrist centre from axis 2")
        for i1, (c1, s1) in enumerate(roots1):
            b.section(rf"SP3 for $\theta_3$ and SP1 for $\theta_2$ (root {i1 + 1} of $\theta_1$)")
            # a = p1 + R(k1, -θ1)(w - p1) - p2
            w1 = b.vec(sub(rot.rotate_point(k1, p[0], c1, -s1, wt), p[1]))
            w1p = P(w1)
            d2 = b.s(dot(w1p, w1p))
            E3 = b.s((d2 - dot(u, u) - dot(a, a)) / 2 - C3)
            roots3, ls3, near3, dup3 = _sp4_const(b, A3, B3, E3, rho2, f"3_{i1}")
            for i3, (c3, s3) in enumerate(roots3):
                xfull = b.vec(sub(rot.rotate_point(k3, p[2], c3, s3, pw), p[1]))
                c2, s2, sing2 = _sp1(b, k2, xfull, w1, L4)
                valid = (1 - dup1 if i1 else 1) * (1 - dup3 if i3 else 1)
                arms.append(((c1, s1), (c2, s2), (c3, s3), [ls1, ls3], [near1, free1, near3, sing2], valid))

    return _wrist(b, rot, dhw, form, k, arms, g6, gv, v6)


def _general_arm(b, rot, robot, r, k, p, pw, wt, L4):
    """The arm of family spherical (axes 1, 2, 3 in general position): SP5 for
    (θ1, θ2, θ3) (4 slots), or where axes 2, 3 meet in p23 SP3 θ1 on
    ‖e1⁻¹ w − p23‖ = ‖p_w − p23‖ (2) and SP2 (θ2, θ3) (2).  Returns the arm
    tuples of :func:`spherical`."""
    src = robot.origin or robot.name
    L = sp.nsimplify(robot.length_scale())
    k1, k2, k3 = k[0], k[1], k[2]
    mk1 = scale(-1, k1)
    y1 = b.vec(sub(wt, p[0]))
    p23 = _meet(r, 1, 2, robot.length_scale())
    arms = []
    if p23 is not None:
        p23 = tuple(sp.nsimplify(x) for x in p23)
        q = sub(p23, p[0])
        x = tuple(sp.nsimplify(v) for v in sub(pw, p23))
        xx = sp.nsimplify(dot(x, x))
        if xx == 0:
            raise RobotError(src, "axes 2, 3", "meet at the wrist centre: θ1 does not change its distance")
        b.section(r"SP3 for $\theta_1$: $\|R(k_1, -\theta_1)(w - p_1) - (p_{23} - p_1)\| = \|p_w - p_{23}\|$ "
                  r"(axes 2, 3 meet in $p_{23}$)")
        kq, ky = sp.nsimplify(dot(mk1, q)), b.s(dot(mk1, y1))
        A = b.s(dot(q, y1) - kq * ky)
        Bv = b.s(dot(q, cross(mk1, y1)))
        E = b.s((dot(y1, y1) + sp.nsimplify(dot(q, q)) - xx) / 2 - kq * ky)
        roots1, ls1, near1, dup1, free1 = _sp4_var(b, A, Bv, E, "1", L4)
        for i1, (c1, s1) in enumerate(roots1):
            b.section(rf"SP2 for $\theta_2, \theta_3$ (root {i1 + 1} of $\theta_1$): "
                      r"$R(k_2,\theta_2) R(k_3,\theta_3) (p_w - p_{23}) = e_1^{-1} w - p_{23}$, then SP1 for each")
            t = b.vec(sub(rot.rotate_point(k1, p[0], c1, -s1, wt), p23))
            zs, ls23, near23, dup23 = _sp2(b, k2, k3, x, t, xx, L * L)
            for i23, z in enumerate(zs):
                c3, s3, sing3 = _sp1(b, k3, x, z, L4)
                c2, s2, sing2 = _sp1(b, k2, z, t, L4)
                valid = (1 - dup1 if i1 else 1) * (1 - dup23 if i23 else 1)
                arms.append(((c1, s1), (c2, s2), (c3, s3), [ls1, ls23], [near1, free1, near23, sing2, sing3], valid))
        return arms
    b.section(r"SP5 for $(\theta_1, \theta_2, \theta_3)$: $(p_1 - p_2) + R(-k_1, \theta_1)(w - p_1) = "
              r"R(k_2, \theta_2)((p_3 - p_2) + R(k_3, \theta_3)(p_w - p_3))$, the height along $k_2$ and the norm "
              r"as SP6 in $(\theta_1, \theta_3)$, SP1 $\theta_2$")
    cst = lambda v: tuple(sp.nsimplify(x) for x in v)  # noqa: E731
    try:
        slots = _sp5(b, cst(sub(p[0], p[1])), y1, cst(sub(p[2], p[1])), cst(sub(pw, p[2])), mk1, k2, k3, L, L4)
    except ValueError as e:
        raise RobotError(src, "axes 1, 2, 3", str(e)) from None
    any_real = b.s(Max(*[sl[3] for sl in slots]))
    for i, ((c1, s1), (c2, s2), (c3, s3), real, near, dup, sing) in enumerate(slots):
        # no real root at all (unreachable): the first slot, clamped, is the least-squares one
        ok = b.s(Max(real, 1 - any_real)) if i == 0 else real
        arms.append(((c1, s1), (c2, s2), (c3, s3), [b.s(1 - real)], [near, sing], b.s(ok * (1 - dup))))
    return arms


def _wrist(b, rot, dhw, form, k, arms, g6, gv, v6):
    """Every wrist solution (SP2 θ4, θ5 and SP1 θ6, the Euler form or the D-H form)
    of each arm solution: (q expressions, flags, valid indicators)."""
    k6 = k[5]
    flip = (all(x == y for x, y in zip(k[3], k[5])) or all(x == -y for x, y in zip(k[3], k[5]))) \
        and dot(k[3], k[4]) == 0
    qout, flags, valids = [], [], []
    for n_arm, ((c1, s1), (c2, s2), (c3, s3), ls_arm, sing_arm, valid) in enumerate(arms, 1):
        b.section(rf"wrist for arm solution {n_arm}: " +
                  (r"Euler angles from $R_{36}$" if form == "dh" else
                   r"SP2 for $\theta_4, \theta_5$: $R_4 R_5 k_6 = R_w k_6$; SP1 for $\theta_6$"))
        arm = [(k[0], c1, s1), (k[1], c2, s2), (k[2], c3, s3)]
        if form != "dh":
            y6 = rot.undo(arm, g6)
            yv = rot.undo(arm, gv)
        th = [_angle(b, c1, s1), _angle(b, c2, s2), _angle(b, c3, s3)]
        if form == "dh":
            wrist, near45, dup45 = _dh_wrist(b, dhw, rot.R, [(c1, s1), (c2, s2), (c3, s3)])
            ls45 = 0
            zs = []
        elif flip:
            wrist, near45, dup45 = _euler_wrist(b, rot, k, y6, yv, v6)
            ls45, zs = 0, []
        else:
            zs, ls45, near45, dup45 = _sp2(b, k[3], k[4], k6, y6, 1, 1, xx_is_yy=True)
            wrist = []
        for i45, z in enumerate(zs if not flip else zs[:1]):
            c5, s5, sing5 = _sp1(b, k[4], k6, z, 1)
            c4, s4, sing4 = _sp1(b, k[3], z, y6, 1)
            t = rot.undo([(k[3], c4, s4), (k[4], c5, s5)], yv)
            c6, s6, sing6 = _sp1(b, k[5], v6, t, 1, normalise=False)
            t4, t5, t6 = _angle(b, c4, s4), _angle(b, c5, s5), _angle(b, c6, s6)
            wrist.append(((t4, t5, t6), [sing4, sing5, sing6], i45))
        if flip and form != "dh":
            (t4, t5, t6), sw, _ = wrist[0]
            wrist.append(((_wrap_pi(b, t4), b.s(-t5), _wrap_pi(b, t6)), sw, 1))
        for (t4, t5, t6), sw, i45 in wrist:
            ls = b.s(Max(*ls_arm, ls45))
            sing = b.s(Max(*sing_arm, *sw, near45))
            qout += [th[0], th[1], th[2], t4, t5, t6]
            flags.append(1 + ls + 4 * sing)
            # the flip of the wrist-singular representative repeats it: dup45 drops it
            valids.append(valid * (1 - dup45 if i45 else 1))
    return qout, flags, valids

"""The generated IK of the first_three_parallel_two_intersecting family
(plan.py's families/first_three_parallel.py)."""
from __future__ import annotations

import sympy as sp

from ...robot import RobotError
from ..symbolic_subproblems import _angle, _pair, _sp1, _sp4_const, _sp4_var, add, cross, dot, ind, scale, \
    sub
from ..tolerances import FREE3_RESIDUAL_TOL, WRIST3_FREE_TOL
from .three_parallel import _dh_to_q, dh_phi_pair, target_56
from ..lattice import Max, Min


def first_three_parallel(b, rot, dhw, robot, r, k, p, MRt, Mt, L4):
    """Family first_three_parallel_two_intersecting (plan.py): every branch,
    θ4 (2) × θ6 (2) × θ2 (2).  Rotations about 1 ∥ 2 ∥ 3 keep the k1
    component of points and directions; R_gᵀ k1 = M_R R_Tᵀ k1 is formed from
    three rotated constants.  ``dhw`` (algebras.DHParallel, the ``dh`` form):
    θ6, θ5 and φ read off the D-H rotation instead (:func:`_dh_theta6`,
    :func:`_dh_wrist`).  Returns (q expressions, flags, valid indicators)."""
    src = robot.origin or robot.name
    k1, k2, k3, k4, k5, k6 = k
    p1, p2, p3 = p[0], p[1], p[2]
    p56, p4, v6, u6, wt, g6, gv = target_56(b, rot, robot, r, k, p, MRt, Mt)
    sig2 = 1 if float(dot(k1, k2)) > 0 else -1
    sig3 = 1 if float(dot(k1, k3)) > 0 else -1
    # h = R_gᵀ k1: its components k1ᵀ R_g e_i
    eye = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    hg = b.vec(tuple(dot(k1, rot.target_rotate(tuple(MRt * sp.Matrix(e)))) for e in eye))
    P = lambda vv: sub(vv, scale(dot(k1, vv), k1))  # noqa: E731
    # θ4: k1ᵀ R(k4, θ4)(p_56 − p4) = k1ᵀ (w − p4)
    v4 = sub(p56, p4)
    A4 = sp.nsimplify(dot(k1, sub(v4, scale(dot(k4, v4), k4))))
    B4 = sp.nsimplify(dot(k1, cross(k4, v4)))
    C4 = sp.nsimplify(dot(k1, k4) * dot(k4, v4))
    rho4 = sp.nsimplify(A4 * A4 + B4 * B4)
    if rho4 == 0:
        raise RobotError(src, "axes 4, 5, 6", "θ4 does not change the k1 component of p_56")
    b.section(r"SP4 for $\theta_4$: $k_1^T R(k_4, \theta_4)(p_{56} - p_4) = k_1^T (w - p_4)$")
    E4 = b.s(dot(k1, sub(wt, p4)) - C4)
    roots4, ls4, near4, dup4 = _sp4_const(b, A4, B4, E4, rho4, "4")
    # in the plane: distances from axis 1 (the point e2 p3)
    u = P(sub(p3, p2))
    a = P(sub(p2, p1))
    A2 = sp.nsimplify(dot(a, sub(u, scale(dot(k2, u), k2))))
    B2 = sp.nsimplify(dot(a, cross(k2, u)))
    C2 = sp.nsimplify(dot(a, k2) * dot(k2, u))
    rho2 = sp.nsimplify(A2 * A2 + B2 * B2)
    if rho2 == 0:
        raise RobotError(src, "axes 1, 2", "θ2 does not change the distance of axis 3 from axis 1")
    dmid = Max(sp.sqrt(sp.nsimplify(dot(u, u))), sp.sqrt(sp.nsimplify(dot(a, a))))
    # θ6: hᵀ R(−k6, θ6) k5 = k1ᵀ R4 k5 = A6 cos θ6 + B6 sin θ6 + C6
    m6 = scale(-1, k6)
    k5p = sub(k5, scale(dot(m6, k5), m6))
    W = None if dhw is None else (dhw.base.T * dhw.tail(b, rot.R)).applyfunc(b.s)
    qout, flags, valids = [], [], []
    for i4, (c4, s4) in enumerate(roots4):
        b.section(rf"SP4 for $\theta_6$, SP1 for $\theta_5$ and $\varphi = \theta_1 + \theta_2 + \theta_3$ "
                  rf"(root {i4 + 1} of $\theta_4$)")
        if dhw is None:
            A6 = b.s(dot(hg, k5p))
            B6 = b.s(dot(hg, cross(m6, k5)))
            E6 = b.s(dot(k1, rot.rotate(k4, c4, s4, k5)) - dot(hg, m6) * dot(m6, k5))
        else:
            N, (A6, B6, E6) = _dh_theta6(b, dhw, W, c4, s4)
        roots6, ls6, near6, dup6, free6i = _sp4_var(b, A6, B6, E6, f"6_{i4}", 1)
        # θ6 free (axis 6 ∥ 1, 2, 3 in the target, to ~1e-11 as in the UR family): then the
        # equation must hold for every θ6 (E6 = 0), else this θ4 branch is least squares
        free6 = sp.LessThan(b.s(A6 * A6 + B6 * B6), WRIST3_FREE_TOL ** 0.5)
        ls6 = b.s(Max(ls6, ind(sp.And(free6, sp.StrictGreaterThan(sp.Abs(E6), FREE3_RESIDUAL_TOL)))))
        a1 = rot.rotate(k4, c4, -s4, k1)  # R4ᵀ k1
        off = b.vec(add(rot.rotate(k4, c4, s4, v4), sub(p4, p3)))  # R4 (p_56 − p4) + p4 − p3
        # φ* for the free θ6 (axis 6 ∥ 1, 2, 3 in the target): e1 e2 p3 = w − R(k1, φ*) off at
        # the distance d* from axis 1 nearest the middle of the reachable annulus
        hh = P(sub(wt, p1))
        po = P(off)
        nh2, r2 = b.s(dot(hh, hh)), b.s(dot(po, po))
        nh, roff = b.s(sp.sqrt(nh2)), b.s(sp.sqrt(r2))
        dstar = b.s(Min(Max(dmid, sp.Abs(nh - roff)), nh + roff))
        rootsf, _, _, _, _ = _sp4_var(b, b.s(dot(hh, po)), b.s(dot(hh, cross(k1, po))),
                                      b.s((nh2 + r2 - dstar * dstar) / 2), f"f_{i4}", L4 ** sp.Rational(1, 2))
        cpf, spf = rootsf[0]
        for i6, (c6, s6) in enumerate(roots6):
            if dhw is None:
                bb = rot.rotate(k6, c6, s6, hg)  # R6 R_gᵀ k1
                c5, s5, sing5 = _sp1(b, k5, bb, a1, 1)
                x1 = rot.rotate(k4, c4, s4, rot.rotate(k5, c5, s5, k6))  # R4 R5 k6
                x2 = rot.rotate(k4, c4, s4, rot.rotate(k5, c5, s5, add(scale(c6, v6), scale(s6, u6))))
                cpp, spp = 0, 0
                for xx, zz in ((x1, g6), (x2, gv)):
                    cpp += dot(xx, zz) - dot(k1, xx) * dot(k1, zz)
                    spp += dot(k1, cross(xx, zz))
                cph, sph, singph = _pair(b, cpp, spp, 1)
            else:
                c5, s5, sing5, cph, sph, singph = _dh_wrist(b, dhw, W, N, c6, s6)
                x1 = rot.rotate(k4, c4, s4, rot.rotate(k5, c5, s5, k6))  # R4 R5 k6
            # where θ6 is free: φ = φ*, θ6 = σ6 (Φ − φ*), Φ = φ + σ6 θ6, σ6 = k1·R4 R5 k6
            sig6 = b.s(dot(k1, x1))
            cT, sT = b.s(cph * c6 - sph * sig6 * s6), b.s(sph * c6 + cph * sig6 * s6)
            c6 = b.s(sp.Piecewise((cT * cpf + sT * spf, free6), (c6, True)))
            s6 = b.s(sp.Piecewise((sig6 * (sT * cpf - cT * spf), free6), (s6, True)))
            cph = b.s(sp.Piecewise((cpf, free6), (cph, True)))
            sph = b.s(sp.Piecewise((spf, free6), (sph, True)))
            b.section(rf"SP3 for $\theta_2$ and SP1 for $\theta_1$ in the plane of axes 1, 2, 3 "
                      rf"(roots {i4 + 1}, {i6 + 1}): the point $e_1 e_2 p_3$")
            b3 = b.vec(sub(wt, rot.rotate(k1, cph, sph, off)))
            w1 = b.vec(sub(b3, p1))
            w1p = P(w1)
            d2 = b.s(dot(w1p, w1p))
            E2 = b.s((d2 - dot(u, u) - dot(a, a)) / 2 - C2)
            roots2, ls2, near2, dup2 = _sp4_const(b, A2, B2, E2, rho2, f"2_{i4}_{i6}")
            t4, t5, t6 = _angle(b, c4, s4), _angle(b, c5, s5), _angle(b, c6, s6)
            for i2, (c2, s2) in enumerate(roots2):
                xfull = b.vec(sub(rot.rotate_point(k2, p2, c2, s2, p3), p1))
                c1, s1, sing1 = _sp1(b, k1, xfull, w1, L4)
                # θ3 = σ3 (φ − θ1 − σ2 θ2) on the (cos, sin) pairs
                ca, sa = b.s(cph * c1 + sph * s1), b.s(sph * c1 - cph * s1)
                c3 = b.s(ca * c2 + sig2 * sa * s2)
                s3 = b.s(sig3 * (sa * c2 - sig2 * ca * s2))
                t1, t2, t3 = _angle(b, c1, s1), _angle(b, c2, s2), _angle(b, c3, s3)
                qout += [t1, t2, t3, t4, t5, t6]
                flags.append(1 + b.s(Max(ls4, ls6, ls2)) + 4 * b.s(Max(near4, near6, free6i, sing5,
                                                                             singph, near2, sing1)))
                # a clamped (least-squares) double root is one solution too, whatever the
                # round-off of ρ² − E² (which differs between the formulations)
                d4, d6 = b.s(Max(dup4, ls4)), b.s(Max(dup6, ls6, ind(free6)))
                d2 = b.s(Max(dup2, ls2))
                valids.append((1 - d4 if i4 else 1) * (1 - d6 if i6 else 1) * (1 - d2 if i2 else 1))
    return qout, flags, valids


def _dh_theta6(b, wr, W, c4, s4):
    """``dh``: θ6's SP4 read off the D-H rotation W = R_baseᵀ R R_toolᵀ Rx(α6)ᵀ =
    Rz(φ_DH) N Rz(θ5) Rx(α5) Rz(θ6), N = Rx(α1 + α2 + α3) Rz(θ4) Rx(α4) known from
    θ4: the third rows give nᵀ Rz(θ5) Rx(α5) Rz(θ6) = mᵀ (n, m the third rows of
    N and W; Rz(φ_DH) keeps it), whose z component after Rz(θ5)ᵀ is
    sin α5 (m_x sin θ6 + m_y cos θ6) = n_z − cos α5 m_z.  Written in the PoE
    angle q6 (θ6 = sign q6 + offset) and multiplied by sign1 sign5 it is the
    poe form's equation, so its roots come in the same order.  Returns
    (N, (A, B, E) of A cos q6 + B sin q6 = E)."""
    ct, st = wr.joint_cs(3, c4, s4)
    N = (wr.rz_rx(wr.alpha_fold, 1, 0) * wr.rz_rx(wr.rows[3].alpha, ct, st)).applyfunc(b.s)
    ca5, sa5 = wr.numeric_cos_sin(wr.rows[4].alpha)
    a, bb, e = sa5 * W[2, 1], sa5 * W[2, 0], N[2, 2] - ca5 * W[2, 2]
    co, so = wr.numeric_cos_sin(wr.rows[5].offset)
    lam = wr.rows[0].sign * wr.rows[4].sign
    A = b.s(lam * (a * co + bb * so))
    B = b.s(lam * wr.rows[5].sign * (bb * co - a * so))
    return N, (A, B, b.s(lam * e))


def _dh_wrist(b, wr, W, N, c6, s6):
    """``dh``, one (θ4, θ6) branch: θ5 from Rz(θ5)ᵀ n = Rx(α5) Rz(θ6) m (the x, y
    components: an SP1 pair of the unit vectors the poe form's SP1 θ5 compares),
    then φ_DH by the poe form's two SP1 pairs (three_parallel.dh_phi_pair), both
    in PoE angles: (c5, s5, singular indicator of θ5, cφ, sφ, singular indicator of φ)."""
    c6d, s6d = wr.joint_cs(5, c6, s6)
    alpha5 = wr.rows[4].alpha
    v = (wr.rz_rx(alpha5, 1, 0) * wr.rz_rx(0, c6d, s6d) * W[2, :].T).applyfunc(b.s)
    nx, ny = N[2, 0], N[2, 1]
    c5d, s5d, sing5 = _pair(b, nx * v[0] + ny * v[1], ny * v[0] - nx * v[1], 1)
    B = (N * wr.rz_rx(alpha5, c5d, s5d) * wr.rz_rx(0, c6d, s6d)).applyfunc(b.s)
    cphd, sphd, singph = dh_phi_pair(b, wr, B, W)
    c5, s5 = _dh_to_q(b, wr, 4, c5d, s5d)
    cph, sph = _dh_to_q(b, wr, 0, cphd, sphd, offset=wr.phi_offset)
    return c5, s5, sing5, cph, sph, singph

"""The generated IK of the three_parallel_two_intersecting family (UR type;
plan.py's families/three_parallel.py), including its D-H wrist."""
from __future__ import annotations

import sympy as sp

from ...fk import _meet
from ...robot import RobotError
from ..symbolic_subproblems import _angle, _pair, _sp1, _sp4_const, _sp4_var, _unit_exact, add, cross, dot, ind, scale, \
    sub
from ..tolerances import NEAR_TOL, WRIST3_FREE_TOL, WRIST_FREE_TOL
from ..lattice import Max, Min


def target_56(b, rot, robot, r, k, p, MRt, Mt):
    """The start of both three-parallel families' programs, where axes 5, 6
    meet in p_56: (p56, p4 the foot of p_56 on axis 4, v6 = k6 x k5 unit,
    u6 = k6 x v6, w the target's p_56, R_g k6, R_g v6)."""
    src = robot.origin or robot.name
    p56 = _meet(r, 4, 5, robot.length_scale())
    if p56 is None:
        raise RobotError(src, "axes 5, 6", "do not meet")
    k4, k5, k6 = k[3], k[4], k[5]
    p4 = add(p[3], scale(sp.nsimplify(dot(k4, sub(p56, p[3]))), k4))  # foot of p_56 on axis 4
    v6 = _unit_exact(cross(k6, k5))
    u6 = tuple(sp.radsimp(x) for x in cross(k6, v6))
    b.section(r"target: rotation of the pose and $w = T M^{-1} p_{56}$, where axes 5 and 6 meet")
    v = tuple(sp.expand(x) for x in MRt * sp.Matrix(sub(p56, Mt)))
    tool_lines = []
    for jj in (4, 5):
        d = tuple(sp.expand(x) for x in MRt * sp.Matrix(k[jj]))
        tool_lines.append((d, cross(v, d)))
    wt = rot.wrist_centre(v, tool_lines)
    g6 = rot.target_rotate(tuple(MRt * sp.Matrix(k6)))
    gv = rot.target_rotate(tuple(MRt * sp.Matrix(v6)))
    return p56, p4, v6, u6, wt, g6, gv


def three_parallel(b, rot, dhw, robot, r, k, p, MRt, Mt, L4):
    """Family three_parallel_two_intersecting (plan.py): every branch, θ1 (2)
    × θ5 (2) × θ3 (2).  Returns (q expressions, flags, valid indicators)."""
    src = robot.origin or robot.name
    Ls = robot.length_scale()
    k1, k2, k3, k4, k5, k6 = k
    p1, p2, p3 = p[0], p[1], p[2]
    p56, p4, v6, u6, wt, g6, gv = target_56(b, rot, robot, r, k, p, MRt, Mt)
    sig3 = 1 if float(dot(k2, k3)) > 0 else -1
    sig4 = 1 if float(dot(k2, k4)) > 0 else -1
    kap = sp.nsimplify(dot(k1, k2))
    y = b.vec(sub(wt, p1))
    dconst = sp.nsimplify(dot(k2, sub(p56, p1)))
    A = b.s(dot(sub(k2, scale(kap, k1)), y))
    Bv = b.s(dot(cross(k1, k2), y))
    E = b.s(dconst - kap * dot(k1, y))
    b.section(r"SP4 for $\theta_1$: $k_2^T R(k_1, -\theta_1)(w - p_1) = k_2^T (p_{56} - p_1)$")
    L2 = sp.nsimplify(Ls) ** 2
    roots1, ls1, near1, dup1, free1 = _sp4_var(b, A, Bv, E, "1", L2)
    # θ5: k2ᵀ R(k5, θ5) k6 = A5 cos θ5 + B5 sin θ5 + m5 = k2ᵀ R_w k6
    m5 = sp.nsimplify(dot(k5, k6) * dot(k2, k5))
    A5 = sp.nsimplify(dot(k2, sub(k6, scale(dot(k5, k6), k5))))
    B5 = sp.nsimplify(dot(k2, cross(k5, k6)))
    rho5 = sp.nsimplify(A5 * A5 + B5 * B5)
    if rho5 == 0:
        raise RobotError(src, "axes 5, 6", "θ5 does not change the k2 component of axis 6")
    # in the plane: distances from axis 2
    P = lambda vv: sub(vv, scale(dot(k2, vv), k2))
    plane = plane_constants(src, k2, k3, p2, p3, p4)
    u, a = plane[:2]
    off = sub(p56, p4)
    roff = sp.sqrt(sp.nsimplify(dot(off, off)))
    dmid = Max(sp.sqrt(sp.nsimplify(dot(u, u))), sp.sqrt(sp.nsimplify(dot(a, a))))
    qout, flags, valids = [], [], []
    for i1, (c1, s1) in enumerate(roots1):
        b.section(rf"wrist for root {i1 + 1} of $\theta_1$: $\theta_5$, $\theta_6$ and "
                  r"$\varphi = \theta_2 + \theta_3 + \theta_4$")
        apt = rot.rotate_point(k1, p1, c1, -s1, wt)  # e1⁻¹ w
        # for a wrist-singular branch (axis 6 ∥ 2, 3, 4, only φ + σ6 θ6 fixed): φ* puts the
        # point e2 e3 p4 = e1⁻¹w − R(k2, φ*) off at the distance d* from axis 2 nearest the
        # middle of the reachable annulus (SP4; it depends on θ1 only)
        cpf, spf = phi_star(b, k2, P(sub(apt, p2)), off, roff, dmid, L2, f"f_{i1}")
        if dhw is None:
            wrists = _tp_wrist_subproblems(b, rot, k, c1, s1, g6, gv, (m5, A5, B5, rho5), v6, u6, cpf, spf)
        else:
            wrists = _tp_wrist_dh(b, rot, dhw, k, c1, s1, cpf, spf)
        for i5, (c5, s5, c6, s6, cph, sph, ls5, sing5, dup5) in enumerate(wrists):
            b.section(rf"SP3 for $\theta_3$ and SP1 for $\theta_2$ in the plane of axes 2, 3, 4 "
                      rf"(roots {i1 + 1}, {i5 + 1}): the point $e_2 e_3 p_4$")
            w1, roots3, ls3, near3, dup3, _ = plane_roots(b, rot, k2, p2, plane, apt, off, cph, sph,
                                                          f"3_{i1}_{i5}")
            t1, t5, t6 = _angle(b, c1, s1), _angle(b, c5, s5), _angle(b, c6, s6)
            for i3, (c3, s3) in enumerate(roots3):
                t2, t3, t4, sing2 = plane_angles(b, rot, k2, k3, p2, p3, p4, w1, c3, s3, cph, sph, sig3, sig4, L4)
                qout += [t1, t2, t3, t4, t5, t6]
                ls = b.s(Max(ls1, ls5, ls3))
                sing = b.s(Max(near1, free1, *sing5, near3, sing2))
                flags.append(1 + ls + 4 * sing)
                valids.append((1 - dup1 if i1 else 1) * (1 - dup5) * (1 - dup3 if i3 else 1))
    return qout, flags, valids


def plane_constants(src, k2, k3, p2, p3, p4):
    """The constants of the SP3 for θ3 in the plane of the three parallel axes
    (the distance of the point of axis 4 from axis 2): (u, a, A3, B3, C3, ρ3²)."""
    P = lambda vv: sub(vv, scale(dot(k2, vv), k2))  # noqa: E731
    u = P(sub(p4, p3))
    a = P(sub(p3, p2))
    A3 = sp.nsimplify(dot(a, sub(u, scale(dot(k3, u), k3))))
    B3 = sp.nsimplify(dot(a, cross(k3, u)))
    C3 = sp.nsimplify(dot(a, k3) * dot(k3, u))
    rho3 = sp.nsimplify(A3 * A3 + B3 * B3)
    if rho3 == 0:
        raise RobotError(src, "axes 2, 3", "θ3 does not change the distance of axis 4 from axis 2")
    return u, a, A3, B3, C3, rho3


def phi_star(b, k2, hh, off, roff, dmid, L2, tag):
    """(cos φ*, sin φ*) for a wrist-singular branch (axis 6 ∥ 2, 3, 4, only φ + σ6 θ6
    fixed): φ* puts the point e2 e3 p4 = e1⁻¹w − R(k2, φ*) off at the distance d* from
    axis 2 nearest the middle of the reachable annulus (SP4; ``hh`` = P(e1⁻¹w − p2))."""
    nh2 = b.s(dot(hh, hh))
    nh = b.s(sp.sqrt(nh2))
    dstar = b.s(Min(Max(dmid, sp.Abs(nh - roff)), nh + roff))
    rootsf, _, _, _, _ = _sp4_var(b, b.s(dot(hh, off)), b.s(dot(hh, cross(k2, off))),
                                  b.s((nh2 + roff * roff - dstar * dstar) / 2), tag, L2)
    return rootsf[0]


def plane_roots(b, rot, k2, p2, plane, apt, off, cph, sph, tag):
    """SP3 for θ3: the point e2 e3 p4 = apt − R(k2, φ) off of axis 4 at its distance
    from axis 2.  Returns (w1 = e2 e3 p4 − p2, roots, ls, near, dup, E3) (E3 = ρ3 cos of
    the root's offset: the discriminant is ρ3² − E3²)."""
    u, a, A3, B3, C3, rho3 = plane
    a4 = b.vec(sub(apt, rot.rotate(k2, cph, sph, off)))
    w1 = b.vec(sub(a4, p2))
    w1p = sub(w1, scale(dot(k2, w1), k2))
    d2 = b.s(dot(w1p, w1p))
    E3 = b.s((d2 - dot(u, u) - dot(a, a)) / 2 - C3)
    return (w1,) + tuple(_sp4_const(b, A3, B3, E3, rho3, tag)) + (E3,)


def plane_angles(b, rot, k2, k3, p2, p3, p4, w1, c3, s3, cph, sph, sig3, sig4, L4):
    """θ2 by SP1 for one θ3 root and θ4 = σ4 (φ − θ2 − σ3 θ3) on the (cos, sin)
    pairs: (θ2, θ3, θ4, the singular indicator of θ2)."""
    xfull = b.vec(sub(rot.rotate_point(k3, p3, c3, s3, p4), p2))
    c2, s2, sing2 = _sp1(b, k2, xfull, w1, L4)
    ca, sa = b.s(cph * c2 + sph * s2), b.s(sph * c2 - cph * s2)
    c4 = b.s(ca * c3 + sig3 * sa * s3)
    s4 = b.s(sig4 * (sa * c3 - sig3 * ca * s3))
    return _angle(b, c2, s2), _angle(b, c3, s3), _angle(b, c4, s4), sing2


def _tp_override(b, rot, k, c5, s5, c6, s6, cph, sph, free6, cpf, spf):
    """Where ``free6`` (axis 6 ∥ 2, 3, 4): φ = φ* and θ6 = σ6 (Φ − φ*) with the
    total Φ = φ + σ6 θ6 of the computed pairs, σ6 = k2·R5 k6 (±1 there)."""
    k2, k5, k6 = k[1], k[4], k[5]
    x1 = rot.rotate(k5, c5, s5, k6)
    sig6 = b.s(dot(k2, x1))
    cT, sT = b.s(cph * c6 - sph * sig6 * s6), b.s(sph * c6 + cph * sig6 * s6)
    c6 = b.s(sp.Piecewise((cT * cpf + sT * spf, free6), (c6, True)))
    s6 = b.s(sp.Piecewise((sig6 * (sT * cpf - cT * spf), free6), (s6, True)))
    cph = b.s(sp.Piecewise((cpf, free6), (cph, True)))
    sph = b.s(sp.Piecewise((spf, free6), (sph, True)))
    return c6, s6, cph, sph


def _tp_wrist_subproblems(b, rot, k, c1, s1, g6, gv, consts, v6, u6, cpf, spf):
    """Three-parallel family, one θ1 root: the two (θ5, θ6, φ) branches by SP4
    (θ5) and SP1 pairs (θ6, φ), as (c5, s5, c6, s6, cφ, sφ, ls, [singular
    indicators], dup) in PoE angles."""
    k1, k2 = k[0], k[1]
    m5, A5, B5, rho5 = consts
    z6 = rot.undo([(k1, c1, s1)], g6)  # R_w k6
    zv = rot.undo([(k1, c1, s1)], gv)  # R_w v6
    zu = b.vec(cross(z6, zv))  # R_w u6
    disc5 = None
    if abs(float(m5)) <= 1e-12 and abs(float(rho5) - 1) <= 1e-12:
        # a UR wrist (k5 ⟂ k2, k6 ⟂ k5 to round-off): cos(θ5 − φ5) = f / N, f = k2·R_w k6,
        # N = |k2| |R_w k6|, and ρ² − E² = |k2 × R_w k6|² / N² (Lagrange's identity, for any
        # norms) from the components: full precision as axis 6 turns parallel to 2, 3, 4
        kz = b.vec(cross(k2, z6))  # named: an expanded |k2 × z|² would cancel again
        inv = b.s(1 / sp.sqrt(sp.nsimplify(dot(k2, k2)) * dot(z6, z6)))
        E5 = b.s(dot(k2, z6) * inv)
        disc5 = dot(kz, kz) * inv * inv
        A5, B5, rho5 = A5 / sp.sqrt(rho5), B5 / sp.sqrt(rho5), sp.Integer(1)
    else:
        E5 = b.s(dot(k2, z6) - m5)
    roots5, ls5, near5, dup5 = _sp4_const(b, A5, B5, E5, rho5, "5", disc=disc5)
    if disc5 is not None:
        # the two roots ±ε lead to different φ (and points of axis 4): one is dropped only
        # where both become the wrist-singular representative (θ6 pair below WRIST3_FREE_TOL)
        dup5 = b.s(ind(sp.LessThan(b.s(disc5), WRIST3_FREE_TOL ** 0.5)))
    xv, xu = b.s(dot(k2, zv)), b.s(dot(k2, zu))  # R_wᵀ k2 in the frame (v6, u6)
    out = []
    for i5, (c5, s5) in enumerate(roots5):
        c6, s6, cph, sph, sing6, singph = theta6_phi(b, rot, k, c5, s5, v6, u6, xv, xu, z6, zv, cpf, spf)
        out.append((c5, s5, c6, s6, cph, sph, ls5, [near5, sing6, singph], dup5 if i5 else 0))
    return out


def theta6_phi(b, rot, k, c5, s5, v6, u6, xv, xu, z6, zv, cpf, spf):
    """θ6 (SP1 pair) and the angle sum φ (two SP1 pairs summed) for one (θ1, θ5)
    of a three-parallel family, φ = φ* and θ6 the rest where θ6 is free:
    (c6, s6, cφ, sφ, singular indicators of θ6 and φ)."""
    k2, k5, k6 = k[1], k[4], k[5]
    r5v = rot.rotate(k5, c5, s5, v6)
    r5u = rot.rotate(k5, c5, s5, u6)
    zv5, zu5 = b.s(dot(k2, r5v)), b.s(dot(k2, r5u))  # R5ᵀ k2 in the frame (v6, u6)
    c6p, s6p = xv * zv5 + xu * zu5, xv * zu5 - xu * zv5
    c6, s6, sing6 = _pair(b, c6p, s6p, 1)
    free6 = sp.LessThan(b.s(c6p * c6p + s6p * s6p), WRIST3_FREE_TOL)
    # R(k2, φ) x = z for x = R5 R6 c, z = R_w c, c = k6 and v6: the sum of both
    # pairs never vanishes (|pair| >= 1 where the pose is reachable)
    x1 = rot.rotate(k5, c5, s5, k6)
    x2 = b.vec(add(scale(c6, r5v), scale(s6, r5u)))
    cpp, spp = 0, 0
    for xx, zz in ((x1, z6), (x2, zv)):
        cpp += dot(xx, zz) - dot(k2, xx) * dot(k2, zz)
        spp += dot(k2, cross(xx, zz))
    cph, sph, singph = _pair(b, cpp, spp, 1)
    c6, s6, cph, sph = _tp_override(b, rot, k, c5, s5, c6, s6, cph, sph, free6, cpf, spf)
    return c6, s6, cph, sph, sing6, singph


def _tp_wrist_dh(b, rot, wr, k, c1, s1, cpf, spf):
    """``dh`` for the three-parallel family: with α2, α3 = 0 or π the D-H rotation
    W = (R_base R01)ᵀ R R_toolᵀ Rx(α6)ᵀ is Rz(φ_DH) Rx(α2 + α3 + α4) Rz(θ5) Rx(α5) Rz(θ6),
    the Euler pattern of a spherical wrist with θ4 replaced by the angle sum
    φ_DH = θ2 + ε2 θ3 + ε2 ε3 θ4 (ε = cos α; algebras.DHWrist): read off as there (θ5 >= 0 and its flip), then in PoE
    angles; wrist-singular branches (sin θ5 below ~1e-11) as in the poe form."""
    row = wr.rows[0]
    ct, st = wr.joint_cs(0, c1, s1)
    R01 = (wr.base * wr.dh_matrix("standard", 0, row.d, row.a, row.alpha, ct, st)[:3, :3]).applyfunc(b.s)
    ca6, sa6 = wr.numeric_cos_sin(wr.alpha6)
    Rx6t = sp.Matrix([[1, 0, 0], [0, ca6, sa6], [0, -sa6, ca6]])
    R = rot.R
    tail = (sp.Matrix(3, 3, lambda i, j: R[i][j]) * wr.tool.T * Rx6t).applyfunc(b.s)
    W = (R01.T * tail).applyfunc(b.s)
    kk = wr.kappa
    s5r = b.s(sp.sqrt(W[0, 2] ** 2 + W[1, 2] ** 2))
    c5r = b.s(kk[(2, 2)] * W[2, 2])
    free = sp.LessThan(s5r, WRIST_FREE_TOL)
    inv = b.s(1 / Max(s5r, WRIST_FREE_TOL))
    c4 = b.s(sp.Piecewise((1, free), (kk[(0, 2)] * W[0, 2] * inv, True)))
    s4 = b.s(sp.Piecewise((0, free), (kk[(1, 2)] * W[1, 2] * inv, True)))
    n5 = b.s(1 / sp.sqrt(c5r * c5r + s5r * s5r))
    c5, s5 = b.s(c5r * n5), b.s(s5r * n5)
    cc = wr.c
    Mid = wr.W.subs({cc[4]: 1, cc[5]: 0}).subs({cc[0]: c4, cc[1]: s4, cc[2]: c5, cc[3]: s5})
    N = (Mid.T * W).applyfunc(b.s)
    c6, s6 = N[0, 0], N[1, 0]
    # the same singular indicators as the poe form: θ5 "near" (sin² θ5 <= NEAR_TOL), the
    # flip a duplicate and φ from the position where sin⁴ θ5 <= WRIST3_FREE_TOL
    sing = b.s(ind(sp.LessThan(s5r * s5r, NEAR_TOL)))
    dup = b.s(ind(sp.LessThan(s5r * s5r, WRIST3_FREE_TOL ** 0.5)))
    free6 = sp.LessThan(s5r ** 4, WRIST3_FREE_TOL)
    phi_off = wr.phi_offset
    out = []
    for flip in (0, 1):
        f4 = (-c4, -s4) if flip else (c4, s4)  # (φ_DH + π, −θ5, θ6 + π)
        f5 = (c5, -s5) if flip else (c5, s5)
        f6 = (-c6, -s6) if flip else (c6, s6)
        q5 = _dh_to_q(b, wr, 4, *f5)
        q6 = _dh_to_q(b, wr, 5, *f6)
        ph = _dh_to_q(b, wr, 1, *f4, offset=phi_off)
        c6q, s6q, cph, sph = _tp_override(b, rot, k, q5[0], q5[1], q6[0], q6[1], ph[0], ph[1], free6,
                                          cpf, spf)
        out.append((q5[0], q5[1], c6q, s6q, cph, sph, 0, [sing], dup if flip else 0))
    return out


def _dh_to_q(b, wr, i, c, s, offset=None):
    """(cos q, sin q) with q = sign (θ − offset) of D-H row i, from (cos θ, sin θ)."""
    row = wr.rows[i]
    co, so = wr.numeric_cos_sin(row.offset if offset is None else offset)
    return b.s(c * co + s * so), b.s(row.sign * (s * co - c * so))


def dh_phi_pair(b, wr, B, W):
    """``dh`` of the parallel families (algebras.DHParallel): (cos φ_DH, sin φ_DH,
    singular indicator) from W = Rz(φ_DH) B (B the D-H rotation of the other
    rows, through Rz(θ6)) by the poe form's two SP1 pairs about z: axis 6 and
    v6 ∝ k6 × k5 of the last link, in D-H frame 5 e3 and (−cos o6, sin o6, 0)
    (o6 the offset of row 6), each mapped by B and by W (theta6_phi's pairs in
    D-H coordinates: the same least-squares angle where the pose is unreachable)."""
    co6, so6 = wr.numeric_cos_sin(wr.rows[5].offset)
    cp, spp = 0, 0
    for xl in (sp.Matrix([0, 0, 1]), sp.Matrix([-co6, so6, 0])):
        x, z = B * xl, W * xl
        cp += x[0] * z[0] + x[1] * z[1]
        spp += x[0] * z[1] - x[1] * z[0]
    return _pair(b, cp, spp, 1)

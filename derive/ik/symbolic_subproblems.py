"""Symbolic subproblems for the generated IK: vector helpers on tuples of
expressions, SP1/SP2/SP4 written into a Builder with (cos, sin) pairs and
selection guards (derive_ik.py's docstring lists the guards), the final atan2
(``_angle``, with the CopySign printed as copysign), and the Euler-form wrist."""
from __future__ import annotations

import sympy as sp

from .tolerances import CLAMP_TOL, DUP_TOL, FREE_TOL, NEAR_TOL, SING_TOL, WRIST_FREE_TOL, WRIST_SING_TOL


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def scale(k, a):
    return tuple(k * x for x in a)


def ind(cond):
    """1.0 where cond holds, else 0.0."""
    return sp.Piecewise((sp.Integer(1), cond), (sp.Integer(0), True))


def keeps_branches(b) -> bool:
    """Whether the program being built starts a polish (near.py: the ideal arm
    of a near-ideal one, ``b.keep_branches``): then every branch is kept (no
    double root or clamp drops one; the polish merges what converges to one
    solution), a clamped root's sibling starts on the other side of the fold
    (:func:`_branch_root`), and the least-squares indicators are 0 (the polish
    sets the flags)."""
    return getattr(b, "keep_branches", False)


def _branch_root(b, E, rho, disc_raw):
    """(root, 1 / (ρ |(Ec, root)|)) of a clamped-aware SP4 where the branches
    are kept: root = sqrt|ρ² − E²|, so beyond the fold (|E| > ρ) the two
    starts are θ0 ± δ with cos δ = ρ / |E| (the mirror of the reachable side's
    cos δ = |E| / ρ), and |(Ec, root)| = max(ρ, |E|) normalises the pair."""
    root = b.s(sp.sqrt(sp.Abs(disc_raw)))
    return root, b.s(1 / (rho * sp.Max(rho, sp.Abs(E))))


def _sp4_const(b, A, B, E, rho2, tag, disc=None):
    """A cos θ + B sin θ = E with constant A, B (ρ² = A² + B² > 0): both roots
    as (c, s) pairs, least-squares and double-root indicators.  ``disc``, if
    given, is ρ² − E² computed by the caller without cancellation."""
    rho = sp.sqrt(rho2)
    Ec = b.s(sp.Max(sp.Min(E, rho), -rho))
    if keeps_branches(b):
        root, inv = (_branch_root(b, E, rho, rho2 - E * E) if disc is None
                     else (b.s(sp.sqrt(sp.Max(disc, 0))), 1 / rho2))
        roots = [(b.s((A * Ec - sg * B * root) * inv), b.s((B * Ec + sg * A * root) * inv)) for sg in (1, -1)]
        return roots, 0, 0, 0
    disc = b.s(rho2 - Ec * Ec) if disc is None else b.s(disc)
    root = b.s(sp.sqrt(sp.Max(disc, 0)))
    ls = b.s(ind(sp.StrictGreaterThan(sp.Abs(E), rho * (1 + CLAMP_TOL))))
    near = b.s(ind(sp.LessThan(disc, NEAR_TOL * rho2)))
    dup = b.s(ind(sp.LessThan(disc, DUP_TOL * rho2)))
    inv = 1 / rho2
    roots = []
    for sg in (1, -1):
        c = b.s((A * Ec - sg * B * root) * inv)
        s = b.s((B * Ec + sg * A * root) * inv)
        roots.append((c, s))
    return roots, ls, near, dup


def _sp4_var(b, A, B, E, tag, L2):
    """A cos θ + B sin θ = E with A, B varying: guarded against ρ² = 0
    (then θ is free: θ = 0, singular)."""
    rho2 = b.s(A * A + B * B)
    free_cond = sp.LessThan(rho2, FREE_TOL ** 0.5 * L2)
    free = b.s(ind(sp.LessThan(rho2, SING_TOL ** 0.5 * L2)))  # the singular flag
    rho2g = b.s(sp.Max(rho2, FREE_TOL ** 0.5 * L2))
    rho = b.s(sp.sqrt(rho2g))
    Ec = b.s(sp.Max(sp.Min(E, rho), -rho))
    if keeps_branches(b):
        root, inv = _branch_root(b, E, rho, rho2g - E * E)
        roots = [(b.s(sp.Piecewise((1, free_cond), ((A * Ec - sg * B * root) * inv, True))),
                  b.s(sp.Piecewise((0, free_cond), ((B * Ec + sg * A * root) * inv, True)))) for sg in (1, -1)]
        return roots, 0, 0, 0, free
    disc = b.s(rho2g - Ec * Ec)
    root = b.s(sp.sqrt(sp.Max(disc, 0)))
    ls = b.s(ind(sp.And(sp.StrictGreaterThan(sp.Abs(E), rho * (1 + CLAMP_TOL)),
                        sp.StrictGreaterThan(rho2, FREE_TOL ** 0.5 * L2))))
    near = b.s(ind(sp.LessThan(disc, NEAR_TOL * rho2g)))
    dup = b.s(ind(sp.LessThan(disc, DUP_TOL * rho2g)))
    inv = b.s(1 / rho2g)
    roots = []
    for sg in (1, -1):
        c = b.s(sp.Piecewise((1, free_cond), ((A * Ec - sg * B * root) * inv, True)))
        s = b.s(sp.Piecewise((0, free_cond), ((B * Ec + sg * A * root) * inv, True)))
        roots.append((c, s))
    return roots, ls, near, dup, free


def _sp1(b, k, x, z, L4, normalise=True):
    """R(k, θ) x = z in the least-squares sense: (cos θ, sin θ) from
    c' = x⊥·z⊥, s' = k·(x × z), normalised by sqrt(c'² + s'²) (= |x⊥||z⊥|; the
    pair itself is normalised, not the norms' product, which loses digits near
    singular poses); θ = 0 (singular) when x⊥ or z⊥ vanishes.  Without
    ``normalise`` the raw pair is returned (enough for an angle)."""
    kx, kz = dot(k, x), dot(k, z)
    cp = b.s(dot(x, z) - kx * kz)
    spp = b.s(dot(k, cross(x, z)))
    return _pair(b, cp, spp, L4, normalise)


def _pair(b, cp, spp, L4, normalise=True):
    """(cos θ, sin θ) from the unnormalised pair (c', s') of an SP1 (see
    :func:`_sp1`): θ = 0 (singular) when the pair vanishes."""
    n2 = b.s(cp * cp + spp * spp)
    cond = sp.LessThan(n2, FREE_TOL * L4)
    sing = b.s(ind(sp.LessThan(n2, SING_TOL * L4)))
    if not normalise:
        return (b.s(sp.Piecewise((1, cond), (cp, True))), b.s(sp.Piecewise((0, cond), (spp, True))), sing)
    inv = b.s(1 / sp.sqrt(sp.Max(n2, FREE_TOL * L4)))  # finite either way: no branch
    c = b.s(sp.Piecewise((1, cond), (cp * inv, True)))
    s = b.s(sp.Piecewise((0, cond), (spp * inv, True)))
    return c, s, sing


def _sp2(b, k1, k2, x, y, xx, tol_scale, xx_is_yy=False):
    """R(k1, θ1) R(k2, θ2) x = y: z = R2 x = R1ᵀ y = α k1 + β k2 ± γ (k1 × k2)
    with k1·z = k1·y, k2·z = k2·x, |z|² = xx.  Returns the two z, LS and
    double-root indicators.  With ``xx_is_yy`` (|z|² = |y|²) and k1 ⟂ k2,
    γ² = |y − (k1·y) k1|² − β² is formed from the components of y across k1,
    without the cancellation of |y|² − (k1·y)² near axis 1."""
    kap = dot(k1, k2)
    n = cross(k1, k2)
    nn = sp.nsimplify(dot(n, n))
    a1, a2 = dot(k1, y), dot(k2, x)
    den = kap * kap - 1
    alpha = b.s((kap * a2 - a1) / den)
    beta = b.s((kap * a1 - a2) / den)
    if xx_is_yy and kap == 0:
        yp = sub(y, scale(a1, k1))
        g2 = b.s((dot(yp, yp) - beta * beta) / nn)
    else:
        g2 = b.s((xx - alpha * alpha - beta * beta - 2 * kap * alpha * beta) / nn)
    if keeps_branches(b):  # beyond the fold: γ = ±sqrt|γ²|, the two starts on both sides
        gam = b.s(sp.sqrt(sp.Abs(g2)))
        zs = [b.vec(add(add(scale(alpha, k1), scale(beta, k2)), scale(sg * gam, n))) for sg in (1, -1)]
        return zs, 0, 0, 0
    gam = b.s(sp.sqrt(sp.Max(g2, 0)))
    ls = b.s(ind(sp.StrictLessThan(g2, -CLAMP_TOL * tol_scale)))
    near = b.s(ind(sp.LessThan(g2, NEAR_TOL * tol_scale)))
    dup = b.s(ind(sp.LessThan(g2, DUP_TOL * tol_scale)))
    zs = []
    for sg in (1, -1):
        zs.append(b.vec(add(add(scale(alpha, k1), scale(beta, k2)), scale(sg * gam, n))))
    return zs, ls, near, dup


def _angle(b, c, s):
    """θ = atan2(s, c) in [-π, π] with one atan call, which is cheaper than
    atan2: a = atan(s / c) where |s| <= |c| (plus ±π when c < 0), else
    ±π/2 − atan(c / s); the quotient is at most 1 in magnitude and independent of
    the pair's scale.  The selections are between computed values, so C
    compilers emit them without branches.  (c, s) = (0, 0) is excluded by the
    callers (singular cases give (1, 0))."""
    swap = sp.StrictGreaterThan(sp.Abs(s), sp.Abs(c))
    num = b.s(sp.Piecewise((c, swap), (s, True)))
    den = b.s(sp.Piecewise((s, swap), (c, True)))
    a = b.s(sp.atan(num / den))
    half_pi = b.s(CopySign(sp.pi / 2, s))
    pi_s = b.s(CopySign(sp.pi, s))
    off = b.s(sp.Piecewise((half_pi, swap), (sp.Piecewise((0, sp.GreaterThan(c, 0)), (pi_s, True)), True)))
    sa = b.s(sp.Piecewise((-a, swap), (a, True)))
    return b.s(off + sa)


class CopySign(sp.Function):
    """copysign(x, y): |x| with the sign of y (C99 copysign, np.copysign)."""
    nargs = 2


def _euler_wrist(b, rot, k, y6, yv, v6):
    """A wrist with axes 4 ∥ 6 at q = 0 and 5 ⟂ 4 (e = k4, f = k5, g = e × f,
    k6 = σ e): R4 R5 k6 = y6 gives σ y6 = cos θ5 e − sin θ5 cos θ4 g + sin θ5 sin θ4 f,
    so sin θ5 = |(g·y6, f·y6)| >= 0 without cancellation (the SP2 form loses half
    the digits as θ5 -> 0) and (cos θ4, sin θ4) is that pair normalised; θ6 by SP1
    from the rest.  Below WRIST_FREE_TOL, θ4 = 0 and θ6 takes the sum."""
    e, f = k[3], k[4]
    g = cross(e, f)
    sg = 1 if all(x == y for x, y in zip(k[5], e)) else -1
    c5r = b.s(sg * dot(e, y6))
    a = b.s(-sg * dot(g, y6))
    bb = b.s(sg * dot(f, y6))
    s5r = b.s(sp.sqrt(a * a + bb * bb))
    n5 = b.s(1 / sp.sqrt(c5r * c5r + s5r * s5r))
    c5, s5 = b.s(c5r * n5), b.s(s5r * n5)
    free = sp.LessThan(s5r, WRIST_FREE_TOL)
    inv = b.s(1 / sp.Max(s5r, WRIST_FREE_TOL))
    c4 = b.s(sp.Piecewise((1, free), (a * inv, True)))
    s4 = b.s(sp.Piecewise((0, free), (bb * inv, True)))
    sing = b.s(ind(sp.LessThan(s5r, WRIST_SING_TOL)))
    dup = 0 if keeps_branches(b) else b.s(ind(free))
    t = rot.undo([(k[3], c4, s4), (k[4], c5, s5)], yv)
    c6, s6, _ = _sp1(b, k[5], v6, t, 1, normalise=False)
    t4, t5, t6 = _angle(b, c4, s4), _angle(b, c5, s5), _angle(b, c6, s6)
    return [((t4, t5, t6), [sing], 0)], sing, dup


def _wrap_pi(b, theta):
    """θ + π wrapped to (-π, π]."""
    return b.s(sp.Piecewise((theta - sp.pi, sp.StrictGreaterThan(theta, 0)), (theta + sp.pi, True)))


def _quat_to_matrix(b, w, x, y, z):
    n2 = b.s(w * w + x * x + y * y + z * z)
    s = b.s(2 / sp.Max(n2, sp.Rational(1, 2)))  # |q|² is near 1 for every accepted pose
    xx, yy, zz = b.s(s * x * x), b.s(s * y * y), b.s(s * z * z)
    xy, xz, yz = b.s(s * x * y), b.s(s * x * z), b.s(s * y * z)
    wx, wy, wz = b.s(s * w * x), b.s(s * w * y), b.s(s * w * z)
    R = ((1 - yy - zz, xy - wz, xz + wy),
         (xy + wz, 1 - xx - zz, yz - wx),
         (xz - wy, yz + wx, 1 - xx - yy))
    return R, n2


def _matvec(R, v):
    return tuple(sum(R[i][j] * v[j] for j in range(3)) for i in range(3))


def _unit_exact(v):
    n = sp.sqrt(sp.nsimplify(dot(v, v)))
    return tuple(sp.radsimp(x / n) for x in v)

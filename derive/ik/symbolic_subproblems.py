"""Symbolic subproblems for the generated IK: vector helpers on tuples of
expressions, SP1/SP2/SP4 written into a Builder with (cos, sin) pairs and
selection guards (derive_ik.py's docstring lists the guards), the final atan2
(``_angle``, one atan2 node), and the Euler-form wrist."""
from __future__ import annotations

import sympy as sp

from .tolerances import CLAMP_TOL, DUP_TOL, FREE_TOL, NEAR_TOL, SING_TOL, WRIST_FREE_TOL, WRIST_SING_TOL
from .lattice import Max, Min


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
    return root, b.s(1 / (rho * Max(rho, sp.Abs(E))))


def _sp4_const(b, A, B, E, rho2, tag, disc=None):
    """A cos θ + B sin θ = E with constant A, B (ρ² = A² + B² > 0): both roots
    as (c, s) pairs, least-squares and double-root indicators.  ``disc``, if
    given, is ρ² − E² computed by the caller without cancellation."""
    rho = sp.sqrt(rho2)
    Ec = b.s(Max(Min(E, rho), -rho))
    if keeps_branches(b):
        root, inv = (_branch_root(b, E, rho, rho2 - E * E) if disc is None
                     else (b.s(sp.sqrt(Max(disc, 0))), 1 / rho2))
        roots = [(b.s((A * Ec - sg * B * root) * inv), b.s((B * Ec + sg * A * root) * inv)) for sg in (1, -1)]
        return roots, 0, 0, 0
    disc = b.s(rho2 - Ec * Ec) if disc is None else b.s(disc)
    root = b.s(sp.sqrt(Max(disc, 0)))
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
    rho2g = b.s(Max(rho2, FREE_TOL ** 0.5 * L2))
    rho = b.s(sp.sqrt(rho2g))
    Ec = b.s(Max(Min(E, rho), -rho))
    if keeps_branches(b):
        root, inv = _branch_root(b, E, rho, rho2g - E * E)
        roots = [(b.s(sp.Piecewise((1, free_cond), ((A * Ec - sg * B * root) * inv, True))),
                  b.s(sp.Piecewise((0, free_cond), ((B * Ec + sg * A * root) * inv, True)))) for sg in (1, -1)]
        return roots, 0, 0, 0, free
    disc = b.s(rho2g - Ec * Ec)
    root = b.s(sp.sqrt(Max(disc, 0)))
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
    inv = b.s(1 / sp.sqrt(Max(n2, FREE_TOL * L4)))  # finite either way: no branch
    c = b.s(sp.Piecewise((1, cond), (cp * inv, True)))
    s = b.s(sp.Piecewise((0, cond), (spp * inv, True)))
    return c, s, sing


def _sp2(b, k1, k2, x, y, xx, tol_scale, xx_is_yy=False):
    """R(k1, θ1) R(k2, θ2) x = y: z = R2 x = R1ᵀ y = α k1 + β k2 ± γ (k1 × k2)
    with k1·z = k1·y, k2·z = k2·x, |z|² = xx.  Returns the two z, LS and
    double-root indicators.  With ``xx_is_yy`` (|z|² = |y|²),
    γ² = |y − (k1·y) k1|² / |k1 × k2|² − β² is formed from the components of y
    across k1, without the cancellation of |y|² − (k1·y)² near axis 1."""
    kap = dot(k1, k2)
    n = cross(k1, k2)
    nn = sp.nsimplify(dot(n, n))
    a1, a2 = dot(k1, y), dot(k2, x)
    den = kap * kap - 1
    alpha = b.s((kap * a2 - a1) / den)
    beta = b.s((kap * a1 - a2) / den)
    if xx_is_yy:
        # |y|² = α² + β² + 2κ αβ + γ² nn and k1·y = α + κ β give γ² = |y⊥|² / nn − β²
        # (nn = 1 − κ²); y⊥ as statements: the Builder expands values, and |y⊥|²
        # expanded cancels to |y|² − (k1·y)²
        yp = b.vec(sub(y, scale(b.s(a1), k1)))
        g2 = b.s(dot(yp, yp) / nn - beta * beta) if kap != 0 else b.s((dot(yp, yp) - beta * beta) / nn)
    else:
        g2 = b.s((xx - alpha * alpha - beta * beta - 2 * kap * alpha * beta) / nn)
    if keeps_branches(b):  # beyond the fold: γ = ±sqrt|γ²|, the two starts on both sides
        gam = b.s(sp.sqrt(sp.Abs(g2)))
        zs = [b.vec(add(add(scale(alpha, k1), scale(beta, k2)), scale(sg * gam, n))) for sg in (1, -1)]
        return zs, 0, 0, 0
    gam = b.s(sp.sqrt(Max(g2, 0)))
    ls = b.s(ind(sp.StrictLessThan(g2, -CLAMP_TOL * tol_scale)))
    near = b.s(ind(sp.LessThan(g2, NEAR_TOL * tol_scale)))
    dup = b.s(ind(sp.LessThan(g2, DUP_TOL * tol_scale)))
    zs = []
    for sg in (1, -1):
        zs.append(b.vec(add(add(scale(alpha, k1), scale(beta, k2)), scale(sg * gam, n))))
    return zs, ls, near, dup


def _angle(b, c, s):
    """θ = atan2(s, c) in [-π, π], one node: the C printer spells it as the
    generated file's own branch-free atan2 (printers/c.py's ``atan2_source``),
    NumPy as np.arctan2.  (c, s) = (0, 0) is excluded by the callers (singular
    cases give (1, 0))."""
    return b.s(sp.atan2(s, c))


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
    inv = b.s(1 / Max(s5r, WRIST_FREE_TOL))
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
    s = b.s(2 / Max(n2, sp.Rational(1, 2)))  # |q|² is near 1 for every accepted pose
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


class Cbrt(sp.Function):
    """cbrt(x): the real cube root (C99 cbrt, np.cbrt); counted with the square roots."""
    nargs = 1


def _newton(b, f, fp, x, steps):
    """``steps`` guarded Newton steps on the polynomial ``f`` (highest degree first,
    numbers or expressions) from x; a step is taken only where it is small
    (|δ| <= 1e-3 (1 + |x|)) and the derivative is not 0."""
    for _ in range(steps):
        fx = b.s(sum(c * x ** (len(f) - 1 - i) for i, c in enumerate(f)))
        dx = b.s(sum(c * x ** (len(fp) - 1 - i) for i, c in enumerate(fp)))
        ok = sp.And(sp.StrictGreaterThan(sp.Abs(dx), 1e-300),
                    sp.LessThan(sp.Abs(fx), 1e-3 * (1 + sp.Abs(x)) * sp.Abs(dx)))
        x = b.s(sp.Piecewise((x - fx / sp.Piecewise((dx, sp.StrictGreaterThan(sp.Abs(dx), 1e-300)), (1, True)),
                              ok), (x, True)))
    return x


#: quartic roots: Newton steps on the cubic resolvent's root and on each root
QUARTIC_POLISH = 2
#: a quadratic discriminant of Ferrari's factors below -QUARTIC_REAL_TOL (relative
#: to B² + |C|) is a complex pair (the slot is not a root)
QUARTIC_REAL_TOL = 1e-9
#: a root where the quartic's derivative is below this (relative to its terms) is double
QUARTIC_NEAR_TOL = 1e-6
#: two real roots closer than this (relative to 1 + |t|) are one
QUARTIC_DUP_TOL = 1e-7


def _quartic(b, c):
    """The real roots of ``c0 t⁴ + c1 t³ + c2 t² + c3 t + c4`` (c0 away from 0,
    the caller's choice) by Ferrari's method, straight-line: the largest root
    of the resolvent cubic (Cardano with cbrt where it has one real root,
    the trigonometric form where three), QUARTIC_POLISH Newton steps on it,
    the two quadratic factors solved without cancellation, each root
    polished by QUARTIC_POLISH Newton steps on the quartic.  Returns four
    slots ``(t, real, near, dup)``: ``real`` 1 where the slot is a root (its
    factor's discriminant >= -QUARTIC_REAL_TOL, clamped), ``near`` 1 at a
    double root (the quartic's derivative below QUARTIC_NEAR_TOL relative to
    its terms; the root is then polished on the derivative), ``dup`` 1 where a real slot before it holds the same root
    (to QUARTIC_DUP_TOL)."""
    inv = b.s(1 / c[0])
    B, C, D, E = (b.s(x * inv) for x in c[1:])
    s = b.s(B / 4)
    p = b.s(C - 6 * s * s)
    q = b.s(D - 2 * C * s + 8 * s ** 3)
    r = b.s(E - D * s + C * s * s - 3 * s ** 4)
    # resolvent m³ + p m² + (p²/4 − r) m − q²/8 = 0, its largest root m >= 0
    b2, c3 = b.s(p * p / 4 - r), b.s(-q * q / 8)
    P = b.s(b2 - p * p / 3)
    Q = b.s(2 * p ** 3 / 27 - p * b2 / 3 + c3)
    disc = b.s(Q * Q / 4 + P ** 3 / 27)
    sq = b.s(sp.sqrt(Max(disc, 0)))
    u = b.s(Cbrt(-Q / 2 - CopySign(sq, Q)))
    ug = b.s(sp.Piecewise((u, sp.StrictGreaterThan(sp.Abs(u), 1e-300)), (1e-300, True)))
    y1 = b.s(u - P / (3 * ug))
    rr = b.s(sp.sqrt(Max(-P / 3, 0)))
    den = b.s(sp.Piecewise((P * rr, sp.StrictGreaterThan(sp.Abs(P * rr), 1e-300)), (-1e-300, True)))
    arg = b.s(Max(Min(3 * Q / (2 * den), 1), -1))
    y3 = b.s(2 * rr * sp.cos(sp.acos(arg) / 3))
    m = b.s(sp.Piecewise((y1, sp.StrictGreaterThan(disc, 0)), (y3, True)) - p / 3)
    m = _newton(b, (1, p, b2, c3), (3, 2 * p, b2), m, QUARTIC_POLISH)
    m = b.s(Max(m, 1e-300))
    w = b.s(sp.sqrt(2 * m))
    h = b.s(q / (2 * w))
    quart, dquart = (1, B, C, D, E), (4, 3 * B, 2 * C, D)
    out = []
    for sg in (-1, 1):
        Bq, Cq = sg * w, b.s(p / 2 + m - sg * h)  # y² + Bq y + Cq = 0
        Dq = b.s(Bq * Bq - 4 * Cq)
        real = b.s(ind(sp.GreaterThan(Dq, -QUARTIC_REAL_TOL * (Bq * Bq + sp.Abs(Cq)))))
        sqd = b.s(sp.sqrt(Max(Dq, 0)))
        ya = b.s(-(Bq + CopySign(sqd, Bq)) / 2)
        yb = b.s(sp.Piecewise((Cq / ya, sp.StrictGreaterThan(sp.Abs(ya), 1e-300)), (-Bq - ya, True)))
        for y in (ya, yb):
            t = _newton(b, quart, dquart, b.s(y - s), QUARTIC_POLISH)
            fp = b.s(sum(cf * t ** (3 - i) for i, cf in enumerate(dquart)))
            mag = b.s(sum(sp.Abs(cf) * sp.Abs(t) ** (3 - i) for i, cf in enumerate(dquart)))
            near = b.s(ind(sp.LessThan(sp.Abs(fp), QUARTIC_NEAR_TOL * mag)))
            # a double root is a simple root of the derivative: polished there (to round-off,
            # where Newton on the quartic stops ~√ε away)
            td = _newton(b, dquart, (12, 6 * B, 2 * C), t, QUARTIC_POLISH)
            t = b.s(sp.Piecewise((td, sp.GreaterThan(near, 1)), (t, True)))
            dup = 0
            for t0, real0, _, _ in out:
                dup = Max(dup, real0 * ind(sp.LessThan(sp.Abs(t - t0), QUARTIC_DUP_TOL * (1 + sp.Abs(t)))))
            out.append((t, real, near, b.s(dup)))
    return out


def _sp6_quartic_coeffs(G, f, g0):
    """(1 + t²)² (xᵀ G x − 2 fᵀx + g0) at x = ((1 − t²), 2t) / (1 + t²), highest first."""
    (g11, g12), (_, g22) = G
    f1, f2 = f
    return (g11 + 2 * f1 + g0, -4 * g12 - 4 * f2, -2 * g11 + 4 * g22 + 2 * g0, 4 * g12 - 4 * f2,
            g11 - 2 * f1 + g0)


#: Newton steps on SP6's two equations in (θ1, θ2) after the quartic (fixed)
SP6_POLISH = 2


def _rot_small(b, c, s, d):
    """(cos, sin) of θ − d from those of θ, for a small d (|d| <= 1e-3: the series to
    d⁴ and a renormalisation)."""
    cd, sd = 1 - d * d / 2 + d ** 4 / 24, d - d ** 3 / 6
    c2, s2 = c * cd + s * sd, s * cd - c * sd
    n = b.s(1 / sp.sqrt(c2 * c2 + s2 * s2))
    return b.s(c2 * n), b.s(s2 * n)


def _sp6_polish(b, A, Bm, e, c1, s1, c2, s2):
    """SP6_POLISH Newton steps on ``A x1 + B x2 = e`` in (θ1, θ2) (the elimination
    through B⁻¹ loses digits where B is ill-conditioned); a step is taken only
    where the Jacobian is regular and the step small (<= 1e-3 rad)."""
    for _ in range(SP6_POLISH):
        f = [b.s(A[i][0] * c1 + A[i][1] * s1 + Bm[i][0] * c2 + Bm[i][1] * s2 - e[i]) for i in range(2)]
        j = [[b.s(-A[i][0] * s1 + A[i][1] * c1), b.s(-Bm[i][0] * s2 + Bm[i][1] * c2)] for i in range(2)]
        det = b.s(j[0][0] * j[1][1] - j[0][1] * j[1][0])
        mag = b.s(sp.Abs(j[0][0] * j[1][1]) + sp.Abs(j[0][1] * j[1][0]))
        regular = sp.StrictGreaterThan(sp.Abs(det), 1e-12 * mag)
        inv = b.s(1 / sp.Piecewise((det, regular), (1, True)))
        d1 = b.s((j[1][1] * f[0] - j[0][1] * f[1]) * inv)
        d2 = b.s((j[0][0] * f[1] - j[1][0] * f[0]) * inv)
        ok = sp.And(regular, sp.LessThan(sp.Abs(d1), 1e-3), sp.LessThan(sp.Abs(d2), 1e-3))
        d1, d2 = b.s(sp.Piecewise((d1, ok), (0, True))), b.s(sp.Piecewise((d2, ok), (0, True)))
        c1, s1 = _rot_small(b, c1, s1, d1)
        c2, s2 = _rot_small(b, c2, s2, d2)
    return c1, s1, c2, s2


def _sp6(b, A, e, Binv, Bm, free=None):
    """SP6 with the θ2 coefficients constant: ``A x1 + B x2 = e`` for unit
    ``x1 = (cos θ1, sin θ1)``, ``x2 = (cos θ2, sin θ2)``, ``A`` (2x2, rows) and
    ``e`` expressions, ``Binv`` = B⁻¹ numbers.  x2 = g − F x1 (F = B⁻¹A,
    g = B⁻¹e) and ‖x2‖² = 1 is a conic on the unit circle: a quartic in
    t = tan((θ1 − φ0)/2), with φ0 = 0 or π/2, the one whose leading
    coefficient is the larger fraction of the coefficients' sum (a root at
    θ1 = φ0 + π is at t = ∞); each root polished by :func:`_sp6_polish`
    (``Bm`` = B).  Returns four slots (c1, s1, c2, s2, real, near, dup)
    (see :func:`_quartic`).  ``free`` (a condition, optional): θ1 does not enter
    the equations (A = 0): the quartic is replaced by one with the fixed roots
    ±1, ±2 (finite slots), slot 1 is θ1 = 0 (real, the representative), the others
    not real."""
    F = [[b.s(sum(Binv[i][j] * A[j][l] for j in range(2))) for l in range(2)] for i in range(2)]
    g = [b.s(sum(Binv[i][j] * e[j] for j in range(2))) for i in range(2)]
    G = [[b.s(F[0][i] * F[0][j] + F[1][i] * F[1][j]) for j in range(2)] for i in range(2)]
    f = [b.s(F[0][i] * g[0] + F[1][i] * g[1]) for i in range(2)]
    g0 = b.s(g[0] * g[0] + g[1] * g[1] - 1)
    c0 = [b.s(x) for x in _sp6_quartic_coeffs(G, f, g0)]
    # x = J x' (a quarter turn): G' = Jᵀ G J, f' = Jᵀ f
    c1 = [b.s(x) for x in _sp6_quartic_coeffs(((G[1][1], -G[0][1]), (-G[0][1], G[0][0])), (f[1], -f[0]), g0)]
    n0, n1 = b.s(sum(sp.Abs(x) for x in c0)), b.s(sum(sp.Abs(x) for x in c1))
    turn = sp.StrictGreaterThan(sp.Abs(c1[0]) * n0, sp.Abs(c0[0]) * n1)
    cs = [b.s(sp.Piecewise((y, turn), (x, True))) for x, y in zip(c0, c1)]
    if free is not None:  # (t² − 1)(t² − 4): finite roots where the quartic vanishes
        cs = [b.s(sp.Piecewise((y, free), (x, True))) for x, y in zip(cs, (1, 0, -5, 0, 4))]
    out = []
    for i, (t, real, near, dup) in enumerate(_quartic(b, cs)):
        d = b.s(1 / (1 + t * t))
        xc, xs = b.s((1 - t * t) * d), b.s(2 * t * d)
        cc = b.s(sp.Piecewise((-xs, turn), (xc, True)))
        ss = b.s(sp.Piecewise((xc, turn), (xs, True)))
        if free is not None:
            cc, ss = b.s(sp.Piecewise((1, free), (cc, True))), b.s(sp.Piecewise((0, free), (ss, True)))
            real = b.s(sp.Piecewise((1 if i == 0 else 0, free), (real, True)))
            near, dup = b.s(sp.Piecewise((0, free), (near, True))), b.s(sp.Piecewise((0, free), (dup, True)))
        y0 = b.s(g[0] - F[0][0] * cc - F[0][1] * ss)
        y1 = b.s(g[1] - F[1][0] * cc - F[1][1] * ss)
        ny = b.s(1 / sp.sqrt(Max(y0 * y0 + y1 * y1, 1e-300)))
        out.append(_sp6_polish(b, A, Bm, e, cc, ss, b.s(y0 * ny), b.s(y1 * ny)) + (real, near, dup))
    return out


#: SP5: θ1 is free where p1's distance from axis 1 is below SP5_FREE_TOL · L
#: (the representative θ1 = 0), flagged singular below SP5_SING_TOL · L
SP5_FREE_TOL = 1e-12
SP5_SING_TOL = 1e-9


def _circle(c0, k, p):
    """(c, a, b) with c0 + R(k, θ) p = c + a cos θ + b sin θ."""
    kp = dot(k, p)
    return add(c0, scale(kp, k)), sub(p, scale(kp, k)), cross(k, p)


def _sp5(b, p0, p1, p2, p3, k1, k2, k3, L, L4):
    """SP5 ``p0 + R(k1, θ1) p1 = R(k2, θ2)(p2 + R(k3, θ3) p3)`` with the right-hand
    circle constant (p2, p3, k1, k2, k3 numbers; p0, p1 expressions: the
    spherical family's case).  The common point has the same height along k2
    and the same norm on both sides (R(k2, θ2) keeps both), two equations
    linear in u = (cos θ1, sin θ1) and v = (cos θ3, sin θ3): with the circles
    c + a cos θ + b sin θ (|a| = |b|, a ⟂ b)

        ``A u + B v = e``,  A = [[k2·a1, k2·b1], [2 c1·a1, 2 c1·b1]],
        B = −[[k2·a3, k2·b3], [2 c3·a3, 2 c3·b3]],
        e = (k2·c3 − k2·c1, |c3|² + |a3|² − |c1|² − |a1|²),

    SP6 with constant B (:func:`_sp6`: a quartic in the half-angle tangent of
    θ1, Ferrari straight-line, each root polished by Newton steps on these two
    equations), then θ2 by SP1 (R(k2, θ2) y = x).  B must be invertible (the
    caller checks: circle 3's height and norm independent).  Where |a1| <=
    SP5_FREE_TOL L (p1 on axis 1) θ1 is free: θ1 = 0, flagged singular (below
    SP5_SING_TOL L).  Returns four slots ``((c1, s1), (c2, s2), (c3, s3), real,
    near, dup, sing)`` (see :func:`_quartic`; sing: θ1 or θ2 singular)."""
    c1v, a1, b1 = _circle(p0, k1, b.vec(p1))
    c1v = b.vec(c1v)
    a1, b1 = b.vec(a1), b.vec(b1)
    c3v, a3, b3 = (tuple(sp.nsimplify(x) for x in v) for v in _circle(p2, k3, p3))
    Bm = sp.Matrix([[dot(k2, a3), dot(k2, b3)], [2 * dot(c3v, a3), 2 * dot(c3v, b3)]]).applyfunc(
        lambda x: -sp.nsimplify(x))
    if abs(float(Bm.det())) <= 1e-12 * float(max(abs(x) for x in Bm)) ** 2:
        raise ValueError("sp5: the height and norm of the constant circle are dependent (B singular)")
    Binv = Bm.inv().applyfunc(sp.nsimplify)
    A = [[b.s(dot(k2, a1)), b.s(dot(k2, b1))], [b.s(2 * dot(c1v, a1)), b.s(2 * dot(c1v, b1))]]
    aa1 = b.s(dot(a1, a1))
    e = [b.s(sp.nsimplify(dot(k2, c3v)) - dot(k2, c1v)),
         b.s(sp.nsimplify(dot(c3v, c3v) + dot(a3, a3)) - dot(c1v, c1v) - aa1)]
    free = sp.LessThan(aa1, SP5_FREE_TOL ** 2 * L * L)
    sing1 = b.s(ind(sp.LessThan(aa1, SP5_SING_TOL ** 2 * L * L)))
    slots = _sp6(b, A, e, [[Binv[0, 0], Binv[0, 1]], [Binv[1, 0], Binv[1, 1]]],
                 [[Bm[0, 0], Bm[0, 1]], [Bm[1, 0], Bm[1, 1]]], free)
    out = []
    for c1, s1, c3, s3, real, near, dup in slots:
        x = b.vec(add(add(c1v, scale(c1, a1)), scale(s1, b1)))
        y = tuple(c3v[i] + a3[i] * c3 + b3[i] * s3 for i in range(3))
        c2, s2, sing2 = _sp1(b, k2, y, x, L4)
        out.append(((c1, s1), (c2, s2), (c3, s3), real, near, dup, b.s(Max(sing1, sing2))))
    return out

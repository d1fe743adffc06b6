"""Paden–Kahan subproblems SP1–SP4 in IK-Geo form: the numeric reference.

Plain NumPy on float64 scalars and 3-vectors.  Every axis ``k`` (and ``k1``,
``k2``) is a unit vector through the origin: a caller with an axis through a
point ``r`` subtracts ``r`` from its points first.  ``R(k, θ)`` is the rotation
by ``θ`` about ``k`` (Rodrigues, right hand, active).

Every function returns a list of solutions, each with a flag:

``"exact"``
    the angles satisfy the equation (to round-off, see the tolerances below).
``"least_squares"``
    the equation has no exact solution; the angles minimise its residual
    (the quantity named in each function's doc).  Where the residual is the
    same for a whole continuum of angles the representative is the one with
    the free angle 0.
``"singular"``
    the solution set is degenerate and the returned angles satisfy the
    equation: either a continuum (a point on the axis, parallel axes: every
    θ, or every θ1 − ±θ2, solves it; the representative sets the free angle
    to 0) or a double root (tangency: the two solutions of SP2/SP3/SP4 have
    merged into the one returned).

Solution counts: SP1 one; SP2, SP3, SP4 two exact, one singular (tangent),
or one least-squares.  Angles are wrapped to [-π, π].

Numerical rules: no division by a quantity that can be zero (each divisor is
tested against a tolerance first); ``acos`` arguments are clamped to [-1, 1]
and a clamp by more than :data:`CLAMP_TOL` is reported as least squares.
"""
from __future__ import annotations

import contextlib
import contextvars
import math

import numpy as np

EXACT = "exact"
LEAST_SQUARES = "least_squares"
SINGULAR = "singular"
FLAGS = (EXACT, LEAST_SQUARES, SINGULAR)

#: Relative: a length below ZERO_TOL times the problem's scale (the norms of
#: its points) counts as zero: a point on an axis, parallel axes.
ZERO_TOL = 1e-12
#: Relative: a double root.  Where the ``acos`` argument ``x`` of SP3/SP4 is
#: near ±1 (or the circles of SP2 nearly touch), the two roots are merged into
#: one (flagged singular, ``x`` clamped to ±1) when the merged root's residual
#: is within CLAMP_TOL: SP4 ``||x| − 1| <= CLAMP_TOL``; SP3 the distance error
#: relative to ``‖p1‖ + ‖p2‖``; SP2 the unit-vector residual.  ``|x| > 1``
#: beyond that is no round-off: clamped and flagged least squares.
CLAMP_TOL = 1e-12
#: Relative: a residual below RESIDUAL_TOL times the problem's scale is zero
#: (SP1 and SP2 exactness, consistency of a degenerate case).
RESIDUAL_TOL = 1e-10

_TWO_PI = 2.0 * math.pi
# |x| this close to 1 (SP3/SP4), or γ² this small (SP2), is tested as a
# possible double root, by its residual
_MERGE_WINDOW = 1e-6


def wrap(theta: float) -> float:
    """θ mod 2π in [-π, π]."""
    return math.remainder(float(theta), _TWO_PI)


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _dot(a, b) -> float:
    return float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def _norm(a) -> float:
    return math.sqrt(_dot(a, a))


def rot(k, theta: float) -> np.ndarray:
    """R(k, θ) = I + sin θ [k] + (1 - cos θ) [k]² for a unit axis k."""
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = float(k[0]), float(k[1]), float(k[2])
    v = 1.0 - c
    return np.array([
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [x * y * v + z * s, c + y * y * v, y * z * v - x * s],
        [x * z * v - y * s, y * z * v + x * s, c + z * z * v],
    ])


def _rotate(k, theta: float, p) -> np.ndarray:
    """R(k, θ) p by Rodrigues' formula on the vector."""
    c, s = math.cos(theta), math.sin(theta)
    kxp = _cross(k, p)
    return p * c + kxp * s + k * (_dot(k, p) * (1.0 - c))


# ---------------------------------------------------------------------------
# SP1

def sp1(k, p1, p2) -> list:
    """SP1: θ with ``R(k, θ) p1 = p2``.  Returns ``[(θ, flag)]``.

    Exact when ``‖p1‖ = ‖p2‖`` and ``kᵀp1 = kᵀp2`` (to RESIDUAL_TOL relative);
    otherwise the least-squares θ, which minimises ``‖R(k, θ) p1 − p2‖`` (it
    aligns the components of p1 and p2 perpendicular to k).  If p1 is on the
    axis every θ gives the same residual: θ = 0, flagged singular when
    ``p1 = p2``, least squares otherwise.  If p2 is on the axis but p1 is not,
    the residual is again the same for every θ: θ = 0, least squares.
    """
    k = np.asarray(k, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    p2 = np.asarray(p2, dtype=float)
    scale = max(_norm(p1), _norm(p2))
    kxp = _cross(k, p1)  # = k × p1_perp, |kxp| = |p1_perp|
    tol = RESIDUAL_TOL * scale
    if _norm(kxp) <= ZERO_TOL * scale:
        flag = SINGULAR if _norm(p1 - p2) <= tol else LEAST_SQUARES
        return [(0.0, flag)]
    p1_perp = p1 - k * _dot(k, p1)
    p2_perp = p2 - k * _dot(k, p2)
    # R p1 = k kᵀp1 + cos θ p1_perp + sin θ (k × p1); maximise p2ᵀ R p1.  The dots are taken
    # with p2's part across k: with p1, p2 nearly along k the parallel parts would swamp them
    y, x = _dot(kxp, p2_perp), _dot(p1_perp, p2_perp)
    if math.hypot(x, y) <= ZERO_TOL * scale * _norm(kxp):
        theta = 0.0  # p2 on the axis, p1 not: the residual is the same for every θ
    else:
        theta = math.atan2(y, x)
    res = _norm(_rotate(k, theta, p1) - p2)
    return [(wrap(theta), EXACT if res <= tol else LEAST_SQUARES)]


# ---------------------------------------------------------------------------
# keeping both branches (near-ideal arms: the ideal arm's roots start a polish)

_KEEP = contextvars.ContextVar("keep_branches", default=False)


@contextlib.contextmanager
def keeping_branches():
    """Within it, a clamped SP4/SP3/SP2 returns both branches (least squares)
    as the generated code of a near-ideal arm's ideal arm starts them
    (symbolic_subproblems.keeps_branches): SP4 θ0 ± acos(1 / |x|), SP2
    v0 ± sqrt|γ²| (k1 × k2), so that the polish on the true arm can reach
    both of its solutions."""
    token = _KEEP.set(True)
    try:
        yield
    finally:
        _KEEP.reset(token)


# ---------------------------------------------------------------------------
# SP4 (SP3 reduces to it)

def _sp4(h, k, p, d: float, residual=None) -> list:
    # hᵀ R p = hᵀ(k kᵀp) + cos θ hᵀ p_perp + sin θ hᵀ(k × p) = ρ cos(θ − φ) + hᵀk kᵀp.
    # ``residual(θ)``, if given, measures a merged double root in the caller's
    # terms (SP3: |distance − d| / scale); by default it is |x| − 1 (SP4's own).
    kp = _dot(k, p)
    p_perp = p - k * kp
    a = _dot(h, p_perp)
    b = _dot(h, _cross(k, p))
    c = d - _dot(h, k) * kp
    rho = math.hypot(a, b)  # = |h_perp| |p_perp|
    scale = _norm(h) * _norm(p)
    if rho <= ZERO_TOL * scale:
        # h ∥ k or p ∥ k: hᵀ R p = hᵀk kᵀp for every θ
        flag = SINGULAR if abs(c) <= RESIDUAL_TOL * max(scale, abs(d)) else LEAST_SQUARES
        return [(0.0, flag)]
    phi = math.atan2(b, a)
    x = c / rho
    ax = abs(x)
    if ax >= 1.0 - _MERGE_WINDOW:
        theta = wrap(phi if x > 0 else phi + math.pi)  # acos(clamp(x)) = 0 or π
        r = abs(ax - 1.0) if residual is None else residual(theta)
        if r <= CLAMP_TOL:
            return [(theta, SINGULAR)]  # a double root (or a clamp within round-off)
        if ax >= 1.0 and _KEEP.get():
            delta = math.acos(1.0 / ax)
            return [(wrap(theta - delta), LEAST_SQUARES), (wrap(theta + delta), LEAST_SQUARES)]
        if ax >= 1.0:
            return [(theta, LEAST_SQUARES)]  # clamped beyond round-off
    alpha = math.acos(x)
    return [(wrap(phi - alpha), EXACT), (wrap(phi + alpha), EXACT)]


def sp4(h, k, p, d: float) -> list:
    """SP4: θ with ``hᵀ R(k, θ) p = d``.  Returns ``[(θ, flag), …]``.

    ``h`` need not be unit (SP3 calls it with ``h = p2``).  With
    ``hᵀR(k, θ)p = ρ cos(θ − φ) + (hᵀk)(kᵀp)``: two exact solutions
    ``φ ± acos(x)`` for ``|x| < 1``, ``x = (d − (hᵀk)(kᵀp)) / ρ``; one singular
    (tangent) for ``|x| = 1``; one least-squares θ (``φ`` or ``φ + π``,
    minimising ``|hᵀR(k, θ)p − d|``) for ``|x| > 1``.  If ``ρ = 0`` (h or p
    along k) the left side does not depend on θ: θ = 0, singular if it equals
    d, least squares otherwise.
    """
    return _sp4(np.asarray(h, dtype=float), np.asarray(k, dtype=float),
                np.asarray(p, dtype=float), float(d))


def sp3(k, p1, p2, d: float) -> list:
    """SP3: θ with ``‖R(k, θ) p1 − p2‖ = d`` (``d >= 0``).  Returns ``[(θ, flag), …]``.

    Squaring, ``p2ᵀ R(k, θ) p1 = (‖p1‖² + ‖p2‖² − d²) / 2``: SP4 with ``h = p2``.
    Two exact, one singular (tangent: d is the largest or smallest distance
    reachable, to CLAMP_TOL in distance — not in the squared form, which would
    be lax for a small d) or one least-squares θ, which minimises ``|‖R p1 − p2‖ − d|``
    (the reachable distance nearest to d).  If p1 or p2 is on the axis the
    distance does not depend on θ: θ = 0, singular or least squares.
    """
    d = float(d)
    if d < 0:
        raise ValueError(f"sp3: distance d = {d} is negative")
    k = np.asarray(k, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    p2 = np.asarray(p2, dtype=float)
    scale = max(_norm(p1) + _norm(p2), d)

    def residual(theta):  # a merged root, as a distance error relative to the scale
        return abs(_norm(_rotate(k, theta, p1) - p2) - d) / scale

    return _sp4(p2, k, p1, 0.5 * (_dot(p1, p1) + _dot(p2, p2) - d * d), residual)


# ---------------------------------------------------------------------------
# SP2

def sp2(k1, k2, p1, p2) -> list:
    """SP2: (θ1, θ2) with ``R(k1, θ1) p1 = R(k2, θ2) p2``.  Returns ``[((θ1, θ2), flag), …]``.

    The common vector ``v`` lies on the circle of p1 about k1 and on that of
    p2 about k2 (on unit vectors): ``v = α k1 + β k2 ± γ (k1 × k2)`` from
    ``k1ᵀv = k1ᵀp1``, ``k2ᵀv = k2ᵀp2``, ``‖v‖ = 1``; then θ1, θ2 are SP1
    ``R(k1, θ1) p1 = v`` and ``R(k2, θ2) p2 = v``.  Two exact pairs, one
    singular (tangent circles: the merged pair's residual is within
    CLAMP_TOL), or one least-squares pair minimising
    ``‖R(k1, θ1) p1 − R(k2, θ2) p2‖`` (also the result when ``‖p1‖ ≠ ‖p2‖``:
    the angles are those of the unit vectors).

    Singular cases (a continuum of solutions, representative given):
    - ``k1 ∥ k2`` (``k2 = s k1``): only ``θ1 − s θ2`` is determined; θ2 = 0.
    - p1 on axis k1: θ1 is free, θ1 = 0 and θ2 from SP1; likewise p2 on k2.
    - p1 = p2 = 0: everything solves it, (0, 0).
    Each is flagged singular if the representative solves the equation and
    least squares otherwise.
    """
    k1 = np.asarray(k1, dtype=float)
    k2 = np.asarray(k2, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    p2 = np.asarray(p2, dtype=float)
    n1, n2 = _norm(p1), _norm(p2)
    scale = max(n1, n2)
    tol = RESIDUAL_TOL * scale
    zero = ZERO_TOL * scale

    def finish(t1, t2, flag):
        if flag != LEAST_SQUARES and _norm(_rotate(k1, t1, p1) - _rotate(k2, t2, p2)) > tol:
            flag = LEAST_SQUARES
        return ((wrap(t1), wrap(t2)), flag)

    if n1 <= zero or n2 <= zero:  # includes scale == 0
        return [finish(0.0, 0.0, SINGULAR)]
    if _norm(_cross(k1, k2)) <= ZERO_TOL:
        # k2 = s k1: R(k2, θ2) = R(k1, s θ2), so R(k1, θ1 − s θ2) p1 = p2
        (t, f), = sp1(k1, p1, p2)
        return [finish(t, 0.0, LEAST_SQUARES if f == LEAST_SQUARES else SINGULAR)]
    on1 = _norm(_cross(k1, p1)) <= zero
    on2 = _norm(_cross(k2, p2)) <= zero
    if on1 and on2:
        return [finish(0.0, 0.0, SINGULAR)]
    if on1:  # R(k1, θ1) p1 = p1: R(k2, θ2) p2 = p1
        (t2, f), = sp1(k2, p2, p1)
        return [finish(0.0, t2, LEAST_SQUARES if f == LEAST_SQUARES else SINGULAR)]
    if on2:
        (t1, f), = sp1(k1, p1, p2)
        return [finish(t1, 0.0, LEAST_SQUARES if f == LEAST_SQUARES else SINGULAR)]

    u1, u2 = p1 / n1, p2 / n2
    norms_match = abs(n1 - n2) <= tol
    # v = α k1 + β k2 ± γ (k1 × k2) with k1ᵀv = a1, k2ᵀv = a2, ‖v‖ = 1 (Paden–Kahan):
    # γ² s⁴ = s² r2² − (a1 − c a2)² = s² r1² − (a2 − c a1)², r_i the circles' radii.
    # The form with the smaller radius keeps full precision when that circle
    # shrinks to a point (near the singular case above): no 1 − cos² cancellation.
    c = _dot(k1, k2)
    n = _cross(k1, k2)
    s2 = _dot(n, n)  # > ZERO_TOL² here
    a1, a2 = _dot(k1, u1), _dot(k2, u2)
    r1, r2 = _norm(u1 - k1 * a1), _norm(u2 - k2 * a2)
    e1, e2 = a1 - c * a2, a2 - c * a1
    N = s2 * r2 * r2 - e1 * e1 if r2 <= r1 else s2 * r1 * r1 - e2 * e2
    v0 = k1 * (e1 / s2) + k2 * (e2 / s2)

    def pair(v):
        t1, t2 = sp1(k1, u1, v)[0][0], sp1(k2, u2, v)[0][0]
        return t1, t2, _norm(_rotate(k1, t1, u1) - _rotate(k2, t2, u2))

    if N <= _MERGE_WINDOW * s2 * s2:  # γ² <= window: the circles may touch at v0
        t1, t2, r0 = pair(v0)
        if r0 <= CLAMP_TOL:  # they do: a double root
            return [finish(t1, t2, SINGULAR if norms_match else LEAST_SQUARES)]
    if N > 0.0 or _KEEP.get():
        g = math.sqrt(abs(N)) / s2
        out = []
        for sign in (-1.0, 1.0):
            t1, t2, _ = pair(v0 + n * (sign * g))
            out.append(finish(t1, t2, EXACT if norms_match else LEAST_SQUARES))
        return out
    # circles apart: the closest pair lies in the plane of k1 and k2, at one of
    # the two in-plane points of circle 1 (the extremes φ, φ + π of k2ᵀR(k1, θ1)u1)
    phi = math.atan2(_dot(k2, _cross(k1, u1)), _dot(k2, u1 - k1 * a1))
    best = None
    for t1 in (phi, phi + math.pi):
        v = _rotate(k1, t1, u1)
        t2 = sp1(k2, u2, v)[0][0]
        r = _norm(v - _rotate(k2, t2, u2))
        if best is None or r < best[0]:
            best = (r, t1, t2)
    return [finish(best[1], best[2], LEAST_SQUARES)]


# ---------------------------------------------------------------------------
# polynomial roots in closed form (for SP5), fixed steps only

#: Newton steps that polish each closed-form root (fixed: no input-dependent loop)
POLISH_STEPS = 3
#: Relative: roots of the (normalised) quartic closer than this are one double
#: root (merged, flagged); a quadratic discriminant within its square of 0 is
#: clamped to 0 (roots that close cannot be told apart in double precision).
ROOT_MERGE_TOL = 1e-7
#: Relative: a complex pair whose quadratic discriminant is this close to 0 is
#: kept as a candidate double root (a double root perturbed by round-off);
#: SP5 keeps it only if it solves the equation.
NEAR_REAL_TOL = 1e-9


def _polish(coeffs, x: float) -> float:
    """POLISH_STEPS Newton steps on the polynomial (highest degree first);
    a step is skipped where the derivative vanishes (a double root)."""
    d = np.polyder(coeffs)
    for _ in range(POLISH_STEPS):
        f, fp = float(np.polyval(coeffs, x)), float(np.polyval(d, x))
        if abs(fp) > 1e-300 and math.isfinite(f / fp):
            step = f / fp
            if abs(step) <= 1e-3 * (1.0 + abs(x)):  # a Newton step never leaves its root's basin
                x -= step
    return x


def _cubic_largest_root(a: float, b: float, c: float) -> float:
    """The largest real root of t³ + a t² + b t + c (Cardano / trigonometric)."""
    p = b - a * a / 3.0
    q = 2.0 * a ** 3 / 27.0 - a * b / 3.0 + c
    disc = (q / 2.0) ** 2 + (p / 3.0) ** 3
    if disc > 0.0:  # one real root
        sq = math.sqrt(disc)
        u = -q / 2.0 + (sq if q <= 0 else -sq)
        cu = math.copysign(abs(u) ** (1.0 / 3.0), u)
        t = cu - p / (3.0 * cu) if cu != 0.0 else 0.0
    elif p == 0.0:
        t = 0.0
    else:  # three real roots: the largest is k = 0
        r = math.sqrt(-p / 3.0)
        arg = max(-1.0, min(1.0, (3.0 * q / (2.0 * p)) / r))
        t = 2.0 * r * math.cos(math.acos(arg) / 3.0)
    return t - a / 3.0


def quartic_real_roots(coeffs) -> list:
    """The real roots of ``c0 z⁴ + c1 z³ + c2 z² + c3 z + c4`` (c0 ≠ 0), each
    as ``(z, double)``: Ferrari's method (the largest root of the resolvent
    cubic, then two quadratics), every root polished by POLISH_STEPS Newton
    steps on the quartic; a quadratic discriminant within ROOT_MERGE_TOL of 0
    (relative) is clamped to 0 and its root reported once with ``double``
    True, as are two roots that agree to ROOT_MERGE_TOL.  Sorted."""
    c = np.asarray(coeffs, dtype=float)
    if c.shape != (5,) or c[0] == 0.0 or not np.all(np.isfinite(c)):
        raise ValueError("quartic_real_roots: 5 finite coefficients with c0 != 0")
    mono = c / c[0]
    # scale z = λ t so that the monic coefficients are O(1)
    lam = max(abs(mono[i]) ** (1.0 / i) for i in range(1, 5)) or 1.0
    b, cc, d, e = (mono[i] / lam ** i for i in range(1, 5))
    s = b / 4.0  # t = y − s
    p = cc - 6.0 * s * s
    q = d - 2.0 * cc * s + 8.0 * s ** 3
    r = e - d * s + cc * s * s - 3.0 * s ** 4
    cand = []  # (y, double)

    def quad(B, C):  # y² + B y + C = 0
        D = B * B - 4.0 * C
        scale = max(B * B, abs(C), 1e-300)
        if D < -NEAR_REAL_TOL * scale:
            return
        if D <= ROOT_MERGE_TOL ** 2 * scale:  # a double root, or a pair within round-off of one
            cand.append((-B / 2.0, True))
            return
        sq = math.sqrt(D)
        y1 = -(B + math.copysign(sq, B)) / 2.0  # no cancellation; the other from the product
        cand.append((y1, False))
        cand.append((C / y1 if y1 != 0.0 else -B - y1, False))

    if abs(q) <= 1e-14 * max(1.0, abs(p), abs(r)):  # biquadratic: y² = w
        ws = []
        D = p * p - 4.0 * r
        scale = max(p * p, abs(r), 1e-300)
        if D >= -ROOT_MERGE_TOL ** 2 * scale:
            sq = math.sqrt(max(D, 0.0))
            ws = [(-p + sq) / 2.0, (-p - sq) / 2.0] if D > ROOT_MERGE_TOL ** 2 * scale else [-p / 2.0]
        for w in ws:
            if w > ROOT_MERGE_TOL * max(1.0, abs(p)):
                cand += [(math.sqrt(w), False), (-math.sqrt(w), False)]
            elif w >= -ROOT_MERGE_TOL * max(1.0, abs(p)):
                cand.append((0.0, True))
    else:
        # (y² + p/2 + m)² = 2m (y − q / (4m))² for the resolvent root m > 0:
        # m³ + p m² + (p²/4 − r) m − q²/8 = 0
        m = _cubic_largest_root(p, p * p / 4.0 - r, -q * q / 8.0)
        m = _polish(np.array([1.0, p, p * p / 4.0 - r, -q * q / 8.0]), m)
        m = max(m, 1e-300)
        w = math.sqrt(2.0 * m)
        quad(-w, p / 2.0 + m + q / (2.0 * w))
        quad(w, p / 2.0 + m - q / (2.0 * w))
    poly = np.array([1.0, b, cc, d, e])
    roots = sorted((_polish(poly, y - s), dbl) for y, dbl in cand)
    out = []
    for t, dbl in roots:
        if out and abs(t - out[-1][0]) <= ROOT_MERGE_TOL * max(1.0, abs(t)):
            out[-1] = (0.5 * (out[-1][0] + t), True)
        else:
            out.append((t, dbl))
    # a double root is a simple root of the derivative: polished there
    dpoly = np.polyder(poly)
    return [((_polish(dpoly, t) if dbl else t) * lam, dbl) for t, dbl in out]


# ---------------------------------------------------------------------------
# SP5

def _dot2(a, b) -> float:
    return float(a[0] * b[0] + a[1] * b[1])


def sp5(p0, p1, p2, p3, k1, k2, k3) -> list:
    """SP5: (θ1, θ2, θ3) with ``p0 + R(k1, θ1) p1 = R(k2, θ2) (p2 + R(k3, θ3) p3)``.
    Returns ``[((θ1, θ2, θ3), flag), …]``, up to 4.

    The common point has the same height ``z`` along k2 and the same norm on
    both sides (R(k2, ·) keeps both).  On circle 1, ``x = c1 + A1 u`` with
    ``u = (cos θ1, sin θ1)``: ``z = α1 + β1ᵀu`` fixes u up to the sign of a
    square root, and then ``‖x‖² = P1(z) ± S1 √(‖β1‖² − (z − α1)²)``; likewise
    circle 3.  Equal norms, squared twice, is a quartic in z (IK-Geo's
    construction); its real roots (:func:`quartic_real_roots`) each give the
    sign pair with the smaller norm mismatch, then θ2 by SP1.  Flags: exact
    when the equation holds to RESIDUAL_TOL (relative), singular for a double
    root of the quartic, least squares otherwise.  No real root: [].
    Requires circles 1 and 3 to change height along k2 (k1 ∦ k2, p1 off axis
    1; k3 ∦ k2, p3 off axis 3): ValueError otherwise.
    """
    p0, p1, p2, p3, k1, k2, k3 = (np.asarray(v, dtype=float) for v in (p0, p1, p2, p3, k1, k2, k3))
    scale = max(_norm(p0) + _norm(p1), _norm(p2) + _norm(p3), 1e-300)

    def circle(c0, k, p):
        c = c0 + k * _dot(k, p)
        a, b = p - k * _dot(k, p), _cross(k, p)
        alpha = _dot(k2, c)
        beta = np.array([_dot(k2, a), _dot(k2, b)])
        gamma = _dot(c, c) + _dot(a, a)
        delta = 2.0 * np.array([_dot(c, a), _dot(c, b)])
        return c, a, b, alpha, beta, gamma, delta

    C1, C3 = circle(p0, k1, p1), circle(p2, k3, p3)
    for name, C in (("1", C1), ("3", C3)):
        if _dot2(C[4], C[4]) <= (ZERO_TOL * scale) ** 2:
            raise ValueError(f"sp5: circle {name} does not change its height along k2")

    def parts(C):
        """n(z) = P(z) ± S √R(z): P, R as polynomials in z, S a number."""
        _, _, _, alpha, beta, gamma, delta = C
        bb = _dot2(beta, beta)
        J = np.array([-beta[1], beta[0]])
        P = np.array([_dot2(delta, beta) / bb, gamma - alpha * _dot2(delta, beta) / bb])
        S = _dot2(delta, J) / bb
        R = np.array([-1.0, 2.0 * alpha, bb - alpha * alpha])
        return P, S, R

    P1, S1, R1 = parts(C1)
    P3, S3, R3 = parts(C3)
    D = np.polysub(P1, P3)
    A, B = S1 * S1 * R1, S3 * S3 * R3
    E = np.polysub(np.polymul(D, D), np.polyadd(A, B))
    quart = np.polysub(np.polymul(E, E), 4.0 * np.polymul(A, B))
    quart = np.concatenate([np.zeros(5 - len(quart)), quart])
    if abs(quart[0]) <= 1e-14 * float(np.max(np.abs(quart))):
        raise ValueError("sp5: degenerate quartic (leading coefficient vanishes)")

    def point(C, z, sg):
        c, a, b, alpha, beta, _, _ = C
        bb = _dot2(beta, beta)
        h = z - alpha
        root = math.sqrt(max(bb - h * h, 0.0))
        J = np.array([-beta[1], beta[0]])
        u = (h * beta + sg * root * J) / bb
        return u, c + a * u[0] + b * u[1]

    def g(z, s1, s3):
        """n1 − n3 on the branch (s1, s3) and its derivative in z."""
        val, der = np.polyval(D, z), D[0]
        for sg, S, R in ((s1, S1, R1), (-s3, S3, R3)):
            rr = max(float(np.polyval(R, z)), 0.0)
            sq = math.sqrt(rr)
            val += sg * S * sq
            if sq > 0.0:
                der += sg * S * float(np.polyval(np.polyder(R), z)) / (2.0 * sq)
        return float(val), float(der)

    out = []
    for z, dbl in quartic_real_roots(quart):
        # the branch (signs of the two square roots) the root belongs to; then the root
        # polished on the unsquared equation n1(z) = n3(z) of that branch (fixed steps)
        s1, s3 = min(((a, b) for a in (1.0, -1.0) for b in (1.0, -1.0)), key=lambda sb: abs(g(z, *sb)[0]))
        for _ in range(POLISH_STEPS):
            val, der = g(z, s1, s3)
            if abs(der) > 1e-300 and abs(val / der) <= 1e-3 * scale:
                z -= val / der
        (u, x), (v, y) = point(C1, z, s1), point(C3, z, s3)
        t1, t3 = math.atan2(u[1], u[0]), math.atan2(v[1], v[0])
        (t2, _), = sp1(k2, y, x)
        q = (wrap(t1), wrap(t2), wrap(t3))
        res = _norm(p0 + _rotate(k1, t1, p1) - _rotate(k2, t2, p2 + _rotate(k3, t3, p3)))
        flag = LEAST_SQUARES if res > RESIDUAL_TOL * scale else (SINGULAR if dbl else EXACT)
        if dbl and flag == LEAST_SQUARES:
            continue  # a complex pair near a double root that is not one
        if any(max(abs(wrap(a - b)) for a, b in zip(q, q2)) <= 1e-9 for q2, _ in out):
            continue  # two roots polished onto one solution
        out.append((q, flag))
    return out


# ---------------------------------------------------------------------------
# SP6

def _trig_terms(h, k, p):
    """(a, c) with ``hᵀ R(k, θ) p = a · (cos θ, sin θ) + c``."""
    kp = _dot(k, p)
    return np.array([_dot(h, p - k * kp), _dot(h, _cross(k, p))]), _dot(h, k) * kp


def _rot2(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


#: SP6 substitutes t = tan((θ − φ0) / 2); φ0 is the one of these (fixed list) that
#: keeps the quartic's leading coefficient largest (a root at θ = φ0 + π would
#: be at t = ∞)
_SP6_SHIFTS = (0.0, 0.5 * math.pi, 0.25 * math.pi, 0.75 * math.pi)


def _sp6_quartic(G, f, g0, phi0):
    """Coefficients (highest first) of (1 + t²)² q for ``q(x) = xᵀ G x − 2 fᵀx + g0``
    with ``x = R(φ0) ((1 − t²), 2t) / (1 + t²)``."""
    Rp = _rot2(phi0)
    G = Rp.T @ G @ Rp
    f = Rp.T @ f
    g11, g12, g22 = float(G[0, 0]), float(G[0, 1]), float(G[1, 1])
    f1, f2 = float(f[0]), float(f[1])
    # (1−t²)² = 1 − 2t² + t⁴, (1−t²)2t = 2t − 2t³, (1−t²)(1+t²) = 1 − t⁴, 2t(1+t²) = 2t + 2t³
    return np.array([g11 + 2 * f1 + g0,
                     -4 * g12 - 4 * f2,
                     -2 * g11 + 4 * g22 + 2 * g0,
                     4 * g12 - 4 * f2,
                     g11 - 2 * f1 + g0])


def sp6(h, k, p, d) -> list:
    """SP6: (θ1, θ2) with

        ``h1ᵀ R(k1, θ1) p1 + h2ᵀ R(k2, θ2) p2 = d1``
        ``h3ᵀ R(k3, θ1) p3 + h4ᵀ R(k4, θ2) p4 = d2``

    (``h``, ``k``, ``p`` sequences of four 3-vectors, ``d`` of two numbers).
    Returns ``[((θ1, θ2), flag), …]``, up to 4.

    Each term is ``a · (cos θ, sin θ) + c``, so the two equations are linear
    in ``x1 = (cos θ1, sin θ1)`` and ``x2 = (cos θ2, sin θ2)``:
    ``A x1 + B x2 = e``.  The better conditioned of A, B is inverted (if it
    is B: ``x2 = B⁻¹(e − A x1)``), and ``‖x2‖² = 1`` is a conic in x1 on the
    unit circle: ``q(θ1) = x1ᵀ G x1 − 2 fᵀ x1 + g0 = 0``, with
    ``t = tan((θ1 − φ0)/2)`` a quartic (:func:`quartic_real_roots`; φ0 from a
    fixed list, the one with the largest leading coefficient).  Each real
    root is polished by POLISH_STEPS Newton steps on q(θ1), θ2 is the angle
    of ``B⁻¹(e − A x1)``.  A double root of the quartic (the two ellipses
    touch) is returned once, flagged singular.  No real root (unreachable):
    the θ1 that minimise |q| (the real roots of the quartic of q′, the
    smallest |q| kept), θ2 from the normalised x2, flagged least squares.
    Flags: exact when both equations hold to RESIDUAL_TOL (relative to the
    problem's scale), singular for a double root, least squares otherwise.
    Requires A or B invertible (ValueError when both are singular to
    ZERO_TOL relative).
    """
    h, k, p = ([np.asarray(v, dtype=float) for v in vs] for vs in (h, k, p))
    d = np.asarray(d, dtype=float)
    t = [_trig_terms(h[i], k[i], p[i]) for i in range(4)]
    A = np.array([t[0][0], t[2][0]])
    B = np.array([t[1][0], t[3][0]])
    e = d - np.array([t[0][1] + t[1][1], t[2][1] + t[3][1]])
    scale = max(float(np.max(np.abs(A))), float(np.max(np.abs(B))), float(np.max(np.abs(e))), 1e-300)
    dA, dB = abs(float(np.linalg.det(A))), abs(float(np.linalg.det(B)))
    if max(dA, dB) <= ZERO_TOL * scale * scale:
        raise ValueError("sp6: both 2x2 coefficient matrices are singular")
    swap = dA > dB  # solve for x1 from x2: the roles of θ1, θ2 exchange
    U, V = (B, A) if swap else (A, B)
    Vi = np.linalg.inv(V)
    F, g = Vi @ U, Vi @ e  # x_other = g − F x
    G, f, g0 = F.T @ F, F.T @ g, float(g @ g) - 1.0

    def q(th):
        x = np.array([math.cos(th), math.sin(th)])
        r = g - F @ x
        return float(r @ r) - 1.0, r

    def dq(th):
        x = np.array([math.cos(th), math.sin(th)])
        dx = np.array([-x[1], x[0]])
        return 2.0 * float(x @ G @ dx) - 2.0 * float(f @ dx)

    def d2q(th):
        x = np.array([math.cos(th), math.sin(th)])
        dx = np.array([-x[1], x[0]])
        return 2.0 * float(dx @ G @ dx) - 2.0 * float(x @ G @ x) + 2.0 * float(f @ x)

    def roots(coeff_fn):
        best = max(_SP6_SHIFTS, key=lambda ph: abs(coeff_fn(ph)[0]) / max(float(np.max(np.abs(coeff_fn(ph)))), 1e-300))
        c = coeff_fn(best)
        if abs(c[0]) <= 1e-14 * float(np.max(np.abs(c))):
            return []  # q vanishes identically in a direction: no isolated root
        return [(wrap(best + 2.0 * math.atan(z)), dbl) for z, dbl in quartic_real_roots(c)]

    def newton(th, fn, der):
        for _ in range(POLISH_STEPS):
            v, dv = fn(th), der(th)
            if abs(dv) > 1e-300 and abs(v / dv) <= 1e-3:
                th -= v / dv
        return wrap(th)

    def finish(th, flag):
        _, r = q(th)
        nr = math.hypot(r[0], r[1])
        x2 = r / nr if nr > 0.0 else np.array([1.0, 0.0])
        th2 = math.atan2(x2[1], x2[0])
        t1, t2 = (th2, th) if swap else (th, th2)
        res = max(abs(_dot(h[0], _rotate(k[0], t1, p[0])) + _dot(h[1], _rotate(k[1], t2, p[1])) - d[0]),
                  abs(_dot(h[2], _rotate(k[2], t1, p[2])) + _dot(h[3], _rotate(k[3], t2, p[3])) - d[1]))
        if res > RESIDUAL_TOL * scale:
            flag = LEAST_SQUARES
        return ((wrap(t1), wrap(t2)), flag)

    out = []
    for th, dbl in roots(lambda ph: _sp6_quartic(G, f, g0, ph)):
        th = newton(th, dq, d2q) if dbl else newton(th, lambda x: q(x)[0], dq)
        sol = finish(th, SINGULAR if dbl else EXACT)
        if sol[1] == LEAST_SQUARES and dbl:
            continue  # a near-real complex pair that is not a root
        if any(max(abs(wrap(a - b)) for a, b in zip(sol[0], s2)) <= 1e-9 for s2, _ in out):
            continue
        out.append(sol)
    if out:
        return out
    # no real root: the extremes of q (q′ = 0 is the quartic of the same form with
    # G' = [[2 g12, g22 − g11], [g22 − g11, −2 g12]] / 2 … written via dq's trig form)
    # dq(θ) = 2 xᵀ G Jx − 2 fᵀ Jx, J the quarter turn: xᵀ (G J + Jᵀ G)/2 x ·2 − 2 (Jᵀ f)ᵀ x
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    Gd = G @ J + J.T @ G  # dq = xᵀ Gd x − 2 (Jᵀ f)ᵀ x
    fd = J.T @ f
    cands = [th for th, _ in roots(lambda ph: _sp6_quartic(Gd, fd, 0.0, ph))] or [0.0]
    th = min(cands, key=lambda x: abs(q(x)[0]))
    return [finish(th, LEAST_SQUARES)]

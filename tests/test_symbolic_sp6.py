"""The symbolic SP6 and quartic builders (derive/ik/symbolic_subproblems.py
_sp6, _quartic), printed as straight-line Python (the generated module's
scalar printer), against the numeric SP6 of
derive/ik/subproblems.py (itself checked against an independent scan in
test_subproblem6.py)."""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from derive.ik.subproblems import EXACT, sp5, sp6
from derive.ik.symbolic_subproblems import _quartic, _sp6
from derive.printers.pyscalar import MathPrinter
from derive.program import Builder, Output, Program

N = 150


def _compile(prog: Program):
    pr = MathPrinter()
    args = [s.name for _, syms in prog.inputs for s in syms]
    body = pr.lines(prog)
    rets = [pr.expr(e) for o in prog.outputs for e in o.exprs]
    src = f"def f({', '.join(args)}):\n" + "\n".join(body) + f"\n    return [{', '.join(rets)}]\n"
    ns = {"math": math}
    exec(compile(src, "<sp6>", "exec"), ns)  # noqa: S102  generated from our own program, in a test
    return ns["f"], src


def _sp6_program(B):
    b = Builder()
    a = [sp.Symbol(f"a{i}", real=True) for i in range(4)]
    e = [sp.Symbol(f"e{i}", real=True) for i in range(2)]
    slots = _sp6(b, [[a[0], a[1]], [a[2], a[3]]], e, np.linalg.inv(B).tolist(), B.tolist())
    outs = [x for sl in slots for x in sl]
    return Program("sp6", [("a", a), ("e", e)], b.stmts, [Output("out", outs)])


def _planar(A, B, e):
    z, x = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    P = lambda v: np.array([v[0], -v[1], 0.0])  # noqa: E731
    return [x] * 4, [z] * 4, [P(A[0]), P(B[0]), P(A[1]), P(B[1])], np.asarray(e, dtype=float)


def _adist(a, b):
    return float(np.max(np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)))


def test_symbolic_sp6_matches_numeric():
    """Random instances built from known angles: the real slots of the
    generated SP6 are the numeric SP6's exact solutions (to 1e-9 rad), the
    generating angles among them, every slot finite."""
    rng = np.random.default_rng(8)
    B = rng.normal(size=(2, 2))
    f, src = _compile(_sp6_program(B))
    assert "cbrt" not in src or "math.copysign" in src
    for i in range(N):
        A = rng.normal(size=(2, 2)) * 10.0 ** rng.uniform(-1, 1)
        t = rng.uniform(-math.pi, math.pi, 2)
        e = A @ [math.cos(t[0]), math.sin(t[0])] + B @ [math.cos(t[1]), math.sin(t[1])]
        out = np.array(f(*A.ravel(), *e)).reshape(4, 7)
        assert np.all(np.isfinite(out))
        got = [(math.atan2(s1, c1), math.atan2(s2, c2)) for c1, s1, c2, s2, real, near, dup in out
               if real and not dup]
        ref = [s for s, fl in sp6(*_planar(A, B, e)) if fl == EXACT]
        assert any(_adist(g, t) < 1e-9 for g in got), (i, t, got)
        for r in ref:
            assert min(_adist(r, g) for g in got) < 1e-9, (i, r, got)
        assert len(got) == len(ref), (i, got, ref)


def test_symbolic_quartic_roots():
    """Quartics with known real roots (spread, close, double, complex pairs)."""
    b = Builder()
    c = [sp.Symbol(f"c{i}", real=True) for i in range(5)]
    slots = _quartic(b, c)
    f, _ = _compile(Program("q", [("c", c)], b.stmts, [Output("o", [x for s in slots for x in s])]))
    rng = np.random.default_rng(9)
    for _ in range(300):
        r = rng.normal(size=4) * 10.0 ** rng.uniform(-1, 1)
        srt = np.sort(r)
        if np.min(np.diff(srt)) < 1e-3 * max(1.0, np.max(np.abs(srt))):
            continue
        out = np.array(f(*(np.poly(r) * rng.uniform(0.5, 2.0)))).reshape(4, 4)
        assert out[:, 1].all() and not out[:, 2:].any()
        assert np.allclose(np.sort(out[:, 0]), srt, rtol=1e-9, atol=1e-12)
    # (t − 1)² (t − 3)(t + 2): the double root flagged near, once
    out = np.array(f(*np.poly([1.0, 1.0, 3.0, -2.0]))).reshape(4, 4)
    keep = (out[:, 1] == 1) & (out[:, 3] == 0)
    assert sorted(np.round(out[keep, 0], 6).tolist()) == [-2.0, 1.0, 3.0]
    assert out[np.abs(out[:, 0] - 1.0) < 1e-6, 2].all()
    # (t² + 1)(t − 2)(t + 5): two real slots, the complex pair's slots not real
    out = np.array(f(*np.polymul([1.0, 0.0, 1.0], np.poly([2.0, -5.0])))).reshape(4, 4)
    assert sorted(np.round(out[out[:, 1] == 1, 0], 9).tolist()) == [-5.0, 2.0]
    assert np.all(np.isfinite(out))


def _unit(v):
    return v / np.linalg.norm(v)


def test_symbolic_sp5_matches_numeric():
    """The symbolic SP5 (constant right-hand circle, _sp5) against the numeric
    sp5 on instances built from known angles: its real slots are the numeric
    exact solutions (to 1e-9 rad) one to one, the generating angles among them,
    every slot finite; p1 on axis 1 gives θ1 = 0 flagged singular, solving."""
    from derive.ik.subproblems import rot
    from derive.ik.symbolic_subproblems import _sp5
    rng = np.random.default_rng(5)
    k1, k2, k3 = (_unit(rng.normal(size=3)) for _ in range(3))
    p2, p3 = rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.3
    b = Builder()
    p0s = [sp.Symbol(f"p0{i}", real=True) for i in range(3)]
    p1s = [sp.Symbol(f"p1{i}", real=True) for i in range(3)]
    num = lambda v: tuple(sp.Float(float(x), 17) for x in v)  # noqa: E731
    slots = _sp5(b, p0s, p1s, num(p2), num(p3), num(k1), num(k2), num(k3), 1, 1)
    outs = [x for (c1, s1), (c2, s2), (c3, s3), *fl in slots for x in (c1, s1, c2, s2, c3, s3, *fl)]
    f, _ = _compile(Program("sp5", [("p0", p0s), ("p1", p1s)], b.stmts, [Output("out", outs)]))
    for i in range(N):
        t = rng.uniform(-math.pi, math.pi, 3)
        p1 = rng.normal(size=3) * 0.3
        p0 = rot(k2, t[1]) @ (p2 + rot(k3, t[2]) @ p3) - rot(k1, t[0]) @ p1
        out = np.array(f(*p0, *p1)).reshape(4, 10)
        assert np.all(np.isfinite(out))
        got = [tuple(math.atan2(o[j + 1], o[j]) for j in (0, 2, 4)) for o in out if o[6] and not o[8]]
        ref = [s for s, fl in sp5(p0, p1, p2, p3, k1, k2, k3) if fl == EXACT]
        assert any(_adist(g, t) < 1e-9 for g in got), (i, t, got)
        for r in ref:
            assert min(_adist(r, g) for g in got) < 1e-9, (i, r, got)
        assert len(got) == len(ref), (i, got, ref)
    # p1 on axis 1: θ1 free, the representative 0 (flagged singular) solves the equation
    for _ in range(5):
        t = rng.uniform(-math.pi, math.pi, 3)
        p1 = k1 * rng.uniform(0.1, 0.5)
        p0 = rot(k2, t[1]) @ (p2 + rot(k3, t[2]) @ p3) - p1
        out = np.array(f(*p0, *p1)).reshape(4, 10)
        assert np.all(np.isfinite(out))
        assert out[0, 6] == 1 and out[0, 9] == 1 and not out[1:, 6].any()
        th = [math.atan2(out[0, j + 1], out[0, j]) for j in (0, 2, 4)]
        assert abs(th[0]) < 1e-15
        lhs = p0 + rot(k1, th[0]) @ p1
        assert np.linalg.norm(lhs - rot(k2, th[1]) @ (p2 + rot(k3, th[2]) @ p3)) < 1e-12


def test_sp5_constant_circle_regularity():
    """The generated SP5 needs circle 3's 2x2 (height along k2, norm) regular:
    sp5_constant_circle_regular agrees with the determinant formed here from
    points of the circle, and is False where the circle's centre is the origin
    on axis 2 (its norm constant: the second row vanishes)."""
    from derive.ik.derive_ik import sp5_constant_circle_regular
    from derive.ik.subproblems import rot
    rng = np.random.default_rng(11)
    for _ in range(20):
        k2, k3 = _unit(rng.normal(size=3)), _unit(rng.normal(size=3))
        c0, p = rng.normal(size=3), rng.normal(size=3)
        # height and norm² of c0 + R(k3, θ) p are h0 + (cos, sin)·h and n0 + (cos, sin)·n: fit from 3 points
        th = np.array([0.3, 1.7, 4.0])
        pts = np.array([c0 + rot(k3, t) @ p for t in th])
        X = np.stack([np.ones(3), np.cos(th), np.sin(th)], axis=1)
        h = np.linalg.solve(X, pts @ k2)[1:]
        n = np.linalg.solve(X, np.sum(pts * pts, axis=1))[1:]
        det = h[0] * n[1] - h[1] * n[0]
        d = {"k2": k2, "k3": k3, "p3_minus_p2": c0, "p_w_minus_p3": p}
        assert sp5_constant_circle_regular(d) == (abs(det) > 1e-6)
        centred = dict(d, p3_minus_p2=-k3 * (k3 @ p))
        assert not sp5_constant_circle_regular(centred)

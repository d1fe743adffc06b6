"""The one-point Python printer's registers (derive/printers/pyscalar.py):
each top-level temporary gets a local name reused once its value is dead.
Checked by running the printed function against sympy's own evaluation of the
same program, on programs built here: straight-line code where every
temporary is read late (no reuse possible) or once (reuse everywhere), a
branch whose cases read top-level values, dead assignments, and input names
that collide with the register names."""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from derive.printers.pyscalar import MathPrinter, registers
from derive.program import Assign, Branch, Output, Program


def _function(program):
    pr = MathPrinter()
    body = pr.lines(program)
    ret = ", ".join(pr.expr(e) for o in program.outputs for e in o.exprs)
    args = ", ".join(s.name for s in program.input_symbols())
    src = "\n".join([f"def f({args}):", *body, f"    return [{ret}]"])
    env = {"math": math, "np": np}
    exec(compile(src, "<printed>", "exec"), env)
    return env["f"], src


def _reference(program, values):
    """The program evaluated by substitution, statement by statement (a Branch
    takes its first case whose condition holds)."""
    env = dict(zip(program.input_symbols(), values))

    def run(stmts):
        for st in stmts:
            if isinstance(st, Assign):
                env[st.symbol] = float(st.expr.subs(env))
            else:
                for cond, body in st.cases:
                    if cond is None or bool(cond.subs(env)):
                        run(body)
                        break
    run(program.statements)
    return [float(e.subs(env)) for o in program.outputs for e in o.exprs]


def _chain(names, n, reuse):
    """x, y in; t_k = t_{k-1} * 1.5 + y (reuse: each value read once, by the
    next statement) or t_k = t_{k-1} + t_0 (t_0 read to the end)."""
    x, y = sp.symbols(names)
    ts = sp.symbols(f"t0:{n}")
    st = [Assign(ts[0], x * 2 + y)]
    for k in range(1, n):
        st.append(Assign(ts[k], ts[k - 1] * sp.Rational(3, 2) + (y if reuse else ts[0])))
    return Program("chain", [("p", [x, y])], st, [Output("out", [ts[-1], x])])


def test_registers_reuse_dead_values_and_keep_live_ones():
    for reuse in (True, False):
        prog = _chain("x y", 40, reuse)
        regs = registers(prog)
        f, src = _function(prog)
        assert np.allclose(f(0.3, -0.7), _reference(prog, (0.3, -0.7)), rtol=1e-14), src
        # each value read once: two registers suffice; t0 read to the end keeps its own
        assert len(set(regs.values())) == (1 if reuse else 2), (reuse, sorted(set(regs.values())))


def test_registers_avoid_colliding_input_names():
    prog = _chain("r0 r1", 10, True)
    regs = registers(prog)
    assert not {"r0", "r1"} & set(regs.values()), regs
    f, src = _function(prog)
    assert np.allclose(f(1.25, 0.5), _reference(prog, (1.25, 0.5)), rtol=1e-14), src


def test_registers_with_a_branch_and_dead_values():
    x, y = sp.symbols("x y")
    a, b, c, d, e, phi = sp.symbols("a b c d e phi")
    prog = Program("branchy", [("p", [x, y])], [
        Assign(a, x * y),
        Assign(b, x + 1),          # read only inside the branch
        Assign(c, y * 3),          # dead
        Branch([phi], [(sp.Gt(a, 0), [Assign(d, b * 2), Assign(phi, d + a)]),
                       (None, [Assign(phi, b - a)])]),
        Assign(e, phi * phi + x),  # may take a register freed by the branch
    ], [Output("out", [e, phi])])
    f, src = _function(prog)
    for v in ((0.5, 2.0), (-0.5, 2.0), (1.5, -3.0)):
        assert np.allclose(f(*v), _reference(prog, v), rtol=1e-14), (v, src)

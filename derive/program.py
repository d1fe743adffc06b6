"""The one program representation every printer and the op counter share.

A :class:`Program` is named inputs (flat arrays of doubles), an ordered list of
statements and named outputs.  A statement is either an :class:`Assign`
(single assignment ``symbol = sympy expression``) or a :class:`Branch`: guarded
cases (``if cond … elif … else``), each a list of statements assigning the same
*phi* symbols.  Outputs are sympy expressions written into output array slots.

Everything after the derivation reads only this form: :func:`cse` rewrites it,
``opcount`` counts it, printers print it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Tuple

import sympy as sp

from . import optcse


@dataclass
class Assign:
    symbol: sp.Symbol
    expr: sp.Expr


@dataclass
class Branch:
    """``if cases[0].cond: … elif …: … else: …`` — the last case has cond None.
    Every case assigns every symbol in ``phis``."""

    phis: List[sp.Symbol]
    cases: List[Tuple[Optional[sp.Basic], List["Statement"]]]


Statement = object  # Assign | Branch


def branch(phis, cases) -> list:
    """The statements of ``Branch(phis, cases)`` with conditions that are
    constant at generation time decided now: false cases dropped, a true one
    made the last.  One case left: its statements, without a branch.  A case
    whose condition is false here may be one its caller proved unreachable."""
    kept = []
    for cond, body in cases:
        if cond is sp.false:
            continue
        if cond is None or cond is sp.true:
            kept.append((None, body))
            break
        kept.append((cond, body))
    if kept and kept[-1][0] is not None:
        # the else case was dropped: the caller knows the remaining conditions
        # cover every input, so the last of them becomes the else
        kept[-1] = (None, kept[-1][1])
    if len(kept) == 1:
        return list(kept[0][1])
    return [Branch(list(phis), kept)]


@dataclass
class Output:
    name: str  # array name in the signature
    exprs: List[sp.Expr]


@dataclass
class Program:
    name: str  # function name suffix, e.g. "fk_dualquat"
    inputs: List[Tuple[str, List[sp.Symbol]]]  # ("q", [q1, …, qn]): q[i] is symbols[i]
    statements: List[Statement]
    outputs: List[Output]
    doc: str = ""
    #: a program run once per solution after this one (near-ideal IK: the
    #: polish on the true geometry, derive/ik/near.py): inputs the pose and one
    #: solution's joints, output the joints and flags that replace the slot's;
    #: the printers emit it as its own function
    per_solution: Optional["Program"] = None

    def input_symbols(self):
        return [s for _, syms in self.inputs for s in syms]

    def assigned(self):
        out = []
        for st in self.statements:
            if isinstance(st, Assign):
                out.append(st.symbol)
            else:
                out.extend(st.phis)
        return out


class Names:
    """Fresh temporary symbols t0, t1, … shared across the passes of one program."""

    def __init__(self, prefix="t"):
        self.prefix = prefix
        self.i = 0

    def __call__(self):
        s = sp.Symbol(f"{self.prefix}{self.i}", real=True)
        self.i += 1
        return s

    def __iter__(self):
        while True:
            yield self()


#: the expansion methods sp.expand applies (its default hints), each defined
#: by a few node classes (Mul, Pow, exp, log, Sum/Product)
_HINTS = tuple(f"_eval_expand_{h}" for h in ("basic", "log", "multinomial", "mul", "power_base", "power_exp"))


def _expanded(e) -> bool:
    """Whether ``sp.expand(e)`` leaves ``e`` as it is, decided from its tree: a
    node changes only where one of :data:`_HINTS` rewrites it.  A product
    (``_eval_expand_mul``) is rebuilt from its numerator and denominator, the
    same factors: kept when no factor is a sum or a sum to a negative integer
    power and the factors are as sympy's product stores them; a power (multinomial, power_base, power_exp) when its
    exponent is rational, its base no product and not E, and a sum as base
    has an exponent of magnitude below 1, or -1; a node of any other class
    with one of the hints, or a non-rational exponent: not decided here
    (False)."""
    if e.is_Atom:
        return True
    args = e.args
    if e.is_Mul:
        # rebuilt from the same factors: kept when they are in the form sympy builds,
        # a number first, then distinct bases (no number raised to a power: 2**(1/3)*2**(1/5)
        # stays apart until rebuilt)
        bases = set()
        for i, f in enumerate(args):
            if f.is_Number:
                if i:
                    return False
                continue
            if f.is_Add or f.is_Mul or f.is_number or (f.is_Pow and f.base.is_Add and f.exp.is_Integer and f.exp < 0):
                return False
            base = f.base if f.is_Pow else f
            if base in bases:
                return False
            bases.add(base)
    elif e.is_Pow:
        b, x = args
        if not x.is_Rational or b.is_Mul or b is sp.S.Exp1:
            return False
        if b.is_Add and not (abs(x.p) < x.q or x is sp.S.NegativeOne):
            return False
    elif any(hasattr(e, h) for h in _HINTS):
        return False
    return all(_expanded(a) for a in args)


def expand(e):
    """``sp.expand(e)``, without its passes over an expression they leave as
    it is (:func:`_expanded`; most of a derivation's values are sums of
    products already)."""
    if isinstance(e, sp.Basic) and _expanded(e):
        return e
    return sp.expand(e)


class Builder:
    """Collects single assignments while a derivation builds its values, with
    value numbering: an expression built twice (say in two branches) becomes one
    statement.  ``rewrite`` normalises each value first (default:
    :func:`expand`, sp.expand's result);
    values that are atoms, or a constant times an atom, stay inline."""

    def __init__(self, prefix="v", rewrite=expand):
        self.stmts: List[Assign] = []
        self.names = Names(prefix)
        self.rewrite = rewrite
        self.seen = {}
        self.marks = []  # (statement index, title): the derivation's steps, for LaTeX

    def value(self, e):
        e = self.rewrite(e)
        if e.is_Atom or (e.is_Mul and len(e.args) == 2 and e.args[0].is_Number and e.args[1].is_Atom):
            return e
        if e in self.seen:
            return self.seen[e]
        sym = self.names()
        self.stmts.append(Assign(sym, e))
        self.seen[e] = sym
        return sym

    s = value

    def vec(self, v):
        return tuple(self.value(x) for x in v)

    def section(self, title):
        self.marks.append((len(self.stmts), title))

    def steps(self):
        """[(title, statements)] between the marks, in derivation order."""
        bounds = self.marks + [(len(self.stmts), None)]
        return [(title, self.stmts[i:j]) for (i, title), (j, _) in zip(bounds, bounds[1:]) if j > i]


def cse(program: Program, names: Optional[Names] = None, keep=frozenset()) -> Program:
    """Common-subexpression elimination over the straight-line parts of a program.

    Each maximal run of assignments plus the outputs (after the last branch) is
    CSE'd together; assignments whose value is another symbol or a constant are
    propagated.  Branch cases are CSE'd on their own."""
    names = names or Names()
    new_statements: List[Statement] = []
    run: List[Assign] = []

    def flush(extra_exprs=()):
        syms = [a.symbol for a in run]
        exprs = [a.expr for a in run] + list(extra_exprs)
        if not exprs:
            return []
        repl, reduced = _cse(exprs, names)
        block = [Assign(s, e) for s, e in repl] + [Assign(s, e) for s, e in zip(syms, reduced[:len(syms)])]
        new_statements.extend(_dependency_order(block))
        run.clear()
        return reduced[len(syms):]

    for st in program.statements:
        if isinstance(st, Assign):
            run.append(st)
        else:
            flush()
            cases = []
            for cond, body in st.cases:  # a case body is CSE'd on its own; its
                # condition is evaluated before it and stays as written
                body_prog = Program("", [], body, [Output("_phi", list(st.phis))])
                cases.append((cond, cse(body_prog, names, keep=keep | set(st.phis)).statements))
            new_statements.append(Branch(st.phis, cases))
    flat = [e for o in program.outputs for e in o.exprs]
    reduced = flush(flat)
    outputs, k = [], 0
    for o in program.outputs:
        outputs.append(Output(o.name, list(reduced[k:k + len(o.exprs)])))
        k += len(o.exprs)
    return propagate(Program(program.name, program.inputs, new_statements, outputs, program.doc), keep)


#: stand-ins for Max / Min while sp.cse runs (see _cse)
_LATTICE = ((sp.Max, sp.Function("_cse_max")), (sp.Min, sp.Function("_cse_min")))


def _cse(exprs, names):
    """sp.cse of ``exprs``, Max and Min kept as they are.  sp.cse rebuilds every
    node it visits, and a Max or Min rebuilt with evaluation compares its
    arguments pairwise (assumption queries on whole sums: a fifth of a large
    arm's generation time); so they go through as plain functions and come back
    unevaluated (ordered and deduplicated as sympy stores them).  The CSE is
    ``sp.cse(..., order="none")``'s, with :mod:`derive.optcse`'s sign tests."""
    def hide(e):
        for lattice, stand_in in _LATTICE:
            if e.has(lattice):
                e = e.replace(lambda x, lattice=lattice: isinstance(x, lattice),
                              lambda x, stand_in=stand_in: stand_in(*x.args))
        return e

    def back(e):
        for lattice, stand_in in _LATTICE:
            if e.has(stand_in):
                e = e.replace(lambda x, stand_in=stand_in: isinstance(x, sp.Function) and x.func == stand_in,
                              lambda x, lattice=lattice: lattice(*x.args, evaluate=False))
        return e

    repl, reduced = optcse.cse([hide(e) for e in exprs], names)
    return [(s, back(e)) for s, e in repl], [back(e) for e in reduced]


def _dependency_order(block):
    """Order assignments so that each comes after those it reads (stable DFS)."""
    by_sym = {a.symbol: a for a in block}
    done, out = set(), []

    def visit(a, stack=()):
        if a.symbol in done:
            return
        for s in sorted(a.expr.free_symbols, key=lambda x: x.name):
            if s in by_sym and s not in done:
                if s in stack:
                    raise ValueError(f"cyclic assignment through {s}")
                visit(by_sym[s], stack + (a.symbol,))
        done.add(a.symbol)
        out.append(a)

    for a in block:
        visit(a)
    return out


def propagate(program: Program, keep=frozenset()) -> Program:
    """Substitute assignments whose value is a symbol, a number or a negated symbol,
    and drop assignments nobody reads."""
    sub = {}
    stmts: List[Statement] = []
    for st in program.statements:
        if isinstance(st, Assign):
            e = st.expr.xreplace(sub) if sub else st.expr
            if e.is_Atom and st.symbol not in keep:
                sub[st.symbol] = e
            else:
                stmts.append(Assign(st.symbol, e))
        else:
            cases = []
            for cond, body in st.cases:
                inner = propagate_block(body, dict(sub), keep=set(keep) | set(st.phis))
                cases.append((cond.xreplace(sub) if cond is not None else None, inner))
            stmts.extend(branch(st.phis, cases))  # a condition may have become constant
    outputs = [Output(o.name, [e.xreplace(sub) for e in o.exprs]) for o in program.outputs]
    return prune(Program(program.name, program.inputs, stmts, outputs, program.doc))


def propagate_block(body, sub, keep):
    out = []
    for st in body:
        if isinstance(st, Assign):
            e = st.expr.xreplace(sub)
            if e.is_Atom and st.symbol not in keep:
                sub[st.symbol] = e
            else:
                out.append(Assign(st.symbol, e))
        else:
            cases = [(c.xreplace(sub) if c is not None else None, propagate_block(b, dict(sub), keep | set(st.phis)))
                     for c, b in st.cases]
            out.extend(branch(st.phis, cases))
    return out


def _free(e):
    return e.free_symbols if isinstance(e, sp.Basic) else set()


def prune(program: Program) -> Program:
    """Drop assignments whose symbol is never read (dead code)."""
    live = set()
    for o in program.outputs:
        for e in o.exprs:
            live |= _free(e)

    def walk(stmts, live):
        kept = []
        for st in reversed(stmts):
            if isinstance(st, Assign):
                if st.symbol in live:
                    kept.append(st)
                    live |= _free(st.expr)
            else:
                if not any(p in live for p in st.phis):
                    continue
                cases = []
                case_live = set()
                for cond, body in st.cases:
                    l2 = set(live) | set(st.phis)
                    b2 = walk(body, l2)
                    case_live |= l2
                    if cond is not None:
                        case_live |= _free(cond)
                    cases.append((cond, b2))
                live |= case_live
                kept.append(Branch(st.phis, cases))
        kept.reverse()
        return kept

    stmts = walk(program.statements, live)
    return Program(program.name, program.inputs, stmts, program.outputs, program.doc)

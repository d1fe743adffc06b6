"""The expression reader for numeric fields of robot and D-H files.

A field such as ``point: [0, 0, "l0 + 0.1"]`` or ``alpha: "pi/2"`` holds a
small arithmetic expression.  Its text is untrusted: it is parsed into a
Python syntax tree (``ast.parse``, which only parses) and the tree is turned
into sympy objects node by node.  Nothing is evaluated as Python, and the text
never reaches ``eval``, ``sympify`` or ``parse_expr``.

Accepted: numbers (``3``, ``0.375``, ``1e-3``), the file's parameter names,
``+ - * / ** ^`` (``^`` is ``**``, with its precedence), parentheses, unary
minus and plus, ``pi``, and the functions ``sqrt sin cos tan atan2 deg``
(``deg(90)`` is π/2).  Anything else is a one-line :class:`RobotError`.

Bounded so that every field is read in milliseconds: at most
:data:`MAX_LENGTH` characters and :data:`MAX_DEPTH` levels of nesting,
exponents that are numbers of magnitude at most :data:`MAX_EXPONENT`, exact
numbers of at most :data:`MAX_BITS` bits, and every intermediate value
(parameters substituted) of magnitude at most :data:`MAX_INTERMEDIATE`.
"""
from __future__ import annotations

import ast
import math

import sympy as sp

from ..robot import RobotError, exact_number

#: Longest expression text accepted (characters).
MAX_LENGTH = 200
#: Deepest nesting of the syntax tree accepted.
MAX_DEPTH = 24
#: Largest |exponent| of a power.
MAX_EXPONENT = 64
#: Largest numerator or denominator of an exact number (bits).
MAX_BITS = 1024
#: Largest magnitude of an intermediate value (the field's value itself is
#: bounded by MAX_MAGNITUDE when the loader checks it).
MAX_INTERMEDIATE = 1e15

FUNCTIONS = {  # name: (number of arguments, sympy builder, float evaluator)
    "sqrt": (1, sp.sqrt, math.sqrt),
    "sin": (1, sp.sin, math.sin),
    "cos": (1, sp.cos, math.cos),
    "tan": (1, sp.tan, math.tan),
    "atan2": (2, sp.atan2, math.atan2),
    "deg": (1, lambda x: x * sp.pi / 180, math.radians),
}
CONSTANTS = {"pi": (sp.pi, math.pi)}
#: Names a parameter may not take (they mean something in an expression).
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS)

_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


class _Reject(Exception):
    """Why the text is not accepted (turned into a RobotError by the caller)."""


def parse_expression(text: str, symbols: dict, values: dict, source: str, where: str) -> sp.Expr:
    """The sympy expression of ``text``.

    ``symbols`` maps parameter names to their sympy symbols, ``values`` maps
    those symbols to their (numeric) values; the value of the whole expression,
    parameters substituted, must be finite and at most MAX_MAGNITUDE."""
    shown = text if len(text) <= 40 else text[:37] + "..."
    if len(text) > MAX_LENGTH:
        raise RobotError(source, where, f"expression {shown!r} is {len(text)} characters long "
                                        f"(at most {MAX_LENGTH})")
    try:
        # ^ is a power with the precedence of ** (l1^2 + l2^2 is (l1²) + (l2²)):
        # Python's ^ binds looser than +, so it is rewritten before parsing
        tree = ast.parse(text.strip().replace("^", "**"), mode="eval")
    except (SyntaxError, ValueError, MemoryError, RecursionError):
        raise RobotError(source, where, f"cannot parse {shown!r} as an expression")
    reader = _Reader(symbols, values)
    try:
        # an unknown name is the most telling problem: name it first
        for n in ast.walk(tree):
            if isinstance(n, ast.Name) and n.id not in symbols and n.id not in CONSTANTS \
                    and n.id not in FUNCTIONS:
                raise _Reject(f"{n.id!r} is not a number, a parameter or an allowed function"
                              + reader._known())
        expr, value = reader.node(tree.body, 1)
        if not expr.free_symbols and expr.has(sp.sin, sp.cos, sp.tan, sp.atan2, sp.atan):
            # a transcendental constant sympy could not reduce (sin(1), atan2(1, 3)): its
            # decimal value, as a number typed in the file is; exact forms such as
            # sin(pi/6) = 1/2 or atan2(1, 1) = pi/4 were reduced and stay exact
            expr = exact_number(value)
    except _Reject as e:
        msg = str(e)
        if not msg.startswith(repr(text.strip())):
            msg += f" (in {shown!r})"
        raise RobotError(source, where, msg)
    return expr


def _fmt(node) -> str:
    try:
        s = ast.unparse(node)
    except Exception:  # unparse of an odd node: name its kind instead
        s = type(node).__name__
    return s if len(s) <= 30 else s[:27] + "..."


class _Reader:
    def __init__(self, symbols: dict, values: dict):
        self.symbols, self.values = symbols, values

    def node(self, n, depth):
        """(sympy expression, float value with the parameters' values)."""
        if depth > MAX_DEPTH:
            raise _Reject(f"nested deeper than {MAX_DEPTH} levels")
        if isinstance(n, ast.Constant):
            v = n.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise _Reject(f"{_fmt(n)!r} is not a number")
            try:
                fv = float(v)
            except OverflowError:
                raise _Reject(f"{_fmt(n)} is larger than {MAX_INTERMEDIATE:g}")
            if not math.isfinite(fv) or abs(fv) > MAX_INTERMEDIATE:
                raise _Reject(f"{_fmt(n)} is larger than {MAX_INTERMEDIATE:g}")
            return self._checked(exact_number(v), fv)
        if isinstance(n, ast.Name):
            if n.id in self.symbols:
                s = self.symbols[n.id]
                return s, float(self.values[s])
            if n.id in CONSTANTS:
                return CONSTANTS[n.id]
            raise _Reject(f"{n.id!r} is not a number, a parameter or an allowed function"
                          + self._known())
        if isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.USub, ast.UAdd)):
            e, v = self.node(n.operand, depth + 1)
            return (-e, -v) if isinstance(n.op, ast.USub) else (e, v)
        if isinstance(n, ast.BinOp) and type(n.op) in _BINARY:
            a, va = self.node(n.left, depth + 1)
            b, vb = self.node(n.right, depth + 1)
            return self._binary(n.op, a, va, b, vb)
        if isinstance(n, ast.Call):
            return self._call(n, depth)
        what = {ast.Attribute: "attribute access", ast.Subscript: "indexing",
                ast.Compare: "a comparison", ast.BoolOp: "'and'/'or'",
                ast.Lambda: "a lambda", ast.IfExp: "'if'/'else'"}.get(type(n))
        if isinstance(n, ast.BinOp):
            what = f"the operator {type(n.op).__name__}"
        raise _Reject(f"{what or repr(_fmt(n))} is not allowed (numbers, parameters, "
                      f"+ - * / ** ^, pi and {', '.join(FUNCTIONS)})")

    def _known(self):
        names = sorted(self.symbols)
        return f" (parameters: {', '.join(names)})" if names else " (the file has no parameters)"

    def _binary(self, op, a, va, b, vb):
        try:
            if isinstance(op, ast.Add):
                return self._checked(a + b, va + vb)
            if isinstance(op, ast.Sub):
                return self._checked(a - b, va - vb)
            if isinstance(op, ast.Mult):
                return self._checked(a * b, va * vb)
            if isinstance(op, ast.Div):
                if vb == 0.0 or b == 0:
                    raise _Reject("division by zero")
                return self._checked(a / b, va / vb)
            # ** and ^: the exponent must be a number, and not a large one
            if b.free_symbols:
                raise _Reject("an exponent must be a number, not a parameter")
            if abs(vb) > MAX_EXPONENT:
                raise _Reject(f"exponent {vb:g} is larger than {MAX_EXPONENT}")
            if va == 0.0 and vb < 0:
                raise _Reject("division by zero")
            if va < 0 and not float(vb).is_integer():
                raise _Reject("a negative number to a fractional power")
            v = va ** vb
            if isinstance(v, complex):
                raise _Reject("a negative number to a fractional power")
            return self._checked(a ** b, v)
        except OverflowError:
            raise _Reject(f"a value larger than {MAX_INTERMEDIATE:g}")

    def _call(self, n, depth):
        if not isinstance(n.func, ast.Name) or n.func.id not in FUNCTIONS:
            name = n.func.id if isinstance(n.func, ast.Name) else _fmt(n.func)
            raise _Reject(f"{name!r} is not a number, a parameter or an allowed function"
                          f" (functions: {', '.join(FUNCTIONS)})")
        nargs, build, evaluate = FUNCTIONS[n.func.id]
        if n.keywords or len(n.args) != nargs or any(isinstance(a, ast.Starred) for a in n.args):
            raise _Reject(f"{n.func.id} takes {nargs} argument{'s' if nargs > 1 else ''}")
        args = [self.node(a, depth + 1) for a in n.args]
        if n.func.id == "atan2" and all(v == 0.0 for _, v in args):
            raise _Reject("atan2 is not defined at 0, 0")
        try:
            v = evaluate(*(v for _, v in args))
        except (ValueError, OverflowError):
            raise _Reject(f"{n.func.id} is not defined at {', '.join(f'{v:g}' for _, v in args)}")
        return self._checked(build(*(e for e, _ in args)), v)

    def _checked(self, e, v):
        if isinstance(e, sp.Basic) and e.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
            raise _Reject("an undefined value")
        if not math.isfinite(v) or abs(v) > MAX_INTERMEDIATE:
            raise _Reject(f"a value larger than {MAX_INTERMEDIATE:g}")
        for r in (e.atoms(sp.Rational) if isinstance(e, sp.Basic) else ()):
            if r.p.bit_length() > MAX_BITS or r.q.bit_length() > MAX_BITS:
                raise _Reject(f"a number with more than {MAX_BITS} bits")
        return e, v

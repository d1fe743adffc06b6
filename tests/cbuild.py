"""Build generated C with the project's strict flags, call it through ctypes,
and count the operators in each C function body against its ``// ops:`` line.
"""
from __future__ import annotations

import ctypes
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

CC = "cc"
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2")
SHARED_FLAGS = ("-shared", "-fPIC")


class CompileError(AssertionError):
    """The compiler failed or printed anything (a warning fails the test)."""


def _run_cc(args: Sequence[str], what: str) -> None:
    proc = subprocess.run([CC, *args], capture_output=True, text=True)
    out = (proc.stdout + proc.stderr).strip()
    if proc.returncode != 0 or out:
        raise CompileError(
            f"compiling {what} failed (rc={proc.returncode}):\n$ {CC} {' '.join(args)}\n{out}")


def compile_shared(c_file, out_dir, include_dirs: Sequence = (), opt: str = "-O2",
                   extra: Sequence[str] = ()) -> Path:
    """``cc -std=c99 -Wall -Wextra -Werror -O2 -shared -fPIC`` -> path of the .so
    (``opt`` replaces -O2, e.g. -O0 for a very long straight-line function;
    ``extra``: more flags, e.g. macros)."""
    c_file = Path(c_file)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    so = out_dir / f"lib{c_file.stem}.so"
    incs = [f"-I{d}" for d in (c_file.parent, *include_dirs)]
    flags = [f if f != "-O2" else opt for f in CFLAGS]
    _run_cc([*flags, *extra, *SHARED_FLAGS, *incs, "-o", str(so), str(c_file), "-lm"], str(c_file))
    return so


def compile_object(c_file, out_dir, include_dirs: Sequence = ()) -> Path:
    """Compile one translation unit to an object with the strict flags."""
    c_file = Path(c_file)
    obj = Path(out_dir) / f"{c_file.stem}.o"
    incs = [f"-I{d}" for d in (c_file.parent, *include_dirs)]
    _run_cc([*CFLAGS, "-fPIC", *incs, "-c", "-o", str(obj), str(c_file)], str(c_file))
    return obj


_DPTR = ctypes.POINTER(ctypes.c_double)
_CANARY = 12345.678901


class CSolver:
    """ctypes wrapper around ``<name>_fk_<form>`` / ``<name>_fk``."""

    def __init__(self, lib_path, name: str, n_joints: int):
        self.lib = ctypes.CDLL(str(lib_path))
        self.name = name
        self.n = n_joints
        self._funcs = {}

    def symbol(self, form: Optional[str] = None, with_params: bool = False, addresses: bool = False):
        fname = f"{self.name}_fk" if form is None else f"{self.name}_fk_{form}"
        key = (fname, with_params, addresses)
        if key not in self._funcs:
            f = self.lib[fname]     # a fresh function object; AttributeError if not exported
            arg = ctypes.c_void_p if addresses else _DPTR
            f.argtypes = [arg] * (3 if with_params else 2)
            f.restype = None
            self._funcs[key] = f
        return self._funcs[key]

    def fk(self, q, form: Optional[str] = None, params=None) -> np.ndarray:
        """Call the C function on q of shape (..., n); returns (..., 7).

        ``params`` (a 1-d array) is passed as a middle ``const double p[]``
        argument, for solvers generated with their parameters kept symbolic.
        Every output row has an eighth slot holding a canary: writing past
        pose[6] is reported as an error.
        """
        if params is not None:
            pbuf = np.ascontiguousarray(params, dtype=float)
        q = np.ascontiguousarray(q, dtype=float)
        if q.shape[-1] != self.n:
            raise ValueError(f"q has {q.shape[-1]} joints, expected {self.n}")
        flat = np.ascontiguousarray(q.reshape(-1, self.n))
        out = np.full((flat.shape[0], 8), np.nan)
        out[:, 7] = _CANARY
        # one call per row, by address (ctypes' data_as per call costs ten times the call)
        f = self.symbol(form, with_params=params is not None, addresses=True)
        qa, oa, qs, os_ = flat.ctypes.data, out.ctypes.data, flat.strides[0], out.strides[0]
        if params is None:
            for i in range(flat.shape[0]):
                f(qa + i * qs, oa + i * os_)
        else:
            pa = pbuf.ctypes.data
            for i in range(flat.shape[0]):
                f(qa + i * qs, pa, oa + i * os_)
        if not np.all(out[:, 7] == _CANARY):
            raise AssertionError(f"{f.__name__} wrote past pose[6]")
        return out[:, :7].reshape(q.shape[:-1] + (7,))


# ---------------------------------------------------------------------------
# C tokeniser and operator counting
# ---------------------------------------------------------------------------

_TOKEN_RE = re.compile(r"""
  (?P<comment>//[^\n]*|/\*.*?\*/)
| (?P<pp>^[ \t]*\#(?:\\\n|[^\n])*)
| (?P<string>"(?:[^"\\\n]|\\.)*"|'(?:[^'\\\n]|\\.)*')
| (?P<number>0[xX][0-9a-fA-F]+[uUlL]*
           |(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?[fFlLuU]*)
| (?P<ident>[A-Za-z_]\w*)
| (?P<op>\.\.\.|<<=|>>=|\+\+|--|->|<=|>=|==|!=|&&|\|\||\+=|-=|\*=|/=|%=|&=|\|=|\^=|<<|>>
        |[-+*/%=<>!&|^~?:;,.(){}\[\]])
| (?P<ws>\s+)
""", re.VERBOSE | re.DOTALL | re.MULTILINE)

C_KEYWORDS = frozenset("""
auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct
switch typedef union unsigned void volatile while _Bool size_t
""".split())

SQRT_NAMES = frozenset({"sqrt"})
TRIG_NAMES = frozenset({"sin", "cos", "tan", "atan2", "acos", "asin", "atan", "derive_atan2",
                        "sinh", "cosh", "tanh"})
#: The generated file's own spelling of a libm function (counted as that function).
ALIASES = {"derive_atan2": "atan2"}
COMPARISONS = frozenset({"<", ">", "<=", ">=", "==", "!="})
#: Calls that are a comparison and a selection (the generator counts them as cmp).
SELECT_NAMES = frozenset({"derive_max", "derive_min", "fmax", "fmin", "fabs", "copysign"})
OP_KEYS = ("mul", "add", "neg", "div", "sqrt", "trig")


@dataclass
class Token:
    kind: str
    text: str
    line: int


def tokenize_c(src: str) -> list:
    tokens = []
    pos, line = 0, 1
    while pos < len(src):
        m = _TOKEN_RE.match(src, pos)
        if not m:
            raise ValueError(f"cannot tokenise C at line {line}: {src[pos:pos + 30]!r}")
        kind, text = m.lastgroup, m.group()
        if kind != "ws":
            tokens.append(Token(kind, text, line))
        line += text.count("\n")
        pos = m.end()
    return tokens


def _operand_end(tok: Optional[Token]) -> bool:
    """True if tok can end an operand, so a following + - * is binary."""
    if tok is None:
        return False
    if tok.kind == "number":
        return True
    if tok.kind == "ident":
        return tok.text not in C_KEYWORDS
    return tok.kind == "op" and tok.text in (")", "]", "++", "--")


def count_ops_tokens(body: Sequence[Token]) -> dict:
    """Static operator counts of a token sequence (comments excluded).

    Keys: mul add neg div sqrt trig cmp, ``by_name`` (trig calls by name),
    and for information ``neg_literal`` (unary minus directly on a numeric
    literal: a negative constant, not counted as ``neg``), ``calls`` (other
    function calls) and ``incdec`` (``++``/``--``, not counted).
    """
    c = {k: 0 for k in OP_KEYS}
    c.update(cmp=0, neg_literal=0, incdec=0, by_name={}, calls={})
    toks = [t for t in body if t.kind != "comment"]
    prev: Optional[Token] = None
    for i, t in enumerate(toks):
        nxt = toks[i + 1] if i + 1 < len(toks) else None
        if t.kind == "op":
            s = t.text
            if s in ("*", "+", "-"):
                if _operand_end(prev):
                    c["mul" if s == "*" else "add"] += 1
                elif s == "-":
                    if nxt is not None and nxt.kind == "number":
                        c["neg_literal"] += 1
                    else:
                        c["neg"] += 1
                # unary + and * (dereference / pointer declarator): no cost
            elif s == "*=":
                c["mul"] += 1
            elif s in ("+=", "-="):
                c["add"] += 1
            elif s in ("/", "/="):
                c["div"] += 1
            elif s in COMPARISONS:
                c["cmp"] += 1
            elif s in ("++", "--"):
                c["incdec"] += 1
        elif t.kind == "ident" and nxt is not None and nxt.text == "(" \
                and t.text not in C_KEYWORDS:
            if t.text in SELECT_NAMES:
                c["cmp"] += 1
            elif t.text in SQRT_NAMES:
                c["sqrt"] += 1
            elif t.text in TRIG_NAMES:
                c["trig"] += 1
                name = ALIASES.get(t.text, t.text)
                c["by_name"][name] = c["by_name"].get(name, 0) + 1
            else:
                c["calls"][t.text] = c["calls"].get(t.text, 0) + 1
        prev = t
    return c


def count_ops_c_expr(code: str) -> dict:
    """Convenience: counts for a C fragment (used by the self-checks)."""
    return count_ops_tokens(tokenize_c(code))


_OPS_RE = re.compile(r"\bops:\s*(?P<body>[^\n]*)")
_KV_RE = re.compile(r"([A-Za-z_]\w*)\s*=\s*(\d+)")


def parse_ops_comment(text: str) -> Optional[dict]:
    """``ops: mul=N add=N ... (sin=6 cos=6) cmp=N`` -> dict.

    ``key=N`` pairs outside parentheses are the counts; a parenthesised group
    of trig names (``sin=6 cos=6``) is the by-name breakdown, under
    ``by_name`` (None if there is none).  Other parenthesised remarks, e.g.
    ``(calls robot_fk_dualquat)``, are ignored.
    """
    m = _OPS_RE.search(text)
    if not m:
        return None
    body = re.sub(r"\*/\s*$", "", m.group("body"))
    groups = re.findall(r"\(([^)]*)\)", body)
    main = re.sub(r"\([^)]*\)", " ", body)
    out = {k: int(v) for k, v in _KV_RE.findall(main)}
    by_name = None
    for g in groups:
        kv = _KV_RE.findall(g)
        if kv and all(k in TRIG_NAMES for k, _ in kv):
            by_name = by_name or {}
            for k, v in kv:
                by_name[k] = by_name.get(k, 0) + int(v)
    out["by_name"] = by_name
    return out


@dataclass
class CFunction:
    name: str
    line: int
    comment: Optional[str]           # the ops comment text, if any
    declared: Optional[dict]         # parsed ops comment
    counted: dict = field(default_factory=dict)

    def mismatches(self) -> list:
        """Differences between the ops comment and the counted body."""
        if self.declared is None:
            return [f"{self.name} (line {self.line}): no 'ops:' comment just above it"]
        out = []
        for k in OP_KEYS:
            if k not in self.declared:
                out.append(f"{self.name}: ops comment lacks {k}= (counted {self.counted[k]})")
            elif self.declared[k] != self.counted[k]:
                out.append(f"{self.name}: {k} declared {self.declared[k]}, "
                           f"counted {self.counted[k]}")
        if "cmp" in self.declared or self.counted["cmp"]:
            d = self.declared.get("cmp")
            if d != self.counted["cmp"]:
                out.append(f"{self.name}: cmp declared {d}, counted {self.counted['cmp']}")
        names = self.declared.get("by_name")
        if names is not None:
            if names != self.counted["by_name"]:
                out.append(f"{self.name}: trig by name declared {names}, "
                           f"counted {self.counted['by_name']}")
            if sum(names.values()) != self.declared.get("trig"):
                out.append(f"{self.name}: trig={self.declared.get('trig')} but by-name "
                           f"breakdown sums to {sum(names.values())}")
        return out

    def describe(self) -> str:
        cnt = {k: self.counted[k] for k in OP_KEYS + ("cmp",)}
        return (f"{self.name} (line {self.line}): comment {self.comment!r}; counted {cnt} "
                f"by_name={self.counted['by_name']} neg_literal={self.counted['neg_literal']} "
                f"calls={self.counted['calls']}")


def _match_back(tokens, i, open_, close) -> int:
    depth = 0
    for j in range(i, -1, -1):
        if tokens[j].text == close:
            depth += 1
        elif tokens[j].text == open_:
            depth -= 1
            if depth == 0:
                return j
    raise ValueError("unbalanced parentheses")


def c_functions(src: str) -> list:
    """Every function definition in a C source, with its ops comment and the
    operators counted in its body."""
    tokens = tokenize_c(src)
    sig = [i for i, t in enumerate(tokens) if t.kind != "comment"]
    funcs = []
    depth = 0
    k = 0
    while k < len(tokens):
        t = tokens[k]
        if t.kind == "op" and t.text == "{":
            if depth == 0:
                # previous non-comment token
                p = max((i for i in sig if i < k), default=None)
                if p is not None and tokens[p].text == ")":
                    lp = _match_back(tokens, p, "(", ")")
                    name_i = max((i for i in sig if i < lp), default=None)
                    if name_i is not None and tokens[name_i].kind == "ident":
                        # start of the declaration: after the last ; } or pp
                        s = name_i
                        while s - 1 >= 0 and tokens[s - 1].kind not in ("comment", "pp") \
                                and tokens[s - 1].text not in (";", "}"):
                            s -= 1
                        # the contiguous comments immediately before it
                        comments = []
                        c = s - 1
                        while c >= 0 and tokens[c].kind == "comment":
                            comments.insert(0, tokens[c])
                            c -= 1
                        ops_c = [x for x in comments if _OPS_RE.search(x.text)]
                        comment = ops_c[-1].text if ops_c else None
                        # the body
                        d, e = 0, k
                        while True:
                            if tokens[e].text == "{":
                                d += 1
                            elif tokens[e].text == "}":
                                d -= 1
                                if d == 0:
                                    break
                            e += 1
                        body = tokens[k + 1:e]
                        funcs.append(CFunction(
                            name=tokens[name_i].text, line=tokens[name_i].line,
                            comment=comment,
                            declared=parse_ops_comment(comment) if comment else None,
                            counted=count_ops_tokens(body)))
                        k = e + 1
                        continue
            depth += 1
        elif t.kind == "op" and t.text == "}":
            depth -= 1
        k += 1
    return funcs


# ---------------------------------------------------------------------------
# inverse kinematics through ctypes
# ---------------------------------------------------------------------------

_IK_CANARY_INT = -123456789


class CIKSolver:
    """ctypes wrapper around ``int <name>_ik_<form>(const double pose[7],
    double q[][N], int flags[])`` / ``<name>_ik``.

    Buffers have one slot more than ``max_solutions`` and are pre-filled with
    canaries: rows beyond the returned count (all rows when -1 is returned)
    must stay untouched, which :meth:`solve` checks.
    """

    def __init__(self, lib_path, name: str, n_joints: int, max_solutions: int):
        self.lib = ctypes.CDLL(str(lib_path))
        self.name = name
        self.n = n_joints
        self.max_solutions = max_solutions
        self._funcs = {}

    def symbol(self, form: Optional[str] = None):
        fname = f"{self.name}_ik" if form is None else f"{self.name}_ik_{form}"
        if fname not in self._funcs:
            f = self.lib[fname]     # AttributeError if not exported
            f.argtypes = [_DPTR, _DPTR, ctypes.POINTER(ctypes.c_int)]
            f.restype = ctypes.c_int
            self._funcs[fname] = f
        return self._funcs[fname]

    def solve(self, pose, form: Optional[str] = None):
        """One pose (7,) -> (count, q (max(count, 0), n), flags (max(count, 0),)).

        Raises AssertionError if the function wrote outside the rows it
        reported (or anything at all when it returned -1)."""
        f = self.symbol(form)
        p = np.ascontiguousarray(pose, dtype=float)
        if p.shape != (7,):
            raise ValueError(f"pose must have shape (7,), got {p.shape}")
        m = self.max_solutions + 1
        qbuf = np.full((m, self.n), _CANARY)
        fbuf = np.full(m, _IK_CANARY_INT, dtype=np.intc)
        n = f(p.ctypes.data_as(_DPTR), qbuf.ctypes.data_as(_DPTR),
              fbuf.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        k = max(n, 0)
        if n < -1 or n > self.max_solutions:
            raise AssertionError(f"{f.__name__} returned {n} (max {self.max_solutions})")
        if not (np.all(qbuf[k:] == _CANARY) and np.all(fbuf[k:] == _IK_CANARY_INT)):
            raise AssertionError(f"{f.__name__} returned {n} but wrote beyond row {k} "
                                 f"for pose {np.array2string(p, precision=17)}")
        return n, qbuf[:k].copy(), fbuf[:k].astype(int)

    def solve_batch(self, poses, form: Optional[str] = None):
        """Poses (N, 7) -> list of (count, q, flags)."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 7)
        return [self.solve(p, form) for p in poses]

    def solve_many(self, poses, form: Optional[str] = None):
        """Poses (N, 7) -> (counts (N,), q (N, max_solutions, n), flags (N, max_solutions)),
        one call per pose as :meth:`solve` makes it and with its checks: each
        pose gets rows of its own, one more than ``max_solutions``, filled with
        canaries; a count outside -1 … max_solutions or a row written past the
        count raises AssertionError.  Rows past a pose's count are NaN / -1 in
        the result.  (The buffers are allocated and checked once for all poses,
        the calls take addresses: about 3 µs a pose instead of :meth:`solve`'s 60.)"""
        fname = f"{self.name}_ik" if form is None else f"{self.name}_ik_{form}"
        key = (fname, "addresses")
        if key not in self._funcs:
            f = self.lib[fname]     # a function object of its own: argtypes are addresses
            f.argtypes = [ctypes.c_void_p] * 3
            f.restype = ctypes.c_int
            self._funcs[key] = f
        f = self._funcs[key]
        P = np.ascontiguousarray(np.asarray(poses, dtype=float).reshape(-1, 7))
        N, m = len(P), self.max_solutions + 1
        qbuf = np.full((N, m, self.n), _CANARY)
        fbuf = np.full((N, m), _IK_CANARY_INT, dtype=np.intc)
        pa, qa, fa = P.ctypes.data, qbuf.ctypes.data, fbuf.ctypes.data
        ps, qs, fs = P.strides[0], qbuf.strides[0], fbuf.strides[0]
        ret = np.fromiter((f(pa + i * ps, qa + i * qs, fa + i * fs) for i in range(N)), dtype=int, count=N)
        bad = np.flatnonzero((ret < -1) | (ret > self.max_solutions))
        if bad.size:
            raise AssertionError(f"{fname} returned {ret[bad[0]]} (max {self.max_solutions})")
        beyond = np.arange(m)[None, :] >= np.maximum(ret, 0)[:, None]
        untouched = np.all(qbuf == _CANARY, axis=-1) & (fbuf == _IK_CANARY_INT)
        wrote = np.flatnonzero((beyond & ~untouched).any(axis=1))
        if wrote.size:
            i = wrote[0]
            raise AssertionError(f"{fname} returned {ret[i]} but wrote beyond row {max(ret[i], 0)} "
                                 f"for pose {np.array2string(P[i], precision=17)}")
        q = np.where(beyond[..., None], np.nan, qbuf)[:, :-1]
        flags = np.where(beyond, -1, fbuf)[:, :-1].astype(int)
        return ret, q, flags

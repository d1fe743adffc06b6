"""The robot model: joints as screw axes at q = 0 in the base frame.

Every loader (robot file, D-H table, URDF) produces a :class:`Robot`; every
later stage reads only this.  Lengths are sympy expressions: exact rationals
for numbers (``0.375`` is kept as ``3/8``, so generated constants are the
decimal the user wrote) and symbols for named parameters, so a derivation can
keep link lengths symbolic or substitute their values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional

import sympy as sp

REVOLUTE = "revolute"
PRISMATIC = "prismatic"
JOINT_TYPES = (REVOLUTE, PRISMATIC)

#: |‖axis‖ - 1| above this is an error (a typo), below it the axis is normalised.
AXIS_NORM_TOL = 1e-6
#: |‖quaternion‖ - 1| above this is an error for a home orientation.
QUAT_NORM_TOL = 1e-6
#: Numbers this close to 0 or ±1 (after normalisation) are snapped exactly.
SNAP_TOL = 1e-12
#: Largest magnitude of any length (m) or angle (rad) in a robot description.
MAX_MAGNITUDE = 1e6
#: Longest robot name (characters): it names files and C identifiers.
MAX_NAME = 64
#: Longest error message (characters) before it is shortened.
_MAX_MESSAGE = 400


def printable(text, limit: int = _MAX_MESSAGE) -> str:
    """``text`` on one line: control characters, line breaks and other
    non-printable characters written as escapes, shortened beyond ``limit``."""
    text = str(text)
    out = "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in text)
    return out if len(out) <= limit else out[:limit - 3] + "..."


def number_problem(v: float, text=None):
    """Why a float may not be a length or angle (None when it may)."""
    shown = printable(text if text is not None else repr(v), 40)
    if not math.isfinite(v):
        return f"non-finite number {shown}"
    if abs(v) > MAX_MAGNITUDE:
        return f"{shown} is larger than {MAX_MAGNITUDE:g} in magnitude"
    return None


class RobotError(ValueError):
    """Bad robot input. The message names the file, the joint and the problem,
    on one line (whatever characters the input holds)."""

    def __init__(self, source: str, where: str, problem: str):
        self.source, self.where, self.problem = source, where, problem
        loc = f"{printable(source, 120)}: {printable(where, 120)}" if where else printable(source, 120)
        super().__init__(printable(f"{loc}: {problem}"))


Expr = sp.Expr
Vec3 = tuple  # tuple of three sympy expressions


@dataclass(frozen=True)
class Joint:
    """One joint, as a screw axis at q = 0 in the base frame.

    Attributes:
        name: the joint's name.
        type: ``"revolute"`` or ``"prismatic"``.
        axis: the unit direction (three sympy expressions).
        point: a point on the axis (not used by a prismatic joint's motion).
        limits: ``(lower, upper)`` floats (radians, metres for a prismatic
            joint), or None for a joint without limits.
    """

    name: str
    type: str  # REVOLUTE or PRISMATIC
    axis: Vec3  # unit direction in the base frame at q = 0
    point: Vec3  # any point on the axis (ignored for the motion of a prismatic joint)
    limits: Optional[tuple] = None  # (lower, upper) floats, radians or metres

    @property
    def revolute(self) -> bool:
        return self.type == REVOLUTE

    @property
    def sample_range(self) -> tuple:
        """(lower, upper) where values of the joint are sampled or swept: its
        limits, or -pi, pi for a joint without them."""
        return self.limits if self.limits is not None else (-math.pi, math.pi)


@dataclass(frozen=True)
class DHRow:
    """One D-H link. For a revolute joint theta = sign*q + offset, d fixed;
    for a prismatic joint d = sign*q + offset, theta fixed (stored in theta/d)."""

    type: str
    theta: Expr
    d: Expr
    a: Expr
    alpha: Expr
    offset: Expr = sp.Integer(0)
    sign: int = 1


@dataclass(frozen=True)
class DHTable:
    """A D-H table: its convention, its rows (:class:`DHRow`), an optional base
    and tool transform, and whether it was derived from the screw axes."""

    convention: str  # "standard" (distal) or "modified" (Craig)
    rows: tuple
    base: tuple = None  # 4x4 as nested tuples, None = identity
    tool: tuple = None  # 4x4 as nested tuples, None = identity
    derived: bool = False  # True when derived from the screw axes (not given by the user)


@dataclass(frozen=True)
class Robot:
    """A serial arm as every stage after the loaders sees it.

    Attributes:
        name: the name files, directories and C symbols are made from.
        source: where the numbers come from (the robot file's ``source``).
        joints: the joints (:class:`Joint`), base to tip.
        home_position: the tool frame's origin at q = 0.
        home_orientation: the tool frame's rotation at q = 0, ``(w, x, y, z)``.
        parameters: ``((symbol, value), ...)``: the named lengths, which the
            joints and home pose are written in.
        dh: the D-H table, given or derived from the axes, or None.
        origin: the file it was read from (for messages).
        load_args: the robot arguments that load it again (quoted in banners).
    """

    name: str
    source: str
    joints: tuple
    home_position: Vec3
    home_orientation: tuple  # (w, x, y, z)
    parameters: tuple = ()  # ((Symbol, value Expr), ...)
    dh: Optional[DHTable] = None
    origin: str = ""  # file the robot was read from, for messages and banners
    #: the robot arguments that load it again, as typed: ``(ROBOT, "--base", B,
    #: "--tip", T, "--name", N)`` (what the banners' regenerate line quotes)
    load_args: tuple = ()
    snaps: tuple = ()  # geometry.Snap records: round-off the geometry cleaner replaced
    near_tolerances: Optional[tuple] = None  # (rad, x length scale) of near-ideal IK; None: defaults

    @property
    def n(self) -> int:
        return len(self.joints)

    @property
    def c_name(self) -> str:
        return c_identifier(self.name)

    @property
    def parameter_values(self) -> dict:
        return {s: v for s, v in self.parameters}

    def numeric(self) -> "Robot":
        """The same robot with every parameter replaced by its value."""
        if not self.parameters:
            return self
        sub = self.parameter_values
        joints = tuple(replace(j, axis=tuple(_s(a, sub) for a in j.axis),
                               point=tuple(_s(p, sub) for p in j.point)) for j in self.joints)
        dh = None
        if self.dh is not None:
            rows = tuple(replace(r, theta=_s(r.theta, sub), d=_s(r.d, sub), a=_s(r.a, sub),
                                 alpha=_s(r.alpha, sub), offset=_s(r.offset, sub))
                         for r in self.dh.rows)
            dh = replace(self.dh, rows=rows,
                         base=_s_mat(self.dh.base, sub), tool=_s_mat(self.dh.tool, sub))
        return replace(self, joints=joints, dh=dh,
                       home_position=tuple(_s(p, sub) for p in self.home_position),
                       home_orientation=tuple(_s(p, sub) for p in self.home_orientation),
                       parameters=())

    def numeric_values(self):
        """(axes, points, home 4x4) as float numpy arrays, parameters substituted."""
        import numpy as np
        r = self.numeric()
        axes = np.array([[float(a) for a in j.axis] for j in r.joints])
        points = np.array([[float(p) for p in j.point] for j in r.joints])
        return axes, points, r.home_matrix_float()

    def home_matrix_float(self):
        import numpy as np
        r = self.numeric()
        w, x, y, z = (float(v) for v in r.home_orientation)
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix((w, x, y, z))
        T[:3, 3] = [float(v) for v in r.home_position]
        return T

    def length_scale(self) -> float:
        """A characteristic length of the arm (m): the largest distance of a joint
        point or the home position from the base origin, at least 1e-3."""
        r = self.numeric()
        pts = [j.point for j in r.joints] + [r.home_position]
        return max([1e-3] + [math.sqrt(sum(float(c) ** 2 for c in p)) for p in pts])


def as_expr(e) -> sp.Expr:
    """A number or sympy object as a sympy object; text is refused (text is read
    only by :mod:`derive.loaders.expr`, never by sympify)."""
    if isinstance(e, str):
        raise TypeError("text is not converted to an expression here")
    return sp.sympify(e)


def _s(e, sub):
    e = as_expr(e)
    return e.subs(sub) if e.free_symbols else e


def _s_mat(m, sub):
    if m is None:
        return None
    return tuple(tuple(_s(v, sub) for v in row) for row in m)


def quat_to_matrix(q):
    """Unit quaternions (..., 4) = (w, x, y, z) -> rotation matrices (..., 3, 3), floats."""
    import numpy as np
    q = np.asarray(q, float)
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def c_identifier(name: str) -> str:
    """The name as a C and Python identifier and a file name: ASCII letters,
    digits and underscores only (no path separator, no dot), not starting
    with a digit or an underscore."""
    out = "".join(ch if (ch.isascii() and (ch.isalnum() or ch == "_")) else "_" for ch in name)
    if not out or not out[0].isalpha():
        out = "r" + ("_" if not out.startswith("_") else "") + out
    return out


# ---------------------------------------------------------------------------
# numbers and validation shared by every loader

def exact_number(x) -> sp.Expr:
    """A float as the exact decimal it prints as (0.02 -> 1/50); ints exact."""
    if isinstance(x, bool):
        raise TypeError("boolean is not a number")
    if isinstance(x, int):
        return sp.Integer(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            raise ValueError(f"non-finite number {x!r}")
        if abs(x) < SNAP_TOL:
            return sp.Integer(0)
        for target in (1, -1):
            if abs(x - target) < SNAP_TOL:
                return sp.Integer(target)
        return sp.Rational(repr(x))
    if isinstance(x, sp.Expr):
        return x
    raise TypeError(f"not a number: {x!r}")


def check_finite(e: sp.Expr, values: dict, source: str, where: str) -> float:
    """The float value of ``e`` (parameters substituted): finite and of
    magnitude at most MAX_MAGNITUDE, else a RobotError."""
    try:
        v = float(as_expr(e).subs(values))
    except (TypeError, ValueError, OverflowError):
        raise RobotError(source, where, f"value {printable(e, 60)} does not evaluate to a number")
    problem = number_problem(v, str(e))
    if problem:
        raise RobotError(source, where, f"value {problem}")
    return v


def normalise_axis(axis: tuple, values: dict, source: str, where: str, strict: bool = True) -> tuple:
    """Check a direction is unit (within AXIS_NORM_TOL) and return it exactly unit.

    ``strict=False`` (URDF) accepts any nonzero length and normalises it."""
    if len(axis) != 3:
        raise RobotError(source, where, f"axis must have 3 components, got {len(axis)}")
    num = [check_finite(a, values, source, where + " axis") for a in axis]
    norm = math.sqrt(sum(v * v for v in num))
    if norm < 1e-9:
        raise RobotError(source, where, f"axis {list(num)} is zero")
    if strict and abs(norm - 1.0) > AXIS_NORM_TOL:
        raise RobotError(source, where, f"axis {list(num)} is not unit (norm {norm:.9g}; "
                                        f"tolerance {AXIS_NORM_TOL:g})")
    if any(as_expr(a).free_symbols for a in axis):
        return tuple(as_expr(a) for a in axis)  # symbolic axis: trust the user
    exact = [as_expr(a) for a in axis]
    n2 = sum(a * a for a in exact)
    if n2 == 1:
        return tuple(exact)
    # normalise in floating point, snap near 0/±1, keep as exact decimals
    return tuple(exact_number(v / norm) for v in num)


def validate(robot: Robot) -> Robot:
    """Structural checks common to every loader (axes already normalised)."""
    src = robot.origin or robot.name
    if not isinstance(robot.name, str) or not robot.name.strip():
        raise RobotError(src, "name", f"name must be a non-empty string, got {robot.name!r}")
    if len(robot.name) > MAX_NAME:
        raise RobotError(src, "name", f"name is {len(robot.name)} characters long (at most "
                                      f"{MAX_NAME}; give a shorter one with --name)")
    if not isinstance(robot.source, str):
        raise RobotError(src, "source", f"source must be a string, got {type(robot.source).__name__}")
    if robot.n == 0:
        raise RobotError(src, "joints", "no joints")
    names = set()
    for i, j in enumerate(robot.joints, 1):
        where = f"joint {i} ({j.name})"
        if j.name in names:
            raise RobotError(src, where, f"duplicate joint name {j.name!r}")
        names.add(j.name)
        if j.type not in JOINT_TYPES:
            raise RobotError(src, where, f"unknown joint type {j.type!r} (expected one of {', '.join(JOINT_TYPES)})")
        if j.limits is not None:
            lo, hi = j.limits
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
                raise RobotError(src, where, f"limits {list(j.limits)} must be finite with lower <= upper")
    return robot

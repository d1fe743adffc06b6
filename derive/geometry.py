"""The geometry cleaner: round-off in a robot description snapped to the exact
values it stands for, before anything is derived from it.

Robot descriptions carry the round-off of whoever wrote them: URDFs write
π/2 as ``1.57079632679`` (4.9e-12 off), a rotation composed in floating point
leaves ``6.1e-17`` where a zero was meant and ``1.0000000000000004`` where a
one was.  Derived exactly, such a number is a term that does not cancel, a
pair of axes that are "not quite" parallel, a constant like ``8.28e-51`` in
the generated code.  The cleaner replaces, with the tolerances below:

* an angle (URDF ``rpy``, D-H ``alpha``, ``theta``, revolute ``offset``)
  within :data:`ANGLE_TOL` rad of a multiple of π/12 by that multiple (exact);
* a unit vector (joint direction, home orientation quaternion) whose
  components are within :data:`DIRECTION_TOL` of 0, ±1/2, ±√2/2, ±√3/2 or ±1
  by those exact values, the other components rescaled so that the vector
  stays unit (exactly unit when every component snaps);
* a length (joint point, home position, D-H ``a``, ``d``, prismatic
  ``offset``, frame translations) of magnitude below :data:`LENGTH_DROP` × L
  (L the arm's length scale, :meth:`Robot.length_scale`) by 0, and one within
  :data:`NEAR_EXACT_ULPS` units in the last place of a decimal of at most
  :data:`NEAR_EXACT_DIGITS` significant digits by that decimal
  (``0.30000000000000004`` -> ``0.3``).

Each replacement is a :class:`Snap` on ``Robot.snaps`` (the URDF loader adds
its ``rpy`` snaps there, made before the rotations are composed so that axes,
points and the home pose stay consistent); ``derive ROBOT --explain`` lists
them and ``--exact-geometry`` turns the cleaner off.  Symbolic values
(parameters) and exact irrational values (``pi/2`` written as text) are left
as they are.  A snapped angle moves the geometry by at most ANGLE_TOL rad, so
FK of the cleaned arm matches FK of the file to about ANGLE_TOL × L.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import sympy as sp

from .robot import Robot, as_expr, exact_number

#: An angle this close (rad) to a multiple of π/12 is that multiple.
ANGLE_TOL = 1e-9
#: A unit-vector component this close to 0, ±1/2, ±√2/2, ±√3/2, ±1 is that value.
DIRECTION_TOL = 1e-9
#: A length below LENGTH_DROP × L (L the arm's length scale) is zero.
LENGTH_DROP = 1e-12
#: A float within this many units in the last place of a short decimal is that decimal ...
NEAR_EXACT_ULPS = 4
#: ... of at most this many significant digits.
NEAR_EXACT_DIGITS = 12

_HALF = sp.Rational(1, 2)
#: The exact unit-vector components (non-negative; signs are tried both ways).
_SPECIAL = (sp.Integer(0), _HALF, sp.sqrt(2) / 2, sp.sqrt(3) / 2, sp.Integer(1))
_SPECIAL_F = tuple(float(s) for s in _SPECIAL)


@dataclass(frozen=True)
class Snap:
    """One replaced value: where (a joint, the home pose, a D-H row), which
    field, the value before and after, and the largest difference."""

    where: str
    field: str
    old: str
    new: str
    diff: float

    def describe(self) -> str:
        return f"{self.where}: {self.field} {self.old} -> {self.new} (diff {self.diff:.2g})"


# ---------------------------------------------------------------------------
# single values

def is_number(e) -> bool:
    """A plain (rational or float) number, the only kind the cleaner changes."""
    e = as_expr(e)
    return bool(e.is_Rational or e.is_Float)


def snap_angle(a: float, tol: float = ANGLE_TOL):
    """The exact multiple of π/12 within ``tol`` of ``a`` (sympy), or None."""
    k = round(a / (math.pi / 12))
    if abs(a - k * math.pi / 12) <= tol:
        return sp.Rational(k, 12) * sp.pi
    return None


def _special_component(c: float, tol: float):
    for s, f in zip(_SPECIAL, _SPECIAL_F):
        if abs(abs(c) - f) <= tol:
            return s if c >= 0 or s == 0 else -s
    return None


def snap_unit(v, tol: float = DIRECTION_TOL):
    """The unit vector ``v`` (floats) with its special components exact and the
    others rescaled to keep it unit, as sympy numbers; None when no component
    is within ``tol`` of a special value it does not already have."""
    v = [float(c) for c in v]
    snapped = [_special_component(c, tol) for c in v]
    for attempt in range(2):
        fixed = [s for s in snapped if s is not None]
        rest = 1 - sum(s * s for s in fixed)  # exact: squares of the specials are rational
        free = [i for i, s in enumerate(snapped) if s is None]
        nf = math.sqrt(sum(v[i] ** 2 for i in free))
        if (not free and rest == 0) or (free and rest > 0 and nf > 0):
            break
        # the specials do not make a unit vector: keep only the zeros
        snapped = [s if s == 0 else None for s in snapped]
    else:
        return None
    if all(s is None or (s.is_Rational and float(s) == c) for s, c in zip(snapped, v)):
        return None  # every special component is already exactly that value
    out = list(snapped)
    if free:
        scale = math.sqrt(float(rest)) / nf
        for i in free:
            out[i] = exact_number(v[i] * scale)
    return tuple(out)


def _short_decimal(x: float):
    """The shortest decimal of at most NEAR_EXACT_DIGITS significant digits
    within NEAR_EXACT_ULPS ulps of ``x`` (a float), or None."""
    lim = NEAR_EXACT_ULPS * math.ulp(x)
    for digits in range(1, NEAR_EXACT_DIGITS + 1):
        d = float(f"{x:.{digits}g}")
        if abs(d - x) <= lim:
            return d
    return None


def clean_length(e, scale: float):
    """A numeric length cleaned (sympy), or None when it stays as it is."""
    if not is_number(e):
        return None
    x = float(e)
    if x == 0:
        return None
    if abs(x) < LENGTH_DROP * scale:
        return sp.Integer(0)
    d = _short_decimal(x)
    if d is None:
        return None
    new = exact_number(d)
    return None if new == as_expr(e) else new


def clean_angle(e, tol: float = ANGLE_TOL):
    if not is_number(e):
        return None
    new = snap_angle(float(e), tol)
    return None if new is None or new == as_expr(e) else new


def _fmt(e) -> str:
    e = as_expr(e)
    if e.is_Rational and not e.is_Integer:
        return repr(float(e))
    return str(e)


def _fmt_vec(v) -> str:
    return "[" + ", ".join(_fmt(c) for c in v) + "]"


def _diff(a, b) -> float:
    return abs(float(as_expr(a)) - float(as_expr(b)))


# ---------------------------------------------------------------------------
# the robot

class _Cleaner:
    def __init__(self, robot: Robot, tol: float):
        self.tol = tol
        self.scale = robot.length_scale()
        self.snaps = []

    def vector(self, v, where, field):
        """A point or translation, component by component."""
        out = list(v)
        for k, c in enumerate(v):
            new = clean_length(c, self.scale)
            if new is not None:
                self.snaps.append(Snap(where, f"{field}[{k}]", _fmt(c), _fmt(new), _diff(c, new)))
                out[k] = new
        return tuple(out)

    def unit(self, v, where, field):
        if not all(is_number(c) for c in v):
            return tuple(v)
        new = snap_unit(v, self.tol)
        if new is None or all(a == as_expr(b) for a, b in zip(new, v)):
            return tuple(v)
        self.snaps.append(Snap(where, field, _fmt_vec(v), _fmt_vec(new),
                               max(_diff(a, b) for a, b in zip(v, new))))
        return new

    def angle(self, e, where, field):
        new = clean_angle(e, self.tol)
        if new is None:
            return e
        self.snaps.append(Snap(where, field, _fmt(e), _fmt(new), _diff(e, new)))
        return new

    def length(self, e, where, field):
        new = clean_length(e, self.scale)
        if new is None:
            return e
        self.snaps.append(Snap(where, field, _fmt(e), _fmt(new), _diff(e, new)))
        return new

    def frame(self, M, where):
        """A 4x4 frame (nested tuples): rotation columns as unit vectors,
        the translation as lengths."""
        if M is None:
            return None
        rows = [list(r) for r in M]
        for j in range(3):
            col = self.unit([rows[i][j] for i in range(3)], where, f"rotation column {j}")
            for i in range(3):
                rows[i][j] = col[i]
        t = self.vector([rows[i][3] for i in range(3)], where, "translation")
        for i in range(3):
            rows[i][3] = t[i]
        return tuple(tuple(r) for r in rows)


def clean(robot: Robot, tol: float = ANGLE_TOL) -> Robot:
    """The robot with its round-off snapped (see the module docstring); the
    snaps appended to ``robot.snaps``.  A D-H table the robot file gives is
    cleaned and the screw axes rebuilt from it; a table derived from the
    screw axes is dropped (derive it again from the cleaned axes)."""
    c = _Cleaner(robot, tol)
    dh = robot.dh
    if dh is not None and not dh.derived:
        return _clean_dh(robot, c)
    joints = []
    for i, j in enumerate(robot.joints, 1):
        where = f"joint {i} ({j.name})"
        joints.append(replace(j, axis=c.unit(j.axis, where, "axis"),
                              point=c.vector(j.point, where, "point")))
    home_p = c.vector(robot.home_position, "home", "position")
    home_q = c.unit(robot.home_orientation, "home", "orientation")
    if not c.snaps:
        return robot
    return replace(robot, joints=tuple(joints), home_position=home_p, home_orientation=home_q,
                   dh=None if dh is not None and dh.derived else dh,
                   snaps=tuple(robot.snaps) + tuple(c.snaps))


def _clean_dh(robot: Robot, c: _Cleaner) -> Robot:
    from .loaders.dh import robot_with_table
    from .robot import REVOLUTE
    rows = []
    for i, (r, j) in enumerate(zip(robot.dh.rows, robot.joints), 1):
        where = f"dh joint {i} ({j.name})"
        fields = dict(a=c.length(r.a, where, "a"), alpha=c.angle(r.alpha, where, "alpha"))
        if r.type == REVOLUTE:
            fields.update(d=c.length(r.d, where, "d"), offset=c.angle(r.offset, where, "offset"))
        else:
            fields.update(theta=c.angle(r.theta, where, "theta"),
                          offset=c.length(r.offset, where, "offset"))
        rows.append(replace(r, **fields))
    table = replace(robot.dh, rows=tuple(rows), base=c.frame(robot.dh.base, "dh base"),
                    tool=c.frame(robot.dh.tool, "dh tool"))
    if not c.snaps:
        return robot
    return replace(robot_with_table(robot, table), snaps=tuple(robot.snaps) + tuple(c.snaps))


def explain(robot: Robot) -> str:
    """What the cleaner did, for ``--explain``."""
    head = (f"geometry cleaner: angles within {ANGLE_TOL:g} rad of a multiple of pi/12, unit-vector "
            f"components within {DIRECTION_TOL:g} of 0, 1/2, sqrt(2)/2, sqrt(3)/2, 1 snapped; "
            f"lengths below {LENGTH_DROP:g} x L = {LENGTH_DROP * robot.length_scale():.3g} m dropped; "
            f"floats within {NEAR_EXACT_ULPS} ulp of a decimal of <= {NEAR_EXACT_DIGITS} digits "
            "rounded (--exact-geometry: off)")
    if not robot.snaps:
        return head + "\n  no value changed"
    lines = [head, f"  {len(robot.snaps)} value(s) changed, largest difference "
                   f"{max(s.diff for s in robot.snaps):.2g}:"]
    lines += ["    " + s.describe() for s in robot.snaps]
    return "\n".join(lines)

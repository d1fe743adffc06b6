"""Axis relations of a robot at q = 0: which joint axes intersect, are parallel,
and whether the last three meet (spherical wrist).  Numeric, on the robot's
float values (parameters substituted).

Joint numbers are 1-based throughout (``relation(1, 2)`` is joints 1 and 2),
as in every message.  Tolerances:

- two lines are **parallel** when the angle between their directions (sign
  ignored) is at most :data:`ANGLE_TOL` radians;
- two lines **intersect** when their distance (length of the common normal,
  or the distance between them if parallel) is at most
  ``DISTANCE_TOL_REL * robot.length_scale()`` metres; parallel lines that
  intersect coincide.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

#: Angle between two axis directions (rad) at or below which they are parallel.
ANGLE_TOL = 1e-9
#: Distance between two axes, relative to the arm's length scale, at or below
#: which they intersect (distance tolerance = DISTANCE_TOL_REL * length_scale m).
DISTANCE_TOL_REL = 1e-9


@dataclass(frozen=True)
class AxisRelation:
    """How the axes of joints ``i`` and ``j`` (1-based) lie at q = 0."""

    i: int
    j: int
    angle: float  # between the directions, sign ignored, in [0, π/2] (rad)
    distance: float  # common normal length, or distance of parallel lines (m)
    parallel: bool
    intersecting: bool  # meet in a point, or coincide
    point: Optional[tuple]  # the intersection (midpoint of the common normal); None if parallel

    @property
    def coincident(self) -> bool:
        return self.parallel and self.intersecting


@dataclass(frozen=True)
class Structure:
    name: str
    source: str
    n: int
    revolute: tuple  # per joint
    axes: tuple  # unit directions, base frame, q = 0
    points: tuple  # a point on each axis
    home: tuple  # M as nested tuples (4x4)
    length_scale: float  # m
    angle_tol: float  # rad
    distance_tol: float  # m
    relations: dict = field(repr=False)  # {(i, j): AxisRelation}, 1-based, i < j
    spherical_wrist: bool = False  # axes 4, 5, 6 meet in one point (and 4∦5, 5∦6)
    wrist_centre: Optional[tuple] = None  # that point
    wrist_residual: float = math.inf  # largest distance of the wrist centre from axes 4, 5, 6 (m)
    axes_12_intersect: bool = False  # in a point (not coincident)
    point_12: Optional[tuple] = None
    axes_23_parallel: bool = False  # parallel and not coincident

    def relation(self, i: int, j: int) -> AxisRelation:
        return self.relations[(min(i, j), max(i, j))]

    def describe(self) -> str:
        lines = [f"axis structure of {self.name} ({self.n} joints, length scale {self.length_scale:.6g} m)",
                 f"  tolerances: parallel if angle <= {self.angle_tol:g} rad, "
                 f"intersecting if distance <= {self.distance_tol:.3g} m"]
        for (i, j), r in sorted(self.relations.items()):
            if r.parallel or r.intersecting:
                what = ("coincident" if r.coincident else "parallel" if r.parallel
                        else "intersect at " + _fmt(r.point))
                lines.append(f"  axes {i}, {j}: {what} (angle {r.angle:.3g} rad, distance {r.distance:.3g} m)")
        if self.n == 6:
            lines.append("  spherical wrist: " + (f"yes, centre {_fmt(self.wrist_centre)}" if self.spherical_wrist
                                                  else f"no (residual {self.wrist_residual:.3g} m)"))
        return "\n".join(lines)


def _fmt(p) -> str:
    return "(" + ", ".join(f"{v:.9g}" for v in p) + ")" if p is not None else "-"


def line_relation(i: int, j: int, k1, p1, k2, p2, angle_tol: float, distance_tol: float) -> AxisRelation:
    """Relation of the lines ``p1 + s k1`` and ``p2 + t k2`` (unit k1, k2)."""
    k1, p1, k2, p2 = (np.asarray(v, dtype=float) for v in (k1, p1, k2, p2))
    c = np.cross(k1, k2)
    sn, cs = float(np.linalg.norm(c)), float(abs(k1 @ k2))
    angle = math.atan2(sn, cs)
    w = p2 - p1
    parallel = angle <= angle_tol
    if parallel:
        distance = float(np.linalg.norm(w - k1 * (k1 @ w)))
        return AxisRelation(i, j, angle, distance, True, distance <= distance_tol, None)
    # closest points p1 + s k1, p2 + t k2; 1 - (k1·k2)² = sn² > 0 here
    b = float(k1 @ k2)
    d, e = float(k1 @ w), float(k2 @ w)
    den = sn * sn
    s = (d - b * e) / den
    t = (b * d - e) / den
    c1, c2 = p1 + s * k1, p2 + t * k2
    distance = float(np.linalg.norm(c1 - c2))
    point = tuple(float(v) for v in 0.5 * (c1 + c2))
    return AxisRelation(i, j, angle, distance, False, distance <= distance_tol, point)


def closest_point(axes, points):
    """The point nearest (least squares) to the lines ``points[i] + s axes[i]``,
    and its largest distance from any of them; (None, inf) if the lines are all parallel."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for k, p in zip(axes, points):
        P = np.eye(3) - np.outer(k, k)
        A += P
        b += P @ p
    if np.linalg.matrix_rank(A, tol=1e-9) < 3:
        return None, math.inf
    x = np.linalg.solve(A, b)
    res = max(float(np.linalg.norm((np.eye(3) - np.outer(k, k)) @ (x - p))) for k, p in zip(axes, points))
    return x, res


def analyse(robot) -> "Structure":
    """The axis relations of ``robot`` (a derive.robot.Robot) at q = 0."""
    axes, points, M = robot.numeric_values()
    L = robot.length_scale()
    angle_tol, distance_tol = ANGLE_TOL, DISTANCE_TOL_REL * L
    n = robot.n
    rel = {}
    for i in range(n):
        for j in range(i + 1, n):
            rel[(i + 1, j + 1)] = line_relation(i + 1, j + 1, axes[i], points[i], axes[j], points[j],
                                                angle_tol, distance_tol)
    kw = {}
    if n >= 3:
        r12, r23 = rel[(1, 2)], rel[(2, 3)]
        kw.update(axes_12_intersect=r12.intersecting and not r12.parallel,
                  point_12=r12.point if (r12.intersecting and not r12.parallel) else None,
                  axes_23_parallel=r23.parallel and not r23.intersecting)
    if n == 6:
        c, res = closest_point(axes[3:6], points[3:6])
        ok = (c is not None and res <= distance_tol
              and not rel[(4, 5)].parallel and not rel[(5, 6)].parallel)
        kw.update(spherical_wrist=bool(ok), wrist_residual=float(res),
                  wrist_centre=tuple(float(v) for v in c) if ok else None)
    return Structure(
        name=robot.name, source=robot.origin or robot.name, n=n,
        revolute=tuple(j.revolute for j in robot.joints),
        axes=tuple(tuple(float(v) for v in a) for a in axes),
        points=tuple(tuple(float(v) for v in p) for p in points),
        home=tuple(tuple(float(v) for v in row) for row in M),
        length_scale=float(L), angle_tol=angle_tol, distance_tol=distance_tol,
        relations=rel, **kw)

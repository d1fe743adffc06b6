"""The reversed chain of a serial arm: the same mechanism read from the tool.

With ``T = exp(ξ1 q1) … exp(ξn qn) M`` (space frame, CONVENTIONS.md),

    T⁻¹ = M⁻¹ exp(−ξn qn) … exp(−ξ1 q1) = exp(ξ'1 q'1) … exp(ξ'n q'n) M'

with ``q'i = q(n+1−i)``, ``M' = M⁻¹`` and ``ξ'i = −Ad(M⁻¹) ξ(n+1−i)``: joint
i of the reversed chain is joint n+1−i of the arm, its direction
``−R_Mᵀ k`` and its point ``R_Mᵀ (p − t_M)``, all in the tool frame at q = 0
(the reversed chain's base).  An IK family of the reversed chain solves the
arm: solve for the target ``T⁻¹`` and read the angles backwards.  A
spherical shoulder (axes 1, 2, 3 meet) is a spherical wrist of the reversed
chain; axes 3 ∥ 4 ∥ 5 with axes 1, 2 meeting are the UR family's 2 ∥ 3 ∥ 4
with 5, 6 meeting.

The reversed robot keeps exact values: the rotation of M is taken with its
entries snapped to 0 and ±1 where they are within round-off of them (the
robot file's quaternion is a decimal), lengths stay exact rationals or
expressions in the robot's parameters.
"""
from __future__ import annotations

import math
from dataclasses import replace

import sympy as sp

from ..robot import Robot, exact_number

#: entries of the home rotation within this of 0 or ±1 are snapped (a decimal
#: quaternion such as 0.707106781186548 gives entries 1e-16 off)
SNAP_TOL = 1e-12


def _snap(x):
    if x.free_symbols:
        return x
    v = float(x)
    for target in (0, 1, -1):
        if abs(v - target) <= SNAP_TOL:
            return sp.Integer(target)
    return sp.nsimplify(x)


def home_rotation(robot: Robot) -> sp.Matrix:
    """R_M of the robot as an exact matrix (entries near 0, ±1 snapped)."""
    from ..algebra.quaternion import to_matrix
    return to_matrix(robot.home_orientation).applyfunc(lambda e: _snap(sp.expand(e)))


def _unit(v, like):
    """v exactly unit: as it is when its norm² is 1 exactly (or symbolic),
    else normalised in floating point and kept as exact decimals."""
    n2 = sp.expand(sum(x * x for x in v))
    if n2.free_symbols or n2 == 1:
        return tuple(v)
    num = [float(x) for x in v]
    norm = math.sqrt(sum(x * x for x in num))
    return tuple(exact_number(x / norm) for x in num)


def reversed_robot(robot: Robot) -> Robot:
    """The reversed chain of ``robot`` (module doc), named ``<name>_reversed``;
    no D-H table (the loaders' ``with_dh`` derives one from the axes)."""
    R = home_rotation(robot)
    Rt = R.T
    t = sp.Matrix(robot.home_position)
    joints = []
    for j in reversed(robot.joints):
        a = tuple(sp.expand(-x) for x in Rt * sp.Matrix(j.axis))
        p = tuple(sp.expand(x) for x in Rt * (sp.Matrix(j.point) - t))
        joints.append(replace(j, axis=_unit(a, j.axis), point=p))
    w, x, y, z = robot.home_orientation
    home = tuple(sp.expand(-v) for v in Rt * t)
    return replace(robot, name=f"{robot.name}_reversed", joints=tuple(joints), home_position=home,
                   home_orientation=(w, -x, -y, -z), dh=None,
                   source=f"reversed chain of {robot.source}")


def with_reversed_dh(robot: Robot) -> Robot:
    """The reversed chain with a D-H table derived from its axes (for the
    ``dh`` formulation), when one can be derived."""
    from ..loaders import with_dh
    return with_dh(reversed_robot(robot))

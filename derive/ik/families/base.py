"""Names, tolerances and the Step record shared by plan.py and the family modules.

Here rather than in plan.py because plan.py dispatches to the family modules,
which build the steps (no import cycles); plan.py re-exports every name.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FAMILY_INTERSECTING = "spherical_two_intersecting"
FAMILY_PARALLEL = "spherical_two_parallel"
FAMILY_THREE_PARALLEL = "three_parallel_two_intersecting"
FAMILY_FIRST_THREE_PARALLEL = "first_three_parallel_two_intersecting"
#: IK-Geo's ``spherical``: a spherical wrist, axes 1, 2, 3 in general position (SP5)
FAMILY_SPHERICAL = "spherical"
#: IK-Geo's ``three_parallel``: axes 2 ∥ 3 ∥ 4, axes 5, 6 skew (SP6)
FAMILY_THREE_PARALLEL_SKEW = "three_parallel"
DIRECT_FAMILIES = (FAMILY_INTERSECTING, FAMILY_PARALLEL, FAMILY_THREE_PARALLEL, FAMILY_FIRST_THREE_PARALLEL,
                   FAMILY_SPHERICAL, FAMILY_THREE_PARALLEL_SKEW)
#: families whose plan starts from the point where axes 5, 6 meet (no spherical wrist)
PARALLEL_56_FAMILIES = (FAMILY_THREE_PARALLEL, FAMILY_FIRST_THREE_PARALLEL)
SPHERICAL_FAMILIES = (FAMILY_INTERSECTING, FAMILY_PARALLEL)
#: A family of the reversed chain (reverse.py) is the arm's family ``reversed_<family>``.
REVERSED_PREFIX = "reversed_"
REVERSED_FAMILIES = tuple(REVERSED_PREFIX + f for f in DIRECT_FAMILIES)
FAMILIES = DIRECT_FAMILIES + REVERSED_FAMILIES
#: What each family of the reversed chain is on the arm itself (joint i' = joint 7 − i).
REVERSED_SHAPES = {
    FAMILY_INTERSECTING: "spherical shoulder: axes 1, 2, 3 meet; axes 5, 6 meet",
    FAMILY_PARALLEL: "spherical shoulder: axes 1, 2, 3 meet; axes 4 ∥ 5",
    FAMILY_THREE_PARALLEL: "axes 3 ∥ 4 ∥ 5; axes 1, 2 meet",
    FAMILY_FIRST_THREE_PARALLEL: "axes 4 ∥ 5 ∥ 6; axes 1, 2 meet",
    FAMILY_SPHERICAL: "spherical shoulder: axes 1, 2, 3 meet; axes 4, 5, 6 in general position",
    FAMILY_THREE_PARALLEL_SKEW: "axes 3 ∥ 4 ∥ 5; axes 1, 2 skew",
}

#: A solution is exact when FK reproduces the target to this: rotation entries
#: (dimensionless) and translation relative to the arm's length scale.
POSE_TOL = 1e-9
#: A configuration whose wrist or arm measure (:func:`singularity`) is at or
#: below this is singular (dimensionless: a sine, or det J / length_scale³).
SINGULAR_TOL = 1e-9
#: Two solutions closer than this in every joint (rad, mod 2π) are one.
DUPLICATE_TOL = 1e-9


@dataclass(frozen=True)
class Step:
    name: str
    subproblem: str  # "setup", "SP1" … "SP6", "difference"
    joints: tuple  # 1-based joints this step determines
    equation: str
    data: dict = field(default_factory=dict)  # name -> float or tuple of floats
    branches: int = 1  # most solutions this step can add per incoming branch


def _t(v) -> tuple:
    return tuple(float(x) + 0.0 for x in np.asarray(v, dtype=float).ravel())  # + 0.0: no -0


def _unit(v):
    return v / np.linalg.norm(v)

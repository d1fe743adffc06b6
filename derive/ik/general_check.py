"""The general 6R method's round trip at generation time.

The elimination (families/general_6r.py) passes algebraic checks that do not
prove the run time finds every solution: before the run time changed its
variable where real eigenvalues cluster, the Franka Panda's chain of joints
1-6 (axes 1, 3, 5 coincident at home, 1, 2, 3 meeting) passed them and got
the generating joint vector back for 21 of 32 random poses.  So before the
method is generated for an arm, :func:`round_trip` solves the FK poses of
ROUND_TRIP_POSES seeded random joint vectors (within the limits) with the
same run time the generated NumPy module carries (plan.solve) and counts the
generating vectors found among the solutions that reproduce their pose (exact
or singular); the pipeline generates the method only if at least
ROUND_TRIP_MIN of them are."""
from __future__ import annotations

import math

import numpy as np

#: random joint vectors solved at generation time
ROUND_TRIP_POSES = 32
#: the fraction of them whose generating vector must come back (a rare miss near a
#: singularity is the method's nature on a random arm, a loss on a third of the poses is not)
ROUND_TRIP_MIN = 0.9
#: a generating vector is found when an exact solution is within this of it (rad, wrapped)
FOUND_TOL = 1e-6


def round_trip(pl, robot) -> tuple:
    """(found, tried, a joint vector not found or None) for the general plan ``pl`` of
    the 6R ``robot``."""
    from .plan import LEAST_SQUARES, forward, solve
    rng = np.random.default_rng(6)
    lo, hi = np.array([j.sample_range for j in robot.joints], dtype=float).T
    found, missed = 0, None
    for q in rng.uniform(lo, hi, size=(ROUND_TRIP_POSES, 6)):
        sols = solve(pl, forward(pl, q))
        if any(flag != LEAST_SQUARES and np.abs((s - q + math.pi) % (2 * math.pi) - math.pi).max() <= FOUND_TOL
               for s, flag in sols):
            found += 1
        elif missed is None:
            missed = q
    return found, ROUND_TRIP_POSES, missed

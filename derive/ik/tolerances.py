"""Tolerances of the generated IK code (derive_ik.py and the builders it uses;
explain_generated() states them)."""

#: Discriminants below -CLAMP_TOL (relative) are least-squares (clamped beyond round-off).
CLAMP_TOL = 1e-10
#: Discriminants below +NEAR_TOL (relative; the two roots within ~1e-6 rad) flag
#: the solution singular (stretched or folded elbow, wrist at the shoulder offset).
NEAR_TOL = 1e-12
#: Discriminants below +DUP_TOL (the roots within ~1e-9 rad) drop the "−" root: one solution.
DUP_TOL = 1e-18
#: SP1 (and the SP4 of θ1 in the parallel family) with the point within
#: ~1e-9 L of the axis flags the solution singular: |x⊥|²|z⊥|² <= SING_TOL · L⁴.
#: The angle is still computed from the pair (its components carry absolute
#: errors ~1e-16 L, so it stays accurate); only when the pair vanishes to
#: FREE_TOL (|x⊥||z⊥| <= 1e-30 L²) is the free angle set to the representative 0.
SING_TOL = 1e-36
FREE_TOL = 1e-60
#: The wrist (axes 4 ∥ 6 at q = 0, 5 ⟂ 4) is singular when sin θ5 <= WRIST_SING_TOL;
#: below WRIST_FREE_TOL θ4 is set to 0 and θ6 takes the sum.
WRIST_SING_TOL = 1e-9
WRIST_FREE_TOL = 1e-13
#: Three-parallel family: the θ6 pair |x⊥|²|z⊥|² below this (θ5 within ~1e-11 of
#: axis 6 ∥ 2, 3, 4) sets φ from the position and θ6 takes the rest.
WRIST3_FREE_TOL = 1e-44
#: First-three-parallel family: with θ6 free, a θ4 branch whose θ6 equation is
#: off by more than this (dimensionless: a difference of unit-vector components)
#: is least squares.
FREE3_RESIDUAL_TOL = 1e-10

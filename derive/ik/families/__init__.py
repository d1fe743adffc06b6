"""The IK families of plan.py, one module each: the planner (the plan's steps),
why the family applies or not, the numeric candidates that plan.solve checks,
and the singularity measures.  base.py holds the names and the Step record."""

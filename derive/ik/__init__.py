"""Inverse kinematics: subproblems, axis structure, IK plans (numeric reference layer)."""

"""Symbolic algebra over sympy expressions: quaternions, dual quaternions, SE(3)."""

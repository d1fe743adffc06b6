"""derive: closed-form robot kinematics derived with sympy, emitted as NumPy and C."""
__version__ = "0.1.0"

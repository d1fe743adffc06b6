"""The generated IK program of each family, one module each (derive_ik.py chains them)."""

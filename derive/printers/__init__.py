"""Printers: a program -> code text (C99, NumPy), through the shared walker."""

"""The shipped robots' checked-in solvers, generated/<name>/, for tests that
need a shipped robot's NumPy module or C library but not a fresh run of the
generator.

tests/test_golden.py regenerates every shipped robot and holds generated/
byte-identical to it, so these files are what ``derive NAME --out DIR``
writes now; regenerating them again in every test file only costs time.
Tests of the generator itself (other arms, other options) still generate.

Each module is imported and each C file compiled at most once per process
(``cc`` with the strict flags of tests/cbuild.py, into a temporary directory
removed at exit).
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import cbuild
import reference as ref

GENERATED = ref.REPO / "generated"
ROBOTS = ref.SHIPPED_ROBOTS

_BUILD = []
_LIBS = {}


def directory(name: str) -> Path:
    """generated/<name>/, which must hold <name>.py, .h and .c."""
    if name not in ROBOTS:
        raise ValueError(f"{name!r} is not a shipped robot {ROBOTS}")
    d = GENERATED / name
    missing = [f"{name}{ext}" for ext in (".py", ".h", ".c") if not (d / f"{name}{ext}").is_file()]
    assert not missing, f"generated/{name}/ lacks {missing} (regenerate: derive {name} --out generated)"
    return d


def module(name: str):
    """The imported NumPy module generated/<name>/<name>.py (one per process)."""
    from derive.genmod import import_module
    return import_module(directory(name) / f"{name}.py")


def library(name: str) -> Path:
    """generated/<name>/<name>.c compiled to a shared library (once per process)."""
    if name not in _LIBS:
        if not _BUILD:
            d = Path(tempfile.mkdtemp(prefix="derive-shipped-"))
            atexit.register(shutil.rmtree, d, True)
            _BUILD.append(d)
        _LIBS[name] = cbuild.compile_shared(directory(name) / f"{name}.c", _BUILD[0] / name)
    return _LIBS[name]


def fk_solver(name: str) -> cbuild.CSolver:
    """ctypes FK solver of the checked-in C (``<name>_fk*``)."""
    return cbuild.CSolver(library(name), name, ref.load_robot(name).n)


def ik_solver(name: str, max_solutions: int = 8) -> cbuild.CIKSolver:
    """ctypes IK solver of the checked-in C (``<name>_ik*``)."""
    return cbuild.CIKSolver(library(name), name, ref.load_robot(name).n, max_solutions)

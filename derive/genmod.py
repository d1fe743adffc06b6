"""Generate a robot's solvers into a directory and import the NumPy module.

Used by ``derive bench``, ``derive simulate`` and ``derive draw``: they run the
same generator as ``derive ROBOT`` (through :func:`derive.cli.main`) and work
on what it wrote, so they measure and animate exactly the emitted code.
"""
from __future__ import annotations

import atexit
import contextlib
import importlib.util
import io
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from . import loaders


@dataclass
class Generated:
    robot: object          # derive.robot.Robot
    directory: Path        # <out>/<name>
    py: Path
    h: Path
    c: Path
    counts_table: str      # what `derive ROBOT` printed on stdout

    def module(self):
        return import_module(self.py)


def _paths(robot, out_dir):
    d = Path(out_dir) / robot.c_name
    stem = robot.c_name
    return d, d / f"{stem}.py", d / f"{stem}.h", d / f"{stem}.c"


def generate(spec: str, out_dir, extra_args=()) -> Generated:
    """Run ``derive SPEC --out OUT_DIR -q`` in-process; raise on failure."""
    from .commands.cli import _derive
    robot = loaders.load(spec)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = _derive([spec, "--out", str(out_dir), "-q", *extra_args])  # bad input raises RobotError
    if rc != 0:
        raise RuntimeError(f"derive {spec} failed (exit {rc})")
    d, py, h, c = _paths(robot, out_dir)
    return Generated(robot, d, py, h, c, buf.getvalue())


def existing(spec: str, out_dir) -> Generated:
    """A robot already generated into OUT_DIR (e.g. the checkout's generated/)."""
    robot = loaders.load(spec)
    d, py, h, c = _paths(robot, out_dir)
    if not py.exists():
        raise FileNotFoundError(f"{py} does not exist (run `derive {spec} --out {out_dir}`)")
    return Generated(robot, d, py, h, c, "")


_TMP = []
_CACHE = {}


def _tmpdir() -> Path:
    if not _TMP:
        d = Path(tempfile.mkdtemp(prefix="derive-gen-"))
        _TMP.append(d)
        atexit.register(shutil.rmtree, d, True)
    return _TMP[0]


def cached(spec: str, generated_dir=None) -> Generated:
    """Fresh generation into a per-process temporary directory (once per robot),
    or, with ``generated_dir``, the files already there."""
    key = (spec, str(generated_dir) if generated_dir else None)
    if key not in _CACHE:
        _CACHE[key] = existing(spec, generated_dir) if generated_dir else generate(spec, _tmpdir())
    return _CACHE[key]


_MODS = {}


def import_module(py_path):
    """Import a generated NumPy module from its file (no bytecode written)."""
    py_path = Path(py_path).resolve()
    if py_path in _MODS:
        return _MODS[py_path]
    modname = f"_derive_generated_{len(_MODS)}_{py_path.stem}"
    spec = importlib.util.spec_from_file_location(modname, py_path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {py_path}")
    mod = importlib.util.module_from_spec(spec)
    old = sys.dont_write_bytecode
    sys.dont_write_bytecode = True
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.dont_write_bytecode = old
    _MODS[py_path] = mod
    return mod

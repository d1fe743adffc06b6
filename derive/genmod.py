"""Generate a robot's solvers into a directory and import the NumPy module.

Used by ``derive bench``, ``accuracy``, ``simulate`` and ``draw``: they
generate through :func:`derive.pipeline.generate` (what ``derive ROBOT``
runs) and work on what it wrote, so they measure and animate exactly the
emitted code.
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .binding import import_module  # noqa: F401  (imported from here by the commands and tests)
from .pipeline import GeneratedFiles, generate as _generate, robot as _load


@dataclass
class Generated:
    robot: object          # derive.robot.Robot
    directory: Path        # <out>/<name>
    py: Path
    h: Path
    c: Path
    files: GeneratedFiles = None   # what derive.generate returned (None for existing files)

    def module(self):
        return import_module(self.py)


def _located(robot, out_dir, files=None) -> Generated:
    d = Path(out_dir) / robot.c_name
    stem = robot.c_name
    return Generated(robot, d, d / f"{stem}.py", d / f"{stem}.h", d / f"{stem}.c", files)


def generate(robot, out_dir, progress=None, **options) -> Generated:
    """:func:`derive.generate` of ``robot`` (a Robot or a spec) into ``out_dir``."""
    r = _load(robot)
    return _located(r, out_dir, _generate(r, out_dir, progress=progress, **options))


def existing(robot, out_dir) -> Generated:
    """A robot already generated into OUT_DIR (e.g. the checkout's generated/)."""
    r = _load(robot)
    g = _located(r, out_dir)
    if not g.py.exists():
        raise FileNotFoundError(f"{g.py} does not exist (run `derive {r.name} --out {out_dir}`)")
    return g


_TMP = []
_CACHE = {}


def tmpdir() -> Path:
    """A temporary directory for this process, removed at exit."""
    if not _TMP:
        d = Path(tempfile.mkdtemp(prefix="derive-gen-"))
        _TMP.append(d)
        atexit.register(shutil.rmtree, d, True)
    return _TMP[0]


def cached(robot, generated_dir=None, progress=None) -> Generated:
    """Fresh generation into a per-process temporary directory (once per robot),
    or, with ``generated_dir``, the files already there."""
    r = _load(robot)
    key = (r.load_args or r.name, str(generated_dir) if generated_dir else None)
    if key not in _CACHE:
        _CACHE[key] = existing(r, generated_dir) if generated_dir else generate(r, tmpdir(), progress)
    return _CACHE[key]

"""What every loader shares: the bounded file reader and the check of a
section's keys (a leaf module: the loaders import it, it imports none of them)."""
from __future__ import annotations

import difflib
from pathlib import Path

from ..robot import RobotError, printable

#: Known keys of a robot file's ``home`` section (also a D-H file's ``base``/``tool``).
HOME_KEYS = ("position", "orientation")


def read_input(path: Path, src: str, max_bytes: int, what: str) -> bytes:
    """The bytes of an input file, at most ``max_bytes``, with one-line errors
    for what the file system says (``what`` names the kind of file expected)."""
    try:
        if path.is_dir():
            raise RobotError(src, "", f"is a directory, not {what}")
        size = path.stat().st_size
        if size > max_bytes:
            raise RobotError(src, "", f"file is {size} bytes (at most {max_bytes})")
        return path.read_bytes()
    except OSError as e:
        raise RobotError(src, "", f"cannot read file ({e.strerror or e})")


def check_keys(d: dict, known, source: str, where: str):
    """A RobotError for the first key of ``d`` that is not in ``known``."""
    for k in d:
        if k not in known:
            near = difflib.get_close_matches(str(k), known, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else f" (known: {', '.join(known)})"
            raise RobotError(source, where, f"unknown field {printable(k, 40)!r}{hint}")



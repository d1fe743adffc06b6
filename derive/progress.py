"""Progress on stderr: one line per stage, and a tqdm bar over long loops.

The bar is drawn only when stderr is a terminal (a log file or a pipe gets the
stage lines alone) and never when the caller asked for silence (``-q``).
Stage lines go through ``tqdm.write`` so that they do not break a bar that is
being drawn.
"""
from __future__ import annotations

import sys

from tqdm import tqdm


def _tty() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def bar(iterable=None, *, total=None, desc=None, unit="it", enabled=True):
    """``iterable`` wrapped in a tqdm bar on stderr; when ``enabled`` is false or
    stderr is not a terminal, the bar is disabled (iterating costs nothing more)."""
    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr, leave=False,
                disable=not (enabled and _tty()), dynamic_ncols=True)


def stderr_lines(quiet: bool = False):
    """The ``progress`` callable of the commands: each line to stderr, or None with ``quiet``."""
    if quiet:
        return None

    def write(line: str):
        tqdm.write(line, file=sys.stderr)
        sys.stderr.flush()
    return write

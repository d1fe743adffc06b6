"""Untrusted text (robot names, sources, file names, commands) made safe for
the place it is written to: a C comment, a Python docstring, LaTeX, a shell.

Every function first reduces the text to one line of printable characters
(control characters and line breaks become spaces), so nothing can end a
line comment or start a new statement; then it escapes what ends or changes
a comment or string of that language.
"""
from __future__ import annotations

import shlex

#: Longest piece of untrusted text written into a generated file.
MAX_TEXT = 300


def one_line(text, limit: int = MAX_TEXT) -> str:
    text = "".join(ch if ch.isprintable() else " " for ch in str(text))
    return text if len(text) <= limit else text[:limit - 3] + "..."


def c_comment(text) -> str:
    """Text inside ``/* ... */`` or after ``//``: no ``*/``, no ``/*`` (which
    -Wcomment rejects), no trigraph ``??``, no backslash (a line splice)."""
    t = one_line(text).replace("\\", "/")
    while "*/" in t or "/*" in t or "??" in t:
        t = t.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")
    return t


def py_docstring(text) -> str:
    """Text inside a ``\"\"\"`` docstring: backslashes and double quotes escaped,
    so the string holds the text as given and cannot end early."""
    return one_line(text).replace("\\", "\\\\").replace('"', '\\"')


def py_comment(text) -> str:
    """Text after ``#``: one line is enough."""
    return one_line(text)


_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#",
    "%": r"\%", "_": r"\_", "^": r"\textasciicircum{}", "~": r"\textasciitilde{}",
    "<": r"\textless{}", ">": r"\textgreater{}", "|": r"\textbar{}", '"': "''",
}


def latex_text(text) -> str:
    """Text for LaTeX's text mode: every special character escaped, non-ASCII
    characters (which pdflatex may not know) replaced by ``?``."""
    t = one_line(text)
    return "".join(_LATEX_SPECIAL.get(ch, ch if ch.isascii() else "?") for ch in t)


def latex_comment(text) -> str:
    """Text after ``%``: one line, so the comment cannot end early (and no
    ``^^`` notation, which TeX reads as a character code)."""
    t = one_line(text)
    while "^^" in t:
        t = t.replace("^^", "^ ^")
    return t


def shell_command(argv) -> str:
    """A command line that a POSIX shell runs as ``argv``."""
    return " ".join(shlex.quote(str(a)) for a in argv)

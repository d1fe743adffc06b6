"""What every derive command parses the same way: the argument parser (a
command-line error is one line on stderr and exit status 2; argparse would
print the usage first) and the robot arguments ``ROBOT --base --tip --name``."""
from __future__ import annotations

import argparse
import sys

from ..robot import printable


class ArgumentParser(argparse.ArgumentParser):
    def error(self, message):
        print(f"{self.prog}: error: {printable(message)} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


ROBOT_HELP = "a shipped robot name, or a path to a .yaml robot/D-H file or a .urdf"


def add_robot_arguments(parser, default: str = None):
    """Add ``ROBOT`` (optional when ``default`` is given), ``--base``, ``--tip``
    and ``--name`` to ``parser``: the robot arguments of every command."""
    if default is None:
        parser.add_argument("robot", help=ROBOT_HELP)
    else:
        parser.add_argument("robot", nargs="?", default=default, help=f"{ROBOT_HELP} (default: {default})")
    g = parser.add_argument_group("robot")
    g.add_argument("--base", help="URDF base link (required for a URDF)")
    g.add_argument("--tip", help="URDF tip link, the tool frame (required for a URDF)")
    g.add_argument("--name", help="robot name: output directory, file names, C symbols (default: the "
                                  "file's name; for a URDF <robot>_<tip>)")
    return parser


def load_robot(args):
    """The robot the parsed robot arguments name (see :func:`derive.robot`)."""
    from ..pipeline import robot
    return robot(args.robot, base=args.base, tip=args.tip, name=args.name)


def add_quiet(parser):
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress output (stage lines and progress bars on stderr)")
    return parser


def split_list(text):
    """``"a, b,,c"`` -> ``("a", "b", "c")``; None for None."""
    if text is None:
        return None
    return tuple(t.strip() for t in text.split(",") if t.strip())

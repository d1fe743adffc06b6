"""The argument parser of every derive command: a command-line error is one
line on stderr and exit status 2 (argparse would print the usage first)."""
from __future__ import annotations

import argparse
import sys

from ..robot import printable


class ArgumentParser(argparse.ArgumentParser):
    def error(self, message):
        print(f"{self.prog}: error: {printable(message)} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)

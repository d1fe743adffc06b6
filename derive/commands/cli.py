"""The ``derive`` command line: argument parsing and printing only; the work
is :mod:`derive.pipeline`'s."""
from __future__ import annotations

import sys
import time

from .args import ArgumentParser, add_quiet, add_robot_arguments, load_robot, split_list
from ..robot import RobotError, printable


def _parser():
    p = ArgumentParser(
        prog="derive",
        description="Derive closed-form kinematics of a serial arm and emit NumPy and C solvers. "
                    "Other commands: derive {tables,accuracy,bench,simulate,draw} --help.")
    add_robot_arguments(p)
    p.add_argument("--out", default="generated", help="output directory (default: generated)")
    p.add_argument("--forms", default=None,
                   help="comma-separated formulations among dh, poe, quaternion, dualquat, for FK and "
                        "IK alike (default: all that apply)")
    p.add_argument("--symbolic", action="store_true",
                   help="keep the robot file's parameters (link lengths) as symbols")
    p.add_argument("--angle-sums", action="store_true",
                   help="rewrite c_i c_j - s_i s_j as cos(q_i + q_j) and the like: fewer "
                        "multiplications, more trig calls")
    p.add_argument("--explain", action="store_true",
                   help="print the axis structure and the IK plan (subproblems, tolerances) and stop")
    p.add_argument("--emit", default="code",
                   help="comma-separated outputs: code (NumPy and C, the default), latex (the derivation "
                        "as a document), listing (with latex: the programs as an appendix), ikfast "
                        "(<name>_ikfast_solver.cpp for MoveIt's IKFast plugin, with the C it includes)")
    p.add_argument("--no-ik", action="store_true", help="generate forward kinematics only")
    p.add_argument("--method", default="auto", choices=("auto", "general"),
                   help="IK method: auto (a closed-form family where one applies, else the general 6R "
                        "method), general (the general 6R method on any 6R arm)")
    p.add_argument("--free", default=None, metavar="JOINT",
                   help="7-joint arms: the joint whose angle becomes a run-time input; the IK of the other "
                        "joints' 6R chain for every value (NumPy ik(pose, free, ...), ik_sweep; C "
                        "<name>_ik(pose, free, q, flags)); --explain without it suggests one")
    add_quiet(p)
    return p


def _command(name):
    def run(argv):
        import importlib
        return importlib.import_module(f"derive.commands.{name}").main(argv)
    return run


SUBCOMMANDS = {name: _command(name) for name in ("tables", "bench", "simulate", "draw", "accuracy")}


def main(argv=None) -> int:
    """The ``derive`` command.  Bad input (robot file, command line, file
    system) is one line on stderr and exit status 2, never a traceback."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] in SUBCOMMANDS:
            return SUBCOMMANDS[argv[0]](argv[1:])
        return _derive(argv)
    except RobotError as e:
        print(f"derive: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        where = printable(e.filename) if e.filename else "derive"
        print(f"derive: error: {where}: {printable(e.strerror or e)}", file=sys.stderr)
        return 2


def _derive(argv) -> int:
    from .. import pipeline
    from ..progress import stderr_lines
    args = _parser().parse_args(argv)
    progress = stderr_lines(args.quiet)
    log = progress or (lambda line: None)
    t0 = time.perf_counter()
    robot = load_robot(args)
    log(f"[derive] {printable(robot.name, 80)}: {robot.n} joints from "
        f"{printable(robot.origin) or printable(robot.name, 80)} ({time.perf_counter() - t0:.2f} s)")
    if args.explain:
        text, _has_ik = pipeline.explain(robot, method=args.method, free=args.free)
        print(text)
        return 0  # explained, with or without an IK plan
    files = pipeline.generate(robot, args.out, forms=split_list(args.forms), symbolic=args.symbolic,
                              emit=split_list(args.emit), progress=progress,
                              angle_sums=args.angle_sums, ik=not args.no_ik,
                              method=args.method, free=args.free)
    sys.stdout.write(files.counts_table())
    log(f"[derive] total {time.perf_counter() - t0:.2f} s")
    return 0

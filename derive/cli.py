"""Command line: argument parsing and progress only."""
from __future__ import annotations

import sys
import time

from .argparsing import ArgumentParser
from .robot import RobotError, printable


def _parser():
    p = ArgumentParser(
        prog="derive",
        description="Derive closed-form kinematics of a serial arm and emit NumPy and C solvers.")
    p.add_argument("robot", help="a shipped robot name, or a path to a .yaml robot/D-H file or a .urdf")
    p.add_argument("--out", default="generated", help="output directory (default: generated)")
    p.add_argument("--forms", default=None,
                   help="comma-separated formulations among dh, poe, quaternion, dualquat "
                        "(default: all that apply)")
    p.add_argument("--symbolic", action="store_true",
                   help="keep the robot file's parameters (link lengths) as symbols")
    p.add_argument("--angle-sums", action="store_true",
                   help="rewrite c_i c_j - s_i s_j as cos(q_i + q_j) and the like: fewer "
                        "multiplications, more trig calls")
    p.add_argument("--explain", action="store_true",
                   help="print the axis structure and the IK plan (subproblems, tolerances) and stop")
    p.add_argument("--emit", default="code",
                   help="comma-separated outputs: code (NumPy and C, the default), latex (the derivation "
                        "as a document), listing (with latex: the programs as an appendix)")
    p.add_argument("--no-ik", action="store_true", help="generate forward kinematics only")
    p.add_argument("--base", help="URDF base link")
    p.add_argument("--tip", help="URDF tip link")
    p.add_argument("--name", help="robot name to use (default: from the file)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    return p


def tables_main(argv) -> int:
    p = ArgumentParser(prog="derive tables",
                                description="The seed's op-count tables 6.2, 6.3 and section 6.2, "
                                            "literal counts beside the seed's, and derived counts")
    p.add_argument("--format", choices=("markdown", "csv", "latex"), default="markdown")
    p.add_argument("--robots", default="thesis_arm,staubli_tx60,staubli_tx60l,ur5,puma560,franka_panda",
                   help="comma-separated robots whose derived counts are listed ('' for none)")
    args = p.parse_args(argv)
    from .tables import render, rows
    robots = [r for r in args.robots.split(",") if r]
    sys.stdout.write(render(rows(robots=robots), args.format))
    return 0


SUBCOMMANDS = {"tables": tables_main}
SUBCOMMANDS["bench"] = lambda argv: __import__("derive.bench", fromlist=["main"]).main(argv)
SUBCOMMANDS["simulate"] = lambda argv: __import__("derive.simulate", fromlist=["main"]).main(argv)
SUBCOMMANDS["draw"] = lambda argv: __import__("derive.draw", fromlist=["main"]).main(argv)
SUBCOMMANDS["accuracy"] = lambda argv: __import__("derive.accuracy", fromlist=["main"]).main(argv)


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


def regenerate_command(args) -> list:
    """The argument vector that regenerates the files of ``args`` (without --out)."""
    cmd = ["derive", args.robot]
    for opt in ("base", "tip", "name", "forms"):
        if getattr(args, opt):
            cmd += [f"--{opt}", getattr(args, opt)]
    for flag in ("symbolic", "angle_sums", "no_ik"):
        if getattr(args, flag):
            cmd.append("--" + flag.replace("_", "-"))
    if args.emit != "code":
        cmd += ["--emit", args.emit]
    return cmd


def _derive(argv) -> int:
    args = _parser().parse_args(argv)
    log = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr, flush=True))
    from . import loaders
    from .emit import write_robot
    from .fk import available_forms, derive_fk
    from .opcount import count_program
    t0 = time.perf_counter()
    if not args.explain:
        from .emit import check_out
        check_out(args.out)  # before the derivation, not after it
    robot = loaders.load(args.robot, base=args.base, tip=args.tip, name=args.name)
    shown = printable(robot.name, 80)
    forms = available_forms(robot, symbolic=args.symbolic)
    if args.forms:
        asked = [f.strip() for f in args.forms.split(",") if f.strip()]
        bad = [f for f in asked if f not in forms]
        if bad:
            print(f"derive: error: {shown}: formulation(s) {', '.join(bad)} not available "
                  f"(available: {', '.join(forms)})", file=sys.stderr)
            return 2
        forms = tuple(asked)
    if args.symbolic and not robot.parameters:
        print(f"derive: error: {printable(robot.origin) or shown}: --symbolic needs a robot file with "
              "'parameters'", file=sys.stderr)
        return 2
    log(f"[derive] {shown}: {robot.n} joints from {printable(robot.origin) or shown} "
        f"({time.perf_counter() - t0:.2f} s)")
    if args.explain:
        from dataclasses import replace
        from .ik.plan import plan
        from .ik.structure import analyse
        robot = replace(robot, name=shown, origin=printable(robot.origin))  # printed, one line each
        try:
            print(plan(robot).explain())
            from .ik.derive_ik import explain_generated
            print(explain_generated())
        except RobotError as e:  # explained: the arm gets FK only
            print(analyse(robot).describe())
            print(f"no IK plan: {e}")
        return 0
    programs = {}
    for form in forms:
        t = time.perf_counter()
        programs[form] = derive_fk(robot, form, symbolic=args.symbolic, angle_sums=args.angle_sums)
        log(f"[derive] FK {form}: derived, simplified, CSE ({time.perf_counter() - t:.2f} s)")
    ik_programs = {}
    if not args.no_ik:
        from .ik.derive_ik import available_ik_forms, derive_ik
        from .ik.plan import plan
        try:
            plan(robot)
        except RobotError as e:
            log(f"[derive] IK not generated: {e}")
        else:
            ik_forms = [f for f in available_ik_forms(robot, symbolic=args.symbolic) if f in forms]
            if not ik_forms:
                log(f"[derive] IK not generated: none of the formulations {', '.join(forms)} has IK "
                    f"for this arm")
            for form in ik_forms:
                t = time.perf_counter()
                ik_programs[form] = derive_ik(robot, form, symbolic=args.symbolic)
                log(f"[derive] IK {form}: derived, CSE ({time.perf_counter() - t:.2f} s)")
    t = time.perf_counter()
    emit = {e.strip() for e in args.emit.split(",") if e.strip()}
    unknown = emit - {"code", "latex", "listing"}
    if unknown:
        print(f"derive: error: unknown --emit value(s) {', '.join(sorted(unknown))} "
              "(expected code, latex, listing)", file=sys.stderr)
        return 2
    paths = []
    if "code" in emit:
        paths += write_robot(robot, programs, args.out, symbolic=args.symbolic, ik_programs=ik_programs,
                             command=regenerate_command(args))
    if "latex" in emit or "listing" in emit:
        from .emit import write_latex
        paths.append(write_latex(robot, programs, args.out, symbolic=args.symbolic,
                                 ik_programs=ik_programs, command=regenerate_command(args),
                                 listing="listing" in emit))
    log(f"[derive] wrote {', '.join(printable(p) for p in paths)} ({time.perf_counter() - t:.2f} s)")
    rows = [(f"fk_{form}", count_program(prog)) for form, prog in programs.items()]
    rows += [(f"ik_{form}", count_program(prog)) for form, prog in ik_programs.items()]
    print(f"{shown}: operation counts of the generated functions")
    print(f"  {'function':<16} {'mul':>5} {'add':>5} {'neg':>5} {'div':>5} {'sqrt':>5} {'trig':>5} {'cmp':>5}")
    for name, c in rows:
        print(f"  {name:<16} {c.mul:>5} {c.add:>5} {c.neg:>5} {c.div:>5} {c.sqrt:>5} {c.trig:>5} {c.cmp:>5}")
    log(f"[derive] total {time.perf_counter() - t0:.2f} s")
    return 0

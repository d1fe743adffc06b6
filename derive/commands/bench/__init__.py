"""``derive bench``: time the generated FK and IK, in C and NumPy (the seed's
figures 6.5 and 6.6, regenerated).

The robot is generated into a temporary directory with the same code path as
``derive ROBOT``.  Its C file is compiled with ``cc -O2 -std=c99`` together
with a small benchmark driver (``DRIVER_C`` below, a separate translation
unit, so no call is inlined into the timing loop); the driver times each
``<name>_fk_<form>`` and ``<name>_ik_<form>`` with ``clock_gettime`` over
many calls on a pool of 1024 seeded random joint vectors (for IK: their FK
poses) and prints the median over repeated runs in ns per call.  The NumPy
module is timed for one pose per call and for one batch of 10^5 poses.  If
``py_opw_kinematics`` (Rust behind a Python binding) is importable, its IK of
the TX60 is timed beside ours as a reference, and where the opw_kinematics C++
headers (``--opw-include``) and Eigen are found, the C IK against it at -O3
(:mod:`.opw_cpp`: solution sets checked first, then interleaved).  Results: a table on stdout,
two PNG bar charts, and a section in BENCHMARKS.md.
"""
from __future__ import annotations

import datetime as _dt
import os
import shlex
import sys
import tempfile
from pathlib import Path

from ..args import ArgumentParser, add_quiet, add_robot_arguments, load_robot
from ... import genmod
from ...progress import stderr_lines
from ...ik.families.general_6r import GENERAL_FORM
from .c_timing import run_c
from .numpy_timing import run_numpy, run_opw
from .opw_cpp import cxx_version, run_opw_cpp
from .report import (charts, opw_cpp_lines, opw_cpp_section, opw_lines, replace_section, text_table,
                     update_markdown)
from .results import CC, CFLAGS, POOL, Results, machine_info, ops_lines, short_ops  # noqa: F401

__all__ = ["run", "main", "ops_lines", "short_ops", "Results"]

BATCH = 100_000
QUICK_BATCH = 10_000
#: the NumPy batch of an arm whose IK is the general 6R method (milliseconds per pose)
GENERAL_BATCH = 2_000
QUICK_GENERAL_BATCH = 200
#: (repetitions, ms each) of the opw_kinematics C++ comparison, full and --quick
OPW_CPP_REPS = {False: (41, 10.0), True: (5, 2.0)}


def run(robot="staubli_tx60", quick=False, log=None, opw_include=None) -> Results:
    """Generate ``robot`` (a Robot or a spec; once per process, into a
    temporary directory) and time its C and NumPy functions.  ``log``: the progress callable (as in
    :func:`derive.generate`; with one, progress bars on a terminal).  ``opw_include``:
    the opw_kinematics C++ headers (None: the checkout's ``../shared/third_party/
    opw_kinematics/include``), compared where the robot has an OPW model and they
    and Eigen are found (else a note says why not)."""
    show = log is not None
    log = log or (lambda *a: None)
    reps_c, target_ms = (3, 5.0) if quick else (15, 50.0)
    reps_single, reps_batch, target_s = (3, 2, 0.02) if quick else (9, 7, 0.2)
    batch = QUICK_BATCH if quick else BATCH
    with tempfile.TemporaryDirectory(prefix="derive-bench-") as work:
        gen = genmod.cached(robot, progress=log if show else None)
        mod = genmod.import_module(gen.py)
        fk_forms = list(mod.FORMS)
        ik_forms = list(getattr(mod, "IK_FORMS", ()))
        nsol = int(getattr(mod, "MAX_SOLUTIONS", 1))
        oc, op = ops_lines(gen.c), ops_lines(gen.py)
        name = gen.robot.c_name
        if GENERAL_FORM in ik_forms:
            batch = min(batch, QUICK_GENERAL_BATCH if quick else GENERAL_BATCH)
        ops_c = {("fk", f): oc.get(f"{name}_fk_{f}", "?") for f in fk_forms}
        ops_c.update({("ik", f): oc.get(f"{name}_ik_{f}", "?") for f in ik_forms})
        ops_py = {("fk", f): op.get(f"_fk_{f}", "?") for f in fk_forms}
        ops_py.update({("ik", f): op.get(f"_ik_{f}", "?") for f in ik_forms})
        log(f"[bench] C: {CC} {' '.join(CFLAGS)}, {reps_c} repetitions of ~{target_ms:g} ms")
        c, sols, _ = run_c(gen, fk_forms, ik_forms, nsol, work, reps_c, target_ms, show)
        opw_cpp, opw_cpp_note = _opw_cpp(gen, ik_forms, opw_include, work, quick, log)
        log(f"[bench] NumPy: one call ({reps_single} repetitions), batch {batch} ({reps_batch})")
        single, bat, Qb, Pb = run_numpy(mod, fk_forms, ik_forms, reps_single, reps_batch,
                                        target_s, batch, show)
        np_found = {f: float(mod.ik(Pb[:POOL], form=f).valid.sum()) for f in ik_forms}
        opw, note = run_opw(gen.robot.name, mod, Qb, reps_single, reps_batch, target_s, batch)
    res = Results(robot=gen.robot.c_name, fk_forms=fk_forms, ik_forms=ik_forms, c=c,
                  np_single=single, np_batch=bat, ops_c=ops_c, ops_py=ops_py, opw=opw,
                  batch=batch, quick=quick, machine=machine_info(), command="",
                  date=_dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
                  solutions_c=sols, reps_c=reps_c, reps_single=reps_single,
                  reps_batch=reps_batch, target_ms=target_ms)
    res.opw_cpp, res.opw_cpp_note = opw_cpp, opw_cpp_note
    if note:
        res.notes.append(note)
    fill = oc.get(f"{name}_ik_{GENERAL_FORM}_fill")
    if GENERAL_FORM in ik_forms and fill is not None:
        res.notes.append(f"{name}_ik_{GENERAL_FORM}: ops not counted (loops and an eigen solver, "
                         f"derive/ik/general_runtime.c); its generated fill program "
                         f"{name}_ik_{GENERAL_FORM}_fill: {short_ops(fill)}")
    for f, n in np_found.items():
        # half of what the C found (a general 6R arm has fewer real solutions than MAX_SOLUTIONS)
        if n < 0.5 * min(nsol * POOL, sols.get(f, (nsol * POOL,))[0]):
            res.notes.append(f"WARNING: the NumPy ik(form={f!r}) returned only {int(n)} valid "
                             f"solutions for {POOL} reachable poses (C: "
                             f"{sols.get(f, ('?',))[0]}): its time is that of the computation, "
                             "its output is wrong")
    res.np_found = np_found
    return res


def _opw_cpp(gen, ik_forms, opw_include, work, quick, log):
    if not ik_forms:
        return None, f"opw_kinematics C++: {gen.robot.c_name} has no IK: not compared"
    log("[bench] opw_kinematics C++ against the C IK, -O3, interleaved")
    return run_opw_cpp(gen, opw_include, work, *OPW_CPP_REPS[quick])


def run_opw_only(robot, quick=False, log=None, opw_include=None):
    """Only the opw_kinematics C++ comparison: (robot identifier, OpwCpp or
    None, the note saying why not)."""
    gen = genmod.cached(robot, progress=log)
    log = log or (lambda *a: None)
    mod = genmod.import_module(gen.py)
    with tempfile.TemporaryDirectory(prefix="derive-bench-") as work:
        o, note = _opw_cpp(gen, list(getattr(mod, "IK_FORMS", ())), opw_include, work, quick, log)
    return gen.robot.c_name, o, note


def _rel(p: Path, base: Path) -> str:
    try:
        return os.path.relpath(p.resolve(), base.resolve())
    except ValueError:
        return str(p)


def _write_opw_section(md, name, o, note, date, command):
    """Print the opw_kinematics comparison and write its section of ``md``."""
    for line in (opw_cpp_lines(name, o) if o is not None else [note]):
        print(line)
    replace_section(md, f"opw_kinematics {name}",
                    opw_cpp_section(name, o, note, machine_info(), date, command, cxx_version()))


def _peers(args, argv, md, date, command, progress) -> int:
    from .peers import robot_lines, run_peers, section
    robots = [load_robot(args)] if args.robot in argv else ["staubli_tx60", "ur5"]
    runs = []
    for rb in robots:
        runs.append(run_peers(rb, quick=args.quick, log=progress, opw_include=args.opw_include,
                              n_check=args.poses, generated=args.generated))
        print("\n".join(robot_lines(runs[-1])))
    replace_section(md, "peers", section(runs, machine_info(), date, command, args.quick))
    (progress or (lambda *a: None))(f"[bench] wrote the peers section of {md}")
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = ArgumentParser(prog="derive bench", description=__doc__.split("\n\n")[0])
    add_robot_arguments(ap, default="staubli_tx60")
    ap.add_argument("--out", default="bench", help="directory of the PNG charts (default: bench)")
    ap.add_argument("--markdown", default="BENCHMARKS.md",
                    help="Markdown file whose section for ROBOT is written or replaced "
                         "(default: BENCHMARKS.md)")
    ap.add_argument("--opw-include", default=None, metavar="DIR",
                    help="opw_kinematics C++ headers (DIR/opw_kinematics/opw_kinematics.h; needs "
                         "Eigen, Debian libeigen3-dev): its IK is timed against the C IK where "
                         "the robot has an OPW model (default: ../shared/third_party/"
                         "opw_kinematics/include beside the checkout; skipped with a note "
                         "when absent)")
    ap.add_argument("--opw-only", action="store_true",
                    help="only the C IK against opw_kinematics C++ (its own section of the "
                         "Markdown file; no charts)")
    ap.add_argument("--peers", action="store_true",
                    help="the same poses through derive.load, the NumPy module, the C IK and every "
                         "installed peer (EAIK, IK-Geo, py-opw-kinematics, opw_kinematics C++): "
                         "correctness, then interleaved timings, into the Markdown file's peers "
                         "section (ROBOT left out: staubli_tx60 and ur5)")
    ap.add_argument("--generated", default=None, metavar="DIR",
                    help="with --peers: use the files already generated into DIR/<name>/ (default: "
                         "generate the robot now)")
    ap.add_argument("--poses", type=int, default=None, metavar="N",
                    help="with --peers: poses of the correctness check (default 1024, --quick 16)")
    ap.add_argument("--quick", action="store_true",
                    help="fewer repetitions and a batch of 10^4 (for tests; numbers are noisier)")
    add_quiet(ap)
    args = ap.parse_args(argv)
    progress = stderr_lines(args.quiet)
    log = progress or (lambda *a: None)
    as_module = Path(sys.argv[0]).resolve() == Path(__file__).resolve().parents[2] / "__main__.py"
    command = shlex.join((["python", "-m"] if as_module else []) + ["derive", "bench", *argv])
    md = Path(args.markdown)
    date = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    if args.peers:
        return _peers(args, argv, md, date, command, progress)
    if args.opw_only:
        name, o, note = run_opw_only(load_robot(args), quick=args.quick, log=progress,
                                     opw_include=args.opw_include)
        _write_opw_section(md, name, o, note, date, command)
        log(f"[bench] wrote the opw_kinematics {name} section of {md}")
        return 0
    res = run(load_robot(args), quick=args.quick, log=progress, opw_include=args.opw_include)
    res.command = command
    print(f"{res.robot}: medians ({'quick' if res.quick else 'full'} run)")
    print(text_table(res))
    for line in opw_lines(res):
        print(f"py_opw_kinematics (Rust behind Python) {line}")
    for n in res.notes:
        print(n)
    pngs = charts(res, args.out)
    names = [_rel(p, md.parent) for p in pngs]
    update_markdown(md, res, names)
    _write_opw_section(md, res.robot, res.opw_cpp, res.opw_cpp_note, res.date, command)
    log(f"[bench] wrote {', '.join(str(p) for p in pngs)} and the {res.robot} section of {md}")
    return 0

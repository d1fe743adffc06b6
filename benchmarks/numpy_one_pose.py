"""One pose through the generated NumPy module (no compiler), now and at a git
revision, side by side.

    python benchmarks/numpy_one_pose.py [ROBOT ...] [--before REF] [--rounds N] [--no-write]

Loads generated/<robot>/<robot>.py of this checkout (tests/test_golden.py keeps
it equal to a fresh run) and, with ``--before REF``, the same file as it was
at REF (``git show``), for ROBOT (default: staubli_tx60 ur5 puma560
thesis_arm).  Correctness first, on 64 poses (FK of seeded joint vectors
uniform within LIMITS, -pi..pi for a joint without limits): ``ik(pose)`` of
each pose alone against the batch ``ik(P)`` row (flags and NaN equal, q to the
printed difference: the one-pose path's math.atan2 may differ from NumPy's
arctan2 in the last bit), and against REF's module (the same flags, q to the printed
difference).  Then ``ik(pose, form)`` per call (wall and this process's CPU
time), for every IK formulation,
cycling over the 64 poses for at least 0.2 s, every row once per round, round
after round (the machine is shared and noisy): medians, min – max over the
rounds, and the median of the within-round ratio now / REF.

Results go into BENCHMARKS.md between ``<!-- numpy_one_pose: begin/end -->``.
"""
from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from derive.commands.bench.timing import fmt_t, per_call, round_ratio, run_rounds  # noqa: E402
from numpy_speed import header_lines, write_block  # noqa: E402  (benchmarks/ is on sys.path as the script's directory)

ROBOTS = ("staubli_tx60", "ur5", "puma560", "thesis_arm")
TARGET = 50e-6  # issue 10 item 4: one pose in at most 50 µs


def _import(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _poses(m, n=64):
    rng = np.random.default_rng(10)
    lo = np.where(np.isfinite(m.LIMITS[:, 0]), m.LIMITS[:, 0], -np.pi)
    hi = np.where(np.isfinite(m.LIMITS[:, 1]), m.LIMITS[:, 1], np.pi)
    return m.fk(rng.uniform(lo, hi, (n, m.N_JOINTS)))


def _bitwise(a, b) -> bool:
    return all(np.array_equal(x, y, equal_nan=True) and x.dtype == y.dtype for x, y in zip(a, b))


def _check(m, old, P):
    """Notes on the one-pose path against the batch and against REF's module."""
    notes = []
    for form in m.IK_FORMS:
        batch = m.ik(P, form)
        same, dq = 0, 0.0
        for k, p in enumerate(P):
            one, row = m.ik(p, form), type(batch)(*[a[k] for a in batch])
            same += _bitwise(one, row)
            assert all(np.array_equal(x, y) for x, y in zip(one[1:], row[1:])), (form, k)
            assert np.array_equal(np.isnan(one.q), np.isnan(row.q)), (form, k)
            dq = max(dq, float(np.nanmax(np.abs(one.q - row.q), initial=0.0)))
        text = (f"{form}: ik(pose) against the ik(P) row: flags and NaN equal on {len(P)}/{len(P)} poses, "
                f"q within {dq:.1e} (bitwise equal on {same}; math.atan2 and NumPy's SIMD arctan2 "
                f"can differ in the last bit)")
        if old is not None:
            dq = 0.0
            for p in P:
                a, b = m.ik(p, form), old.ik(p, form)
                assert all(np.array_equal(x, y) for x, y in zip(a[1:], b[1:])), form
                assert np.array_equal(np.isnan(a.q), np.isnan(b.q)), form
                dq = max(dq, float(np.nanmax(np.abs(a.q - b.q), initial=0.0)))
            text += f"; flags equal to REF's, q within {dq:.1e}"
        notes.append(text)
    return notes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robots", nargs="*", default=list(ROBOTS))
    ap.add_argument("--before", metavar="REF", help="git revision to time side by side")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--no-write", action="store_true", help="print only, leave BENCHMARKS.md alone")
    args = ap.parse_args(argv)
    tests, cpu, checks, pairs = {}, {}, [], []
    with tempfile.TemporaryDirectory(prefix="numpy-one-pose-") as work:
        for robot in args.robots:
            m = _import(REPO / "generated" / robot / f"{robot}.py", f"now_{robot}")
            old = None
            if args.before:
                src = subprocess.run(["git", "show", f"{args.before}:generated/{robot}/{robot}.py"], cwd=REPO,
                                     check=True, capture_output=True, text=True).stdout
                path = Path(work) / f"{robot}_before.py"
                path.write_text(src, encoding="utf-8")
                old = _import(path, f"before_{robot}")
            P = list(_poses(m))
            checks += [f"{robot} {n}" for n in _check(m, old, np.array(P))]
            for form in m.IK_FORMS:
                now = f"{robot} ik(pose, {form!r})"
                for key, mod in ((f"{now}, {args.before}", old), (f"{now}, now", m)):
                    if mod is not None:
                        cpu[key] = []
                        tests[key] = lambda f=form, o=mod, P=P, c=cpu[key]: per_call(lambda p: o.ik(p, f), P, 0.2, c)
                pairs.append((robot, form, now))
    res, med = run_rounds(tests, args.rounds, lambda t: print(t, file=sys.stderr))
    cmd = "python benchmarks/numpy_one_pose.py" + \
        (f" {' '.join(args.robots)}" if tuple(args.robots) != ROBOTS else "") + \
        (f" --before {args.before}" if args.before else "") + \
        (f" --rounds {args.rounds}" if args.rounds != 7 else "")
    cols = ["robot", "form"] + ([f"{args.before}, wall", "now, wall", "now / before, wall",
                                 f"{args.before}, CPU", "now, CPU", "now / before, CPU"]
                                if args.before else ["now, wall", "range", "now, CPU"])
    head = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    rows, met = [], []
    for robot, form, now in pairs:
        a, b = f"{now}, now", f"{now}, {args.before}"
        cells = [robot, form]
        if args.before:
            cells += [fmt_t(med[b]), fmt_t(med[a]), f"{round_ratio(res, a, b):.2f}",
                      fmt_t(statistics.median(cpu[b])), fmt_t(statistics.median(cpu[a])),
                      f"{round_ratio(cpu, a, b):.2f}"]
        else:
            cells += [fmt_t(med[a]), f"{fmt_t(min(res[a]))} – {fmt_t(max(res[a]))}",
                      fmt_t(statistics.median(cpu[a]))]
        rows.append("| " + " | ".join(cells) + " |")
        met.append((robot, form, med[a], statistics.median(cpu[a])))
    text = ["<!-- numpy_one_pose: begin -->",
            "## NumPy module, one pose: ik(pose) per formulation",
            "",
            *header_lines(cmd),
            "",
            f"Medians of {args.rounds} interleaved rounds (every row once per round, ≥ 0.2 s each, "
            "cycling over 64 poses: FK of seeded joint vectors within LIMITS); `ik(pose, form)` with a "
            "(7,) array, the Python call and the IKSolutions construction included. "
            + (f"`{args.before}`: generated/ at that revision, timed in the same rounds. " if args.before else "")
            + "Wall: perf_counter; CPU: this process's CPU time over the same calls (less affected "
            "by the other processes on the machine, not by their use of the shared caches). "
            "Ratio: the median over the rounds of the within-round ratio.",
            "",
            *head,
            *rows,
            "",
            "Checked before timing:",
            "",
            *[f"- {c}" for c in checks],
            "",
            f"Issue 10 item 4, one pose ≤ {fmt_t(TARGET)} (medians above, wall / CPU):",
            "",
            *[f"- {r} {f}: {fmt_t(t)} / {fmt_t(c)} — {'met' if t <= TARGET else 'NOT met'} on wall time, "
              f"{'met' if c <= TARGET else 'NOT met'} on CPU time" for r, f, t, c in met],
            "<!-- numpy_one_pose: end -->"]
    block = "\n".join(text) + "\n"
    print(block)
    if not args.no_write:
        write_block("numpy_one_pose", block)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Speed and memory of the generated NumPy module (no compiler involved).

    python benchmarks/numpy_speed.py [ROBOT] [--rounds N] [--no-write]

Generates ROBOT (default staubli_tx60) with this checkout's derive into a
temporary directory, then measures, interleaved round by round (the machine is
shared and noisy: medians of the rounds are reported):

- one pose: ``ik(pose)`` with a (7,) pose (the one-point path), the same pose
  as a batch of one ``ik(pose[None])`` (the array path), ``ik(matrix)`` with a
  (4, 4) matrix, ``fk(q)`` with a (6,) q; py-opw-kinematics' ``inverse`` on the
  same pose when it is installed and has a model of the robot;
- batches: ``ik`` per pose at 10^3, 10^5 and 10^6 poses (chunked), and at 10^5
  with chunking switched off (``_CHUNK`` set above the batch size);
- ``fk`` per pose at 10^5 for every formulation, next to py-opw's
  ``batch_forward`` on the same joint vectors;
- memory: the tracemalloc peak of ``ik`` / ``fk`` on 10^6 poses minus the
  bytes of its output (the input exists before the call).

Results go into BENCHMARKS.md between ``<!-- numpy_speed ROBOT: begin/end -->``
markers, with the command, the machine and the load average.
"""
from __future__ import annotations

import argparse
import datetime
import importlib.util
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from derive.commands.bench.results import OPW_MODELS  # noqa: E402
from derive.commands.bench.timing import fmt_t, peak_beyond_output, per_call, per_item, run_rounds  # noqa: E402,F401


def generate(robot, out):
    subprocess.run([sys.executable, "-m", "derive", robot, "--out", str(out), "-q"], cwd=REPO,
                   check=True, stdout=subprocess.DEVNULL)
    path = Path(out) / robot / f"{robot}.py"
    spec = importlib.util.spec_from_file_location(f"bench_{robot}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robot", nargs="?", default="staubli_tx60")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--no-write", action="store_true", help="print only, leave BENCHMARKS.md alone")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory(prefix="numpy-speed-") as work:
        m = generate(args.robot, work)
    lo = np.where(np.isfinite(m.LIMITS[:, 0]), m.LIMITS[:, 0], -np.pi)
    hi = np.where(np.isfinite(m.LIMITS[:, 1]), m.LIMITS[:, 1], np.pi)
    Q6 = rng.uniform(lo, hi, (10 ** 6, m.N_JOINTS))
    P6 = m.fk(Q6)
    Q5, P5, P3 = Q6[:10 ** 5], P6[:10 ** 5], P6[:10 ** 3]
    one = list(P6[:200])
    onem = list(m.pose_to_matrix(P6[:200]))
    oneq = list(Q6[:200])
    opw = None
    if args.robot in OPW_MODELS:
        try:
            from py_opw_kinematics import KinematicModel, Robot as OPWRobot
            opw = OPWRobot(KinematicModel(**OPW_MODELS[args.robot]), degrees=False)
            err = float(np.abs(opw.batch_forward(Q5[:100]).as_matrix() - m.fk_matrix(Q5[:100])).max())
            if err > 1e-9:
                print(f"py-opw's FK differs from ours by {err:.1e}: not timed")
                opw = None
        except ImportError:
            print("py_opw_kinematics not installed: no peer timings")
    if opw is not None:
        T = opw.batch_forward(Q6[:200])
        opw_one = [T[i] for i in range(200)]
    # correctness first: the one-point path equals the array path on these poses
    diff = 0.0
    for p in one:
        a, b = m.ik(p), m.ik(p[None])
        assert all(np.array_equal(np.isnan(x), np.isnan(y[0])) for x, y in zip(a, b))
        assert np.array_equal(a.valid, b.valid[0])
        diff = max(diff, float(np.nanmax(np.abs(a.q - b.q[0]), initial=0.0)))
    chunk = m._CHUNK
    tests = {
        "ik(pose), one (7,) pose": lambda: per_call(m.ik, one, 0.3),
        "ik(pose[None]), batch of one (array path)": lambda: per_call(lambda p: m.ik(p[None]), one[:50], 0.3),
        "ik(matrix), one (4, 4) matrix": lambda: per_call(m.ik, onem, 0.3),
        "fk(q), one (6,) q": lambda: per_call(m.fk, oneq, 0.2),
    }
    if opw is not None:
        tests["py-opw inverse(T), one pose"] = lambda: per_call(opw.inverse, opw_one, 0.2)
        tests["py-opw forward(q), one q"] = lambda: per_call(opw.forward, oneq, 0.2)
    tests["ik, batch 10^3, per pose"] = lambda: per_item(m.ik, P3, len(P3), 0.3)
    tests["ik, batch 10^5, per pose"] = lambda: per_item(m.ik, P5, len(P5), 0.5)
    tests["ik, batch 10^6, per pose"] = lambda: per_item(m.ik, P6, len(P6), 0.1)

    def unchunked():
        m._CHUNK = 10 ** 9
        try:
            return per_item(m.ik, P5, len(P5), 0.5)
        finally:
            m._CHUNK = chunk
    tests["ik, batch 10^5, per pose, not chunked"] = unchunked
    for form in m.FORMS:
        tests[f"fk form={form}, batch 10^5, per pose"] = (
            lambda form=form: per_item(lambda q: m.fk(q, form), Q5, len(Q5), 0.3))
    if opw is not None:
        tests["py-opw batch_forward, batch 10^5, per pose"] = lambda: per_item(opw.batch_forward, Q5, len(Q5), 0.3)
    res, med = run_rounds(tests, args.rounds, lambda t: print(t, file=sys.stderr))
    mem_ik = peak_beyond_output(m.ik, P6)
    mem_fk = peak_beyond_output(m.fk, Q6)
    lines = [f"| {k} | {fmt_t(v)} | {fmt_t(min(res[k]))} – {fmt_t(max(res[k]))} |" for k, v in med.items()]
    ratio_one = med["ik(pose), one (7,) pose"] / med["ik(pose[None]), batch of one (array path)"]
    ratio_batch = med["ik, batch 10^6, per pose"] / med["ik, batch 10^3, per pose"]
    best_fk = min((k for k in med if k.startswith("fk form=")), key=med.get)
    cmd = "python benchmarks/numpy_speed.py" + (f" {args.robot}" if args.robot != "staubli_tx60" else "") \
        + (f" --rounds {args.rounds}" if args.rounds != 5 else "")
    text = [f"<!-- numpy_speed {args.robot}: begin -->",
            f"## NumPy module without a compiler: {args.robot}",
            "",
            *header_lines(cmd),
            "",
            f"Medians of {args.rounds} interleaved rounds (each round runs every row once, ≥ 0.1–0.5 s "
            "per row); the range is min – max over the rounds. Joint vectors uniform within LIMITS "
            "(seeded), poses their FK. One pose: cycling over 200 of them, Python call overhead "
            f"included. Chunk size `_CHUNK` = {chunk}. Before timing, the one-point path was checked "
            f"against the array path on the 200 poses: same validity, NaN pattern, q to {diff:.1e}.",
            "",
            "| call | median | range |",
            "|---|---|---|",
            *lines,
            "",
            f"- one pose, one-point path / array path: {ratio_one:.3f}",
            f"- batch, per pose at 10^6 / at 10^3: {ratio_batch:.2f}",
            f"- memory beyond input and output, 10^6 poses (tracemalloc peak minus the output's bytes): "
            f"ik {mem_ik / 1e6:.1f} MB, fk {mem_fk / 1e6:.1f} MB",
            ]
    if opw is not None:
        r_fk = med[best_fk] / med["py-opw batch_forward, batch 10^5, per pose"]
        text.append(f"- FK batch 10^5, fastest form ({best_fk.split(',')[0]}) / py-opw batch_forward: {r_fk:.2f}")
    text.append(f"<!-- numpy_speed {args.robot}: end -->")
    block = "\n".join(text) + "\n"
    print(block)
    if not args.no_write:
        write_block(f"numpy_speed {args.robot}", block)
    return 0


def header_lines(cmd):
    """The date, command and machine lines of a BENCHMARKS.md block (the load average now)."""
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return [f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
            f"- command: `{cmd}`",
            f"- machine: `{' '.join(platform.uname())}`, {os.cpu_count()} logical CPUs, "
            f"Python {platform.python_version()}, NumPy {np.__version__}; load average at the end {load}"]


def write_block(marker, block):
    """Put block (starting and ending with the ``<!-- MARKER: begin/end -->`` lines)
    into BENCHMARKS.md in place of the block with the same markers, or at the end."""
    path = REPO / "BENCHMARKS.md"
    old = path.read_text(encoding="utf-8") if path.exists() else "# Benchmarks\n"
    b, e = f"<!-- {marker}: begin -->", f"<!-- {marker}: end -->\n"
    if b in old and e in old:
        new = old[:old.index(b)] + block + old[old.index(e) + len(e):]
    else:
        new = old.rstrip("\n") + "\n\n" + block
    path.write_text(new, encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())

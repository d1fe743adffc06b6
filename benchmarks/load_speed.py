"""IK through ``derive.load`` (the generated C as a CPython extension) next to
EAIK and the generated NumPy module, on the same poses.

    python benchmarks/load_speed.py [ROBOT] [--rounds N] [--threads T] [--no-write]

Loads ROBOT (default staubli_tx60) from this checkout's generated/ with
``derive.load`` (built into a temporary cache), sets up EAIK's ``HPRobot`` of
the same axes (its tool frame at q = 0 is the base frame: a target T becomes
(R_T R_M^T, p_T)), checks correctness first (on the one-pose set: every exact
solution of ours is one of EAIK's and the counts agree; the extension's
results equal the NumPy module's), then measures, interleaved round by round
(the machine is shared and noisy):

- one pose, Python call included: ``derive.load`` ``ik(pose)`` with a (7,)
  array and with a list, the NumPy module's one-pose ``ik(pose)``, EAIK
  ``IK(T)`` with a (4, 4) matrix; cycling over 256 poses;
- a batch of 10^5 poses: ``derive.load`` ``ik(P, threads=t)`` and EAIK
  ``IK_batched(T, t)`` for t = 1 .. T (default 2), per pose.

Ratios are taken within each round and their median reported.  Results go
into BENCHMARKS.md between ``<!-- load_speed ROBOT: begin/end -->`` markers,
with the command, the machine and the load average.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from numpy_speed import REPO, write_block  # noqa: E402

sys.path.insert(0, str(REPO))
import derive  # noqa: E402
from derive.commands.bench.peers import angdiff, eaik_robot  # noqa: E402
from derive.commands.bench.timing import fmt_t, per_call, per_item, round_ratio, run_rounds  # noqa: E402


def check(m, rb, P, G):
    """Poses where our exact solution set equals EAIK's (counted over the ones
    that reproduce the pose by our FK to 1e-9), and the largest difference
    between the extension and the NumPy module."""
    agree = 0
    for p, g in zip(P, G):
        s = m.ik(p)
        ours = s.q[s.exact]
        theirs = np.asarray(rb.IK(g).Q, dtype=float).reshape(-1, m.N_JOINTS)
        if len(theirs):
            err = np.abs(m.fk(theirs) - p).max(axis=1)
            theirs = theirs[err <= 1e-9]
        distinct = []
        for x in theirs:
            if not any(angdiff(x, y).max() < 1e-6 for y in distinct):
                distinct.append(x)
        if len(distinct) == len(ours) and all(
                any(angdiff(x, y).max() < 1e-6 for y in distinct) for x in ours):
            agree += 1
    a, b = m.ik(P), m.NUMPY.ik(P)
    same = all(np.array_equal(x, y) for x, y in zip(a[1:], b[1:]))
    diff = float(np.nanmax(np.abs(a.q - b.q)))
    return agree, same, diff


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robot", nargs="?", default="staubli_tx60")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2, help="batch thread counts 1 .. T")
    ap.add_argument("--no-write", action="store_true", help="print only, leave BENCHMARKS.md alone")
    args = ap.parse_args(argv)
    load0 = " ".join(f"{x:.2f}" for x in os.getloadavg())
    with tempfile.TemporaryDirectory(prefix="load-speed-") as cache:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # no silent fallback to NumPy
            m = derive.load(args.robot, generated=REPO / "generated", cache=cache)
        t_build = time.perf_counter() - t0
        mod = m.NUMPY
        rb, RM = eaik_robot(derive.robot(args.robot))
        rng = np.random.default_rng(0)
        lo = np.where(np.isfinite(m.LIMITS[:, 0]), m.LIMITS[:, 0], -np.pi)
        hi = np.where(np.isfinite(m.LIMITS[:, 1]), m.LIMITS[:, 1], np.pi)
        Q = rng.uniform(lo, hi, (10 ** 5, m.N_JOINTS))
        P = m.fk(Q)
        T = m.pose_to_matrix(P)
        G = T.copy()
        G[:, :3, :3] = T[:, :3, :3] @ RM.T
        one, one_list, one_g = list(P[:256]), [p.tolist() for p in P[:256]], list(G[:256])
        agree, same, diff = check(m, rb, P[:256], G[:256])
        tests = {
            "derive.load ik(pose), (7,) array": lambda: per_call(m.ik, one, 0.3),
            "derive.load ik(pose), list of 7": lambda: per_call(m.ik, one_list, 0.3),
            "EAIK IK(T), (4, 4) matrix": lambda: per_call(rb.IK, one_g, 0.3),
            "NumPy module ik(pose), (7,) array": lambda: per_call(mod.ik, one[:16], 0.3),
        }
        for t in range(1, args.threads + 1):
            tests[f"derive.load ik(P, threads={t}), 10^5 poses, per pose"] = (
                lambda t=t: per_item(lambda x: m.ik(x, threads=t), P, len(P), 0.5))
            tests[f"EAIK IK_batched(T, {t}), 10^5 poses, per pose"] = (
                lambda t=t: per_item(lambda x: rb.IK_batched(x, t), G, len(G), 0.5))
        res, med = run_rounds(tests, args.rounds, lambda t: print(t, file=sys.stderr))

    def ratio(a, b):
        return round_ratio(res, a, b)

    ratios = [("one pose: derive.load (7,) array / EAIK IK()",
               ratio("derive.load ik(pose), (7,) array", "EAIK IK(T), (4, 4) matrix")),
              ("one pose: derive.load list / EAIK IK()",
               ratio("derive.load ik(pose), list of 7", "EAIK IK(T), (4, 4) matrix")),
              ("one pose: derive.load (7,) array / NumPy module",
               ratio("derive.load ik(pose), (7,) array", "NumPy module ik(pose), (7,) array"))]
    for t in range(1, args.threads + 1):
        ratios.append((f"batch 10^5, {t} thread{'s' if t > 1 else ''}: derive.load / EAIK IK_batched",
                       ratio(f"derive.load ik(P, threads={t}), 10^5 poses, per pose",
                             f"EAIK IK_batched(T, {t}), 10^5 poses, per pose")))
    from importlib.metadata import version
    load1 = " ".join(f"{x:.2f}" for x in os.getloadavg())
    cmd = "python benchmarks/load_speed.py" + (f" {args.robot}" if args.robot != "staubli_tx60" else "") \
        + (f" --rounds {args.rounds}" if args.rounds != 5 else "") \
        + (f" --threads {args.threads}" if args.threads != 2 else "")
    text = [f"<!-- load_speed {args.robot}: begin -->",
            f"## derive.load (compiled C from Python) and EAIK: {args.robot}",
            "",
            f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
            f"- command: `{cmd}`",
            f"- machine: `{' '.join(platform.uname())}`, {os.cpu_count()} logical CPUs, "
            f"Python {platform.python_version()}, NumPy {np.__version__}, EAIK {version('eaik')}; "
            f"load average at the start {load0}, at the end {load1}",
            f"- extension: `{' '.join(m.BUILD.compiler)} {' '.join(m.BUILD.flags)}`, built in {t_build:.1f} s "
            "(first load, empty cache)",
            "",
            "Correctness first, on the 256 one-pose poses (FK of joint vectors uniform within LIMITS, "
            f"seeded): the exact solution sets of derive.load and EAIK agree on {agree}/256 poses "
            "(EAIK's solutions counted when they reproduce the pose by our FK to 1e-9); derive.load's "
            f"flags {'equal' if same else 'DIFFER FROM'} the NumPy module's, q within {diff:.1e}.",
            "",
            f"Medians of {args.rounds} interleaved rounds (each round runs every row once, ≥ 0.3–0.5 s "
            "per row); the range is min – max over the rounds. One pose: cycling over the 256 poses "
            "(the NumPy module over 16 of them), the Python call and the result's construction included. "
            "Ratios: the median over the rounds of the ratio within a round.",
            "",
            "| call | median | range |",
            "|---|---|---|",
            *[f"| {k} | {fmt_t(v)} | {fmt_t(min(res[k]))} – {fmt_t(max(res[k]))} |" for k, v in med.items()],
            "",
            *[f"- {k}: {v:.3f}" for k, v in ratios],
            f"<!-- load_speed {args.robot}: end -->"]
    block = "\n".join(text) + "\n"
    print(block)
    if not args.no_write:
        write_block(f"load_speed {args.robot}", block)
    return 0


if __name__ == "__main__":
    sys.exit(main())

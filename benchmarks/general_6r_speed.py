"""Speed of the general 6R IK (families/general_6r.py): generation time, the
generated C (``<name>_ik`` in ``<name>.c``) and the generated NumPy ``ik``.

    python benchmarks/general_6r_speed.py [ROBOT_FILE] [--pool N] [--reps N] [--no-write]

ROBOT_FILE defaults to benchmarks/jaco2_like.yaml (the Jaco-2-like arm of
tests/test_ik_general.py).  The arm is generated with this checkout's derive
into a temporary directory (``pipeline.generate``, all FK formulations: the
time of ``derive ROBOT``; wall and process CPU time).  Then:

- C: a driver compiled in its own translation unit (``cc -O2 -std=c99``, so
  no call is inlined into the loop) calls ``<name>_ik`` on a pool of N poses
  (the FK of seeded random joint vectors in [-π, π]), all solutions per call;
  each repetition is one pass over the pool, timed with CLOCK_MONOTONIC (wall)
  and CLOCK_PROCESS_CPUTIME_ID (this process's CPU time: less sensitive to the
  other jobs on a shared machine); medians and minima over the repetitions.
- NumPy: ``ik(poses)`` on the same pool in one call, per pose (median of 3).
- where valgrind is installed: the instructions per call counted by callgrind
  (the driver on 100 poses minus the driver on none, divided by 100), a count
  that does not depend on the load of the machine.

The result goes into BENCHMARKS.md between ``<!-- derive bench general_6r
NAME: begin/end -->`` markers, with the command, the machine and the load.
"""
from __future__ import annotations

import argparse
import datetime
import importlib.util
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from derive.commands.bench.report import replace_section  # noqa: E402
from derive.commands.bench.results import machine_info  # noqa: E402
from derive.pipeline import generate  # noqa: E402

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "@NAME@.h"

static double now(clockid_t c)
{
    struct timespec ts;
    clock_gettime(c, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        return 2;
    }
    int n = atoi(argv[2]), reps = atoi(argv[3]);
    double *p = malloc(sizeof(double) * 7 * (size_t)n);
    FILE *f = fopen(argv[1], "rb");
    if (!p || !f || fread(p, sizeof(double), 7 * (size_t)n, f) != 7 * (size_t)n) {
        return 2;
    }
    fclose(f);
    double q[@UNAME@_MAX_SOLUTIONS][6];
    int fl[@UNAME@_MAX_SOLUTIONS];
    for (int r = 0; r < reps; r++) {
        long sols = 0;
        double w0 = now(CLOCK_MONOTONIC), c0 = now(CLOCK_PROCESS_CPUTIME_ID);
        for (int i = 0; i < n; i++) {
            sols += @NAME@_ik(p + 7 * i, q, fl);
        }
        double c1 = now(CLOCK_PROCESS_CPUTIME_ID), w1 = now(CLOCK_MONOTONIC);
        printf("%.1f %.1f %ld\n", (w1 - w0) / n, (c1 - c0) / n, sols);
    }
    free(p);
    return 0;
}
"""


def _module(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _us(ns):
    return f"{ns / 1e3:.1f} µs"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robot", nargs="?", default=str(REPO / "benchmarks" / "jaco2_like.yaml"))
    ap.add_argument("--pool", type=int, default=1000)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--no-write", action="store_true")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        w0, c0 = time.perf_counter(), time.process_time()
        files = generate(a.robot, out=tmp / "out")
        gen_wall, gen_cpu = time.perf_counter() - w0, time.process_time() - c0
        name = files.robot.c_name
        d = tmp / "out" / name
        mod = _module(d / f"{name}.py")
        ik, fk = mod.ik, mod.fk
        q = np.random.default_rng(0).uniform(-np.pi, np.pi, (a.pool, 6))
        poses = np.ascontiguousarray(fk(q))
        poses.tofile(tmp / "poses.bin")
        (tmp / "driver.c").write_text(DRIVER.replace("@NAME@", name).replace("@UNAME@", name.upper()))
        cflags = ["-O2", "-std=c99"]
        for src in ("driver.c", str(d / f"{name}.c")):
            subprocess.run(["cc", *cflags, f"-I{d}", "-c", src, "-o", str(tmp / (Path(src).stem + ".o"))],
                           check=True, cwd=tmp)
        subprocess.run(["cc", "-o", "bench", "driver.o", f"{name}.o", "-lm"], check=True, cwd=tmp)
        out = subprocess.run([str(tmp / "bench"), "poses.bin", str(a.pool), str(a.reps)], check=True, cwd=tmp,
                             capture_output=True, text=True).stdout.split("\n")
        rows = [tuple(float(x) for x in line.split()) for line in out if line.strip()]
        wall, cpu, sols = [r[0] for r in rows], [r[1] for r in rows], int(rows[0][2])
        instr = None
        if shutil.which("valgrind"):
            ir = []
            for k in (0, 100):
                p = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", "./bench",
                                    "poses.bin", str(k), "1"], cwd=tmp, capture_output=True, text=True, check=True)
                ir.append(int(re.search(r"refs:\s*([\d,]+)", p.stderr).group(1).replace(",", "")))
            instr = (ir[1] - ir[0]) / 100
        nt = []
        for _ in range(3):
            t = time.perf_counter()
            res = ik(poses)
            nt.append((time.perf_counter() - t) / a.pool * 1e9)
        numpy_sols = int(res.valid.sum())
        method = next(line for line in (d / f"{name}.h").read_text().splitlines()
                      if "general 6R IK (" in line).strip("/* ").strip()
    m = machine_info()
    rel = Path(a.robot).resolve()
    shown = rel.relative_to(REPO) if rel.is_relative_to(REPO) else rel
    cmd = "python benchmarks/general_6r_speed.py" + ("" if shown == Path("benchmarks/jaco2_like.yaml") else f" {shown}")
    if a.pool != 1000 or a.reps != 7:
        cmd += f" --pool {a.pool} --reps {a.reps}"
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    L = [f"<!-- derive bench general_6r {name}: begin -->",
         f"## {name}: general 6R IK",
         "",
         f"- date: {date}",
         f"- command: `{cmd}`",
         f"- machine: `{m['uname']}`",
         f"- CPU: {m['cpu']} ({m['ncpu']} logical CPUs)",
         f"- compiler: {m['cc']}; flags `{' '.join(cflags)}` (driver and solver in separate translation units)",
         f"- Python {m['python']}, NumPy {m['numpy']}; load average at the end {m['load']} (1, 5, 15 min)",
         "",
         f"{method}. Pool: {a.pool} poses, the FK of seeded random joint vectors in [-π, π]; "
         f"every call returns all solutions ({sols} on the pool from C, {numpy_sols} from NumPy).",
         "",
         "| what | per pose |",
         "|---|---|",
         f"| C `{name}_ik`, wall (median / min of {a.reps} passes over the pool) | "
         f"{_us(statistics.median(wall))} / {_us(min(wall))} |",
         f"| C `{name}_ik`, process CPU time (median / min) | {_us(statistics.median(cpu))} / {_us(min(cpu))} |",
         f"| NumPy `ik(poses)`, one call on the pool (median of 3) | {_us(statistics.median(nt))} |",
         *([f"| C `{name}_ik`, instructions per call (callgrind, the first 100 poses) | {instr / 1e6:.2f} million |"]
           if instr is not None else []),
         "",
         f"Generation (`derive` on the arm, all FK formulations and the general IK, NumPy and C): "
         f"{gen_wall:.1f} s wall, {gen_cpu:.1f} s CPU.",
         "",
         f"<!-- derive bench general_6r {name}: end -->",
         ""]
    text = "\n".join(L)
    print(text)
    if not a.no_write:
        replace_section(REPO / "BENCHMARKS.md", f"general_6r {name}", text)


if __name__ == "__main__":
    main()

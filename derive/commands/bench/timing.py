"""Timing helpers shared by ``derive bench --peers`` and the scripts in
benchmarks/: per-call and per-item seconds, interleaved rounds, the
tracemalloc peak of a call beyond its output."""
from __future__ import annotations

import statistics
import time
import tracemalloc

import numpy as np


def per_call(f, items, min_s, cpu=None):
    """Seconds per call of f(item), cycling over items for at least min_s; with
    a list ``cpu``, this process's CPU seconds per call appended to it."""
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        for it in items:
            f(it)
        n += len(items)
        t = time.perf_counter() - t0
        if t >= min_s:
            if cpu is not None:
                cpu.append((time.process_time() - c0) / n)
            return t / n


def per_item(f, arg, n_items, min_s):
    """Seconds per item of one call f(arg) over n_items items (repeated for min_s)."""
    k, t0 = 0, time.perf_counter()
    while True:
        f(arg)
        k += 1
        t = time.perf_counter() - t0
        if t >= min_s:
            return t / (k * n_items)


def peak_beyond_output(f, arg):
    """Bytes: the tracemalloc peak while f(arg) runs minus the bytes of its
    output arrays (the input exists before the call)."""
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        out = f(arg)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    outs = out if isinstance(out, tuple) else (out,)
    return peak - sum(np.asarray(a).nbytes for a in outs)


def run_rounds(tests, rounds, log=None):
    """Every test once per round, round after round: ({name: [seconds per round]},
    {name: median})."""
    res = {k: [] for k in tests}
    for r in range(rounds):
        for k, f in tests.items():
            res[k].append(f())
        if log is not None:
            log(f"round {r + 1}/{rounds} done")
    return res, {k: statistics.median(v) for k, v in res.items()}


def round_ratio(res, a, b):
    """The median over the rounds of res[a] / res[b] within each round."""
    return statistics.median(x / y for x, y in zip(res[a], res[b]))


def fmt_t(s):
    return f"{s * 1e6:.1f} µs" if s >= 1e-6 else f"{s * 1e9:.0f} ns"

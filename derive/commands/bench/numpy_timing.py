"""The generated NumPy module, timed for one pose per call and for a batch, and
``py_opw_kinematics`` (Rust behind a Python binding) beside it as a reference."""
from __future__ import annotations

import statistics
import time

import numpy as np

from ...progress import bar
from .results import OPW_MODELS, Timing

def _time_single(fn, arg, reps, target_s):
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn(arg)
        dt = time.perf_counter() - t0
        if dt > 0.2 * target_s or n >= 1 << 20:
            break
        n *= 4
    n = max(1, int(n * target_s / max(dt, 1e-9)))
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n):
            fn(arg)
        ts.append((time.perf_counter() - t0) / n * 1e9)
    return Timing(statistics.median(ts), min(ts), reps, {"calls": n})


def _time_batch(fn, arg, reps, size):
    fn(arg)  # warm-up
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn(arg)
        ts.append((time.perf_counter() - t0) / size * 1e9)
    return Timing(statistics.median(ts), min(ts), reps, {"batch": size})


def run_numpy(mod, fk_forms, ik_forms, reps_single, reps_batch, target_s, batch, show=False):
    """Timings of every generated function, one call and a batch: (single,
    batch, the batch's joint vectors, their poses).  ``show``: a progress bar."""
    rng = np.random.default_rng(2024)
    Qb = rng.uniform(-3.0, 3.0, (batch, mod.N_JOINTS))
    Pb = mod.fk(Qb)
    q1, p1 = Qb[0].copy(), Pb[0].copy()
    single, bat = {}, {}
    todo = [("fk", f) for f in fk_forms] + [("ik", f) for f in ik_forms]
    for kind, f in bar(todo, desc="bench: NumPy", unit="function", enabled=show):
        fn, one, many = (mod.fk, q1, Qb) if kind == "fk" else (mod.ik, p1, Pb)
        single[(kind, f)] = _time_single(lambda x, f=f, fn=fn: fn(x, form=f), one, reps_single, target_s)
        bat[(kind, f)] = _time_batch(lambda x, f=f, fn=fn: fn(x, form=f), many, reps_batch, batch)
    return single, bat, Qb, Pb


def run_opw(robot_name, mod, Qb, reps_single, reps_batch, target_s, batch):
    """Timings of py_opw_kinematics (Rust behind a Python binding), or {} with
    the reason as a note."""
    if robot_name not in OPW_MODELS:
        return {}, f"py_opw_kinematics: no OPW model of {robot_name} known here"
    try:
        from py_opw_kinematics import KinematicModel, Robot as OPWRobot
    except ImportError:
        return {}, "py_opw_kinematics not installed: no reference timing"
    opw = OPWRobot(KinematicModel(**OPW_MODELS[robot_name]), degrees=False)
    Ts = opw.batch_forward(Qb)
    ours = mod.fk_matrix(Qb[:100])
    err = float(np.abs(Ts.as_matrix()[:100] - ours).max())
    if err > 1e-9:
        return {}, f"py_opw_kinematics: its FK differs from ours by {err:.1e}: not timed"
    T1 = Ts[0]
    out = {"inverse (one pose, all solutions)":
           _time_single(opw.inverse, T1, reps_single, target_s),
           "batch_inverse (one solution per pose)":
           _time_batch(opw.batch_inverse, Ts, reps_batch, batch)}
    return out, None



"""``derive bench --peers``: the same poses through every derive path and every
installed peer solver, correctness first, then interleaved timings.

derive: ``derive.load`` (the generated C as a CPython extension) one pose at a
time and in one batch call, the NumPy module one pose and batch, the C IK per
call (``cc -O2``, :mod:`.c_timing`) and, where opw_kinematics C++ is found,
at -O3 against it with the batch kernel beside it (:mod:`.opw_cpp`).  Peers,
each skipped with a note when it is not installed or does not cover the arm:
EAIK (``IK``, ``IK_batched``), IK-Geo (``get_ik``, which takes the rotation
transposed: checked below by solving with it untransposed too),
py-opw-kinematics (``inverse``, ``batch_inverse``, ``batch_forward``) and
opw_kinematics C++.

The poses: joint vectors uniform in [-3, 3] rad, the first 1024 the C drivers'
pool (the same xorshift generator, so the C comparisons use the same poses),
the rest from NumPy's ``default_rng(2024)``; a pose is the FK of the generated
NumPy module.  Correctness per solver on the first ``n_check`` poses: poses
where the generating q is among its solutions (angles modulo 2 pi to 1e-6),
the largest FK error of its finite solutions (max abs entry of the 4x4 matrix
by our FK), and poses where its distinct solutions that reproduce the pose to
1e-9 are exactly our exact solutions.  EAIK and IK-Geo get the target
(R_T R_M^T, p_T) (their tool frame at q = 0 is the base frame) and, where two
parallel axes point opposite ways, the axis flipped and its angle negated.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib import metadata

import numpy as np

from ... import genmod
from .c_timing import run_c
from .opw_cpp import BIG, VECTOR_FLAGS, run_opw_cpp
from .results import OPW_MODELS, POOL
from .timing import fmt_t, per_call, per_item, round_ratio, run_rounds

GEN_TOL, EXACT_TOL, DISTINCT_TOL = 1e-6, 1e-9, 1e-6
PEERS = ("eaik", "ik-geo", "py-opw-kinematics", "opw_kinematics C++")

#: (correctness poses, one-pose cycle, batch, small batch, big batch, rounds, min seconds per row,
#:  C repetitions, C ms each)
SIZES = {False: dict(check=POOL, one=256, batch=10 ** 5, small=10 ** 3, big=10 ** 6, rounds=5,
                     min_s=0.3, c_reps=21, c_ms=20.0),
         True: dict(check=16, one=16, batch=10 ** 3, small=10 ** 2, big=10 ** 4, rounds=1,
                    min_s=0.01, c_reps=3, c_ms=2.0)}


def c_pool(n, nj):
    """The first n joint vectors of the C drivers' pool (their xorshift urand(), in
    the same order: (2 urand() - 1) * 3 for joint j of vector k)."""
    mask, s = (1 << 64) - 1, 0x9E3779B97F4A7C15
    out = np.empty((n, nj))
    for k in range(n):
        for j in range(nj):
            s ^= s >> 12
            s ^= (s << 25) & mask
            s ^= s >> 27
            u = (((s * 2685821657736338717) & mask) >> 11) / 9007199254740992.0
            out[k, j] = (2.0 * u - 1.0) * 3.0
    return out


def joint_vectors(n, nj):
    """n joint vectors: the C pool first, then default_rng(2024) in [-3, 3]."""
    k = min(n, POOL)
    rest = np.random.default_rng(2024).uniform(-3.0, 3.0, (n - k, nj))
    return np.vstack([c_pool(k, nj), rest])


def angdiff(a, b):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


def distinct(qs):
    out = []
    for x in qs:
        if not any(angdiff(x, y).max() < DISTINCT_TOL for y in out):
            out.append(x)
    return out


def hp_model(r):
    """EAIK / IK-Geo (H, P, signs, R_M) of the arm: H the axes at q = 0 (an axis
    parallel to an earlier one but pointing the other way flipped: signs),
    P the offsets base -> p1 -> ... -> p6 -> tool, R_M the tool rotation at q = 0."""
    axes, points, home = r.numeric_values()
    H = np.array(axes, dtype=float)
    sg = np.ones(len(H))
    for i in range(1, len(H)):
        for k in range(i):
            d = float(H[i] @ (H[k] * sg[k]))
            if abs(abs(d) - 1.0) < 1e-9:
                sg[i] = -1.0 if d < 0 else 1.0
                break
    P = np.vstack([points[0], np.diff(points, axis=0), home[:3, 3] - points[-1]])
    return H * sg[:, None], P, sg, home[:3, :3]


def eaik_robot(r):
    """EAIK's HPRobot of the arm and the rotation R_M of its tool frame at q = 0
    (no axis flips: what benchmarks/load_speed.py uses for the TX60)."""
    from eaik.IK_HP import HPRobot
    H, P, _, RM = hp_model(r)
    return HPRobot(H, P), RM


@dataclass
class Solver:
    """One peer: ``solve(i)`` the (k, n) solutions of pose i in our joint convention;
    ``one`` / ``batch``: {row name: a callable returning seconds (per call / per pose)}."""
    name: str
    version: str
    solve: object
    one: dict = field(default_factory=dict)
    batch: dict = field(default_factory=dict)
    extra: str = ""   # a line for the notes (a check beyond the solution sets)


def _version(dist):
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "?"


def _eaik(r, G, sz, nb):
    from eaik.IK_HP import HPRobot
    H, P, sg, _ = hp_model(r)
    rb = HPRobot(H, P)
    one = list(G[:sz["one"]])
    Gb = np.ascontiguousarray(G[:nb])
    s = Solver("EAIK", _version("eaik"),
               lambda i: np.asarray(rb.IK(G[i]).Q, dtype=float).reshape(-1, len(sg)) * sg)
    s.one["EAIK IK(T), (4, 4) matrix"] = lambda: per_call(rb.IK, one, sz["min_s"])
    k = min(sz["check"], nb)
    bq = [np.asarray(x.Q, dtype=float) for x in rb.IK_batched(np.ascontiguousarray(G[:k]), 2)]
    s.extra = (f"EAIK IK_batched(T, 2) returned the same solutions as IK(T) on "
               f"{sum(np.array_equal(b, np.asarray(rb.IK(g).Q, dtype=float), equal_nan=True) for b, g in zip(bq, G))}"
               f"/{k} poses")
    for t in (1, 2):
        s.batch[f"EAIK IK_batched(T, {t})"] = (
            lambda t=t: per_item(lambda x: rb.IK_batched(x, t), Gb, nb, sz["min_s"]))
    return s


def _ikgeo(r, Q, G, sz, nb, spherical):
    import ik_geo
    H, P, sg, _ = hp_model(r)
    kind = "spherical_two_parallel" if spherical else "three_parallel_two_intersecting"
    rb = getattr(ik_geo.Robot, kind)(H.tolist(), P.tolist())
    RtP = [(g[:3, :3].T.tolist(), g[:3, 3].tolist()) for g in G]
    RP = [(g[:3, :3].tolist(), g[:3, 3].tolist()) for g in G]

    def sols(i, args=RtP):
        return np.array([q for q, _ in rb.get_ik(*args[i])], dtype=float).reshape(-1, len(sg)) * sg
    s = Solver("IK-Geo", _version("ik-geo"), sols)
    s.untransposed = lambda i: sols(i, RP)
    s.kind = kind
    k = min(len(G), 16)
    fk = [rb.forward_kinematics(q.tolist()) for q in (Q[:k] * sg)]
    s.fk_transposed = max(float(np.abs(np.array(R) - g[:3, :3].T).max()) for (R, _), g in zip(fk, G))
    s.fk_plain = max(float(np.abs(np.array(R) - g[:3, :3]).max()) for (R, _), g in zip(fk, G))
    one = RtP[:sz["one"]]
    s.one["IK-Geo get_ik(R^T, p), lists"] = lambda: per_call(lambda a: rb.get_ik(*a), one, sz["min_s"])
    return s


def _pyopw(name, T, Q, sz, nb, fk_rows, fk_matrix):
    from py_opw_kinematics import KinematicModel, Robot as OPWRobot
    from scipy.spatial.transform import RigidTransform
    opw = OPWRobot(KinematicModel(**OPW_MODELS[name]), degrees=False)
    Ts = [RigidTransform.from_matrix(t) for t in T[:max(sz["one"], sz["check"])]]
    Tb = RigidTransform.from_matrix(T[:nb])
    Qb = np.ascontiguousarray(Q[:nb])
    s = Solver("py-opw-kinematics", _version("py-opw-kinematics"),
               lambda i: np.asarray(opw.inverse(Ts[i]), dtype=float).reshape(-1, 6))
    one = Ts[:sz["one"]]
    s.one["py-opw inverse(T), RigidTransform"] = lambda: per_call(opw.inverse, one, sz["min_s"])
    s.batch["py-opw batch_inverse(T) (one solution per pose)"] = (
        lambda: per_item(opw.batch_inverse, Tb, nb, sz["min_s"]))
    fk_rows["py-opw batch_forward(Q)"] = lambda: per_item(opw.batch_forward, Qb, nb, sz["min_s"])
    k = min(sz["check"], nb)
    fk_err = float(np.abs(opw.batch_forward(Q[:100]).as_matrix() - T[:100]).max())
    bi = np.asarray(opw.batch_inverse(RigidTransform.from_matrix(T[:k])), dtype=float)
    fin = np.isfinite(bi).all(axis=1)
    bi_err = float(np.abs(fk_matrix(bi[fin]) - T[:k][fin]).max()) if fin.any() else float("nan")
    s.extra = (f"py-opw batch_forward(Q) against our FK on 100 q: {fk_err:.1e}; batch_inverse: a finite "
               f"solution on {int(fin.sum())}/{k} poses, FK error up to {bi_err:.1e}")
    return s


def check_solver(solve, Q, T, fk_matrix, ours_exact, n):
    """(poses with the generating q, largest FK error, poses whose good distinct
    solutions are our exact set, finite solutions, good solutions)."""
    gen = same = n_fin = n_good = 0
    err = 0.0
    for i in range(n):
        qs = np.asarray(solve(i), dtype=float)
        qs = qs[np.isfinite(qs).all(axis=1)] if len(qs) else qs.reshape(0, Q.shape[1])
        n_fin += len(qs)
        if not len(qs):
            continue
        e = np.abs(fk_matrix(qs) - T[i]).reshape(len(qs), -1).max(axis=1)
        err = max(err, float(e.max()))
        gen += bool((angdiff(qs, Q[i]).max(axis=1) < GEN_TOL).any())
        good = distinct(qs[e <= EXACT_TOL])
        n_good += len(good)
        ours = ours_exact[i]
        same += len(good) == len(ours) and all(
            any(angdiff(x, y).max() < DISTINCT_TOL for y in good) for x in ours)
    return dict(gen=gen, fk_err=err, same=same, finite=n_fin, good=n_good, poses=n)


def _memory(py_path, n):
    """The n-pose memory measurement in a fresh interpreter (json dict)."""
    out = subprocess.run([sys.executable, "-c", MEMORY_SCRIPT, str(py_path), str(n)], capture_output=True,
                         text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


MEMORY_SCRIPT = r"""
import importlib.util, json, sys, tracemalloc
import numpy as np
spec = importlib.util.spec_from_file_location("m", sys.argv[1])
m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)
n = int(sys.argv[2])
Q = np.random.default_rng(2024).uniform(-3.0, 3.0, (n, m.N_JOINTS))
P = m.fk(Q)
m.ik(P[:4096]); m.fk(Q[:4096])
out = {"poses": n, "input_ik_MB": P.nbytes / 1e6, "input_fk_MB": Q.nbytes / 1e6}
for name, f, x in (("ik", m.ik, P), ("fk", m.fk, Q)):
    tracemalloc.start()
    tracemalloc.reset_peak()
    r = f(x)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    outs = r if isinstance(r, tuple) else (r,)
    nb = sum(np.asarray(a).nbytes for a in outs)
    out[name + "_output_MB"] = nb / 1e6
    out[name + "_beyond_MB"] = (peak - nb) / 1e6
    del r, outs
print(json.dumps(out))
"""


@dataclass
class PeerRun:
    robot: str
    sizes: dict
    checks: dict = field(default_factory=dict)      # solver -> check_solver dict (or text)
    res: dict = field(default_factory=dict)         # row -> [seconds per round]
    med: dict = field(default_factory=dict)
    ratios: list = field(default_factory=list)      # (text, value)
    notes: list = field(default_factory=list)
    versions: dict = field(default_factory=dict)
    c: dict = field(default_factory=dict)           # row -> ns (C drivers)
    c_ratios: list = field(default_factory=list)
    memory: dict = field(default_factory=dict)
    targets: list = field(default_factory=list)     # (target, measured, met)
    build: str = ""
    load: tuple = ("?", "?")


def _loadavg():
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def run_peers(robot, quick=False, log=None, opw_include=None, n_check=None, generated=None) -> PeerRun:
    """Everything ``derive bench --peers`` measures for one robot.  ``generated``: a
    directory the robot was generated into (used as it is; default: generate it
    now); derive.load builds into its usual cache ($DERIVE_CACHE, ~/.cache/derive)."""
    import derive
    from ...ik.structure import analyse
    log = log or (lambda *a: None)
    sz = dict(SIZES[quick])
    if n_check:
        sz["check"] = min(n_check, POOL)
        sz["one"] = min(sz["one"], sz["check"])
    load0 = _loadavg()
    gen = genmod.cached(robot, generated)
    r = gen.robot
    mod = genmod.import_module(gen.py)
    out = PeerRun(robot=r.c_name, sizes=sz)
    nj, nb = r.n, sz["batch"]
    Q = joint_vectors(max(sz["big"], nb), nj)
    P = mod.fk(Q)
    T = mod.fk_matrix(Q[:nb])
    spherical = analyse(r).spherical_wrist
    # -- derive paths
    with tempfile.TemporaryDirectory(prefix="derive-peers-") as work:
        import warnings
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always", RuntimeWarning)
            m = derive.load(r, generated=gen.directory.parent)
        compiled = hasattr(m, "BUILD")
        if compiled:
            out.build = (f"`{' '.join(m.BUILD.compiler)} {' '.join(m.BUILD.flags)}`, loaded in "
                         f"{time.perf_counter() - t0:.1f} s")
        else:
            out.notes.append("derive.load: no compiler, it returned the NumPy module ("
                             + "; ".join(str(x.message) for x in w) + "): its rows are the NumPy module's")
        n = sz["check"]
        s_np = mod.ik(P[:n])
        ours = [s_np.q[i][s_np.exact[i]] for i in range(n)]
        nsol = s_np.q.shape[1]

        def np_solve(i):
            return s_np.q[i][s_np.valid[i]]
        out.checks["derive NumPy module ik(P)"] = check_solver(np_solve, Q, T, mod.fk_matrix, ours, n)
        ones = [m.ik(P[i]) for i in range(n)]
        out.checks["derive.load ik(pose)"] = check_solver(lambda i: ones[i].q[ones[i].valid], Q, T,
                                                          mod.fk_matrix, ours, n)
        s_b = m.ik(P[:n])
        out.checks["derive.load ik(P)"] = check_solver(lambda i: s_b.q[i][s_b.valid[i]], Q, T,
                                                       mod.fk_matrix, ours, n)
        same = all(np.array_equal(a, b, equal_nan=True) for a, b in zip(s_b[1:], s_np[1:]))
        diff = float(np.nanmax(np.abs(s_b.q - s_np.q), initial=0.0))
        out.notes.append(f"derive.load ik(P) against the NumPy module on the {n} poses: flags "
                         f"{'equal' if same else 'DIFFER'}, q within {diff:.1e}")
        # -- peers
        G = T.copy()
        _, _, _, RM = hp_model(r)
        G[:, :3, :3] = T[:, :3, :3] @ RM.T
        peers, fk_rows = [], {}
        for dist, make in (("eaik", lambda: _eaik(r, G, sz, nb)),
                           ("ik-geo", lambda: _ikgeo(r, Q, G, sz, nb, spherical))):
            try:
                peers.append(make())
            except ImportError:
                out.notes.append(f"{dist}: not installed (pip install {dist}): skipped")
        if r.name not in OPW_MODELS:
            out.notes.append(f"py-opw-kinematics: no OPW model of {r.c_name} (OPW covers ortho-parallel "
                             "arms with a spherical wrist): skipped")
        else:
            try:
                peers.append(_pyopw(r.name, T, Q, sz, nb, fk_rows, mod.fk_matrix))
            except ImportError:
                out.notes.append("py-opw-kinematics: not installed (pip install 'derive-kinematics[bench]' "
                                 "or py-opw-kinematics): skipped")
        for p in peers:
            out.versions[p.name] = p.version
            out.checks[p.name] = check_solver(p.solve, Q, T, mod.fk_matrix, ours, n)
            if p.extra:
                out.notes.append(p.extra)
            if out.checks[p.name]["finite"] == 0:
                out.notes.append(f"{p.name} returned no finite solution on any of the {n} poses: its "
                                 "timings below are of a call that does not solve this arm")
            if hasattr(p, "untransposed"):
                c = check_solver(p.untransposed, Q, T, mod.fk_matrix, ours, n)
                out.notes.append(f"IK-Geo ({p.kind}) given R instead of R^T: generating q recovered on "
                                 f"{c['gen']}/{n} poses, FK error up to {c['fk_err']:.1e} (with R^T: "
                                 f"{out.checks[p.name]['gen']}/{n}); its forward_kinematics(q) "
                                 f"rotation is R^T to {p.fk_transposed:.1e} (R itself: off by "
                                 f"{p.fk_plain:.1e})")
        # -- timings, interleaved
        log(f"[bench] {r.c_name}: interleaved Python rounds")
        one = list(P[:sz["one"]])
        Pb, P3, P6 = (np.ascontiguousarray(P[:k]) for k in (nb, sz["small"], sz["big"]))
        Qb = np.ascontiguousarray(Q[:nb])
        ms = sz["min_s"]
        tests = {"derive.load ik(pose), (7,) array": lambda: per_call(m.ik, one, ms),
                 "NumPy module ik(pose), (7,) array": lambda: per_call(mod.ik, one, ms)}
        for p in peers:
            tests.update(p.one)
        tests["derive.load ik(P, threads=1)"] = lambda: per_item(lambda x: m.ik(x, threads=1), Pb, nb, ms)
        tests["derive.load ik(P, threads=2)"] = lambda: per_item(lambda x: m.ik(x, threads=2), Pb, nb, ms)
        for p in peers:
            tests.update(p.batch)
        tests["NumPy module ik(P)"] = lambda: per_item(mod.ik, Pb, nb, ms)
        tests[f"NumPy module ik(P), {sz['small']} poses"] = lambda: per_item(mod.ik, P3, len(P3), ms)
        tests[f"NumPy module ik(P), {sz['big']} poses"] = lambda: per_item(mod.ik, P6, len(P6), ms / 3)
        for f in mod.FORMS:
            tests[f"NumPy module fk(Q, {f!r})"] = lambda f=f: per_item(lambda x: mod.fk(x, f), Qb, nb, ms)
        tests.update(fk_rows)
        out.res, out.med = run_rounds(tests, sz["rounds"], log)
        # -- C
        log(f"[bench] {r.c_name}: C per call")
        form = mod.DEFAULT_IK_FORM
        ct, csol, _ = run_c(gen, [], [form], nsol, work, sz["c_reps"], sz["c_ms"])
        out.c[f"C {r.c_name}_ik_{form} per call (cc -O2)"] = ct[("ik", form)].median
        o, why = run_opw_cpp(gen, opw_include, work, sz["c_reps"], sz["c_ms"])
        if o is None:
            out.notes.append(why)
        else:
            out.versions["opw_kinematics C++"] = f"headers {o.include}, Eigen {o.eigen}"
            c = o.check
            out.checks["opw_kinematics C++ (its own run, the C pool)"] = dict(
                gen=c["gen_opw"], fk_err=c["fk_err"], same=c["same_sets"], finite=c["opw_finite"],
                good=c["opw_good"], poses=c["poses"])
            out.c[f"C {r.c_name}_ik per call (-O3, against opw)"] = o.median("derive")
            out.c["opw_kinematics C++ inverse per call (-O3)"] = o.median("opw")
            out.c[f"C {r.c_name}_ik_batch, {BIG} poses, per pose (-O3)"] = o.median("batch")
            out.c[f"C {r.c_name}_ik_batch, {BIG} poses, per pose (-O3 {' '.join(VECTOR_FLAGS)})"] = \
                o.median("lanes")
            out.c_ratios.append(("C IK / opw_kinematics C++ (-O3, within a repetition)", o.ratio))
    out.memory = _memory(gen.py, sz["big"])
    out.load = (load0, _loadavg())
    _ratios(out, peers, sz)
    return out


def _ratios(out, peers, sz):
    res, rt = out.res, out.ratios
    one_d = "derive.load ik(pose), (7,) array"
    for p in peers:
        for k in p.one:
            rt.append((f"one pose: derive.load / {k}", round_ratio(res, one_d, k)))
    rt.append(("one pose: derive.load / NumPy module", round_ratio(res, one_d, "NumPy module ik(pose), (7,) array")))
    for t in (1, 2):
        k = f"EAIK IK_batched(T, {t})"
        if k in res:
            rt.append((f"batch {sz['batch']}: derive.load threads={t} / EAIK IK_batched {t}",
                       round_ratio(res, f"derive.load ik(P, threads={t})", k)))
    small, big = f"NumPy module ik(P), {sz['small']} poses", f"NumPy module ik(P), {sz['big']} poses"
    r_big = round_ratio(res, big, small)
    rt.append((f"NumPy batch per pose, {sz['big']} / {sz['small']} poses", r_big))
    fk = min((k for k in res if k.startswith("NumPy module fk(")), key=out.med.get)
    t_one = out.med["NumPy module ik(pose), (7,) array"]
    mem = out.memory["ik_beyond_MB"]
    out.targets = [("NumPy ik one pose ≤ 50 µs", fmt_t(t_one), t_one <= 50e-6),
                   (f"NumPy ik, {sz['big']} poses: memory beyond input and output < 300 MB",
                    f"{mem:.0f} MB", mem < 300),
                   (f"NumPy ik per pose at {sz['big']} within 1.5× of {sz['small']}", f"{r_big:.2f}×",
                    r_big <= 1.5)]
    if "py-opw batch_forward(Q)" in res:
        r_fk = round_ratio(res, fk, "py-opw batch_forward(Q)")
        rt.append((f"FK batch {sz['batch']}: {fk} / py-opw batch_forward", r_fk))
        out.targets.append(("NumPy FK batch at least as fast as py-opw batch_forward",
                            f"{r_fk:.2f}× ({fk})", r_fk <= 1.0))


def _pct(c, k):
    return f"{c[k]}/{c['poses']}"


def robot_lines(o: PeerRun) -> list:
    """The Markdown of one robot's run."""
    sz = o.sizes
    L = [f"### {o.robot}", "",
         f"Load average at the start {o.load[0]}, at the end {o.load[1]}. "
         + (f"derive.load extension: {o.build}. " if o.build else "")
         + "Peers: " + (", ".join(f"{k} {v}" for k, v in o.versions.items()) or "none") + ".", "",
         f"Correctness on the first {sz['check']} poses (opw_kinematics C++: its driver's pool of "
         f"{POOL}, the same generator), before any timing:", "",
         "| solver | generating q among its solutions | largest FK error of a finite solution (least-squares ones included) | same solution set as our exact ones "
         "| finite solutions | reproducing the pose (1e-9) |",
         "|---|---|---|---|---|---|"]
    for k, c in o.checks.items():
        L.append(f"| {k} | {_pct(c, 'gen')} | {c['fk_err']:.1e} | {_pct(c, 'same')} | {c['finite']} | {c['good']} |")
    L += ["", f"Python, medians of {sz['rounds']} interleaved rounds (every row once per round, ≥ "
          f"{sz['min_s']:g} s each); range min – max. One pose: cycling over {sz['one']} poses, the "
          f"Python call included; batch: {sz['batch']} poses in one call unless the row says otherwise, "
          "per pose.", "", "| call | median | range |", "|---|---|---|"]
    for k, v in o.med.items():
        L.append(f"| {k} | {fmt_t(v)} | {fmt_t(min(o.res[k]))} – {fmt_t(max(o.res[k]))} |")
    L += ["", f"C, each in its own driver process ({sz['c_reps']} repetitions of ~{sz['c_ms']:g} ms, "
          "medians; the cc -O2 row: wall time; the -O3 rows: this thread's CPU time, interleaved with "
          "each other):", "",
          "| call | median |", "|---|---|"]
    L += [f"| {k} | {v:.0f} ns |" for k, v in o.c.items()]
    L += ["", "Ratios (median over the rounds of the ratio within a round):", ""]
    L += [f"- {k}: {v:.3f}" for k, v in o.ratios + o.c_ratios]
    m = o.memory
    L += ["", "Issue 10 item 4 (NumPy module, no compiler), as measured here:", ""]
    L += [f"- {t}: {v} — {'met' if ok else 'NOT met'}" for t, v, ok in o.targets]
    L += [f"- memory, {m['poses']} poses in a fresh interpreter (tracemalloc peak minus the output's "
          f"bytes; input {m['input_ik_MB']:.0f} MB, output {m['ik_output_MB']:.0f} MB): ik "
          f"{m['ik_beyond_MB']:.1f} MB, fk {m['fk_beyond_MB']:.1f} MB"]
    if o.notes:
        L += ["", "Notes:", ""] + [f"- {n}" for n in o.notes]
    return L


def section(runs, machine, date, command, quick) -> str:
    L = ["<!-- derive bench peers: begin -->",
         "## derive against its peers: the same poses through every solver", "",
         f"- date: {date}", f"- command: `{command}`" + (" (quick: tiny sizes, noisy)" if quick else ""),
         f"- machine: `{machine['uname']}`, {machine['cpu']}, {machine['ncpu']} logical CPUs shared "
         f"with other jobs, Python {machine['python']}, NumPy {machine['numpy']}, {machine['cc']}",
         "", __doc__.split("\n\n", 2)[2].replace("\n", " ").strip(), ""]
    for o in runs:
        L += robot_lines(o) + [""]
    L.append("<!-- derive bench peers: end -->")
    return "\n".join(L) + "\n"

"""Near-ideal arms (derive/ik/near.py): calibrated geometry solved in closed
form for the nearest ideal arm, each solution polished by Newton steps on the
true geometry in one generated function per solution (<name>_polish in C,
_polish / _polish_1 in NumPy), the exact flag set by FK of the true arm; a
pose whose polished solutions are untrusted solved by the per-pose fallback to
the general 6R method of the true arm (up to 16 solutions).

Arms written here: the shipped UR5 with axis 3 tilted by 0.006 rad and axis 6
moved by 0.4 mm (so axes 2, 3 are not parallel and 5, 6 do not meet; the
tilt is beyond the default 1e-3 rad, so ``--near-angle-tol 0.01``), and the
shipped TX60 with axis 6 moved by 0.4 mm (no spherical wrist within 1e-9).
Truth is the independent reference FK (tests/reference.py) of the robot file
as written; the ideal arms' op counts are those of the shipped robots in
generated/.
"""
from __future__ import annotations

import contextlib
import ctypes
import io
import math
import re
import subprocess

import numpy as np
import pytest

import cbuild
import reference as ref
import test_fk
from derive.commands.cli import main
from derive.genmod import import_module
from derive.loaders import SHIPPED_DIR

#: random joint vectors per arm for the round trip (NumPy, vectorised)
N = 10_000
#: the generated code flags a polished solution exact when FK of the true arm
#: reproduces the pose to 1e-10 m and 1e-10 rad (derive/ik/near.py EXACT_TOL)
EXACT_DEF_TOL = 1e-10
#: fraction of random joint vectors whose q must come back: all, since the
#: per-pose fallback to the general 6R method (derive/ik/near.py FALLBACK_SIGMA_ANGLE, FALLBACK_SIGMA_DISTANCE)
#: solves the poses whose polished solutions are untrusted.  Without it
#: (BENCHMARKS.md, the misses of benchmarks/family_roundtrip.py --misses), near
#: the ideal arm's wrist singularity the true arm can have 10 real solutions,
#: more than the 8 slots; two branches can converge to one solution, leaving
#: another without a start; elsewhere next to a singularity the start is too
#: far off for the fixed steps: measured on these N, ur5_cal 0.9949, tx60_cal
#: 0.9977 (NEWTON_STEPS = 10); with the fallback 1.0 and 1.0.
MIN_FOUND = {"ur5_cal": 1.0, "tx60_cal": 1.0}
#: poses of benchmarks/family_roundtrip.py's sample (the reference robot's
#: sample(10⁴, seed 1)) whose generating q the polished closed form missed
#: (BENCHMARKS.md, --misses), with the true arm's real solutions there (600-start
#: reference): θ5 near 0 or π, 10 solutions, two branches polished onto one
MISSED = {"ur5_cal": {1049: 8, 2564: 10, 3724: 10, 705: 8, 5026: 2},
          "tx60_cal": {152: 8, 4056: 10, 5302: 10}}
#: the ideal arm of each calibrated one (its closed form is the shipped robot's family)
IDEAL = {"ur5_cal": "ur5", "tx60_cal": "staubli_tx60"}


def ur5_calibrated() -> str:
    s = (SHIPPED_DIR / "ur5.yaml").read_text().replace("name: ur5", "name: ur5_cal")
    t = 0.006
    old = "  axis: [0.0, 1.0, 0.0]\n  point: [0.425, 0.01615, 0.089159]"
    assert old in s
    s = s.replace(old, f"  axis: [0.0, {math.cos(t)!r}, {math.sin(t)!r}]\n  point: [0.425, 0.01615, 0.089159]")
    old = "point: [0.81725, 0.10915, -0.005491]"
    assert old in s
    return s.replace(old, "point: [0.81765, 0.10915, -0.005491]")


def tx60_calibrated() -> str:
    s = (SHIPPED_DIR / "staubli_tx60.yaml").read_text().replace("name: staubli_tx60", "name: tx60_cal")
    old = "point: [0.0, 0.02, 1.045]\n  limits"
    assert old in s
    return s.replace(old, "point: [0.0004, 0.02, 1.045]\n  limits")


ARMS = {"ur5_cal": (ur5_calibrated, ["--near-angle-tol", "0.01"]),
        "tx60_cal": (tx60_calibrated, [])}


def _run(args):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(args)
    assert rc == 0
    return out.getvalue()


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """{name: (robot file, output dir, module, reference robot, explain text)}:
    every IK formulation (one polish function serves them all)."""
    d = tmp_path_factory.mktemp("near")
    out = {}
    for name, (text, extra) in ARMS.items():
        f = d / f"{name}.yaml"
        f.write_text(text())
        _run([str(f), "--out", str(d), "-q", "--emit", "code,ikfast", *extra])
        explain = _run([str(f), "--explain", "-q", *extra])
        out[name] = (f, d / name, import_module(d / name / f"{name}.py"), ref.load_robot(f), explain)
    return out


def _pose_errors(r, q, T):
    """(|Δp| in m, rotation angle in rad) of the reference FK at q against T."""
    Tq = r.fk_matrix(np.nan_to_num(q))
    dp = np.linalg.norm(Tq[..., :3, 3] - T[..., :3, 3], axis=-1)
    fro = np.linalg.norm(Tq[..., :3, :3] - T[..., :3, :3], axis=(-1, -2))
    return dp, 2 * np.arcsin(np.minimum(fro / (2 * math.sqrt(2)), 1.0))


def _dist(a, b):
    return np.abs((a - b + math.pi) % (2 * math.pi) - math.pi).max(-1)


@pytest.fixture(scope="module")
def roundtrip(generated):
    """{name: (Q, T, poses, solutions)}: FK of N random joint vectors by the
    reference, solved by the generated NumPy IK in one call."""
    out = {}
    for name, (_, _, mod, r, _) in generated.items():
        Q = np.random.default_rng(5).uniform(-math.pi, math.pi, (N, 6))
        T = r.fk_matrix(Q)
        P = ref.matrix_to_pose(T)
        out[name] = (Q, T, P, mod.ik(P))
    return out


@pytest.mark.parametrize("name", sorted(ARMS))
def test_explain_reports_idealisation(generated, name):
    explain = generated[name][4]
    assert "near-ideal arm" in explain and "idealised:" in explain
    assert "called once per solution" in explain
    # the per-pose fallback, its test and its gate
    assert "per-pose fallback: a pose whose polished solutions are untrusted" in explain
    assert "generation-time round trip passed" in explain and "up to 16 solutions" in explain
    if name == "ur5_cal":
        assert "axis 3 direction made parallel to axis 2 (turned by 0.006 rad" in explain
    else:
        assert "axis 6 moved by" in explain


@pytest.mark.parametrize("name", sorted(ARMS))
def test_roundtrip_true_geometry(generated, roundtrip, name):
    """FK -> IK on the true arm: the generating q comes back (MIN_FOUND), no
    NaN, and the exact flag is earned: every exact solution reproduces the pose
    by the reference FK to 1e-10 m and rad, every other valid one misses it."""
    r = generated[name][3]
    Q, T, _, sol = roundtrip[name]
    assert not np.isnan(sol.q[sol.valid]).any()
    found = (np.where(sol.valid, _dist(sol.q, Q[:, None, :]), np.inf).min(-1) < 1e-6).mean()
    dp, ang = _pose_errors(r, sol.q, T[:, None])
    exact = sol.valid & sol.exact
    assert np.where(exact, dp, 0).max() <= 1e-10 and np.where(exact, ang, 0).max() <= 1e-10
    # a valid solution that is not exact misses the pose by more than the flag's tolerance
    ls = sol.valid & ~sol.exact
    assert (np.maximum(dp, ang)[ls] > 0.5 * EXACT_DEF_TOL).all()
    assert found >= MIN_FOUND[name], found


@pytest.mark.parametrize("name", sorted(ARMS))
def test_formulations_agree(generated, roundtrip, name):
    """Every IK formulation returns the same exact solutions (each closed form
    of the ideal arm, then the same polish): per pose the same number (all but
    0.5 % of the poses), each within 1e-8 of one of the default formulation's."""
    mod = generated[name][2]
    P = roundtrip[name][2][:1000]
    want = mod.ik(P)
    assert len(mod.IK_FORMS) >= 3
    wq = np.where(want.exact[..., None], want.q, np.nan)
    for form in mod.IK_FORMS:
        got = mod.ik(P, form)
        same = got.exact.sum(-1) == want.exact.sum(-1)
        # (a solution converging next to a fold can land on either side of the
        # 1e-10 test in one formulation and not the other: a few poses of 1000)
        assert same.mean() >= 0.995, (form, np.where(~same))
        with np.errstate(invalid="ignore"):
            d = _dist(np.where(got.exact[..., None], got.q, 0)[:, :, None, :], wq[:, None, :, :])
        near = np.nan_to_num(d, nan=np.inf).min(-1) < 1e-8
        assert (near | ~got.exact)[same].all(), form


@pytest.mark.parametrize("name", sorted(ARMS))
def test_one_pose_path_agrees(generated, roundtrip, name):
    """ik() of one pose (the Python-float path, _ik_*_1 calling _polish_1)
    equals the same pose in a batch (the NumPy path, _polish over the slots)."""
    mod = generated[name][2]
    P, want = roundtrip[name][2], roundtrip[name][3]
    for i in range(40):
        one = mod.ik(P[i])
        assert np.array_equal(one.valid, want.valid[i]) and np.array_equal(one.exact, want.exact[i])
        assert np.array_equal(one.singular, want.singular[i])
        d = np.abs(np.nan_to_num(one.q) - np.nan_to_num(want.q[i])).max(-1)
        # an exact solution has converged: the two paths agree to round-off; a
        # least-squares one (a branch that the true arm does not reach either)
        # is an iterate still moving, where round-off of the two paths grows
        # (measured up to 9.5e-8 rad on these 40 poses with near.NEWTON_STEPS
        # = 10, 4e-10 with 8)
        assert (d[want.exact[i]] <= 1e-12).all() and (d <= 1e-6).all(), d


def _same_as_numpy(c, want, P, i):
    """Pose i: the C's solutions (packed; the fallback's in its eigenvalue order) are
    NumPy's valid ones, each within 1e-6 rad with the same flags (the fallback's
    general method differs in its numerics: tests/test_ik_general_c.py; measured up
    to 3.4e-9 rad on the first 200 poses of the UR5's round trip)."""
    n, qs, flags = c.solve(P[i])
    v = want.valid[i]
    wf = (want.exact[i] * 1 + want.least_squares[i] * 2 + want.singular[i] * 4)[v]
    assert n == v.sum(), i
    for x, f in zip(want.q[i][v], wf):
        k = np.argmin(_dist(qs, x))
        assert _dist(qs[k], x) <= 1e-6 and flags[k] == f, i


@pytest.fixture(scope="module")
def c_solver(generated, tmp_path_factory):
    """{name: CIKSolver} of each arm's C (-O0: the strict warnings are the same, the
    compile takes seconds)."""
    out = {}
    for name, (_, d, mod, _, _) in generated.items():
        so = cbuild.compile_shared(d / f"{name}.c", tmp_path_factory.mktemp(name), opt="-O0")
        out[name] = cbuild.CIKSolver(so, name, 6, mod.MAX_SOLUTIONS)
    return out


@pytest.mark.parametrize("name", sorted(ARMS))
def test_c_agrees_with_numpy(generated, roundtrip, c_solver, name):
    mod = generated[name][2]
    P = roundtrip[name][2][:200]
    want = mod.ik(P)
    for i in range(len(P)):
        _same_as_numpy(c_solver[name], want, P, i)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_fallback_recovers_missed_poses(generated, c_solver, name):
    """The poses whose generating q the polished closed form missed (MISSED: next to
    the true arm's wrist singularity, 10 real solutions, two branches on one) come
    back through the fallback: in the NumPy batch, the one-pose path and the C; the
    poses with 10 real solutions get all 10, exact by the reference FK."""
    mod, r = generated[name][2], generated[name][3]
    idx = sorted(MISSED[name])
    Q = r.sample(10_000, 1)[idx]
    T = r.fk_matrix(Q)
    P = ref.matrix_to_pose(T)
    sol = mod.ik(P)
    assert mod.MAX_SOLUTIONS == 16
    for m, i in enumerate(idx):
        one = mod.ik(P[m])
        for res in (one, type(one)(*[a[m] for a in sol])):
            assert _dist(res.q[res.valid], Q[m]).min() < 1e-6, i
            ex = res.q[res.valid & res.exact]
            assert len(ex) == MISSED[name][i], (i, len(ex))
            dp, ang = _pose_errors(r, ex, T[m])
            assert dp.max() <= 1e-10 and ang.max() <= 1e-10
        _same_as_numpy(c_solver[name], sol, P, m)
        # the C's <name>_ik_nearest from a seed next to the generating q returns it
        f = c_solver[name].lib[f"{name}_ik_nearest"]
        D = ctypes.POINTER(ctypes.c_double)
        f.argtypes, f.restype = [D, D, D], ctypes.c_int
        seed, got = np.ascontiguousarray(Q[m] + 0.01), np.zeros(6)
        fl = f(np.ascontiguousarray(P[m]).ctypes.data_as(D), seed.ctypes.data_as(D), got.ctypes.data_as(D))
        assert fl & 1 and _dist(got, Q[m]) < 1e-6, (i, fl)


@pytest.mark.parametrize("name", ["tx60_cal"])
def test_c_lane_kernel_polishes_as_ik(generated, roundtrip, name, tmp_path):
    """<name>_ik_batch built with -DDERIVE_VECTOR_BATCH (the lane kernel, which
    calls the polish per solution) against <name>_ik of the same build, bit for
    bit, on 203 poses (not a multiple of its 8 lanes; the last 3 unreachable)."""
    _, d, mod, _, _ = generated[name]
    so = cbuild.compile_shared(d / f"{name}.c", tmp_path, opt="-O0", extra=("-DDERIVE_VECTOR_BATCH",))
    lib = ctypes.CDLL(str(so))
    D, I = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    lib[f"{name}_ik_batch"].argtypes = [ctypes.c_size_t, D, D, I, I, ctypes.c_int]
    lib[f"{name}_ik"].argtypes, lib[f"{name}_ik"].restype = [D, D, I], ctypes.c_int
    P = np.ascontiguousarray(np.concatenate([roundtrip[name][2][:200], [[3.0, 0, 0, 1, 0, 0, 0]] * 3]))
    ns = mod.MAX_SOLUTIONS
    q = np.full((len(P), ns, 6), 7.5)
    fl = np.full((len(P), ns), -7, dtype=np.intc)
    cnt = np.zeros(len(P), dtype=np.intc)
    lib[f"{name}_ik_batch"](len(P), P.ctypes.data_as(D), q.ctypes.data_as(D), fl.ctypes.data_as(I),
                            cnt.ctypes.data_as(I), 1)
    assert (cnt > 0).sum() >= 190
    for i in range(len(P)):
        q1 = np.full((ns, 6), 7.5)
        f1 = np.full(ns, -7, dtype=np.intc)
        n = lib[f"{name}_ik"](np.ascontiguousarray(P[i]).ctypes.data_as(D), q1.ctypes.data_as(D),
                              f1.ctypes.data_as(I))
        assert n == cnt[i] and np.array_equal(q1, q[i]) and np.array_equal(f1, fl[i]), i


@pytest.mark.parametrize("name", sorted(ARMS))
def test_plan_solve_polishes(generated, roundtrip, name, monkeypatch):
    """plan.solve (the numeric plan, what the library and --explain use) polishes
    like the generated code: the same exact solutions (the generated closed form
    without its fallback, which plan.solve does not have)."""
    import derive
    from derive.ik.plan import plan, solve
    f, _, mod, _, _ = generated[name]
    extra = ARMS[name][1]
    robot = derive.robot(str(f), near_angle_tol=float(extra[1]) if extra else None)
    pl = plan(robot)
    assert pl.idealisation is not None
    T = roundtrip[name][1]
    monkeypatch.setattr(mod, "_fallback", lambda pose, res, near: res)
    sol = mod.ik(roundtrip[name][2][:30])
    for i in range(30):
        got = [q for q, flag in solve(pl, T[i]) if flag != "least_squares"]
        want = sol.q[i][sol.valid[i] & sol.exact[i]]
        for q in got:
            assert (_dist(want, q) < 1e-9).any(), i
        for q in want:
            assert any(_dist(q, g) < 1e-9 for g in got), i


def _jacobian_det(r, q):
    """det of the 6x6 space Jacobian of the reference arm at q."""
    J = np.zeros((6, 6))
    R, t = np.eye(3), np.zeros(3)
    for i, j in enumerate(r.joints):
        k, p = R @ j.axis, R @ j.point + t
        J[:3, i], J[3:, i] = -np.cross(k, p), k
        E = ref.rodrigues(j.axis, q[i])
        t = p - R @ E @ j.point
        R = R @ E
    return np.linalg.det(J)


#: fraction of the true arm's singular configurations (by joint: 5 wrist,
#: 3 elbow) whose pose gets a solution flagged singular (exact) or least
#: squares.  Measured on these 20: ur5_cal 0.95 / 0.95, tx60_cal 0.75 / 1.0;
#: the misses: at the wrist the ideal arm's θ4, θ6 are too far off for the
#: polish (the singular solution is missed, the others are exact and regular),
#: at the elbow one exact solution 3e-5 rad from the fold is not flagged.
MIN_SINGULAR_FLAGGED = {4: 0.7, 2: 0.9}


@pytest.mark.parametrize("name", sorted(ARMS))
def test_singular_poses(generated, name):
    """Wrist (θ5 = 0) and elbow (θ3 = 0) poses of the ideal arm, and the true
    arm's own singular configurations next to them (det J = 0, found by
    bisection in θ5 or θ3 within 0.05 rad): never NaN, a solution every time;
    at the true arm's singularities mostly a solution flagged singular (exact)
    or least squares (MIN_SINGULAR_FLAGGED)."""
    from scipy.optimize import brentq
    mod, r = generated[name][2], generated[name][3]
    Q = np.random.default_rng(3).uniform(-math.pi, math.pi, (20, 6))
    for j in (4, 2):
        Qs = Q.copy()
        Qs[:, j] = 0.0
        sing = []
        for q in Q:
            f = lambda x: _jacobian_det(r, np.r_[q[:j], x, q[j + 1:]])  # noqa: E731
            if f(-0.05) * f(0.05) < 0:
                sing.append(np.r_[q[:j], brentq(f, -0.05, 0.05, xtol=1e-15), q[j + 1:]])
        assert len(sing) >= 10
        for Qx, at_singularity in ((Qs, False), (np.array(sing), True)):
            sol = mod.ik(ref.matrix_to_pose(r.fk_matrix(Qx)))
            assert not np.isnan(sol.q[sol.valid]).any()
            assert sol.valid.any(-1).all()
            if at_singularity:
                flagged = (sol.valid & ((sol.exact & sol.singular) | sol.least_squares)).any(-1)
                assert flagged.mean() >= MIN_SINGULAR_FLAGGED[j], (j, np.where(~flagged))


def _remark_total(comment):
    m = re.search(r"in all up to ([^)]*)\)", comment)
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", m.group(1))}


@pytest.mark.parametrize("name", sorted(ARMS))
def test_ops_lines(generated, name):
    """The C and NumPy ops: lines match their bodies (the polish has its own);
    the IK's line adds up to 8 polish calls to its closed form and says so; the
    closed form is within 10 % of the ideal arm's (the shipped robot's)."""
    _, d, _, _, _ = generated[name]
    funcs = {f.name: f for f in cbuild.c_functions((d / f"{name}.c").read_text())}
    # the fallback's general 6R run time (hand-written loops) says "not counted"
    counted = [f for f in funcs.values() if "not counted" not in f.comment]
    assert len(counted) < len(funcs) and f"{name}_ik_general_fill" in {f.name for f in counted}
    problems, msg = test_fk._ops_report(f"{name}.c", counted)
    assert not problems, msg
    problems, msg = test_fk._ops_report(f"{name}.py", test_fk.python_functions((d / f"{name}.py").read_text()))
    assert not problems, msg
    pol = funcs[f"{name}_polish"].counted
    ideal = {f.name: f for f in cbuild.c_functions(
        (ref.REPO / "generated" / IDEAL[name] / f"{IDEAL[name]}.c").read_text())}
    for form in ("poe", "quaternion", "dualquat"):
        ik = funcs[f"{name}_ik_{form}"]
        total = _remark_total(ik.comment)
        for k in ("mul", "add", "div", "sqrt", "trig"):
            assert total[k] == ik.counted[k] + 8 * pol[k], (form, k)
        base = ideal[f"{IDEAL[name]}_ik_{form}"].counted
        assert ik.counted["mul"] <= 1.1 * base["mul"], (form, ik.counted["mul"], base["mul"])
        assert ik.counted["add"] <= 1.1 * base["add"], (form, ik.counted["add"], base["add"])


def test_fallback_gated_by_round_trip(tmp_path, monkeypatch):
    """Where the general method's generation-time round trip fails (here made to
    demand more than every pose), there is no fallback, and the note (--explain's
    and the progress line) says why."""
    import derive
    from derive.ik import general_check
    from derive.ik.plan import plan
    from derive.pipeline import near_fallback
    f = tmp_path / "tx60_cal.yaml"
    f.write_text(tx60_calibrated())
    robot = derive.robot(str(f))
    pl = plan(robot)
    monkeypatch.setattr(general_check, "ROUND_TRIP_MIN", 1.01)
    found, note = near_fallback(robot, pl)
    assert found is None
    assert note.startswith("no per-pose fallback to the general 6R method")
    assert "round trip returned the generating joint vector for" in note
    assert "every pose gets the polished closed form" in note


def test_ikfast_wrapper_with_the_fallback(generated, tmp_path):
    """``--emit ikfast`` of a near-ideal arm (its IK includes the per-pose fallback,
    up to 16 solutions): compiled with g++ against MoveIt's ikfast.h by
    test_ikfast's driver; FK is the reference's and IK returns the generating q
    of every pose, θ5 near 0 included, each solution reproducing its pose."""
    import shutil
    import test_ikfast as tif
    inc = tif._ikfast_dir()
    if inc is None or shutil.which(tif.CXX) is None:
        pytest.skip("shared/third_party/ikfast/ikfast.h or g++ not found")
    _, out_dir, _, r, _ = generated["ur5_cal"]
    drv = out_dir / "driver.cpp"
    drv.write_text(tif.DRIVER.replace("@SOLVER@", "ur5_cal_ikfast_solver.cpp"))
    exe = tmp_path / "driver"
    cmd = [tif.CXX, *tif.CXXFLAGS, f"-I{out_dir}", f"-I{inc}", "-o", str(exe), str(drv)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and not (proc.stdout + proc.stderr).strip(), proc.stdout + proc.stderr
    d = tif.Driver(exe)
    rng = np.random.default_rng(11)
    Q = rng.uniform(-math.pi, math.pi, (200, 6))
    Q[:40, 4] = rng.normal(0.0, 0.01, 40)  # θ5 near 0: where the fallback solves the pose
    T = d.fk(Q)
    assert np.abs(T - r.fk_matrix(Q)).max() < 1e-12
    for (ok, qs), q, Ti in zip(d.ik(T), Q, T):
        assert ok and len(qs) and _dist(qs, q).min() < 1e-7, f"generating q {q} not returned"
        assert np.abs(r.fk_matrix(qs) - Ti).max() < 1e-9

"""Generated inverse kinematics (NumPy ``ik()`` and C ``<name>_ik*``) against
the independent reference FK in tests/reference.py.

Robots: the shipped 6R spherical-wrist arms (staubli_tx60, staubli_tx60l,
thesis_arm, puma560), random arms of both closed-form families written as
robot files by this module (axes 1, 2 intersecting; axes 2 ∥ 3 with a
shoulder offset so that axes 1, 2 are skew), and franka_panda, for which no
IK may be generated (the UR family, ur5 included, is in test_ik_ur.py).  The
shipped arms' solvers are the checked-in generated/<name>/ files (tests/shipped.py;
tests/test_golden.py holds them equal to a fresh run); the other arms are
generated once per session with ``derive.commands.cli.main([robot, '--out',
dir, '-q'])`` (two worker processes), two of them with the default IK
formulation only (ONE_FORM_ARMS).  Every NumPy module is imported and every C
file compiled with the strict flags.

Truth is always the reference FK: a solution is checked by computing its pose
with ``reference.Robot.fk_matrix`` and comparing rotation entries and
position (metres) with the target.
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import importlib.util
import io
import math
import multiprocessing
import re
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml

import cbuild
import reference as ref
import shipped

TWO_PI = 2.0 * math.pi

SHIPPED_IK = ("staubli_tx60", "staubli_tx60l", "thesis_arm", "puma560")
NO_IK = ("franka_panda",)  # ur5: tests/test_ik_ur.py
#: franka_panda is generated for derive's stderr only (the module and C checked are
#: generated/franka_panda's): one formulation is enough for the message
NO_IK_FORMS = "dualquat"
MAX_SOLUTIONS = 8

N_SHIPPED = 10_000          # random joint vectors per shipped robot
N_RANDOM = 2_000            # per random arm

#: the generating q must be among the valid solutions to this (rad, mod 2π)
Q_TOL = 1e-6
#: a solution flagged exact must reproduce the pose to this (rotation
#: entries; position in metres) at generic poses
EXACT_TOL = 1e-10
#: the generator's own definition of exact (FK reproduces T to 1e-9); used
#: at singular poses
EXACT_DEF_TOL = 1e-9
#: NumPy and C solve with the same formulas: solutions agree to this (rad)
IMPL_TOL = 1e-9
#: different formulations of one robot: solutions agree to this (rad)
FORM_TOL = 1e-8
#: two solutions closer than this are the same
DISTINCT_TOL = 1e-6

TABLE_6_5 = (0.6283, 0.5236, 0.4488, 0.5236, 0.2856, 1.0472)
TABLE_6_6 = (0.6283, 0.5236, 1.5708, 0.5236, 0.2856, 1.0472)

FLAG_EXACT, FLAG_LS, FLAG_SINGULAR = 1, 2, 4

# The NumPy-module part of a failure message that points at the emitter.
NUMPY_HINT = ("(NumPy ik(): if valid is all False / flags garbage, check the stores of the "
              "generated _ik_* function: every output group must be written at its own offset "
              "in out[...], see derive/emit.py _numpy_function)")


# ---------------------------------------------------------------------------
# random arms, written as robot files
# ---------------------------------------------------------------------------

def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _fl(v):
    return [float(x) for x in v]


def _robot_yaml(name, axes, points, home_pos, home_quat, source):
    return yaml.safe_dump(dict(
        name=name, source=source,
        joints=[dict(name=f"joint_{i + 1}", type="revolute", axis=_fl(a), point=_fl(p))
                for i, (a, p) in enumerate(zip(axes, points))],
        home=dict(position=_fl(home_pos), orientation=_fl(home_quat))), sort_keys=False)


def random_arm(family: str, seed: int):
    """(name, yaml text) of a random 6R arm with a spherical wrist.

    ``intersecting``: axes 1, 2 meet in a random point, every axis direction
    random (axis 3 in general position).  ``parallel``: axes 1, 2 skew (a
    shoulder offset of 5-20 cm along their common normal), axis 3 ∥ axis 2.
    Link lengths random; wrist axes 4, 5, 6 random through one point; the
    home orientation a random unit quaternion, the tool 10 cm off the wrist.
    """
    rng = np.random.default_rng(seed)
    a1, a2 = _unit(rng), _unit(rng)
    if family == "intersecting":
        p1 = p2 = rng.uniform(-0.2, 0.2, 3)
        a3 = _unit(rng)
    elif family == "parallel":
        p1 = rng.uniform(-0.2, 0.2, 3)
        n12 = np.cross(a1, a2)
        n12 /= np.linalg.norm(n12)
        p2 = p1 + rng.uniform(0.05, 0.2) * n12 + rng.uniform(-0.1, 0.1) * a1
        a3 = -a2 if rng.random() < 0.5 else a2
    else:
        raise ValueError(family)
    p3 = p2 + rng.uniform(0.25, 0.45) * _unit(rng)
    pw = p3 + rng.uniform(0.2, 0.4) * _unit(rng)
    axes = [a1, a2, a3, _unit(rng), _unit(rng), _unit(rng)]
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    name = f"random_{family}_{seed}"
    return name, _robot_yaml(name, axes, [p1, p2, p3, pw, pw, pw], pw + 0.1 * _unit(rng), quat,
                             f"test_ik random arm, family {family}, seed {seed}")


def kuka_like_arm(seed: int):
    """A KUKA KR-type arm with random lengths: axis 1 vertical, axes 2 ∥ 3
    horizontal, shoulder offset a1 (axes 1, 2 skew), forearm offset a2,
    spherical wrist x, y, x; the tool along x."""
    rng = np.random.default_rng(seed)
    a1 = rng.uniform(0.02, 0.2)
    c1 = rng.uniform(0.3, 0.5)
    c2 = rng.uniform(0.3, 0.6)
    a2 = rng.uniform(-0.06, 0.06)
    c3 = rng.uniform(0.3, 0.6)
    c4 = rng.uniform(0.05, 0.12)
    x, y, z = np.eye(3)
    p2 = np.array([a1, 0.0, c1])
    p3 = p2 + c2 * z
    pw = p3 + np.array([c3, 0.0, a2])
    name = f"kuka_like_{seed}"
    s = math.sqrt(0.5)
    return name, _robot_yaml(name, [z, y, y, x, y, x], [np.zeros(3), p2, p3, pw, pw, pw],
                             pw + c4 * x, (s, 0.0, s, 0.0),
                             f"test_ik KUKA-like arm, seed {seed}: a1={a1:.4f} c1={c1:.4f} "
                             f"c2={c2:.4f} a2={a2:.4f} c3={c3:.4f} c4={c4:.4f}")


RANDOM_ARMS = (("intersecting", 101), ("intersecting", 102), ("parallel", 201))
KUKA_SEEDS = (301,)
#: arms generated with the default IK formulation only (``--forms poe``): every
#: formulation is checked on the first arm of each family (random_intersecting_101,
#: random_parallel_201) and on the shipped arms; these add a geometry of the same
#: family, and all formulations of one arm cost 2.5 times its poe alone (measured)
ONE_FORM = "poe"
ONE_FORM_ARMS = ("random_intersecting_102", "kuka_like_301")


# ---------------------------------------------------------------------------
# generation, once per session
# ---------------------------------------------------------------------------

def _derive_worker(robot: str, out: str, quiet: bool, forms: str = None):
    """Run derive.commands.cli.main in a worker process; return (rc, stdout, stderr)."""
    from derive.commands.cli import main
    so, se = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
            rc = main([robot, "--out", out] + (["-q"] if quiet else []) + (["--forms", forms] if forms else []))
    except BaseException as exc:                        # noqa: BLE001
        return -1, so.getvalue(), se.getvalue() + f"\n{type(exc).__name__}: {exc}"
    return rc, so.getvalue(), se.getvalue()


def _load_module(py_path: Path, modname: str):
    spec = importlib.util.spec_from_file_location(modname, py_path)
    assert spec is not None and spec.loader is not None, f"cannot import {py_path}"
    mod = importlib.util.module_from_spec(spec)
    old = sys.dont_write_bytecode
    sys.dont_write_bytecode = True
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.dont_write_bytecode = old
    return mod


def c_ident(name: str) -> str:
    s = re.sub(r"\W", "_", name)
    return "_" + s if s[:1].isdigit() else s


class Arm:
    """One generated robot: reference model, NumPy module, C solver."""

    def __init__(self, key, robot_arg, ref_robot, directory, rc, stdout, stderr):
        self.key = key
        self.robot_arg = robot_arg
        self.r = ref_robot
        self.name = ref_robot.name
        self.dir = directory
        self.rc, self.stdout, self.stderr = rc, stdout, stderr
        self.mod = None
        self.c = None
        self.so = None
        self.error = None
        self._cache = {}

    @property
    def cid(self):
        return c_ident(self.name)

    def require(self):
        if self.error:
            pytest.fail(f"{self.key}: {self.error}", pytrace=False)
        return self

    def forms(self):
        return tuple(self.mod.IK_FORMS)

    def default_form(self):
        return getattr(self.mod, "DEFAULT_IK_FORM", None)


def shipped_arm(name):
    """A shipped robot as an Arm, from its checked-in solver (tests/shipped.py)."""
    arm = Arm(name, name, ref.load_robot(name), shipped.directory(name), 0, "", "")
    try:
        arm.mod = shipped.module(name)
        arm.so = shipped.library(name)
        arm.c = cbuild.CIKSolver(arm.so, arm.cid, arm.r.n, MAX_SOLUTIONS)
    except Exception as exc:                        # noqa: BLE001
        arm.error = f"generated/{name}: {type(exc).__name__}: {exc}"
    return arm


class IKGen:
    """The shipped arms from their checked-in solvers (tests/shipped.py;
    test_golden holds them equal to a fresh generation), the random arms
    generated here, franka_panda generated (FK only, one formulation) for the
    message derive prints when it generates no IK."""

    def __init__(self, tmp_path_factory):
        base = tmp_path_factory.mktemp("ik")
        self.robot_dir = base / "robots"
        self.robot_dir.mkdir()
        jobs = {}
        for name in NO_IK:
            jobs[name] = (name, ref.load_robot(name))
        for family, seed in RANDOM_ARMS:
            name, text = random_arm(family, seed)
            jobs[name] = self._write(name, text)
        for seed in KUKA_SEEDS:
            name, text = kuka_like_arm(seed)
            jobs[name] = self._write(name, text)
        self.keys = SHIPPED_IK + tuple(jobs)
        out = {k: base / f"gen_{i}" for i, k in enumerate(jobs)}
        for d in out.values():
            d.mkdir()
        forms = {**{k: NO_IK_FORMS for k in NO_IK}, **{k: ONE_FORM for k in ONE_FORM_ARMS}}
        args = {k: (arg, str(out[k]), k not in NO_IK, forms.get(k)) for k, (arg, _) in jobs.items()}
        results = {}
        try:
            ctx = multiprocessing.get_context("fork")
            with cf.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as ex:
                futs = {k: ex.submit(_derive_worker, *a) for k, a in args.items()}
                results = {k: f.result() for k, f in futs.items()}
        except Exception:                                   # noqa: BLE001
            results = {k: _derive_worker(*a) for k, a in args.items()}
        self.arms = {}
        for name in SHIPPED_IK:
            self.arms[name] = shipped_arm(name)
        for k, (arg, r) in jobs.items():
            rc, so, se = results[k]
            self.arms[k] = Arm(k, arg, r, out[k] / r.name, rc, so, se)
        build = base / "build"
        to_compile = []
        for k in jobs:
            arm = self.arms[k]
            if arm.rc != 0:
                arm.error = f"derive {arm.robot_arg} returned {arm.rc}:\n{arm.stderr[-3000:]}"
                continue
            try:
                arm.mod = _load_module(arm.dir / f"{arm.name}.py", f"_test_ik_{c_ident(k)}")
            except Exception as exc:                        # noqa: BLE001
                arm.error = f"cannot import the generated module: {type(exc).__name__}: {exc}"
                continue
            to_compile.append(arm)

        def compile_one(arm):
            try:
                arm.so = cbuild.compile_shared(arm.dir / f"{arm.name}.c", build / arm.key)
            except Exception as exc:                        # noqa: BLE001
                arm.error = f"C does not compile: {exc}"

        with cf.ThreadPoolExecutor(max_workers=2) as ex:
            list(ex.map(compile_one, to_compile))
        for arm in to_compile:
            if arm.so is not None and arm.key not in NO_IK:
                arm.c = cbuild.CIKSolver(arm.so, arm.cid, arm.r.n, MAX_SOLUTIONS)

    def _write(self, name, text):
        path = self.robot_dir / f"{name}.yaml"
        path.write_text(text)
        return str(path), ref.load_robot(path)

    def __getitem__(self, key) -> Arm:
        return self.arms[key].require()


@pytest.fixture(scope="session")
def ikgen(tmp_path_factory):
    return IKGen(tmp_path_factory)


RANDOM_KEYS = tuple(random_arm(f, s)[0] for f, s in RANDOM_ARMS) + \
    tuple(kuka_like_arm(s)[0] for s in KUKA_SEEDS)
IK_ROBOTS = SHIPPED_IK + RANDOM_KEYS


def n_samples(key):
    return N_SHIPPED if key in SHIPPED_IK else N_RANDOM


def seed_of(key: str) -> int:
    return zlib.crc32(key.encode())


# ---------------------------------------------------------------------------
# numeric helpers (independent of derive)
# ---------------------------------------------------------------------------

def angdiff(a, b):
    """|a - b| mod 2π in [0, π], NaN propagates."""
    return np.abs(np.mod(np.asarray(a) - np.asarray(b) + math.pi, TWO_PI) - math.pi)


def fmt(q):
    return np.array2string(np.asarray(q, dtype=float), precision=17, separator=", ",
                           max_line_width=400)


def pose_residual(r, q, T):
    """max(|ΔR| entries, |Δp| metres) between FK(q) (reference) and T."""
    F = r.fk_matrix(q)
    dR = np.max(np.abs(F[..., :3, :3] - T[..., :3, :3]), axis=(-2, -1))
    dp = np.max(np.abs(F[..., :3, 3] - T[..., :3, 3]), axis=-1)
    return np.maximum(dR, dp)


def line_meet(k1, p1, k2, p2):
    """Closest points of two lines and their distance (None for parallel)."""
    n = np.cross(k1, k2)
    nn = n @ n
    if nn < 1e-24:
        return None
    d = p2 - p1
    t1 = np.cross(d, k2) @ n / nn
    t2 = np.cross(d, k1) @ n / nn
    a, b = p1 + t1 * k1, p2 + t2 * k2
    return a, b, float(np.linalg.norm(a - b))


def wrist_point(r):
    """The wrist centre at q = 0: where axes 4 and 5 meet (reference joints)."""
    j = r.joints
    a, b, dist = line_meet(j[3].axis, j[3].point, j[4].axis, j[4].point)
    assert dist < 1e-9, f"{r.name}: axes 4, 5 do not meet ({dist:.3e} m)"
    return 0.5 * (a + b)


def shoulder_point(r):
    """Where axes 1 and 2 meet, or None when they are skew/parallel."""
    j = r.joints
    m = line_meet(j[0].axis, j[0].point, j[1].axis, j[1].point)
    if m is None or m[2] > 1e-9:
        return None
    return 0.5 * (m[0] + m[1])


def target_wrist_centre(r, T):
    """w = T M⁻¹ p_w for target matrices (..., 4, 4)."""
    G = T @ np.linalg.inv(r.M)
    pw = wrist_point(r)
    return np.einsum("...ij,j->...i", G[..., :3, :3], pw) + G[..., :3, 3]


def q_wrist_centre(r, q):
    return target_wrist_centre(r, r.fk_matrix(q))


def reach_bound(r):
    """An upper bound of |w - x| over all configurations, x the foot of the
    common normal on axis 1: each link keeps its own length (triangle
    inequality through a point of axis 2 and a point of axis 3)."""
    j = r.joints
    m = line_meet(j[0].axis, j[0].point, j[1].axis, j[1].point)
    x, p2f = (m[0], m[1]) if m is not None else (j[0].point, j[1].point)
    p3f = j[2].point
    pw = wrist_point(r)
    return x, (np.linalg.norm(p2f - x) + np.linalg.norm(p3f - p2f) + np.linalg.norm(pw - p3f))


def elbow_extremes(r):
    """For an intersecting-family arm: θ3 maximising and minimising the
    distance of the wrist centre from the shoulder point (the distance does
    not depend on the other joints).  d²(θ3) = C + A cos θ3 + B sin θ3 is
    fitted from the reference FK at θ3 = 0, π/2, π and checked on a grid."""
    o = shoulder_point(r)
    assert o is not None

    def d2(t3):
        q = np.zeros((np.size(t3), r.n))
        q[:, 2] = t3
        w = q_wrist_centre(r, q)
        return np.sum((w - o) ** 2, axis=-1)

    f0, f1, f2 = d2(np.array([0.0, math.pi / 2, math.pi]))
    C = 0.5 * (f0 + f2)
    A = 0.5 * (f0 - f2)
    B = f1 - C
    t_max = math.atan2(B, A)
    t_min = t_max + math.pi if t_max <= 0 else t_max - math.pi
    grid = np.linspace(-math.pi, math.pi, 3601)
    g = d2(grid)
    assert d2(np.array([t_max]))[0] >= g.max() - 1e-12 and d2(np.array([t_min]))[0] <= g.min() + 1e-12
    rho = math.hypot(A, B)
    return t_max, t_min, math.sqrt(C + rho), math.sqrt(max(C - rho, 0.0)), o


def spatial_jacobian_det(r, q):
    """det of the 6x6 space Jacobian (columns (v, ω) of the moved twists)."""
    q = np.atleast_2d(q)
    N = len(q)
    T = np.broadcast_to(np.eye(4), (N, 4, 4)).copy()
    J = np.empty((N, 6, r.n))
    for i, jt in enumerate(r.joints):
        w = T[:, :3, :3] @ jt.axis
        p = np.einsum("nij,j->ni", T[:, :3, :3], jt.point) + T[:, :3, 3]
        J[:, :3, i] = -np.cross(w, p)
        J[:, 3:, i] = w
        T = T @ ref.screw_exp(jt, q[:, i])
    return np.linalg.det(J)


def arm_length(r):
    pts = [j.point for j in r.joints] + [r.M[:3, 3]]
    return max(1e-3, max(float(np.linalg.norm(p)) for p in pts))


# ---------------------------------------------------------------------------
# calling the solvers; results as packed arrays
# ---------------------------------------------------------------------------

class Sols:
    """Solutions of a batch of N poses: q (N, 8, n) NaN where absent, present
    (N, 8) bool, flags (N, 8) int (-1 where absent), count (N,)."""

    def __init__(self, q, present, flags, label):
        self.q, self.present, self.flags, self.label = q, present, flags, label
        self.count = present.sum(axis=-1)

    @property
    def exact(self):
        return self.present & (self.flags & FLAG_EXACT > 0)

    @property
    def ls(self):
        return self.present & (self.flags & FLAG_LS > 0)

    @property
    def singular(self):
        return self.present & (self.flags & FLAG_SINGULAR > 0)


def numpy_sols(arm, P, form=None) -> Sols:
    res = arm.mod.ik(P, form=form)
    valid = np.asarray(res.valid, dtype=bool)
    flags = (np.asarray(res.exact, bool) * FLAG_EXACT + np.asarray(res.least_squares, bool) * FLAG_LS
             + np.asarray(res.singular, bool) * FLAG_SINGULAR)
    return Sols(np.asarray(res.q, dtype=float), valid, np.where(valid, flags, -1),
                f"{arm.key} NumPy ik(form={form!r})")


def c_sols(arm, P, form=None) -> Sols:
    ret, q, flags = arm.c.solve_many(P, form)   # one call per pose, canaries checked
    s = Sols(q, flags >= 0, flags, f"{arm.key} C {arm.cid}_ik{'' if form is None else '_' + form}")
    s.ret = ret
    return s


def solve(arm, impl, P, form=None) -> Sols:
    return (c_sols if impl == "c" else numpy_sols)(arm, P, form)


IMPLS = ("c", "numpy")


def cached(arm, what, P_key, make):
    key = (what, P_key)
    if key not in arm._cache:
        arm._cache[key] = make()
    return arm._cache[key]


def roundtrip_data(arm):
    """Seeded joint samples, the reference poses/matrices, and the solutions
    of NumPy and C in every form (computed once per arm)."""
    def make():
        q = arm.r.sample(n_samples(arm.key), seed_of(arm.key))
        T = arm.r.fk_matrix(q)
        P = ref.matrix_to_pose(T)
        return q, T, P
    return cached(arm, "samples", None, make)


def sols_for(arm, impl, form):
    q, T, P = roundtrip_data(arm)
    fn = numpy_sols if impl == "numpy" else c_sols
    return cached(arm, impl, form, lambda: fn(arm, P, form))


# ---------------------------------------------------------------------------
# checks
# ---------------------------------------------------------------------------

def generating_q_distance(s: Sols, q_true):
    """Per pose: the distance (max over joints, mod 2π) of the nearest
    present solution to q_true (inf when none)."""
    D = angdiff(s.q, q_true[:, None, :]).max(axis=-1)
    D = np.where(s.present & ~np.isnan(D), D, np.inf)
    return D.min(axis=-1)


def check_generating_q(s: Sols, q_true, tol=Q_TOL):
    d = generating_q_distance(s, q_true)
    worst = int(np.argmax(d))
    bad = d > tol
    assert not bad.any(), (
        f"{s.label}: the generating q is not among the valid solutions (to {tol:g} rad) for "
        f"{int(bad.sum())}/{len(d)} poses; worst distance {d[worst]:.3e} at q = {fmt(q_true[worst])}; "
        f"returned {fmt(s.q[worst][s.present[worst]])} flags {s.flags[worst][s.present[worst]]}")
    return float(d.max())


def check_no_nan(s: Sols):
    nan = s.present & np.isnan(s.q).any(axis=-1)
    assert not nan.any(), (f"{s.label}: {int(nan.sum())} valid solutions contain NaN, e.g. pose "
                           f"{int(np.argwhere(nan)[0][0])}")
    inf = s.present & ~np.isfinite(s.q).all(axis=-1)
    assert not inf.any(), f"{s.label}: {int(inf.sum())} valid solutions are not finite"


def exact_residuals(r, s: Sols, T):
    """Residuals (reference FK vs target) of every solution flagged exact."""
    idx = np.argwhere(s.exact)
    if len(idx) == 0:
        return idx, np.zeros(0)
    q = s.q[idx[:, 0], idx[:, 1]]
    return idx, pose_residual(r, q, T[idx[:, 0]])


def check_exact_reproduces(r, s: Sols, T, tol, q_true=None):
    idx, res = exact_residuals(r, s, T)
    if len(res) == 0:
        return 0.0
    bad = ~(res <= tol)
    if bad.any():
        w = int(np.nanargmax(np.where(np.isnan(res), np.inf, res)))
        i, j = idx[w]
        msg = (f"{s.label}: {int(bad.sum())}/{len(res)} solutions flagged exact do not reproduce the "
               f"pose to {tol:g} (max residual {np.nanmax(res):.3e}, NaN {int(np.isnan(res).sum())}); "
               f"worst: pose {i} slot {j} q = {fmt(s.q[i, j])} flags {s.flags[i, j]} residual "
               f"{res[w]:.3e}; target T = {fmt(T[i])}")
        if q_true is not None:
            msg += f"; generated from q = {fmt(q_true[i])}"
        raise AssertionError(msg)
    return float(res.max())


def set_distance(a: Sols, b: Sols):
    """Per pose: (same count, every solution of a has one of b within the
    distance returned and vice versa, flags of nearest pairs equal)."""
    D = angdiff(a.q[:, :, None, :], b.q[:, None, :, :]).max(axis=-1)   # (N, 8, 8)
    D = np.where(np.isnan(D), np.inf, D)
    mask = a.present[:, :, None] & b.present[:, None, :]
    D = np.where(mask, D, np.inf)
    da = np.where(a.present, D.min(axis=2), 0.0)        # nearest b for each a
    db = np.where(b.present, D.min(axis=1), 0.0)
    dist = np.maximum(da.max(axis=1), db.max(axis=1))
    ja = D.argmin(axis=2)
    fb_near = np.take_along_axis(b.flags, ja, axis=1)
    flag_ok = np.all(~a.present | (a.flags == fb_near), axis=1)
    return a.count == b.count, dist, flag_ok


def check_same_sets(a: Sols, b: Sols, tol, P=None):
    same_count, dist, flag_ok = set_distance(a, b)
    ok = same_count & (dist <= tol) & flag_ok
    if not ok.all():
        i = int(np.argmax(~ok))
        msg = (f"{a.label} and {b.label} differ at {int((~ok).sum())}/{len(ok)} poses "
               f"(count differs: {int((~same_count).sum())}, solutions > {tol:g} rad: "
               f"{int((dist > tol).sum())}, flags: {int((~flag_ok).sum())}); first: pose {i}"
               f"{'' if P is None else ' ' + fmt(P[i])}:\n  {a.label}: count {a.count[i]} "
               f"q {fmt(a.q[i][a.present[i]])} flags {a.flags[i][a.present[i]]}\n  {b.label}: "
               f"count {b.count[i]} q {fmt(b.q[i][b.present[i]])} flags {b.flags[i][b.present[i]]}")
        raise AssertionError(msg)
    return float(dist.max()) if len(dist) else 0.0


def report(*parts):
    print("[test_ik]", *parts)


# ---------------------------------------------------------------------------
# interface
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("key", SHIPPED_IK)
def test_numpy_interface(ikgen, key):
    arm = ikgen[key]
    mod = arm.mod
    assert mod.MAX_SOLUTIONS == MAX_SOLUTIONS, f"{key}: MAX_SOLUTIONS = {mod.MAX_SOLUTIONS}"
    assert isinstance(mod.IK_FORMS, tuple) and mod.IK_FORMS, f"{key}: IK_FORMS = {mod.IK_FORMS!r}"
    assert len(set(mod.IK_FORMS)) == len(mod.IK_FORMS)
    if hasattr(mod, "DEFAULT_IK_FORM"):
        assert mod.DEFAULT_IK_FORM in mod.IK_FORMS
    q, T, P = roundtrip_data(arm)
    n = arm.r.n
    for shape in [(), (5,), (2, 3)]:
        Pin = P[: int(np.prod(shape, dtype=int))].reshape(shape + (7,))
        res = mod.ik(Pin)
        assert tuple(res._fields) == ("q", "valid", "exact", "least_squares", "singular", "rejected"), \
            res._fields
        assert res.rejected.shape == shape and res.rejected.dtype == bool, \
            f"{key}: rejected shape {res.rejected.shape} dtype {res.rejected.dtype}"
        assert not res.rejected.any(), f"{key}: reachable poses rejected"
        assert res.q.shape == shape + (MAX_SOLUTIONS, n), f"{key}: q shape {res.q.shape} for {Pin.shape}"
        for f in ("valid", "exact", "least_squares", "singular"):
            v = getattr(res, f)
            assert v.shape == shape + (MAX_SOLUTIONS,), f"{key}: {f} shape {v.shape}"
            assert v.dtype == bool, f"{key}: {f} dtype {v.dtype}"
        assert np.all(np.isnan(res.q[~res.valid])), f"{key}: q not NaN where invalid"
        for f in ("exact", "least_squares", "singular"):
            assert not np.any(getattr(res, f) & ~res.valid), f"{key}: {f} set on an invalid slot"
    with pytest.raises(ValueError):
        mod.ik(np.zeros(6))
    with pytest.raises(ValueError):
        mod.ik(P[0], form="no_such_form")


@pytest.mark.parametrize("key", SHIPPED_IK)
def test_c_interface(ikgen, key):
    arm = ikgen[key]
    h = (arm.dir / f"{arm.name}.h").read_text()
    cid, N = arm.cid, arm.cid.upper()
    m = re.search(rf"^\s*#\s*define\s+{N}_MAX_SOLUTIONS\s+\(?\s*(\d+)\s*\)?\s*$", h, re.M)
    assert m and int(m.group(1)) == MAX_SOLUTIONS, f"{arm.name}.h: no '#define {N}_MAX_SOLUTIONS 8'"
    proto = (rf"\s*\(\s*const\s+double\s+\w+\s*\[\s*7\s*\]\s*,\s*double\s+\w+\s*\[\s*\]\s*"
             rf"\[\s*{N}_N_JOINTS\s*\]\s*,\s*int\s+\w+\s*\[\s*\]\s*\)\s*;")
    missing = [f"{cid}_ik_{f}" for f in arm.forms() if not re.search(rf"\bint\s+{cid}_ik_{f}{proto}", h)]
    if not re.search(rf"\bint\s+{cid}_ik{proto}", h):
        missing.append(f"{cid}_ik")
    assert not missing, f"{arm.name}.h lacks the prototypes {missing}"
    for f in arm.forms():
        arm.c.symbol(f)
    arm.c.symbol(None)


@pytest.mark.parametrize("key", NO_IK)
def test_no_ik_for_unsupported_arms(ikgen, key):
    """derive says it generates no IK (a fresh run, --forms NO_IK_FORMS), and
    neither that run nor generated/<name> (every formulation) has any."""
    arm = ikgen[key]
    assert "IK not generated" in arm.stderr, f"{key}: derive's stderr lacks 'IK not generated':\n{arm.stderr}"
    for d, mod in ((arm.dir, arm.mod), (shipped.directory(key), shipped.module(key))):
        assert not hasattr(mod, "ik") and not hasattr(mod, "IK_FORMS"), \
            f"{d}: the module has ik/IK_FORMS: {getattr(mod, 'IK_FORMS', None)}"
        h = (d / f"{arm.name}.h").read_text()
        c = (d / f"{arm.name}.c").read_text()
        assert not re.search(rf"\b{arm.cid}_ik\w*\s*\(", h + c), f"{d}: C declares or defines an IK function"
        assert "MAX_SOLUTIONS" not in h


# ---------------------------------------------------------------------------
# 1. round trips FK (reference) -> IK
# ---------------------------------------------------------------------------

def _roundtrip(ikgen, key, impl):
    arm = ikgen[key]
    q, T, P = roundtrip_data(arm)
    lines = []
    for form in (None,) + arm.forms():
        s = sols_for(arm, impl, form)
        if impl == "c":
            assert np.all(s.ret >= 1), (f"{s.label}: returned {sorted(set(s.ret.tolist()))} "
                                        f"(a reachable pose has at least one solution)")
        assert s.count.min() >= 1, (f"{s.label}: {int((s.count == 0).sum())}/{len(P)} reachable poses "
                                    f"without any valid solution {NUMPY_HINT if impl == 'numpy' else ''}")
        check_no_nan(s)
        dq = check_generating_q(s, q)
        de = check_exact_reproduces(arm.r, s, T, EXACT_TOL, q)
        lines.append(f"{s.label}: {len(P)} poses, worst generating-q distance {dq:.2e} rad, worst exact "
                     f"residual {de:.2e}, mean count {s.count.mean():.2f}, exact {s.exact.sum()}, "
                     f"ls {s.ls.sum()}, singular {s.singular.sum()}")
    report(*("\n  " + ln for ln in lines))


@pytest.mark.parametrize("key", IK_ROBOTS)
def test_roundtrip_c(ikgen, key):
    """C <name>_ik and every <name>_ik_<form>: the generating q is among the
    solutions, every exact solution reproduces the pose, no NaN."""
    _roundtrip(ikgen, key, "c")


@pytest.mark.parametrize("key", IK_ROBOTS)
def test_roundtrip_numpy(ikgen, key):
    """NumPy ik() in every form, batched over all samples."""
    _roundtrip(ikgen, key, "numpy")


@pytest.mark.parametrize("key", IK_ROBOTS)
def test_numpy_and_c_agree(ikgen, key):
    arm = ikgen[key]
    q, T, P = roundtrip_data(arm)
    worst = []
    for form in (None,) + arm.forms():
        a = sols_for(arm, "c", form)
        b = sols_for(arm, "numpy", form)
        worst.append(check_same_sets(a, b, IMPL_TOL, P))
    report(f"{key}: NumPy vs C, worst solution distance {max(worst):.2e} rad")


@pytest.mark.parametrize("key", IK_ROBOTS)
def test_forms_agree(ikgen, key):
    """Every IK form gives the default form's solution set (C and NumPy); the
    default <name>_ik is the DEFAULT_IK_FORM one."""
    arm = ikgen[key]
    q, T, P = roundtrip_data(arm)
    worst = 0.0
    for impl in ("c", "numpy"):
        base = sols_for(arm, impl, None)
        for form in arm.forms():
            s = sols_for(arm, impl, form)
            tol = 0.0 if form == arm.default_form() else FORM_TOL
            worst = max(worst, check_same_sets(base, s, max(tol, 1e-15), P))
    report(f"{key}: forms {arm.forms()} agree, worst distance {worst:.2e} rad")


@pytest.mark.parametrize("impl", IMPLS)
def test_tx60_generic_poses_have_8_distinct_solutions(ikgen, impl):
    arm = ikgen["staubli_tx60"]
    q, T, P = roundtrip_data(arm)
    det = np.abs(spatial_jacobian_det(arm.r, q)) / arm_length(arm.r) ** 3
    generic = det > 1e-4
    assert generic.sum() > 0.9 * len(q), f"only {generic.sum()} generic samples"
    for form in (None,) + arm.forms():
        s = sols_for(arm, impl, form)
        g = np.flatnonzero(generic)
        cnt = s.count[g]
        ex = s.exact[g].sum(axis=1)
        sing = s.singular[g].sum(axis=1)
        D = angdiff(s.q[g][:, :, None, :], s.q[g][:, None, :, :]).max(axis=-1)
        D[:, np.arange(8), np.arange(8)] = np.inf
        D = np.where(np.isnan(D), -1.0, D)
        distinct = D.min(axis=(1, 2)) > DISTINCT_TOL
        ok = (cnt == 8) & (ex == 8) & (sing == 0) & distinct
        if not ok.all():
            i = g[int(np.argmax(~ok))]
            raise AssertionError(
                f"{s.label}: {int((~ok).sum())}/{len(g)} generic poses (|det J|/L³ > 1e-4) without 8 "
                f"distinct exact non-singular solutions (count != 8: {int((cnt != 8).sum())}, "
                f"exact != 8: {int((ex != 8).sum())}, singular: {int((sing > 0).sum())}, not distinct: "
                f"{int((~distinct).sum())}); first: q = {fmt(q[i])}: got {fmt(s.q[i][s.present[i]])} "
                f"flags {s.flags[i][s.present[i]]} {NUMPY_HINT if impl == 'numpy' else ''}")
    report(f"staubli_tx60 {impl}: {generic.sum()}/{len(q)} generic poses, all with 8 distinct exact "
           f"solutions in every form")


def test_random_arm_geometry(ikgen):
    """The random arms are of the family they claim (reference geometry)."""
    for key in RANDOM_KEYS:
        r = ikgen[key].r
        j = r.joints
        m12 = line_meet(j[0].axis, j[0].point, j[1].axis, j[1].point)
        if key.startswith("random_intersecting"):
            assert m12 is not None and m12[2] < 1e-12, f"{key}: axes 1, 2 do not meet"
        else:
            assert m12 is None or m12[2] > 0.01, f"{key}: axes 1, 2 meet"
            assert np.linalg.norm(np.cross(j[1].axis, j[2].axis)) < 1e-12, f"{key}: axes 2, 3 not parallel"
        wrist_point(r)


# ---------------------------------------------------------------------------
# 2. py-opw-kinematics
# ---------------------------------------------------------------------------

def _opw_tx60():
    try:
        from py_opw_kinematics import KinematicModel, RigidTransform
        from py_opw_kinematics import Robot as OPWRobot
    except ImportError:
        pytest.skip("py-opw-kinematics not installed")
    model = KinematicModel(a1=0.0, a2=0.0, b=0.02, c1=0.375, c2=0.29, c3=0.31, c4=0.07)
    return OPWRobot(model, degrees=False), RigidTransform


def test_opw_conversion_pinned(ikgen):
    """OPW's TX60 model is our staubli_tx60: q_opw = q, 4x4 pose = our T."""
    opw, _ = _opw_tx60()
    r = ikgen["staubli_tx60"].r
    rng = np.random.default_rng(61)
    for q in rng.uniform(-math.pi, math.pi, (50, 6)):
        assert np.abs(np.asarray(opw.forward(tuple(q)).as_matrix()) - r.fk_matrix(q)).max() < 1e-12


def test_opw_solution_sets_agree(ikgen):
    opw, RigidTransform = _opw_tx60()
    arm = ikgen["staubli_tx60"]
    q = arm.r.sample(300, 62)
    T = arm.r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    s = c_sols(arm, P)
    worst = 0.0
    for i in range(len(q)):
        theirs = np.array(opw.inverse(RigidTransform.from_matrix(T[i])), dtype=float).reshape(-1, 6)
        theirs = theirs[np.isfinite(theirs).all(axis=1)]
        ours = s.q[i][s.exact[i]]
        assert len(theirs) > 0, f"OPW returned nothing at q = {fmt(q[i])}"
        D = angdiff(ours[:, None, :], theirs[None, :, :]).max(axis=2)
        d = max(D.min(axis=1).max(initial=0.0), D.min(axis=0).max(initial=0.0)) if D.size else np.inf
        assert len(ours) == len(theirs) and d < 1e-8, (
            f"staubli_tx60 C ik vs OPW at q = {fmt(q[i])}: ours {len(ours)} exact {fmt(ours)}, "
            f"OPW {len(theirs)} {fmt(theirs)}; set distance {d:.3e}")
        worst = max(worst, d)
    report(f"staubli_tx60 C ik vs py-opw-kinematics: 300 poses, worst set distance {worst:.2e} rad")


# ---------------------------------------------------------------------------
# 3. the seed's tables 6.5 and 6.6
# ---------------------------------------------------------------------------

TABLE_CASES = [(k, i) for k in ("thesis_arm", "staubli_tx60") for i in IMPLS]


def _all_forms(arm, impl, P):
    P = np.atleast_2d(P)
    return [solve(arm, impl, P, f) for f in (None,) + arm.forms()]


@pytest.mark.parametrize("key,impl", TABLE_CASES)
def test_table_6_5_recovered(ikgen, key, impl):
    arm = ikgen[key]
    q = np.array([TABLE_6_5])
    T = arm.r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    for s in _all_forms(arm, impl, P):
        check_no_nan(s)
        qe = s.q[0][s.exact[0]]
        d = angdiff(qe, q[0]).max(axis=-1).min(initial=np.inf)
        assert d < Q_TOL, (f"{s.label}: table 6.5 θ = {TABLE_6_5} not among the exact solutions "
                           f"(nearest {d:.3e}); got {fmt(s.q[0][s.present[0]])} flags "
                           f"{s.flags[0][s.present[0]]} {NUMPY_HINT if 'NumPy' in s.label else ''}")
        check_exact_reproduces(arm.r, s, T, EXACT_TOL, q)
        report(f"{s.label}: table 6.5: {s.count[0]} solutions, {s.exact[0].sum()} exact, generating θ "
               f"recovered to {d:.2e} rad")


@pytest.mark.parametrize("key,impl", TABLE_CASES)
def test_table_6_6(ikgen, key, impl):
    arm = ikgen[key]
    q = np.array([TABLE_6_6])
    T = arm.r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    for s in _all_forms(arm, impl, P):
        check_no_nan(s)
        assert s.exact[0].any(), (f"{s.label}: table 6.6 θ = {TABLE_6_6}: no exact solution; got "
                                  f"{fmt(s.q[0][s.present[0]])} flags {s.flags[0][s.present[0]]} "
                                  f"{NUMPY_HINT if 'NumPy' in s.label else ''}")
        check_exact_reproduces(arm.r, s, T, EXACT_TOL, q)
        d = angdiff(s.q[0][s.present[0]], q[0]).max(axis=-1).min(initial=np.inf)
        report(f"{s.label}: table 6.6: {s.count[0]} solutions {fmt(s.q[0][s.present[0]])} flags "
               f"{s.flags[0][s.present[0]]}; generating θ at {d:.2e} rad")


# ---------------------------------------------------------------------------
# 4. singular poses
# ---------------------------------------------------------------------------

N_SINGULAR = 25


def _wrist_q(r, theta5, seed):
    j = r.joints
    assert np.linalg.norm(np.cross(j[3].axis, j[5].axis)) < 1e-12, \
        f"{r.name}: axes 4 and 6 are not aligned at θ5 = 0"
    q = r.sample(N_SINGULAR, seed)
    q[:, 4] = theta5
    return q


def _elbow_q(r, which, seed):
    t_max, t_min, _, _, _ = elbow_extremes(r)
    q = r.sample(N_SINGULAR, seed)
    q[:, 2] = t_max if which == "stretched" else t_min
    q[:, 4] = np.where(np.abs(np.sin(q[:, 4])) < 0.2, 0.7, q[:, 4])    # keep the wrist regular
    return q


def _shoulder_q(r, seed):
    """Wrist centre on axis 1, or (shoulder offset) as near to it as it gets:
    θ2 solves g(θ2) = (w − o)·(k1 × k2)/|k1 × k2| = 0 at θ1 = 0 (brentq),
    then θ1 is set at random (rotating about axis 1 keeps the distance)."""
    from scipy.optimize import brentq
    o = shoulder_point(r)
    j = r.joints
    n = np.cross(j[0].axis, j[1].axis)
    n /= np.linalg.norm(n)
    t_max, t_min, _, _, _ = elbow_extremes(r)
    rng = np.random.default_rng(seed)
    out = []
    base = r.sample(4 * N_SINGULAR, seed)
    grid = np.linspace(-math.pi, math.pi, 721)
    for q in base:
        if min(angdiff(q[2], t_max), angdiff(q[2], t_min)) < 0.3 or abs(math.sin(q[4])) < 0.2:
            continue
        q = q.copy()

        def g(t2, q=q):
            qq = np.atleast_2d(q).repeat(np.size(t2), 0)
            qq[:, 0] = 0.0
            qq[:, 1] = t2
            return (q_wrist_centre(r, qq) - o) @ n

        vals = g(grid)
        k = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
        assert len(k), f"{r.name}: no θ2 puts the wrist centre over axis 1 at q = {fmt(q)}"
        i = k[rng.integers(len(k))]
        q[1] = brentq(lambda t: float(g(np.array([t]))[0]), grid[i], grid[i + 1], xtol=1e-16, rtol=1e-15,
                      maxiter=200)
        out.append(q)
        if len(out) == N_SINGULAR:
            break
    q = np.array(out)
    # independent check: the wrist centre is at its least distance from axis 1
    w = q_wrist_centre(r, q)
    perp = (w - o) - np.outer((w - o) @ j[0].axis, j[0].axis)
    off = abs(float((j[2].point - o) @ j[1].axis + (wrist_point(r) - j[2].point) @ j[1].axis)) \
        if np.linalg.norm(np.cross(j[1].axis, j[2].axis)) < 1e-12 else None
    dist = np.linalg.norm(perp, axis=-1)
    if off is not None:
        assert np.all(np.abs(dist - off) < 1e-12), f"{r.name}: shoulder construction off: {dist} vs {off}"
    return q


SINGULAR_CASES = [(k, c, i) for k in SHIPPED_IK
                  for c in ("wrist_0", "wrist_1e-10", "elbow_stretched", "elbow_folded", "shoulder")
                  for i in IMPLS]


def _singular_q(r, case, seed):
    if case == "wrist_0":
        return _wrist_q(r, 0.0, seed)
    if case == "wrist_1e-10":
        return _wrist_q(r, 1e-10, seed)
    if case == "elbow_stretched":
        return _elbow_q(r, "stretched", seed)
    if case == "elbow_folded":
        return _elbow_q(r, "folded", seed)
    if case == "shoulder":
        return _shoulder_q(r, seed)
    raise ValueError(case)


@pytest.mark.parametrize("key,case,impl", SINGULAR_CASES, ids=[f"{k}-{c}-{i}" for k, c, i in SINGULAR_CASES])
def test_singular_poses(ikgen, key, case, impl):
    """Every call returns an exact solution, one flagged singular, no NaN;
    every exact solution reproduces the pose (1e-9, the generator's
    definition of exact), so the wrist representative does."""
    arm = ikgen[key]
    q = _singular_q(arm.r, case, seed_of(key + case))
    T = arm.r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    for form in (None,) + arm.forms():
        for s in (solve(arm, impl, P, form),):
            hint = NUMPY_HINT if "NumPy" in s.label else ""
            check_no_nan(s)
            no_exact = ~s.exact.any(axis=1)
            assert not no_exact.any(), (
                f"{s.label} {case}: {int(no_exact.sum())}/{len(q)} poses without an exact solution; first "
                f"q = {fmt(q[np.argmax(no_exact)])} got {fmt(s.q[np.argmax(no_exact)][s.present[np.argmax(no_exact)]])} "
                f"flags {s.flags[np.argmax(no_exact)][s.present[np.argmax(no_exact)]]} {hint}")
            no_sing = ~s.singular.any(axis=1)
            assert not no_sing.any(), (
                f"{s.label} {case}: {int(no_sing.sum())}/{len(q)} poses without a solution flagged "
                f"singular; first q = {fmt(q[np.argmax(no_sing)])} flags "
                f"{s.flags[np.argmax(no_sing)][s.present[np.argmax(no_sing)]]}")
            worst = check_exact_reproduces(arm.r, s, T, EXACT_DEF_TOL, q)
            sing_ex = s.singular & s.exact
            assert sing_ex.any(axis=1).all(), (f"{s.label} {case}: poses whose singular solutions are "
                                               f"none of them exact: {int((~sing_ex.any(axis=1)).sum())}")
            if form is None:
                report(f"{s.label} {case}: {len(q)} poses, counts {sorted(set(s.count.tolist()))}, "
                       f"worst exact residual {worst:.2e}")


def _sweep(arm, impl, qs, groups, labels, what):
    """Solve FK(qs) in every form; each pose has an exact solution, every
    exact solution reproduces the pose to 1e-9; residuals per group."""
    T = arm.r.fk_matrix(qs)
    P = ref.matrix_to_pose(T)
    failures = []
    for form in (None,) + arm.forms():
        s = solve(arm, impl, P, form)
        check_no_nan(s)
        idx, res = exact_residuals(arm.r, s, T)
        per = []
        for g, lab in zip(groups, labels):
            sel = np.isin(idx[:, 0], g)
            no_exact = int((~s.exact[g].any(axis=1)).sum())
            per.append(f"{lab}: max exact residual {res[sel].max(initial=0):.1e}"
                       + (f" ({no_exact} poses without exact)" if no_exact else ""))
        line = f"{s.label} {what}: " + "; ".join(per)
        report(line)
        ok_res = bool(np.all(res <= EXACT_DEF_TOL))
        ok_ex = bool(s.exact.any(axis=1).all())
        if not (ok_res and ok_ex):
            failures.append(line)
            try:
                check_exact_reproduces(arm.r, s, T, EXACT_DEF_TOL, qs)
            except AssertionError as e:
                failures.append("  " + str(e).split("; target T")[0])
    assert not failures, ("solutions flagged exact must reproduce the pose to 1e-9 (and every pose needs "
                          "one):\n" + "\n".join(failures) + ("\n" + NUMPY_HINT if impl == "numpy" else ""))


@pytest.mark.parametrize("impl", IMPLS)
@pytest.mark.parametrize("key", SHIPPED_IK)
def test_near_wrist_singularity_exact_means_exact(ikgen, key, impl):
    """θ5 swept from 1e-12 to 1e-3 (random other joints): every solution
    flagged exact reproduces the pose to 1e-9."""
    arm = ikgen[key]
    eps = (1e-12, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3)
    qs = np.concatenate([_wrist_q(arm.r, e, seed_of(key) + i) for i, e in enumerate(eps)])
    groups = [np.arange(i * N_SINGULAR, (i + 1) * N_SINGULAR) for i in range(len(eps))]
    _sweep(arm, impl, qs, groups, [f"θ5={e:g}" for e in eps], "near the wrist singularity")


@pytest.mark.parametrize("impl", IMPLS)
@pytest.mark.parametrize("key", SHIPPED_IK)
def test_near_shoulder_singularity_exact_means_exact(ikgen, key, impl):
    """From the shoulder-singular configurations of test_singular_poses, θ2
    moved by 1e-9 … 1e-3 rad (the wrist centre moves by ~0.3-0.6 m × Δθ2):
    solutions flagged exact reproduce the pose to 1e-9."""
    arm = ikgen[key]
    q0 = _shoulder_q(arm.r, seed_of(key) + 7)[:10]
    eps = (1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3)
    rows = []
    for e in eps:
        q = q0.copy()
        q[:, 1] += e
        rows.append(q)
    qs = np.concatenate(rows)
    groups = [np.arange(i * len(q0), (i + 1) * len(q0)) for i in range(len(eps))]
    _sweep(arm, impl, qs, groups, [f"Δθ2={e:g}" for e in eps], "near the shoulder singularity")


# ---------------------------------------------------------------------------
# 5. unreachable poses
# ---------------------------------------------------------------------------

def _check_all_ls(s: Sols, what, q=None):
    hint = NUMPY_HINT if "NumPy" in s.label else ""
    check_no_nan(s)
    none = s.count == 0
    assert not none.any(), f"{s.label} {what}: {int(none.sum())}/{len(none)} poses without solutions {hint}"
    ex = s.exact.any(axis=1)
    assert not ex.any(), (f"{s.label} {what}: {int(ex.sum())}/{len(ex)} unreachable poses have a solution "
                          f"flagged exact, first pose {int(np.argmax(ex))}: {fmt(s.q[np.argmax(ex)][s.exact[np.argmax(ex)]])}")
    not_ls = s.present & ~s.ls
    assert not not_ls.any(), (f"{s.label} {what}: {int(not_ls.sum())} solutions of unreachable poses are "
                              f"not flagged least-squares")


@pytest.mark.parametrize("impl", IMPLS)
@pytest.mark.parametrize("key", IK_ROBOTS)
def test_unreachable_beyond_reach(ikgen, key, impl):
    arm = ikgen[key]
    r = arm.r
    q = r.sample(400, seed_of(key) + 5)
    P = r.fk(q)
    P[:, :3] *= 3.0
    T = ref.pose_to_matrix(P)
    x, R = reach_bound(r)
    far = np.linalg.norm(target_wrist_centre(r, T) - x, axis=-1) > 1.05 * R
    assert far.sum() >= 50, f"{key}: only {far.sum()} scaled poses beyond the reach bound {R:.3f} m"
    P = P[far][:100]
    for form in (None,) + arm.forms():
        _check_all_ls(solve(arm, impl, P, form), "beyond reach")


@pytest.mark.parametrize("impl", IMPLS)
@pytest.mark.parametrize("key", SHIPPED_IK)
def test_unreachable_inner_void(ikgen, key, impl):
    """Wrist centre within a tenth of the inner void's radius of the shoulder."""
    arm = ikgen[key]
    r = arm.r
    _, _, d_max, d_min, o = elbow_extremes(r)
    if d_min < 1e-3:
        pytest.skip(f"{key}: no inner void (least shoulder-wrist distance {d_min:.2e} m)")
    rng = np.random.default_rng(seed_of(key) + 9)
    N = 100
    quat = rng.normal(size=(N, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    quat = ref.canonical_quat(quat)
    Rm = ref.quat_to_matrix(quat)
    G = np.linalg.inv(r.M)
    pw = wrist_point(r)
    v = G[:3, :3] @ pw + G[:3, 3]                  # M⁻¹ p_w: w = p + R v
    delta = rng.normal(size=(N, 3))
    delta *= (0.1 * d_min * rng.uniform(0.0, 1.0, (N, 1))) / np.linalg.norm(delta, axis=1, keepdims=True)
    w = o + delta
    p = w - np.einsum("nij,j->ni", Rm, v)
    P = np.concatenate([p, quat], axis=1)
    T = ref.pose_to_matrix(P)
    assert np.all(np.linalg.norm(target_wrist_centre(r, T) - o, axis=-1) < 0.11 * d_min)
    for form in (None,) + arm.forms():
        _check_all_ls(solve(arm, impl, P, form), f"inner void (d_min {d_min:.4f} m)")
    report(f"{key}: inner void radius {d_min:.4f} m, reach {d_max:.4f} m")


# ---------------------------------------------------------------------------
# 6. bad input
# ---------------------------------------------------------------------------

def _bad_poses(P0):
    bad = []
    for i in range(7):
        for v in (np.nan, np.inf, -np.inf):
            p = P0.copy()
            p[i] = v
            bad.append((f"pose[{i}] = {v}", p))
    for scale in (1.01, 0.99, 1 + 1e-5, 1 - 1e-5, 0.0):
        p = P0.copy()
        p[3:] *= scale
        bad.append((f"quaternion norm {scale}", p))
    return bad


@pytest.mark.parametrize("key", SHIPPED_IK)
def test_bad_input_c(ikgen, key):
    arm = ikgen[key]
    q, T, P = roundtrip_data(arm)
    P0 = P[0]
    for form in (None,) + arm.forms():
        for what, p in _bad_poses(P0):
            n, qq, ff = arm.c.solve(p, form)      # raises if anything was written
            assert n == -1, f"{arm.cid}_ik{'_' + form if form else ''}: {what}: returned {n}, not -1"
        # within tolerance: accepted
        for scale in (1 + 1e-7, 1 - 1e-7):
            p = P0.copy()
            p[3:] *= scale
            n, qq, ff = arm.c.solve(p, form)
            assert n >= 1, f"{arm.cid}_ik: quaternion norm {scale} (within 1e-6) rejected: {n}"


@pytest.mark.parametrize("key", SHIPPED_IK)
def test_bad_input_numpy_batch(ikgen, key):
    """A batch mixing good and bad poses: no valid solution for the bad
    entries, the good ones as when solved alone."""
    arm = ikgen[key]
    q, T, P = roundtrip_data(arm)
    bad = _bad_poses(P[0])
    good = P[1:len(bad) + 1]
    batch = np.empty((2 * len(bad), 7))
    batch[0::2] = good
    batch[1::2] = [p for _, p in bad]
    for form in (None,) + arm.forms():
        res = arm.mod.ik(batch, form=form)
        for i, (what, _) in enumerate(bad):
            assert not res.valid[2 * i + 1].any(), f"{key} NumPy ik(form={form!r}): {what}: valid solutions"
            assert np.all(np.isnan(res.q[2 * i + 1])), f"{key} NumPy ik: {what}: q not NaN"
        alone = numpy_sols(arm, good, form)
        mixed = Sols(np.asarray(res.q)[0::2], np.asarray(res.valid)[0::2],
                     np.where(res.valid[0::2], res.exact[0::2] * 1 + res.least_squares[0::2] * 2
                              + res.singular[0::2] * 4, -1), f"{key} NumPy ik mixed batch")
        assert alone.count.min() >= 1, f"{alone.label}: good poses without solutions {NUMPY_HINT}"
        check_same_sets(alone, mixed, 0.0 + 1e-15)
        assert np.array_equal(np.isnan(alone.q), np.isnan(mixed.q))


@pytest.mark.parametrize("key", SHIPPED_IK)
def test_numpy_matrix_input(ikgen, key):
    """(..., 4, 4) matrices give the same as the 7-vectors."""
    arm = ikgen[key]
    q, T, P = roundtrip_data(arm)
    T = T[:2000]
    P = P[:2000]
    for form in (None,) + arm.forms():
        a = numpy_sols(arm, P, form)
        res = arm.mod.ik(T, form=form)
        b = Sols(np.asarray(res.q), np.asarray(res.valid),
                 np.where(res.valid, res.exact * 1 + res.least_squares * 2 + res.singular * 4, -1),
                 f"{key} NumPy ik(4x4, form={form!r})")
        assert a.count.min() >= 1, f"{a.label}: reachable poses without solutions {NUMPY_HINT}"
        check_same_sets(a, b, IMPL_TOL, P)
        # a batch of matrices with extra dimensions
        res2 = arm.mod.ik(T[:6].reshape(2, 3, 4, 4), form=form)
        assert res2.q.shape == (2, 3, MAX_SOLUTIONS, arm.r.n)
        np.testing.assert_array_equal(res2.valid.reshape(6, -1), res.valid[:6])

"""IK of the families added beside the spherical-wrist and UR ones: those
solved through the reversed chain (derive/ik/reverse.py) — a spherical
shoulder (axes 1, 2, 3 meet) with axes 5, 6 meeting or axes 4 ∥ 5, axes
3 ∥ 4 ∥ 5 with axes 1, 2 meeting (the UR family read from the tool), axes
4 ∥ 5 ∥ 6 with axes 1, 2 meeting — and first_three_parallel_two_intersecting
(axes 1 ∥ 2 ∥ 3, axes 5, 6 meeting).  The numeric reference (derive.ik.plan.solve) and the generated
NumPy ``ik()`` / C ``<name>_ik*`` are checked against the independent
reference FK in tests/reference.py, and against EAIK (which reverses such
chains itself) where it is installed.

The arms are random, written as robot files by this module from their
defining geometry (lines through common points, parallel directions), not
from derive's reversal: axis-aligned directions and random millimetre
lengths and signs in the arm's own frame, the whole arm moved by a random
rotation with exact 4-digit entries (so the generated code stays short, as
in test_ik_ur).  In each, axes 1 and 3 are parallel at q = 0 (axis 1 along
z, axis 2 along y), so θ2 = 0 is the singular configuration of the
reversed chain's wrist (first3 / last3: see SINGULAR_JOINTS).

Sample sizes are below the issue's 10⁴ joint vectors per arm to keep this
file near a minute here: N_ROUNDTRIP per arm for NumPy and C in every form.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

import reference as ref
import test_ik as tk
from test_ik_ur import _peer_exact_count, _rand_rot, build_arms
from derive.ik.plan import REVERSED_PREFIX, FAMILY_FIRST_THREE_PARALLEL, FAMILY_INTERSECTING, \
    FAMILY_PARALLEL, FAMILY_THREE_PARALLEL, forward, plan, solve
from derive.ik.derive_ik import available_ik_forms, explain_forms
from derive.loaders import load

N_ROUNDTRIP = 600    # random joint vectors per arm, NumPy and C, every form
N_REFERENCE = 100    # per arm for the scalar numeric reference
N_SING = 20          # poses per singular case
N_PEER = 200         # generic poses compared with EAIK


# ---------------------------------------------------------------------------
# arms

def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _place(rng, name, axes, pts, tool, source, rotate=True):
    """The arm given in its own frame (axis-aligned directions, millimetre
    points) moved by a random rotation Rb with exact 4-digit entries and a
    random translation (``rotate=False``: the translation only); the tool frame is Rb times a half turn about a random
    coordinate axis (or none), so its quaternion is exact too."""
    Rb, qb = _rand_rot(rng) if rotate else (np.eye(3), np.array([1.0, 0.0, 0.0, 0.0]))
    tb = np.round(rng.uniform(-0.3, 0.3, 3), 3)
    q0 = np.eye(4)[rng.integers(0, 4)]
    mm7 = lambda v: np.round(v, 7)  # noqa: E731  4-digit rotation times millimetres: exact
    return name, tk._robot_yaml(name, [np.round(Rb @ k, 4) for k in axes], [mm7(Rb @ p + tb) for p in pts],
                                mm7(Rb @ tool + tb), _quat_mul(qb, q0), source)


def _mm(rng, lo, hi, n=3):
    return np.round(rng.uniform(lo, hi, n), 3)


def shoulder_arm(kind: str, seed: int):
    """A spherical shoulder: axes 1 (z), 2 (y), 3 (±z) through one point; then
    ``intersecting``: axis 4 along x, axes 5 (±y), 6 (±z) through one point;
    ``parallel``: axes 4 ∥ 5 (±y, on distinct lines), axis 6 (±x) skew to 5.
    Lengths and signs random, the arm placed by :func:`_place`."""
    rng = np.random.default_rng(seed)
    x, y, z = np.eye(3)
    sg = lambda: 1.0 if rng.random() < 0.5 else -1.0  # noqa: E731
    ps = np.array([0.0, 0.0, np.round(rng.uniform(0.1, 0.3), 3)])
    p4 = ps + _mm(rng, 0.1, 0.4) * np.array([1.0, sg(), sg()])
    if kind == "intersecting":
        axes = [z, y, sg() * z, x, sg() * y, sg() * z]
        p5 = p4 + _mm(rng, 0.1, 0.4) * np.array([1.0, sg(), sg()])
        p6 = p5
    elif kind == "parallel":
        axes = [z, y, sg() * z, y, sg() * y, sg() * x]
        p5 = p4 + _mm(rng, 0.2, 0.4) * np.array([1.0, 0.0, sg()])
        p6 = p5 + _mm(rng, 0.05, 0.15) * np.array([1.0, sg(), sg()])
    else:
        raise ValueError(kind)
    tool = p6 + _mm(rng, 0.03, 0.1)
    return _place(rng, f"shoulder_{kind}_{seed}", axes, [ps, ps, ps, p4, p5, p6], tool,
                  f"test_ik_families spherical-shoulder arm ({kind}), seed {seed}", rotate=kind == "parallel")


def ur_reversed_arm(seed: int):
    """Axes 1 (z), 2 (y) through one point, axes 3 ∥ 4 ∥ 5 along ±z (distinct
    lines), axis 6 along ±y; lengths and signs random, placed by :func:`_place`."""
    rng = np.random.default_rng(seed)
    x, y, z = np.eye(3)
    sg = lambda: 1.0 if rng.random() < 0.5 else -1.0  # noqa: E731
    p1 = np.array([0.0, 0.0, np.round(rng.uniform(0.05, 0.2), 3)])
    p3 = p1 + _mm(rng, 0.05, 0.12) * np.array([sg(), 1.0, sg()])
    p4 = p3 + _mm(rng, 0.25, 0.45) * np.array([1.0, sg(), 0.1])
    p5 = p4 + _mm(rng, 0.2, 0.4) * np.array([1.0, sg(), 0.1])
    p6 = p5 + _mm(rng, 0.05, 0.12) * np.array([sg(), 0.0, sg()])
    tool = p6 + _mm(rng, 0.03, 0.1)
    return _place(rng, f"ur_reversed_{seed}", [z, y, sg() * z, sg() * z, sg() * z, sg() * y],
                  [p1, p1, p3, p4, p5, p6], tool,
                  f"test_ik_families arm with axes 3 ∥ 4 ∥ 5 and axes 1, 2 meeting, seed {seed}", rotate=False)


def first3_arm(seed: int, reverse: bool = False):
    """Axes 1 ∥ 2 ∥ 3 along ±z (distinct lines), axis 4 along x, axes 5 (y) and
    6 (±z) through one point off axis 4; lengths and signs random, placed by
    :func:`_place`.  Axis 6 is parallel to 1, 2, 3 at θ4 = θ5 = 0.
    ``reverse``: the mirrored pattern, axes 1 (z), 2 (y) through one point,
    axis 3 along x, axes 4 ∥ 5 ∥ 6 along ±z (axis 1 ∥ 4, 5, 6 at θ2 = θ3 = 0)."""
    rng = np.random.default_rng(seed)
    x, y, z = np.eye(3)
    sg = lambda: 1.0 if rng.random() < 0.5 else -1.0  # noqa: E731
    base = np.array([0.0, 0.0, np.round(rng.uniform(0.05, 0.2), 3)])
    if not reverse:
        p1 = base
        p2 = p1 + _mm(rng, 0.25, 0.4) * np.array([1.0, sg(), 0.0])
        p3 = p2 + _mm(rng, 0.2, 0.35) * np.array([1.0, sg(), sg()])
        p4 = p3 + _mm(rng, 0.05, 0.12) * np.array([0.0, sg(), 1.0])
        p5 = p4 + _mm(rng, 0.08, 0.15) * np.array([1.0, 0.5 * sg(), sg()])
        axes, pts = [z, sg() * z, sg() * z, x, y, sg() * z], [p1, p2, p3, p4, p5, p5]
        tool = p5 + _mm(rng, 0.03, 0.1)
        name, what = f"first3_{seed}", "axes 1 ∥ 2 ∥ 3 and axes 5, 6 meeting"
    else:
        p1 = base
        p3 = p1 + _mm(rng, 0.08, 0.15) * np.array([sg(), 1.0, sg()])
        p4 = p3 + _mm(rng, 0.05, 0.12) * np.array([1.0, sg(), 1.0])
        p5 = p4 + _mm(rng, 0.25, 0.4) * np.array([1.0, sg(), 0.0])
        p6 = p5 + _mm(rng, 0.2, 0.35) * np.array([1.0, sg(), sg()])
        axes, pts = [z, y, x, z, sg() * z, sg() * z], [p1, p1, p3, p4, p5, p6]
        tool = p6 + _mm(rng, 0.03, 0.1)
        name, what = f"last3_{seed}", "axes 4 ∥ 5 ∥ 6 and axes 1, 2 meeting"
    return _place(rng, name, axes, pts, tool, f"test_ik_families arm with {what}, seed {seed}",
                  rotate=not reverse)


ARMS = dict((shoulder_arm("intersecting", 601), shoulder_arm("parallel", 602), ur_reversed_arm(603),
             first3_arm(604), first3_arm(605, reverse=True)))
FAMILY = {"shoulder_intersecting_601": REVERSED_PREFIX + FAMILY_INTERSECTING,
          "shoulder_parallel_602": REVERSED_PREFIX + FAMILY_PARALLEL,
          "ur_reversed_603": REVERSED_PREFIX + FAMILY_THREE_PARALLEL,
          "first3_604": FAMILY_FIRST_THREE_PARALLEL,
          "last3_605": REVERSED_PREFIX + FAMILY_FIRST_THREE_PARALLEL}
KEYS = tuple(ARMS)
#: arms generated here without the dh formulation (FK too), to save time: their dh is
#: generated alone by the gen_dh fixture and compared slot by slot with this fixture's poe
#: (ur_reversed_603: the reversed chain's derived D-H table has alpha2 = pi and a4 != 0)
NO_DH = ("ur_reversed_603", "first3_604", "last3_605")


def _derive_arm(key, robot: str, out: str):
    return _derive_worker(robot, out, "poe,quaternion,dualquat" if key in NO_DH else None)


def _derive_worker(robot: str, out: str, forms):
    """Run derive.commands.cli.main in a worker process; return (rc, stdout, stderr)."""
    import contextlib
    import io
    from derive.commands.cli import main
    so, se = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
            rc = main([robot, "--out", out] + (["--forms", forms] if forms else []))
    except BaseException as exc:                        # noqa: BLE001
        return -1, so.getvalue(), se.getvalue() + f"\n{type(exc).__name__}: {exc}"
    return rc, so.getvalue(), se.getvalue()
#: joints set to 0 for the singular configuration of each arm (the reversed chain's wrist
#: singularity, or axis 6 ∥ 1, 2, 3 for first3), and the axes made parallel there
SINGULAR_JOINTS = {"first3_604": ((3, 4), (0, 5)), "last3_605": ((1, 2), (0, 3))}


# ---------------------------------------------------------------------------
# generation once per module: derive, import, compile

class Gen:
    def __init__(self, tmp):
        robot_dir = tmp / "robots"
        robot_dir.mkdir()
        jobs = {}
        for name, text in ARMS.items():
            path = robot_dir / f"{name}.yaml"
            path.write_text(text)
            jobs[name] = (str(path), ref.load_robot(path))
        self.arms = build_arms(tmp, jobs, _derive_arm, "_test_ik_fam")

    def __getitem__(self, key):
        return self.arms[key].require()


@pytest.fixture(scope="module")
def gen(tmp_path_factory):
    return Gen(tmp_path_factory.mktemp("ik_families"))


def samples(arm, n=N_ROUNDTRIP, salt=0):
    q = arm.r.sample(n, tk.seed_of(arm.key) + salt)
    T = arm.r.fk_matrix(q)
    return q, T, ref.matrix_to_pose(T)


def data(arm):
    return tk.cached(arm, "samples", None, lambda: samples(arm))


def sols(arm, impl, form):
    q, T, P = data(arm)
    fn = tk.c_sols if impl == "c" else tk.numpy_sols
    return tk.cached(arm, impl, form, lambda: fn(arm, P, form))


def _robot(tmp_path, key):
    path = tmp_path / f"{key}.yaml"
    path.write_text(ARMS[key])
    return load(str(path)), ref.load_robot(path)


# ---------------------------------------------------------------------------
# geometry of the arms (independent of derive) and the plan

@pytest.mark.parametrize("key", KEYS)
def test_arm_geometry(tmp_path, key):
    """The written arms have the family's shape (reference joints only)."""
    _, r = _robot(tmp_path, key)
    j = r.joints
    par = lambda a, b: np.linalg.norm(np.cross(j[a].axis, j[b].axis)) < 1e-12  # noqa: E731
    meet = lambda a, b: tk.line_meet(j[a].axis, j[a].point, j[b].axis, j[b].point)[2] < 1e-9  # noqa: E731
    if key.startswith("shoulder"):
        a, b, _ = tk.line_meet(j[0].axis, j[0].point, j[1].axis, j[1].point)
        c = 0.5 * (a + b) - j[2].point
        assert meet(0, 1) and meet(1, 2) and np.linalg.norm(c - j[2].axis * (j[2].axis @ c)) < 1e-9
        if key.startswith("shoulder_parallel"):
            assert par(3, 4) and not par(4, 5) and not meet(4, 5)
        else:
            assert meet(4, 5) and not par(3, 4) and not meet(3, 4), "axes 4, 5, 6 do not meet (no wrist)"
    elif key.startswith("ur_reversed"):
        assert par(2, 3) and par(3, 4) and meet(0, 1) and not par(1, 2) and not par(4, 5)
    elif key.startswith("first3"):
        assert par(0, 1) and par(1, 2) and meet(4, 5) and not par(2, 3) and not par(4, 5)
    else:
        assert par(3, 4) and par(4, 5) and meet(0, 1) and not par(2, 3) and not par(0, 1)


@pytest.mark.parametrize("key", KEYS)
def test_plan_family_and_explain(tmp_path, key):
    robot, _ = _robot(tmp_path, key)
    P = plan(robot)
    assert P.family == FAMILY[key] and P.reversed == FAMILY[key].startswith(REVERSED_PREFIX)
    assert P.max_solutions == 8
    text = P.explain()
    assert f"family: {FAMILY[key]}" in text
    for s in P.steps:
        assert s.equation in text
    # every other family is named with a reason
    for fam in set(FAMILY.values()) | {FAMILY_INTERSECTING, FAMILY_PARALLEL, FAMILY_THREE_PARALLEL,
                                       FAMILY_FIRST_THREE_PARALLEL}:
        if fam != P.family:
            assert f"  {fam}: does not apply: " in text, fam
    if P.reversed:
        assert "reversed chain" in text
        # the arm's joint numbers in the subproblem sequence
        seq = text.split("subproblem sequence (the arm's joint numbers) ")[1].split("\n")[0]
        inner_first = [s for s in P.inner.steps if s.subproblem != "setup"][0]
        assert seq.startswith(f"{inner_first.subproblem} θ{7 - inner_first.joints[0]}")


@pytest.mark.parametrize("key", KEYS)
def test_reference_solve(tmp_path, key):
    """plan.solve on FK(q) (reference FK): q is among the solutions, every
    exact or singular solution reproduces T to 1e-10, the plan's FK is the
    reference's."""
    robot, r = _robot(tmp_path, key)
    P = plan(robot)
    q = r.sample(N_REFERENCE, tk.seed_of(key) + 1)
    T = r.fk_matrix(q)
    assert np.max(np.abs(forward(P, q[0]) - T[0])) < 1e-12
    worst = 0.0
    for i in range(len(q)):
        ss = solve(P, T[i])
        assert 1 <= len(ss) <= 8
        d = min(float(tk.angdiff(s, q[i]).max()) for s, _ in ss)
        assert d < tk.Q_TOL, f"{key}: q = {tk.fmt(q[i])} not among {[tk.fmt(s) for s, _ in ss]}"
        for s, f in ss:
            if f != "least_squares":
                res = float(tk.pose_residual(r, s[None], T[i][None])[0])
                assert res <= tk.EXACT_TOL, f"{key}: {f} solution {tk.fmt(s)} residual {res:.3e}"
                worst = max(worst, res)
    tk.report(f"{key} reference: worst exact residual {worst:.2e}")


# ---------------------------------------------------------------------------
# generated code

@pytest.mark.parametrize("impl", tk.IMPLS)
@pytest.mark.parametrize("key", KEYS)
def test_roundtrip(gen, key, impl):
    arm = gen[key]
    q, T, P = data(arm)
    assert FAMILY[key] in (arm.dir / f"{arm.name}.py").read_text()
    assert set(arm.forms()) == {"poe", "quaternion", "dualquat"} | (set() if key in NO_DH else {"dh"}), arm.forms()
    for form in (None,) + arm.forms():
        s = sols(arm, impl, form)
        assert s.count.min() >= 1, f"{s.label}: reachable poses without a solution"
        tk.check_no_nan(s)
        dq = tk.check_generating_q(s, q)
        de = tk.check_exact_reproduces(arm.r, s, T, tk.EXACT_TOL, q)
        tk.report(f"{s.label}: {len(q)} poses, worst generating-q distance {dq:.2e}, worst exact residual "
                  f"{de:.2e}, exact counts {np.bincount(s.exact.sum(axis=1), minlength=9).tolist()}")


@pytest.mark.parametrize("key", KEYS)
def test_numpy_and_c_agree(gen, key):
    arm = gen[key]
    q, T, P = data(arm)
    for form in (None,) + arm.forms():
        tk.check_same_sets(sols(arm, "c", form), sols(arm, "numpy", form), tk.IMPL_TOL, P)


#: least-squares solutions at a clamped double root move by about √ε between
#: formulations (measured up to 1.3e-7 rad on first3_604): compared to this
LS_FORM_TOL = 1e-6


def _exact_only(s):
    return tk.Sols(s.q, s.exact, s.flags, s.label + " (exact)")


@pytest.mark.parametrize("key", KEYS)
def test_forms_agree(gen, key):
    """Same solution sets and flags in every formulation; the exact solutions
    to FORM_TOL, the least-squares ones to LS_FORM_TOL."""
    arm = gen[key]
    q, T, P = data(arm)
    for impl in tk.IMPLS:
        base = sols(arm, impl, None)
        for form in arm.forms():
            other = sols(arm, impl, form)
            tk.check_same_sets(base, other, LS_FORM_TOL, P)
            tk.check_same_sets(_exact_only(base), _exact_only(other), tk.FORM_TOL, P)


@pytest.mark.parametrize("key", KEYS)
def test_generated_matches_reference(gen, key):
    """Generic poses (|det J| / L³ > 1e-3): the generated code's exact
    solutions are the numeric reference's."""
    arm = gen[key]
    q, T, P = data(arm)
    pl = plan(load(arm.robot_arg))
    det = np.abs(tk.spatial_jacobian_det(arm.r, q[:N_REFERENCE])) / tk.arm_length(arm.r) ** 3
    s = sols(arm, "numpy", None)
    checked = 0
    for i in np.flatnonzero(det > 1e-3):
        ex = [x for x, f in solve(pl, T[i]) if f == "exact"]
        mine = s.q[i][s.exact[i]]
        assert len(ex) == len(mine), f"{key}: pose {i}: reference {len(ex)} exact, generated {len(mine)}"
        for x in ex:
            assert tk.angdiff(mine, x).max(axis=1).min() < 1e-8
        checked += 1
    assert checked > N_REFERENCE // 4


def _eaik():
    try:
        from eaik.IK_HP import HPRobot
    except ImportError:
        return None
    return HPRobot


@pytest.mark.parametrize("key", KEYS)
def test_eaik_exact_counts(gen, key):
    """Generic poses: our number of exact solutions equals the number of
    distinct EAIK solutions that reproduce the pose (reference FK, 1e-9).
    EAIK gets the arm as it is (H, P) and reverses the chain itself; its
    parallel axes are given one direction (it mis-solves antiparallel ones,
    see test_ik_ur), the angles multiplied back by the signs."""
    HPRobot = _eaik()
    if HPRobot is None:
        pytest.skip("eaik is not importable (pip install eaik)")
    arm = gen[key]
    r = arm.r
    H = np.array([j.axis for j in r.joints])
    sg = np.ones(6)
    if key.startswith("ur_reversed"):
        sg[3:5] = np.sign(H[3:5] @ H[2])
    elif key.startswith("shoulder_parallel"):
        sg[4] = np.sign(H[4] @ H[3])
    elif key.startswith("first3"):
        sg[1:3] = np.sign(H[1:3] @ H[0])
    elif key.startswith("last3"):
        sg[4:6] = np.sign(H[4:6] @ H[3])
    pts = np.array([j.point for j in r.joints])
    Pv = np.vstack([pts[0], np.diff(pts, axis=0), r.M[:3, 3] - pts[-1]])
    rb = HPRobot(H * sg[:, None], Pv)
    q, T, P = samples(arm, N_PEER, salt=11)
    det = np.abs(tk.spatial_jacobian_det(r, q)) / tk.arm_length(r) ** 3
    s = tk.numpy_sols(arm, P)
    differ, compared = [], 0
    for i in np.flatnonzero(det > 1e-3):
        G = T[i].copy()
        G[:3, :3] = T[i][:3, :3] @ r.M[:3, :3].T
        n_peer = _peer_exact_count(r, T[i], np.asarray(rb.IK(G).Q, dtype=float).reshape(-1, 6) * sg)
        compared += 1
        if n_peer != int(s.exact[i].sum()):
            differ.append((i, int(s.exact[i].sum()), n_peer))
    assert compared > N_PEER // 4
    assert not differ, f"{key} vs eaik: exact counts differ at {len(differ)}/{compared} poses: {differ[:5]}"
    tk.report(f"{key} vs eaik: {compared} generic poses, same exact counts")


# ---------------------------------------------------------------------------
# singular and unreachable poses

@pytest.mark.parametrize("impl", tk.IMPLS)
@pytest.mark.parametrize("theta", (0.0, math.pi))
@pytest.mark.parametrize("key", KEYS)
def test_wrist_singular(gen, key, theta, impl):
    """θ2 = 0 or π (first3: θ4 = θ5 = 0 or π; last3: θ2 = θ3 = ...): axes 1 and
    3 (first3: 1 and 6, last3: 1 and 4) aligned, the reversed chain's wrist
    singularity or the free θ6 of first3: an exact solution, one flagged
    singular, no NaN; every exact solution reproduces the pose to 1e-9."""
    arm = gen[key]
    j = arm.r.joints
    zero, (a, b) = SINGULAR_JOINTS.get(key, ((1,), (0, 2)))
    assert np.linalg.norm(np.cross(j[a].axis, j[b].axis)) < 1e-12
    q = arm.r.sample(N_SING, tk.seed_of(key) + 7)
    q[:, list(zero)] = theta
    T = arm.r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    for form in (None,) + arm.forms():
        s = tk.solve(arm, impl, P, form)
        tk.check_no_nan(s)
        assert s.exact.any(axis=1).all(), f"{s.label}: poses without an exact solution"
        assert (s.singular & s.exact).any(axis=1).all(), f"{s.label}: no exact solution flagged singular"
        tk.check_exact_reproduces(arm.r, s, T, tk.EXACT_DEF_TOL, q)


@pytest.mark.parametrize("impl", tk.IMPLS)
@pytest.mark.parametrize("key", KEYS)
def test_unreachable(gen, key, impl):
    """Positions scaled beyond the reach bound (the sum of the distances
    between consecutive joint points and the tool): all least squares."""
    arm = gen[key]
    r = arm.r
    pts = [j.point for j in r.joints] + [r.M[:3, 3]]
    bound = sum(float(np.linalg.norm(b - a)) for a, b in zip(pts, pts[1:]))
    q = r.sample(400, tk.seed_of(key) + 5)
    P = r.fk(q)
    P[:, :3] = pts[0] + 4.0 * (P[:, :3] - pts[0])
    far = np.linalg.norm(P[:, :3] - pts[0], axis=-1) > 1.05 * bound
    assert far.sum() >= 50, f"{key}: only {far.sum()} poses beyond the reach bound {bound:.3f} m"
    for form in (None,) + arm.forms():
        tk._check_all_ls(tk.solve(arm, impl, P[far][:100], form), "beyond reach")


# ---------------------------------------------------------------------------
# the dh formulation: generated alone, compared slot by slot with poe

#: one arm per family (first_three_parallel and its reversed chain, whose D-H table is
#: derived from the reversed chain's axes), generated with the dh formulation only
DH_KEYS = ("ur_reversed_603", "first3_604", "last3_605")
N_DH = 200          # random poses per arm
N_DH_SING = 10      # poses at the singular configuration (SINGULAR_JOINTS at 0 and at π each)


def _derive_dh(key, robot: str, out: str):
    return _derive_worker(robot, out, "dh")


def generate_dh(tmp, texts: dict, prefix: str):
    """{key: tk.Arm} generated with ``--forms dh`` (NumPy and C) from robot file texts;
    reports the wall time of the generation."""
    (tmp / "robots").mkdir()
    jobs = {}
    for key, text in texts.items():
        path = tmp / "robots" / f"{key}.yaml"
        path.write_text(text)
        jobs[key] = (str(path), ref.load_robot(path))
    t0 = time.perf_counter()
    arms = build_arms(tmp, jobs, _derive_dh, prefix)
    tk.report(f"dh only, {', '.join(texts)}: generated, imported and compiled in {time.perf_counter() - t0:.1f} s")
    return arms


@pytest.fixture(scope="module")
def gen_dh(tmp_path_factory):
    return generate_dh(tmp_path_factory.mktemp("ik_families_dh"), {k: ARMS[k] for k in DH_KEYS}, "_test_ik_fam_dh")


def check_dh_matches_poe(dh_arm, poe_arm, q, n_generic):
    """dh (``dh_arm``, generated with the dh form only) against poe (``poe_arm``) on
    the poses of ``q`` (the first ``n_generic`` random, the rest singular), NumPy
    and C: the same valid slots in the same order, the same flags, exact
    solutions to 1e-10 rad at generic poses (|det J| / L³ > 1e-3; FORM_TOL
    elsewhere, as the other formulations), least-squares ones to LS_FORM_TOL;
    every exact dh solution reproduces its pose by the reference FK (1e-10 at
    the random poses, 1e-9 at the singular ones), the generating q is among the
    valid solutions of the random poses, and NumPy and C agree."""
    r = dh_arm.r
    robot = load(dh_arm.robot_arg)
    assert "dh" in available_ik_forms(robot) and "formulations: dh, poe" in explain_forms(robot)
    assert dh_arm.forms() == ("dh",)
    T = r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    generic = np.zeros(len(q), bool)
    generic[:n_generic] = np.abs(tk.spatial_jacobian_det(r, q[:n_generic])) / tk.arm_length(r) ** 3 > 1e-3
    out = {}
    for impl in tk.IMPLS:
        d, p = tk.solve(dh_arm, impl, P, "dh"), tk.solve(poe_arm, impl, P, "poe")
        tk.check_no_nan(d)
        assert (d.present == p.present).all(), f"{d.label}: valid slots differ from poe at " \
            f"{int((d.present != p.present).any(axis=1).sum())} poses"
        assert (d.flags == p.flags).all(), f"{d.label}: flags differ from poe at " \
            f"{int((d.flags != p.flags).any(axis=1).sum())} poses"
        diff = np.where(d.present, tk.angdiff(d.q, p.q).max(axis=-1), 0.0)
        for what, mask, tol in (("exact, generic pose", d.exact & generic[:, None], 1e-10),
                                ("exact", d.exact, tk.FORM_TOL), ("least squares", d.ls, LS_FORM_TOL)):
            worst = float(np.max(diff, where=mask, initial=0.0))
            assert worst <= tol, f"{d.label} vs poe: {what} solutions differ by {worst:.2e} rad (> {tol:g})"
        tk.check_generating_q(tk.Sols(d.q[:n_generic], d.present[:n_generic], d.flags[:n_generic], d.label),
                              q[:n_generic])
        de = tk.check_exact_reproduces(r, tk.Sols(d.q[:n_generic], d.present[:n_generic], d.flags[:n_generic],
                                                  d.label), T[:n_generic], tk.EXACT_TOL)
        tk.check_exact_reproduces(r, tk.Sols(d.q[n_generic:], d.present[n_generic:], d.flags[n_generic:],
                                             d.label), T[n_generic:], tk.EXACT_DEF_TOL)
        out[impl] = d
        tk.report(f"{d.label}: {len(q)} poses ({len(q) - n_generic} singular), slots and flags as poe, "
                  f"worst angle difference {float(diff.max()):.2e} ({float(np.max(diff, where=d.exact & generic[:, None], initial=0.0)):.2e} "
                  f"exact at generic poses), worst exact residual {de:.2e}")
    tk.check_same_sets(out["c"], out["numpy"], tk.IMPL_TOL, P)


@pytest.mark.parametrize("key", DH_KEYS)
def test_dh_matches_poe(gen, gen_dh, key):
    arm = gen_dh[key].require()
    zero, _ = SINGULAR_JOINTS.get(key, ((1,), (0, 2)))
    q = arm.r.sample(N_DH + 2 * N_DH_SING, tk.seed_of(key) + 13)
    q[N_DH:N_DH + N_DH_SING, list(zero)] = 0.0
    q[N_DH + N_DH_SING:, list(zero)] = math.pi
    check_dh_matches_poe(arm, gen[key], q, N_DH)


# ---------------------------------------------------------------------------
# real chains: example-robot-data's humanoid legs (hip axes meet: a spherical shoulder)

def _erd_robots():
    import sysconfig
    from pathlib import Path
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"


LEGS = (("talos_data/robots/talos_reduced.urdf", "base_link", "leg_left_6_link"),
        ("icub_description/robots/icub.urdf", "root_link", "l_ankle_2"))


@pytest.mark.parametrize("urdf,base,tip", LEGS)
def test_humanoid_legs(urdf, base, tip):
    """6-joint legs of example-robot-data (pip install example-robot-data):
    family reversed_spherical_two_intersecting; the numeric reference
    (plan.solve) on targets from pinocchio's FK of the URDF (pip install
    pin): the generating q among the solutions, every exact one reproducing
    the target by pinocchio's FK to 1e-10."""
    path = _erd_robots() / urdf
    if not path.is_file():
        pytest.skip(f"example-robot-data not installed ({path})")
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(path))
    pdata = model.createData()
    fb, ft = model.getFrameId(base), model.getFrameId(tip)
    robot = load(str(path), base=base, tip=tip)
    idx = [model.joints[model.getJointId(j.name)].idx_q for j in robot.joints]

    def fk(q):
        qq = pin.neutral(model)
        qq[idx] = q
        pin.framesForwardKinematics(model, pdata, qq)
        return (pdata.oMf[fb].inverse() * pdata.oMf[ft]).homogeneous

    P = plan(robot)
    assert P.family == REVERSED_PREFIX + FAMILY_INTERSECTING
    rng = np.random.default_rng(tk.seed_of(urdf))
    worst = 0.0
    for _ in range(60):
        q = rng.uniform(-math.pi, math.pi, 6)
        T = fk(q)
        ss = solve(P, T)
        assert min(float(tk.angdiff(s, q).max()) for s, _ in ss) < tk.Q_TOL
        for s, f in ss:
            if f != "least_squares":
                worst = max(worst, float(np.max(np.abs(fk(s) - T))))
    assert worst < 1e-10, worst
    tk.report(f"{urdf} {base} -> {tip}: worst exact residual (pinocchio FK) {worst:.2e}")

"""IK of the families solved with SP5 and SP6 (derive/ik/families/
spherical_general.py, three_parallel_general.py): IK-Geo's ``spherical`` (a
spherical wrist, axes 1, 2, 3 in general position: SP5; axes 2, 3 meeting:
SP3 and SP2) and ``three_parallel`` (axes 2 ∥ 3 ∥ 4, axes 5, 6 skew: SP6),
and their reversed chains.  These families have a numeric plan
(derive.ik.plan.solve), checked against the independent reference FK
(tests/reference.py), against EAIK and IK-Geo's solvers of the same
families, and on example-robot-data's chains against pinocchio's FK;
three_parallel also has generated NumPy and C code (poe, quaternion,
dualquat, checked against the same reference FK, the numeric plan and across
implementations and formulations; dh, generated alone and compared slot by
slot with poe).

The random arms are written as robot files from their defining geometry
(test_ik_families._place: axis-aligned directions, millimetre lengths, a
random exact rotation), small counts to keep the file near ten seconds.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import reference as ref
import test_ik as tk
from test_ik_families import _derive_worker, _erd_robots, _exact_only, _mm, _place, LS_FORM_TOL, \
    check_dh_matches_poe, generate_dh
from test_ik_ur import _peer_exact_count, build_arms
from derive.ik.plan import FAMILY_SPHERICAL, FAMILY_THREE_PARALLEL_SKEW, REVERSED_PREFIX, forward, plan, solve
from derive.ik.derive_ik import available_ik_forms
from derive.loaders import load

N_REFERENCE = 150    # random joint vectors per arm
N_PEER = 120         # generic poses compared with EAIK / IK-Geo
N_SING = 15          # poses per singular case


def spherical_arm(seed: int, meet23: bool = False):
    """Axis 1 (z), axis 2 (x) skew to it, axis 3 (±y) skew to axis 2 (``meet23``:
    through a point of axis 2), wrist axes 4 (±z), 5 (x), 6 (±y) through one point."""
    rng = np.random.default_rng(seed)
    x, y, z = np.eye(3)
    sg = lambda: 1.0 if rng.random() < 0.5 else -1.0  # noqa: E731
    p1 = np.array([0.0, 0.0, np.round(rng.uniform(0.05, 0.2), 3)])
    p2 = p1 + _mm(rng, 0.05, 0.15) * np.array([0.0, sg(), 1.0])
    p3 = p2 if meet23 else p2 + _mm(rng, 0.05, 0.3) * np.array([1.0, 0.0, sg()])
    pw = p3 + _mm(rng, 0.2, 0.4) * np.array([sg(), sg(), 1.0])
    tool = pw + _mm(rng, 0.03, 0.1)
    name = f"spherical{'23' if meet23 else ''}_{seed}"
    return _place(rng, name, [z, x, sg() * y, sg() * z, x, sg() * y], [p1, p2, p3, pw, pw, pw], tool,
                  f"test_ik_families_sp56 spherical-wrist arm, axes 1, 2 skew, axes 2, 3 "
                  f"{'meeting' if meet23 else 'skew'}, seed {seed}")


def three_parallel_arm(seed: int):
    """UR-like (axis 1 z, axes 2, 3, 4 ±y, axis 5 ±z, axis 6 ±y) with axis 6
    moved along x off axis 5: axes 5, 6 skew."""
    rng = np.random.default_rng(seed)
    x, y, z = np.eye(3)
    sg = lambda: 1.0 if rng.random() < 0.5 else -1.0  # noqa: E731
    p1 = np.array([0.0, 0.0, np.round(rng.uniform(0.05, 0.2), 3)])
    p2 = p1 + np.round(rng.uniform(0.05, 0.15), 3) * y
    p3 = p2 + np.round(rng.uniform(0.25, 0.5), 3) * x + np.round(rng.uniform(-0.1, 0.0), 3) * y
    p4 = p3 + np.round(rng.uniform(0.2, 0.4), 3) * x + np.round(rng.uniform(-0.05, 0.05), 3) * y
    p6 = p4 - np.round(rng.uniform(0.05, 0.12), 3) * z + sg() * np.round(rng.uniform(0.02, 0.06), 3) * x
    tool = p6 + _mm(rng, 0.03, 0.1)
    return _place(rng, f"three_parallel_{seed}", [z, y, sg() * y, sg() * y, sg() * z, sg() * y],
                  [p1, p2, p3, p4, p4, p6], tool,
                  f"test_ik_families_sp56 arm with axes 2 ∥ 3 ∥ 4 and axes 5, 6 skew, seed {seed}")


ARMS = dict((spherical_arm(701), spherical_arm(702, meet23=True), three_parallel_arm(703)))
FAMILY = {"spherical_701": FAMILY_SPHERICAL, "spherical23_702": FAMILY_SPHERICAL,
          "three_parallel_703": FAMILY_THREE_PARALLEL_SKEW}
KEYS = tuple(ARMS)


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    d = tmp_path_factory.mktemp("ik_sp56")
    out = {}
    for key, text in ARMS.items():
        path = d / f"{key}.yaml"
        path.write_text(text)
        robot = load(str(path))
        out[key] = (robot, ref.load_robot(path), plan(robot))
    return out


def _adist(a, b):
    return float(np.max(np.abs(np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi)))


@pytest.mark.parametrize("key", KEYS)
def test_arm_geometry(arms, key):
    """The written arms have the family's shape (reference joints only)."""
    _, r, _ = arms[key]
    j = r.joints
    par = lambda a, b: np.linalg.norm(np.cross(j[a].axis, j[b].axis)) < 1e-12  # noqa: E731
    meet = lambda a, b: tk.line_meet(j[a].axis, j[a].point, j[b].axis, j[b].point)[2] < 1e-9  # noqa: E731
    if key.startswith("spherical"):
        assert meet(3, 4) and meet(4, 5) and meet(3, 5) and not meet(0, 1) and not par(0, 1)
        assert meet(1, 2) == key.startswith("spherical23") and not par(1, 2)
    else:
        assert par(1, 2) and par(2, 3) and not par(0, 1) and not par(3, 4) and not meet(4, 5) and not par(4, 5)


@pytest.mark.parametrize("key", KEYS)
def test_plan_family_and_explain(arms, key):
    """The family is detected; --explain names it, its subproblem sequence and
    why each other family does not apply; no generated IK is claimed."""
    robot, _, P = arms[key]
    assert P.family == FAMILY[key] and P.max_solutions == 8
    text = P.explain()
    assert f"family: {FAMILY[key]}" in text
    seq = {"spherical_701": "SP5 θ1,θ2,θ3 → SP2 θ4,θ5 → SP1 θ6",
           "spherical23_702": "SP3 θ1 → SP2 θ2,θ3 → SP2 θ4,θ5 → SP1 θ6",
           "three_parallel_703": "SP6 θ1,θ5 → SP1 θ6 → SP1 φ → SP3 θ3 → SP1 θ2 → difference θ4"}[key]
    assert f"subproblem sequence {seq}" in text
    for fam in ("spherical_two_intersecting", "spherical_two_parallel", "three_parallel_two_intersecting",
                "first_three_parallel_two_intersecting", FAMILY_SPHERICAL, FAMILY_THREE_PARALLEL_SKEW):
        if fam != P.family:
            assert f"  {fam}: does not apply: " in text, fam
    assert "tolerances: axes parallel if angle <= 1e-09 rad, intersecting if distance <=" in text
    assert available_ik_forms(robot) == FORMS[key]


@pytest.mark.parametrize("key", KEYS)
def test_reference_solve(arms, key):
    """FK(q) by the reference FK: q is among the solutions, every exact or
    singular solution reproduces T to 1e-10 (reference FK), never NaN."""
    _, r, P = arms[key]
    q = r.sample(N_REFERENCE, tk.seed_of(key) + 1)
    T = r.fk_matrix(q)
    assert np.max(np.abs(forward(P, q[0]) - T[0])) < 1e-12
    worst, counts = 0.0, []
    for i in range(len(q)):
        ss = solve(P, T[i])
        assert 1 <= len(ss) <= 8
        assert all(np.all(np.isfinite(s)) for s, _ in ss)
        assert min(_adist(s, q[i]) for s, _ in ss) < tk.Q_TOL, f"{key}: q = {tk.fmt(q[i])}"
        for s, f in ss:
            if f != "least_squares":
                res = float(tk.pose_residual(r, s[None], T[i][None])[0])
                assert res <= tk.EXACT_TOL, f"{key}: {f} solution {tk.fmt(s)} residual {res:.3e}"
                worst = max(worst, res)
        counts.append(sum(f == "exact" for _, f in ss))
    tk.report(f"{key} reference: worst exact residual {worst:.2e}, exact counts "
              f"{np.bincount(counts, minlength=9).tolist()}")


def _peers(family):
    out = {}
    try:
        from eaik.IK_HP import HPRobot
        out["eaik"] = lambda H, Pv: (lambda rb: lambda G: rb.IK(G).Q)(HPRobot(H, Pv))
    except ImportError:
        pass
    try:
        import ik_geo
        make = ik_geo.Robot.spherical if family == FAMILY_SPHERICAL else ik_geo.Robot.three_parallel
        # ik-geo takes the rotation transposed (row-major vs column-major)
        out["ik-geo"] = lambda H, Pv: (lambda rb: lambda G: [s for s, _ in rb.get_ik(
            G[:3, :3].T.tolist(), G[:3, 3].tolist())])(make(H.tolist(), Pv.tolist()))
    except ImportError:
        pass
    return out


@pytest.mark.parametrize("peer", ("eaik", "ik-geo"))
@pytest.mark.parametrize("key", KEYS)
def test_peer_exact_counts(arms, key, peer):
    """Generic poses (|det J| / L³ > 1e-3): our number of exact solutions equals
    the number of distinct peer solutions that reproduce the pose (reference
    FK, 1e-9).  Parallel axes are given the peers one direction (EAIK
    mis-solves antiparallel ones, see test_ik_ur), the angles multiplied back."""
    _, r, P = arms[key]
    solvers = _peers(FAMILY[key])
    if peer not in solvers:
        pytest.skip(f"{peer} is not importable (pip install eaik ik-geo)")
    H = np.array([j.axis for j in r.joints])
    sg = np.ones(6)
    if FAMILY[key] == FAMILY_THREE_PARALLEL_SKEW:
        sg[2:4] = np.sign(H[2:4] @ H[1])
    pts = np.array([j.point for j in r.joints])
    Pv = np.vstack([pts[0], np.diff(pts, axis=0), r.M[:3, 3] - pts[-1]])
    ik = solvers[peer](H * sg[:, None], Pv)
    q = r.sample(N_PEER, tk.seed_of(key) + 11)
    T = r.fk_matrix(q)
    det = np.abs(tk.spatial_jacobian_det(r, q)) / tk.arm_length(r) ** 3
    # IK-Geo's SP5 merges the two solutions per θ1 where axes 2, 3 meet (its quartic in
    # the height has double roots there; measured: 4 or 6 of our 8, EAIK 8): for that
    # arm its solutions must be among ours
    subset = peer == "ik-geo" and key.startswith("spherical23")
    differ, compared = [], 0
    for i in np.flatnonzero(det > 1e-3):
        G = T[i].copy()
        G[:3, :3] = T[i][:3, :3] @ r.M[:3, :3].T
        qs = np.asarray(ik(G), dtype=float).reshape(-1, 6) * sg
        n_peer = _peer_exact_count(r, T[i], qs)
        mine = [s for s, f in solve(P, T[i]) if f == "exact"]
        compared += 1
        if subset:
            good = qs[tk.pose_residual(r, qs, np.broadcast_to(T[i], (len(qs), 4, 4))) <= tk.EXACT_DEF_TOL]
            if n_peer > len(mine) or any(min(_adist(x, s) for s in mine) > tk.DISTINCT_TOL for x in good):
                differ.append((i, len(mine), n_peer))
        elif n_peer != len(mine):
            differ.append((i, len(mine), n_peer))
    assert compared > N_PEER // 4
    assert not differ, f"{key} vs {peer}: exact counts differ at {len(differ)}/{compared} poses: {differ[:5]}"
    tk.report(f"{key} vs {peer}: {compared} generic poses, same exact counts")


#: per arm: the joint set to a singular value (plus 0 or π) and what is singular there
SINGULAR = (("spherical_701", 4, math.pi / 2, "θ5 = ±π/2: axes 4, 5, 6 coplanar (k4 = z, k5 = x, k6 = ±y)"),
            ("spherical23_702", 4, math.pi / 2, "θ5 = ±π/2: axes 4, 5, 6 coplanar"),
            ("three_parallel_703", 2, 0.0, "θ3 = 0 or π: elbow stretched or folded"),
            ("three_parallel_703", 4, 0.0, "θ5 = 0 or π: axis 6 ∥ 2, 3, 4, θ6 free"))


@pytest.mark.parametrize("theta", (0.0, math.pi))
@pytest.mark.parametrize("key,joint,value,what", SINGULAR)
def test_singular(arms, key, joint, value, what, theta):
    """At the singular configuration: an exact solution, at least one flagged
    singular, every exact or singular one reproducing the pose to 1e-9, no NaN."""
    _, r, P = arms[key]
    q = r.sample(N_SING, tk.seed_of(key) + 7)
    q[:, joint] = value + theta
    T = r.fk_matrix(q)
    for i in range(len(q)):
        ss = solve(P, T[i])
        assert all(np.all(np.isfinite(s)) for s, _ in ss)
        good = [s for s, f in ss if f != "least_squares"]
        assert good, f"{key} ({what}): no exact solution"
        assert any(f == "singular" for _, f in ss), f"{key} ({what}): none flagged singular: {ss}"
        for s in good:
            assert float(tk.pose_residual(r, s[None], T[i][None])[0]) <= tk.EXACT_DEF_TOL


@pytest.mark.parametrize("key", KEYS)
def test_unreachable(arms, key):
    """Positions scaled beyond the reach bound: all least squares, never NaN."""
    _, r, P = arms[key]
    pts = [j.point for j in r.joints] + [r.M[:3, 3]]
    bound = sum(float(np.linalg.norm(b - a)) for a, b in zip(pts, pts[1:]))
    q = r.sample(60, tk.seed_of(key) + 5)
    T = r.fk_matrix(q)
    n = 0
    for i in range(len(q)):
        T[i][:3, 3] = pts[0] + 4.0 * (T[i][:3, 3] - pts[0])
        if np.linalg.norm(T[i][:3, 3] - pts[0]) <= 1.05 * bound:
            continue
        ss = solve(P, T[i])
        assert ss and all(f == "least_squares" and np.all(np.isfinite(s)) for s, f in ss)
        n += 1
    assert n >= 20


#: example-robot-data chains of these families (urdf, base, tip, family)
ERD = (("so_arm_description/urdf/so100.urdf", "base", "jaw", FAMILY_THREE_PARALLEL_SKEW),
       ("so_arm_description/urdf/so101.urdf", "base_link", "moving_jaw_so101_v1_link", FAMILY_THREE_PARALLEL_SKEW),
       ("alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf", "PELVIS_LINK", "LEFT_FOOT",
        REVERSED_PREFIX + FAMILY_THREE_PARALLEL_SKEW),
       ("icub_description/robots/icub.urdf", "base_link", "l_shoulder_3", FAMILY_SPHERICAL))


@pytest.mark.parametrize("urdf,base,tip,family", ERD)
def test_example_robot_data(urdf, base, tip, family):
    """Chains of example-robot-data (pip install example-robot-data): the
    family; targets from pinocchio's FK of the URDF (pip install pin): the
    generating q among the solutions, every exact one reproducing the target
    by pinocchio's FK to 1e-10."""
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
    assert P.family == family and P.idealisation is None
    rng = np.random.default_rng(tk.seed_of(urdf + tip))
    worst = 0.0
    for _ in range(40):
        q = rng.uniform(-math.pi, math.pi, 6)
        T = fk(q)
        ss = solve(P, T)
        assert min(_adist(s, q) for s, _ in ss) < tk.Q_TOL
        for s, f in ss:
            if f != "least_squares":
                worst = max(worst, float(np.max(np.abs(fk(s) - T))))
    assert worst < 1e-10, worst
    tk.report(f"{urdf} {base} -> {tip}: {family}, worst exact residual (pinocchio FK) {worst:.2e}")


# ---------------------------------------------------------------------------
# generated code (three_parallel, spherical)

GEN_KEYS = ("three_parallel_703", "spherical_701", "spherical23_702")
#: the formulations with generated IK (the arms' D-H tables are derived from their axes)
FORMS = {"three_parallel_703": ("dh", "poe", "quaternion", "dualquat"),
         "spherical_701": ("dh", "poe", "quaternion", "dualquat"),
         "spherical23_702": ("dh", "poe", "quaternion", "dualquat")}
#: the formulations generated here: all for the SP5 arm; for the arm with axes 2, 3
#: meeting (its own arm steps, the wrist shared) poe and dualquat (its Plücker-line
#: wrist centre); for three_parallel all but dh (generated alone by gen_dh and compared
#: slot by slot with poe), to keep the module's generation time down
GEN_FORMS = dict(FORMS, spherical23_702=("poe", "dualquat"),
                 three_parallel_703=("poe", "quaternion", "dualquat"))
N_ROUNDTRIP = 300    # random joint vectors, NumPy and C, every form
N_BATCH = 10_000     # random joint vectors through the NumPy batch, every form


def _derive_gen(key, robot: str, out: str):
    return _derive_worker(robot, out, ",".join(GEN_FORMS[key]))


@pytest.fixture(scope="module")
def gen(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ik_sp56_gen")
    (tmp / "robots").mkdir()
    jobs = {}
    for key in GEN_KEYS:
        path = tmp / "robots" / f"{key}.yaml"
        path.write_text(ARMS[key])
        jobs[key] = (str(path), ref.load_robot(path))
    arms = build_arms(tmp, jobs, _derive_gen, "_test_ik_sp56")
    return {k: a.require() for k, a in arms.items()}


def _data(arm):
    def make():
        q = arm.r.sample(N_ROUNDTRIP, tk.seed_of(arm.key))
        T = arm.r.fk_matrix(q)
        return q, T, ref.matrix_to_pose(T)
    return tk.cached(arm, "samples", None, make)


def _sols(arm, impl, form):
    q, T, P = _data(arm)
    fn = tk.c_sols if impl == "c" else tk.numpy_sols
    return tk.cached(arm, impl, form, lambda: fn(arm, P, form))


@pytest.mark.parametrize("impl", tk.IMPLS)
@pytest.mark.parametrize("key", GEN_KEYS)
def test_generated_roundtrip(gen, key, impl):
    """Every form: the generating q among the valid solutions, every exact one
    reproducing the pose by the reference FK to 1e-10, no NaN."""
    arm = gen[key]
    q, T, P = _data(arm)
    assert set(arm.forms()) == set(GEN_FORMS[key])
    for form in (None,) + arm.forms():
        s = _sols(arm, impl, form)
        tk.check_no_nan(s)
        dq = tk.check_generating_q(s, q)
        de = tk.check_exact_reproduces(arm.r, s, T, tk.EXACT_TOL, q)
        tk.report(f"{s.label}: {len(q)} poses, worst generating-q distance {dq:.2e}, worst exact residual "
                  f"{de:.2e}, exact counts {np.bincount(s.exact.sum(axis=1), minlength=9).tolist()}")


@pytest.mark.parametrize("key", GEN_KEYS)
def test_generated_numpy_batch(gen, key):
    """N_BATCH random joint vectors through the NumPy batch, every form: the
    generating q among the valid solutions, every exact one reproducing the pose
    by the reference FK to 1e-10, no NaN."""
    arm = gen[key]
    q = arm.r.sample(N_BATCH, tk.seed_of(key) + 21)
    T = arm.r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    for form in arm.forms():
        s = tk.numpy_sols(arm, P, form)
        tk.check_no_nan(s)
        dq = tk.check_generating_q(s, q)
        de = tk.check_exact_reproduces(arm.r, s, T, tk.EXACT_TOL, q)
        tk.report(f"{s.label}: {N_BATCH} poses, worst generating-q distance {dq:.2e}, worst exact residual "
                  f"{de:.2e}, exact counts {np.bincount(s.exact.sum(axis=1), minlength=9).tolist()}")


@pytest.mark.parametrize("key", GEN_KEYS)
def test_generated_numpy_c_and_forms_agree(gen, key):
    arm = gen[key]
    q, T, P = _data(arm)
    for form in (None,) + arm.forms():
        tk.check_same_sets(_sols(arm, "c", form), _sols(arm, "numpy", form), tk.IMPL_TOL, P)
    for impl in tk.IMPLS:
        base = _sols(arm, impl, None)
        for form in arm.forms():
            other = _sols(arm, impl, form)
            tk.check_same_sets(base, other, LS_FORM_TOL, P)
            tk.check_same_sets(_exact_only(base), _exact_only(other), tk.FORM_TOL, P)


@pytest.mark.parametrize("key", GEN_KEYS)
def test_generated_matches_plan(gen, key, arms):
    """Generic poses (|det J| / L³ > 1e-3): the generated exact solutions are the
    numeric plan's, one to one (so their counts are EAIK's and IK-Geo's, above)."""
    arm = gen[key]
    q, T, P = _data(arm)
    pl = arms[key][2]
    det = np.abs(tk.spatial_jacobian_det(arm.r, q)) / tk.arm_length(arm.r) ** 3
    s = _sols(arm, "numpy", None)
    checked = 0
    for i in np.flatnonzero(det > 1e-3)[:100]:
        ex = [x for x, f in solve(pl, T[i]) if f == "exact"]
        mine = s.q[i][s.exact[i]]
        assert len(ex) == len(mine), f"{key}: pose {i}: plan {len(ex)} exact, generated {len(mine)}"
        for x in ex:
            assert tk.angdiff(mine, x).max(axis=1).min() < 1e-8
        checked += 1
    assert checked > 30


@pytest.mark.parametrize("impl", tk.IMPLS)
@pytest.mark.parametrize("key,joint,value,what", [c for c in SINGULAR if c[0] in GEN_KEYS])
def test_generated_singular(gen, key, joint, value, what, impl):
    """Singular configurations (θ0 and θ0 + π): an exact solution and one flagged
    singular per pose, exact ones reproducing the pose to 1e-9, no NaN."""
    arm = gen[key]
    for theta in (0.0, math.pi):
        q = arm.r.sample(N_SING, tk.seed_of(key) + 7)
        q[:, joint] = value + theta
        T = arm.r.fk_matrix(q)
        P = ref.matrix_to_pose(T)
        for form in (None,) + arm.forms():
            s = tk.solve(arm, impl, P, form)
            tk.check_no_nan(s)
            assert s.exact.any(axis=1).all(), f"{s.label} ({what}): poses without an exact solution"
            assert (s.singular & s.exact).any(axis=1).all(), f"{s.label} ({what}): none flagged singular"
            tk.check_exact_reproduces(arm.r, s, T, tk.EXACT_DEF_TOL, q)


def _rodrigues(k, t):
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


def _wrist_centre_on_axis1(r, rng, n):
    """Joint vectors whose wrist centre (axes 4, 5 of the reference robot meet in
    p_w at q = 0) lies on axis 1: (θ2, θ3) by Newton steps on the wrist centre's
    offset from axis 1 from random starts (converged to 1e-13 m), θ1 and the wrist random."""
    j = r.joints
    k1, p1, k2, p2, k3, p3 = j[0].axis, j[0].point, j[1].axis, j[1].point, j[2].axis, j[2].point
    pw = tk.line_meet(j[3].axis, j[3].point, j[4].axis, j[4].point)[0]
    e = np.linalg.svd(k1[None])[2][1:]  # two directions across axis 1
    out = []
    for _ in range(50 * n):
        if len(out) == n:
            break
        t = rng.uniform(-math.pi, math.pi, 2)
        for _ in range(30):
            R2, R3 = _rodrigues(k2, t[0]), _rodrigues(k3, t[1])
            c = p3 - p2 + R3 @ (pw - p3)
            x = p2 + R2 @ c
            J = np.stack([np.cross(k2, R2 @ c), R2 @ np.cross(k3, R3 @ (pw - p3))], axis=1)
            try:
                t = t - np.linalg.solve(e @ J, e @ (x - p1))
            except np.linalg.LinAlgError:
                break
        R2, R3 = _rodrigues(k2, t[0]), _rodrigues(k3, t[1])
        x = p2 + R2 @ (p3 - p2 + R3 @ (pw - p3))
        if np.linalg.norm(e @ (x - p1)) < 1e-13:
            q = rng.uniform(-math.pi, math.pi, 6)
            q[1:3] = t
            out.append(q)
    return np.array(out)


@pytest.mark.parametrize("impl", tk.IMPLS)
def test_generated_wrist_centre_on_axis1(gen, impl):
    """SP5 arm, configurations with the wrist centre on axis 1 (θ1 free): every
    form returns an exact solution flagged singular, exact ones reproducing
    the pose to 1e-9, no NaN."""
    arm = gen["spherical_701"]
    q = _wrist_centre_on_axis1(arm.r, np.random.default_rng(tk.seed_of("spherical_701") + 31), N_SING)
    T = arm.r.fk_matrix(q)
    for form in (None,) + arm.forms():
        s = tk.solve(arm, impl, ref.matrix_to_pose(T), form)
        tk.check_no_nan(s)
        assert (s.singular & s.exact).any(axis=1).all(), f"{s.label}: poses without an exact singular solution"
        tk.check_exact_reproduces(arm.r, s, T, tk.EXACT_DEF_TOL, q)


@pytest.mark.parametrize("impl", tk.IMPLS)
@pytest.mark.parametrize("key", GEN_KEYS)
def test_generated_unreachable(gen, key, impl):
    """Positions scaled beyond the reach bound: all least squares, no NaN."""
    arm = gen[key]
    r = arm.r
    pts = [j.point for j in r.joints] + [r.M[:3, 3]]
    bound = sum(float(np.linalg.norm(b - a)) for a, b in zip(pts, pts[1:]))
    q = r.sample(200, tk.seed_of(key) + 5)
    P = r.fk(q)
    P[:, :3] = pts[0] + 4.0 * (P[:, :3] - pts[0])
    far = np.linalg.norm(P[:, :3] - pts[0], axis=-1) > 1.05 * bound
    assert far.sum() >= 30
    for form in (None,) + arm.forms():
        tk._check_all_ls(tk.solve(arm, impl, P[far][:60], form), "beyond reach")


#: two poses of the 10⁴-sample round trip (benchmarks/family_roundtrip.py, seed 1,
#: samples 958 and 2231) within 1e-4 rad of θ5 = 0 or π: SP6's roots there miss
#: the pose by 9.7e-6 and 6.5e-6 m/rad (each giving 2 solutions), which the
#: program flags least squares by its per-solution FK check; the per-pose fallback
#: to the general 6R method (pipeline.near_fallback, general_runtime.untrusted:
#: a real SP6 root, SP3 reachable, off the pose) solves them instead
SP6_NEAR_THETA5 = np.array([
    [-2.9990693597623244, 2.8510836385343632, -0.29333575390656552, -1.4712548427920535,
     -1.4235464095513350e-05, 2.8023057158851117],
    [-1.0953590410789737, 0.7941338634221395, 2.611189500176791, 2.478495195030855,
     -3.1415214075057163, 1.2369948202316294]])


def test_generated_sp6_near_theta5_degenerate(gen):
    """θ5 within 1e-4 rad of 0 or π, where SP6's roots miss the pose: the generating
    q comes back flagged exact (the general 6R method's fallback), every solution
    flagged exact reproduces the pose by the reference FK to 1e-10, NumPy and C
    agree (count, angles, flags)."""
    arm = gen["three_parallel_703"]
    q = SP6_NEAR_THETA5
    T = arm.r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    for form in (None,) + arm.forms():
        sols = {impl: tk.solve(arm, impl, P, form) for impl in tk.IMPLS}
        for s in sols.values():
            tk.check_no_nan(s)
            tk.check_exact_reproduces(arm.r, s, T, tk.EXACT_TOL, q)
            d = tk.angdiff(s.q, q[:, None, :]).max(axis=-1)
            assert (s.exact & (d < tk.Q_TOL)).any(axis=1).all(), f"{s.label}: the generating q not exact"
        tk.check_same_sets(sols["c"], sols["numpy"], tk.IMPL_TOL, P)


#: three_parallel's dh form: random poses, and poses at θ5 = 0 or π (axis 6 ∥ 2, 3, 4)
N_DH = 200
N_DH_SING = 10


@pytest.fixture(scope="module")
def gen_dh(tmp_path_factory):
    return generate_dh(tmp_path_factory.mktemp("ik_sp56_dh"), {"three_parallel_703": ARMS["three_parallel_703"]},
                       "_test_ik_sp56_dh")


def test_generated_dh_matches_poe(gen, gen_dh):
    """three_parallel_703 with the dh form alone: slot by slot as the poe form
    (test_ik_families.check_dh_matches_poe), on random poses and at θ5 = 0, π."""
    key = "three_parallel_703"
    arm = gen_dh[key].require()
    q = arm.r.sample(N_DH + 2 * N_DH_SING, tk.seed_of(key) + 13)
    q[N_DH:N_DH + N_DH_SING, 4] = 0.0
    q[N_DH + N_DH_SING:, 4] = math.pi
    check_dh_matches_poe(arm, gen[key], q, N_DH)

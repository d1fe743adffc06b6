"""7-joint arms with a free joint (derive ROBOT --free JOINT, derive/ik/free.py).

Two arms, each generated once per module (poe only): franka_panda with its
tool-side joint 7 free (the 6R chain's target is the pose moved by the free
joint) and an SRS arm with the KUKA LBR iiwa 14 R820's published dimensions
(examples/robots/kuka_iiwa14_like.yaml) with its third joint free (the axes
after it move with it).  Joint vectors are drawn within the limits; poses come
from the independent FK of tests/reference.py (which reads the robot file on
its own); the emitted C is compiled with the strict flags and called through
ctypes.
"""
from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest

import cbuild
import reference as ref
import test_ikfast as tf
from derive.genmod import import_module
from derive.robot import RobotError

IIWA = str(Path(__file__).resolve().parent.parent / "examples" / "robots" / "kuka_iiwa14_like.yaml")
ARMS = {"franka_panda": ("franka_panda", "panda_joint7", 6), "iiwa": (IIWA, "a3", 2)}
N_ROUNDTRIP = 10_000   # random joint vectors per arm (the number; one NumPy batch)
N_C = 300              # poses compared between NumPy and the C batch kernel
N_SWEEP = 300          # poses for ik_sweep
EXACT_TOL = 1e-10


def _wrap(d):
    return (d + math.pi) % (2 * math.pi) - math.pi


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request, tmp_path_factory):
    import derive
    spec, free, index = ARMS[request.param]
    out = tmp_path_factory.mktemp(f"free_{request.param}")
    files = derive.generate(spec, out, forms=["poe"], free=free, emit=("code", "ikfast"))
    mod = import_module(files.file(".py"))
    lib = cbuild.compile_shared(files.file(".c"), out / "build")
    r = ref.load_robot(spec)
    lim = np.array([j.limits for j in r.joints])
    rng = np.random.default_rng(7)
    q = rng.uniform(lim[:, 0], lim[:, 1], size=(N_ROUNDTRIP, 7))
    P = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, q))
    return dict(mod=mod, lib=ctypes.CDLL(str(lib)), name=files.robot.c_name, ref=r, free=free, files=files,
                index=index, q=q, P=P, res=mod.ik(P, free=q[:, index]), spec=spec, lim=lim)


def _check_exact(arm, res, P):
    """Every exact-flagged solution reproduces its pose by the reference FK; no NaN among the valid."""
    r = arm["ref"]
    assert not np.isnan(res.q[res.valid]).any()
    Pb = np.broadcast_to(P[..., None, :], res.q.shape[:-1] + (7,))
    got = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, res.q[res.exact]))
    assert ref.max_pose_error(got, Pb[res.exact]) <= EXACT_TOL


def test_generating_q_recovered_given_its_free_value(arm):
    q, res = arm["q"], arm["res"]
    assert res.q.shape == (N_ROUNDTRIP, arm["mod"].MAX_SOLUTIONS, 7)
    d = np.abs(_wrap(res.q - q[:, None, :])).max(axis=-1)
    near = np.where(res.valid & res.exact, d, np.inf).min(axis=-1)
    assert (near <= 1e-8).mean() == 1.0, f"not recovered for q = {q[np.argmax(near)]}"
    # the free joint's column holds the value given
    assert np.all(res.q[..., arm["index"]][res.valid] == np.broadcast_to(q[:, None, arm["index"]], res.valid.shape)[res.valid])
    _check_exact(arm, res, arm["P"])


def test_free_broadcasts_and_one_pose_path_agrees(arm):
    mod, P, q, i = arm["mod"], arm["P"], arm["q"], arm["index"]
    one = mod.ik(P[3], free=q[3, i])
    batch = arm["res"]
    assert np.array_equal(one.valid, batch.valid[3])
    np.testing.assert_allclose(one.q[one.valid], batch.q[3][batch.valid[3]], atol=1e-12)
    # one pose, several free values: (3,) batch
    many = mod.ik(P[3], free=q[:3, i])
    assert many.q.shape[0] == 3 and np.all(many.q[..., i][many.valid] == np.repeat(q[:3, i], many.valid.shape[-1]).reshape(3, -1)[many.valid])
    with pytest.raises(ValueError):
        mod.ik(P[:4], free=q[:3, i])


def _c_batch(arm, P, free):
    n = len(P)
    ms = arm["mod"].MAX_SOLUTIONS
    f = arm["lib"][f"{arm['name']}_ik_batch"]
    f.argtypes = [ctypes.c_size_t] + [ctypes.c_void_p] * 5 + [ctypes.c_int]
    poses = np.ascontiguousarray(P, float)
    fr = np.ascontiguousarray(free, float)
    q = np.full((n, ms, 7), np.nan)
    fl = np.full((n, ms), -1, dtype=np.intc)
    counts = np.zeros(n, dtype=np.intc)
    f(n, poses.ctypes.data, fr.ctypes.data, q.ctypes.data, fl.ctypes.data, counts.ctypes.data, 1)
    return counts, q, fl


def test_c_batch_kernel_agrees_with_numpy(arm):
    P, q, i = arm["P"][:N_C], arm["q"][:N_C], arm["index"]
    counts, qc, fl = _c_batch(arm, P, q[:, i])
    res = arm["mod"].ik(P, free=q[:, i])
    assert np.array_equal(counts, res.valid.sum(axis=-1))
    for k in range(N_C):
        np.testing.assert_allclose(qc[k, :counts[k]], res.q[k][res.valid[k]], atol=1e-9)
        assert np.array_equal(fl[k, :counts[k]] & 1 != 0, res.exact[k][res.valid[k]])


def test_c_ik_nearest_returns_the_generating_q(arm):
    f = arm["lib"][f"{arm['name']}_ik_nearest"]
    f.argtypes = [ctypes.c_void_p] * 4
    f.restype = ctypes.c_int
    for k in range(20):
        pose = np.ascontiguousarray(arm["P"][k])
        seed = np.ascontiguousarray(arm["q"][k])
        free = np.array([seed[arm["index"]]])
        out = np.zeros(7)
        flags = f(pose.ctypes.data, free.ctypes.data, seed.ctypes.data, out.ctypes.data)
        assert flags >= 0 and flags & 1
        assert np.abs(out - seed).max() <= 1e-8


def test_ik_sweep_finds_the_generating_q_from_the_limits_only(arm):
    mod, P, q = arm["mod"], arm["P"][:N_SWEEP], arm["q"][:N_SWEEP]
    lo, hi = arm["lim"][arm["index"]]
    assert mod.FREE_RANGE == (lo, hi) and mod.FREE_JOINT == arm["index"]
    samples, refine = 32, 12  # 32 + 31 + 11 x 32 = 415 values per pose
    sw = mod.ik_sweep(P, samples=samples, refine=refine)
    assert sw.q.shape == (N_SWEEP, 415 * mod.MAX_SOLUTIONS, 7)
    assert np.all(np.diff(sw.free, axis=-1) >= 0) and sw.free.min() == lo and sw.free.max() == hi
    d = np.abs(_wrap(sw.q - q[:, None, :])).max(axis=-1)
    near = np.where(sw.valid, d, np.inf).min(axis=-1)
    assert near.max() <= 0.05, f"{(near > 0.05).sum()} of {N_SWEEP} poses without a solution within 0.05 rad"
    # each solution was solved for its free value, and reproduces the pose where exact
    assert np.all(sw.q[..., arm["index"]][sw.valid] == sw.free[sw.valid])
    _check_exact(arm, type(sw)(*[a[:30] for a in sw]), P[:30])
    # with a seed: the nearest first
    seeded = mod.ik_sweep(P[:50], samples=samples, refine=refine, seed=q[:50])
    first = np.abs(_wrap(seeded.q[:, 0] - q[:50])).max(axis=-1)
    np.testing.assert_allclose(first, near[:50], atol=1e-12)


def test_singular_and_unreachable_poses_have_no_nan(arm):
    mod, r, i = arm["mod"], arm["ref"], arm["index"]
    q = arm["q"][:200].copy()
    rng = np.random.default_rng(3)
    # stretched arm, wrist and shoulder singularities: joints 2, 4, 6 at 0 in turn
    for j in (1, 3, 5):
        qs = q.copy()
        qs[:, j] = np.clip(0.0, arm["lim"][j, 0], arm["lim"][j, 1])
        P = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, qs))
        _check_exact(arm, mod.ik(P, free=qs[:, i]), P)
    # the free joint at 0 and at its limits (the iiwa-like arm: axis 4 then parallel to axis 2)
    for v in (0.0, *arm["lim"][i]):
        qs = q.copy()
        qs[:, i] = v
        P = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, qs))
        res = mod.ik(P, free=v)
        _check_exact(arm, res, P)
        d = np.abs(_wrap(res.q - qs[:, None, :])).max(axis=-1)
        assert (np.where(res.exact, d, np.inf).min(axis=-1) <= 1e-8).all()
    far = arm["P"][:200].copy()
    reach = sum(np.linalg.norm(a.point - b.point) for a, b in zip(r.joints[1:], r.joints)) + np.linalg.norm(r.M[:3, 3])
    far[:, :3] *= rng.uniform(2.0, 10.0, size=(200, 1)) * reach / np.linalg.norm(far[:, :3], axis=-1, keepdims=True)
    res = mod.ik(far, free=q[:, i])
    _check_exact(arm, res, far)
    assert not res.exact.any()
    assert mod.ik(np.full(7, np.nan), free=0.0).rejected


def test_explain_with_free_says_the_family_holds_at_sampled_values(arm):
    import derive
    text, has_ik = derive.explain(arm["spec"], free=arm["free"])
    assert has_ik and f"free joint: {arm['free']}" in text and "at every sampled" in text


def test_no_family_for_every_value_is_a_clear_error(tmp_path):
    import derive
    # joint 2 held: inside the chain the axes after it move with it, and at no sampled value do
    # the other joints' axes form one closed-form family (an end joint would get the general
    # method, tests/test_ik_free_general.py)
    with pytest.raises(RobotError, match=r"--free panda_joint2: no closed-form family .* every value"):
        derive.generate("franka_panda", tmp_path, free="panda_joint2")
    with pytest.raises(RobotError, match="no joint named"):
        derive.generate("franka_panda", tmp_path, free="elbow")
    with pytest.raises(RobotError, match="7-joint arm"):
        derive.generate("ur5", tmp_path, free="elbow_joint")
    assert not any(tmp_path.iterdir())


#: test_ikfast.py's driver head (the plugin template's includes, namespace and enum), then a main
#: that reads "free t0 t1 t2 r0 ... r8" lines
IKFAST_DRIVER = tf.DRIVER[:tf.DRIVER.index("int main()")] + r"""int main()
{
    std::printf("free %d index %d\n", GetNumFreeParameters(), GetFreeParameters()[0]);
    IkReal t[3], r[9], f[1];
    IkSolutionList<IkReal> none;
    while (std::scanf("%lf", &f[0]) == 1) {
        for (int k = 0; k < 3; k++) if (std::scanf("%lf", &t[k]) != 1) return 2;
        for (int k = 0; k < 9; k++) if (std::scanf("%lf", &r[k]) != 1) return 2;
        IkSolutionList<IkReal> solutions;
        bool ok = ComputeIk(t, r, f, solutions);
        std::printf("%d %d", ok ? 1 : 0, ComputeIk(t, r, nullptr, none) ? 1 : 0);
        for (size_t s = 0; s < solutions.GetNumSolutions(); s++) {
            const IkSolutionBase<IkReal>& sol = solutions.GetSolution(s);
            std::vector<IkReal> q(GetNumJoints());
            sol.GetSolution(q.data(), nullptr);
            std::printf(" |");
            for (IkReal v : q) std::printf(" %.17g", v);
        }
        std::printf("\n");
    }
    return 0;
}
"""


def test_ikfast_free_parameter_round_trip(arm, tmp_path):
    """--emit ikfast: the free joint is IKFast's free parameter (pfree[0]); compiled with g++
    against MoveIt's ikfast.h as the plugin includes it, the generating q is among ComputeIk's
    solutions for its free value (ComputeIk is false without pfree)."""
    import shutil
    import subprocess
    inc = ref.shared_dir()
    if inc is None or not (inc / "third_party" / "ikfast" / "ikfast.h").is_file() or not shutil.which("g++"):
        pytest.skip("ikfast.h or g++ not found")
    cpp = arm["files"].file("_ikfast_solver.cpp")
    drv = tmp_path / "driver.cpp"
    drv.write_text(IKFAST_DRIVER.replace("@SOLVER@", cpp.name))
    exe = tmp_path / "driver"
    cmd = ["g++", "-std=c++17", "-Wall", "-Wextra", "-Werror", "-O0", f"-I{cpp.parent}",
           f"-I{inc / 'third_party' / 'ikfast'}", "-o", str(exe), str(drv)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and not (proc.stdout + proc.stderr).strip(), proc.stdout + proc.stderr
    q = arm["q"][:50]
    T = ref.fk_poe(arm["ref"].joints, arm["ref"].M, q)
    lines = [" ".join(repr(float(v)) for v in [qk[arm["index"]], *Tk[:3, 3], *Tk[:3, :3].ravel()])
             for qk, Tk in zip(q, T)]
    out = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True,
                         timeout=120).stdout.splitlines()
    assert out[0] == f"free 1 index {arm['index']}"
    for qk, row in zip(q, out[1:]):
        head, *sols = row.split(" | ")
        assert head == "1 0"
        qs = np.array([[float(v) for v in s.split()] for s in sols])
        assert np.abs(_wrap(qs - qk)).max(axis=-1).min() <= 1e-8


def test_banner_and_command_line(arm, tmp_path, capsys):
    from derive.commands.cli import main
    text = arm["files"].file(".py").read_text()
    assert f"--free {arm['free']}`." in text.split("\n", 1)[0]  # the regenerate command
    assert main(["franka_panda", "--free", "no_such_joint", "--out", str(tmp_path), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no joint named 'no_such_joint'" in err[0] and not any(tmp_path.iterdir())


def test_panda_poses_from_pinocchio(arm):
    """A second, independent FK: pinocchio on example-robot-data's panda.urdf (panda_link0 ->
    panda_link8, the shipped robot file's tool frame); ik recovers q given q7."""
    if arm["name"] != "franka_panda":
        pytest.skip("the iiwa-like arm has no URDF")
    import test_geometry as tg
    path = tg._erd_robots() / "panda_description" / "urdf" / "panda.urdf"
    q = arm["q"][:300]
    T = tg._pin_fk(path, "panda_link0", "panda_link8", [f"panda_joint{k}" for k in range(1, 8)], q)
    P = ref.matrix_to_pose(T)
    res = arm["mod"].ik(P, free=q[:, 6])
    d = np.abs(_wrap(res.q - q[:, None, :])).max(axis=-1)
    assert (np.where(res.exact, d, np.inf).min(axis=-1) <= 1e-8).all()


def test_seven_joint_explain_suggests_a_free_joint():
    """Without --free, franka_panda's --explain tries every joint: 6 and 7 leave a chain of one
    family for every value (5: a numeric-only family except at 0), joint 7 (an end) is suggested."""
    import derive
    text, has_ik = derive.explain("franka_panda")
    assert not has_ik
    assert "no IK plan without a free joint (7 joints); suggested: --free panda_joint7" in text
    for j in (6, 7):
        assert f"--free panda_joint{j}: family reversed_spherical_two_intersecting" in text
    assert "--free panda_joint5: no closed-form family" in text


def test_base_side_free_joint(tmp_path):
    """The free joint at the base end (the iiwa-like arm's a1): the chain of joints 2-7 with the
    target moved by e^(-xi1 theta); the generating q recovered, exact solutions confirmed."""
    import derive
    files = derive.generate(IIWA, tmp_path, forms=["poe"], free="a1")
    mod = import_module(files.file(".py"))
    r = ref.load_robot(IIWA)
    lim = np.array([j.limits for j in r.joints])
    q = np.random.default_rng(11).uniform(lim[:, 0], lim[:, 1], size=(2000, 7))
    P = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, q))
    res = mod.ik(P, free=q[:, 0])
    d = np.abs(_wrap(res.q - q[:, None, :])).max(axis=-1)
    assert (np.where(res.exact, d, np.inf).min(axis=-1) <= 1e-8).all()
    _check_exact(dict(ref=r), res, P)

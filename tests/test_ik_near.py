"""Near-ideal arms (derive/ik/near.py): calibrated geometry solved in closed
form for the nearest ideal arm, each solution polished by Newton steps on the
true geometry in the generated code, the exact flag set by FK of the true arm.

Arms written here: the shipped UR5 with axis 3 tilted by 0.006 rad and axis 6
moved by 0.4 mm (so axes 2, 3 are not parallel and 5, 6 do not meet; the
tilt is beyond the default 1e-3 rad, so ``--near-angle-tol 0.01``), and the
shipped TX60 with axis 6 moved by 0.4 mm (no spherical wrist within 1e-9).
Truth is the independent reference FK (tests/reference.py) of the robot file
as written.
"""
from __future__ import annotations

import contextlib
import io
import math

import numpy as np
import pytest

import cbuild
import reference as ref
from derive.commands.cli import main
from derive.genmod import import_module
from derive.loaders import SHIPPED_DIR

N = 300
#: the generated code flags a solution exact when FK of the true arm
#: reproduces the pose to 1e-9 (rotation entries, translation / L)
EXACT_DEF_TOL = 1e-9
#: fraction of random joint vectors whose q must come back (the Newton steps
#: are a fixed number: near singular configurations some do not converge)
MIN_FOUND = 0.9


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
    d = tmp_path_factory.mktemp("near")
    out = {}
    for name, (text, extra) in ARMS.items():
        f = d / f"{name}.yaml"
        f.write_text(text())
        table = _run([str(f), "--out", str(d), "--forms", "poe", "-q", *extra])
        explain = _run([str(f), "--explain", "-q", *extra])
        out[name] = (f, d / name, table, explain)
    return out


@pytest.mark.parametrize("name", sorted(ARMS))
def test_explain_reports_idealisation(generated, name):
    explain = generated[name][3]
    assert "near-ideal arm" in explain and "idealised:" in explain
    if name == "ur5_cal":
        assert "axis 3 direction made parallel to axis 2 (turned by 0.006 rad" in explain
    else:
        assert "axis 6 moved by" in explain


@pytest.mark.parametrize("name", sorted(ARMS))
def test_fk_ik_roundtrip_true_geometry(generated, name):
    f, d, _, _ = generated[name]
    mod = import_module(d / f"{name}.py")
    r = ref.load_robot(f)
    rng = np.random.default_rng(5)
    Q = rng.uniform(-math.pi, math.pi, (N, 6))
    T = r.fk_matrix(Q)
    sol = mod.ik(ref.matrix_to_pose(T))
    assert not np.isnan(sol.q[sol.valid]).any()
    d_q = np.abs((sol.q - Q[:, None, :] + math.pi) % (2 * math.pi) - math.pi).max(-1)
    found = (np.where(sol.valid, d_q, np.inf).min(-1) < 1e-6).mean()
    Tq = r.fk_matrix(np.nan_to_num(sol.q))
    L = max(1e-3, max(np.linalg.norm(j.point) for j in r.joints), np.linalg.norm(r.M[:3, 3]))
    err = np.maximum(np.abs(Tq[..., :3, :3] - T[:, None, :3, :3]).max((-1, -2)),
                     np.abs(Tq[..., :3, 3] - T[:, None, :3, 3]).max(-1) / L)
    exact = sol.valid & sol.exact
    assert exact.any(-1).mean() >= MIN_FOUND
    # the flag is earned: every exact solution reproduces the pose on the true arm
    assert np.where(exact, err, 0).max() <= EXACT_DEF_TOL
    # and those that converged (nearly all) to far better
    assert (err[exact] <= 1e-10).mean() >= 0.95
    assert found >= MIN_FOUND, found


@pytest.mark.parametrize("name", sorted(ARMS))
def test_c_agrees_with_numpy(generated, name, tmp_path):
    f, d, _, _ = generated[name]
    mod = import_module(d / f"{name}.py")
    # the polished IK is ~20000 operations of straight-line code: -O2 takes about a
    # minute to compile it, -O0 seconds; the strict warnings are the same
    so = cbuild.compile_shared(d / f"{name}.c", tmp_path, opt="-O0")
    c = cbuild.CIKSolver(so, name, 6, mod.MAX_SOLUTIONS)
    rng = np.random.default_rng(6)
    P = mod.fk(rng.uniform(-3, 3, (50, 6)))
    want = mod.ik(P)
    for i in range(len(P)):
        n, qs, flags = c.solve(P[i])
        v = want.valid[i]
        assert n == v.sum()
        assert np.allclose(qs, want.q[i][v], atol=1e-9)
        assert np.array_equal(flags & 1, want.exact[i][v].astype(int))

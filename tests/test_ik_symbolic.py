"""IK generated with --symbolic: link lengths are run-time arguments (NumPy
keywords, C p[]), checked against the reference FK with lengths other than the
robot file's."""
import ctypes
import importlib.util

import numpy as np
import pytest

import cbuild
import reference as ref
from derive.commands.cli import main

LENGTHS = ({"l0": 0.375, "l1": 0.29, "l2": 0.31}, {"l0": 0.5, "l1": 0.41, "l2": 0.23},
           {"l0": 0.1, "l1": 0.8, "l2": 0.6})


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("symik")
    assert main(["thesis_arm", "--symbolic", "--out", str(out), "-q"]) == 0
    d = out / "thesis_arm"
    spec = importlib.util.spec_from_file_location("thesis_arm_symbolic", d / "thesis_arm.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    so = cbuild.compile_shared(d / "thesis_arm.c", out / "build")
    return mod, ctypes.CDLL(str(so)), (d / "thesis_arm.h").read_text()


def _wrapped(q):
    return (q + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("lengths", LENGTHS, ids=lambda p: "l1=%g" % p["l1"])
def test_numpy_and_c_ik_with_other_lengths(generated, lengths):
    mod, lib, header = generated
    assert "const double p[]" in header
    r = ref.load_robot("thesis_arm", params=lengths)
    rng = np.random.default_rng(1)
    Q = rng.uniform(-np.pi, np.pi, (500, 6))
    P = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, Q))
    order = [name for name in ("l0", "l1", "l2")]  # the robot file's parameter order
    pv = np.array([lengths[k] for k in order])
    f = lib["thesis_arm_ik"]
    f.restype = ctypes.c_int
    for form in mod.IK_FORMS:
        s = mod.ik(P, form, **lengths)
        d = np.where(s.valid, np.abs(_wrapped(s.q - Q[:, None, :])).max(-1), np.inf).min(-1)
        assert d.max() < 1e-6, (form, lengths, d.max())
        idx = np.argwhere(s.valid & s.exact)
        F = ref.matrix_to_pose(ref.fk_poe(r.joints, r.M, s.q[idx[:, 0], idx[:, 1]]))
        assert ref.max_pose_error(F, P[idx[:, 0]]) <= 1e-10
    qbuf = np.zeros((8, 6))
    flags = np.zeros(8, dtype=np.int32)
    for k in range(100):
        pose = np.ascontiguousarray(P[k])
        n = f(pose.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
              pv.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
              qbuf.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
              flags.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        assert 1 <= n <= 8
        assert np.abs(_wrapped(qbuf[:n] - Q[k])).max(-1).min() < 1e-6

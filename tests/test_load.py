"""derive.load: the generated C as a CPython extension, against the generated
NumPy module of the same files (written by a different printer: NumPy arrays
and Python floats instead of C): the same solutions in the same slots, the same
flags and rejections, one pose and batches, every formulation, with and without
within_limits/seed, matrices and lists; the build cache (reuse, rebuild on a
changed source or flags, two processes building at once), the fallback to the
NumPy module without a compiler, and a hostile robot name.  The sources are the
shipped files in generated/ (kept equal to a fresh run by test_golden.py); the
cheap FK-only franka_panda carries the cache tests."""
from __future__ import annotations

import shutil
import subprocess
import sys
import warnings

import numpy as np
import pytest

import derive
import reference as ref
from derive.genmod import import_module

GENERATED = ref.REPO / "generated"
N_RANDOM = 300


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("derive-cache")


@pytest.fixture(scope="module")
def built(cache):
    """name -> the loaded extension (built once per test module)."""
    out = {}

    def get(name):
        if name not in out:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # a fallback would warn: fail instead
                out[name] = derive.load(name, generated=GENERATED, cache=cache)
            assert out[name].BUILD.path.exists()
        return out[name]
    return get


def _poses(mod, n, seed):
    """FK poses of random joint vectors (generic), poses with q5 = 0 (singular
    wrist), random poses (mostly unreachable: least-squares) and rejected ones."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-3.0, 3.0, (n, mod.N_JOINTS))
    q[: n // 10, 4] = 0.0
    p = mod.fk(q)
    far = np.concatenate([rng.uniform(-1.2, 1.2, (n // 10, 3)),
                          rng.normal(size=(n // 10, 4))], axis=1)
    far[:, 3:] /= np.linalg.norm(far[:, 3:], axis=1, keepdims=True)
    far[:, 3:] *= np.sign(far[:, 3:4])
    bad = np.tile(p[:1], (3, 1))
    bad[0, 0] = np.nan
    bad[1, 3:] *= 1.01
    bad[2, 0] = 1e7
    return np.concatenate([p, far, bad])


def _same(a, b, where=""):
    assert type(a) is type(b), where
    for name, x, y in zip(a._fields, a, b):
        assert type(x) is type(y) and np.shape(x) == np.shape(y) and np.asarray(x).dtype == np.asarray(y).dtype, \
            f"{where}{name}: {type(x)} {np.shape(x)} vs {type(y)} {np.shape(y)}"
        if name == "q":
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-9, equal_nan=True, err_msg=f"{where}q")
        else:
            bad = np.argwhere(np.asarray(x) != np.asarray(y))
            assert not len(bad), f"{where}{name} differs at {bad[:5].tolist()}"


@pytest.mark.parametrize("name", ["staubli_tx60", "ur5"])
def test_ik_equals_numpy_module(built, name):
    m = built(name)
    mod = m.NUMPY
    P = _poses(mod, N_RANDOM, 7)
    for form in mod.IK_FORMS:
        a, b = m.ik(P, form), mod.ik(P, form)
        _same(a, b, f"{name} {form} batch: ")
        assert a.valid.any(axis=1).sum() > N_RANDOM // 2
        assert a.singular.any() and a.least_squares.any() and a.rejected.sum() == 3
        # the solutions reproduce their poses (by the NumPy FK, to 1e-9)
        i, s = np.nonzero(a.exact)
        err = np.abs(mod.fk(a.q[i, s]) - P[i])
        assert err.max() < 1e-9
        for k in list(range(0, len(P), 37)) + [len(P) - 3, len(P) - 1]:
            _same(m.ik(P[k], form), mod.ik(P[k], form), f"{name} {form} pose {k}: ")
            _same(m.ik(P[k].tolist(), form=form), mod.ik(P[k], form), f"{name} {form} list {k}: ")
    _same(m.ik(P[:12].reshape(3, 4, 7)), mod.ik(P[:12].reshape(3, 4, 7)), "(3, 4, 7): ")
    _same(m.ik(P[:0]), mod.ik(P[:0]), "empty: ")


def test_ik_options_and_inputs_equal_numpy_module(built):
    """within_limits, seed, matrices, strided and float32 input, threads: the results of the NumPy module."""
    m = built("staubli_tx60")
    mod = m.NUMPY
    assert m.BUILD.ik == "c"  # a closed-form arm: ik runs in the C
    P = _poses(mod, 60, 8)
    T = mod.pose_to_matrix(P[:-3])
    seed = np.random.default_rng(3).uniform(-3, 3, (len(P), mod.N_JOINTS))
    cases = [((P,), dict(within_limits=True)), ((P,), dict(seed=seed)), ((P,), dict(seed=seed[0])),
             ((P,), dict(within_limits=True, seed=seed)), ((T,), {}), ((T[5],), {}), ((T[5],), dict(seed=seed[0])),
             ((P[5],), dict(within_limits=True)), ((P[5], "dh"), dict(seed=seed[1])),
             ((P[::2],), {}), ((P.astype(np.float32),), {}), ((np.asfortranarray(P[:8]), "quaternion"), {})]
    for args, kw in cases:
        _same(m.ik(*args, **kw), mod.ik(*args, **kw), f"{[np.shape(a) for a in args]} {sorted(kw)}: ")
    _same(m.ik(P, threads=3), mod.ik(P), "threads=3: ")
    _same(m.ik(P, "dualquat", threads=2), mod.ik(P, "dualquat"), "dualquat threads=2: ")
    for bad in ((P, "nope"), (P[:, :6],), (np.zeros((2, 3, 3)),)):
        with pytest.raises(ValueError) as e1:
            mod.ik(*bad)
        with pytest.raises(ValueError) as e2:
            m.ik(*bad)
        assert str(e1.value) == str(e2.value)
    for bad in (0, 65, 2 ** 70, True, 1.5):
        with pytest.raises(ValueError, match="threads"):
            m.ik(P, threads=bad)


@pytest.mark.parametrize("name", ["staubli_tx60", "franka_panda"])
def test_fk_equals_numpy_module(built, name):
    m = built(name)
    mod = m.NUMPY
    assert m.N_JOINTS == mod.N_JOINTS and m.FORMS == mod.FORMS and m.LIMITS is mod.LIMITS
    Q = np.random.default_rng(5).uniform(-3, 3, (500, mod.N_JOINTS))
    for form in mod.FORMS:
        np.testing.assert_allclose(m.fk(Q, form), mod.fk(Q, form), rtol=0, atol=1e-12)
        np.testing.assert_allclose(m.fk(Q[7], form=form), mod.fk(Q[7], form), rtol=0, atol=1e-12)
        np.testing.assert_allclose(m.fk(Q[7].tolist(), form), mod.fk(Q[7], form), rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.fk(Q.reshape(5, 100, -1), threads=4), mod.fk(Q).reshape(5, 100, 7), atol=1e-12)
    np.testing.assert_allclose(m.fk_matrix(Q[::3]), mod.fk_matrix(Q[::3]), atol=1e-12)
    with pytest.raises(ValueError, match="formulation"):
        m.fk(Q, "nope")


_CHILD = ("import sys, warnings; warnings.simplefilter('error', RuntimeWarning); import derive; "
          "m = derive.load('franka_panda', generated=sys.argv[1], cache=sys.argv[2]); "
          "print(m.BUILD.built, m.BUILD.path)")


def _child(gen, cache):
    return subprocess.Popen([sys.executable, "-c", _CHILD, str(gen), str(cache)], cwd=ref.REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_two_processes_build_at_once_then_reuse(tmp_path):
    """Both succeed with one result in the cache (no temporary directory left); a later load reuses it."""
    cache = tmp_path / "cache"
    procs = [_child(GENERATED, cache) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err
    paths = {out.split()[1] for out, _ in outs}
    assert len(paths) == 1
    assert sorted(p.name for p in (cache / "ext").iterdir()) == [next(iter(paths)).split("/")[-2]]  # no leftovers
    m = derive.load("franka_panda", generated=GENERATED, cache=cache)  # a third load: no build
    assert not m.BUILD.built and str(m.BUILD.path) == next(iter(paths))
    assert m.BUILD.ik is None and not hasattr(m, "ik")  # FK only


def test_rebuilt_when_source_or_flags_change(tmp_path):
    """A second load in the process returns the module; a changed .c or other flags build again."""
    gen = tmp_path / "gen"
    shutil.copytree(GENERATED / "franka_panda", gen / "franka_panda")
    a = derive.load("franka_panda", generated=gen, cache=tmp_path / "cache")
    assert a.BUILD.built
    assert derive.load("franka_panda", generated=gen, cache=tmp_path / "cache") is a
    c = gen / "franka_panda" / "franka_panda.c"
    c.write_text(c.read_text() + "/* changed */\n")
    b = derive.load("franka_panda", generated=gen, cache=tmp_path / "cache")
    assert b.BUILD.built and b.BUILD.path != a.BUILD.path
    # other flags: built again (these: the glue and the C compile without a warning)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = derive.load("franka_panda", generated=gen, cache=tmp_path / "cache",
                        cflags=["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror"])
    assert d.BUILD.built and d.BUILD.path not in (a.BUILD.path, b.BUILD.path)
    np.testing.assert_array_equal(d.fk(np.zeros(7)), a.fk(np.zeros(7)))


def test_no_compiler_falls_back_to_numpy_once(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    mod = import_module(GENERATED / "franka_panda" / "franka_panda.py")
    with pytest.warns(RuntimeWarning, match="no C compiler.*no-such-cc.*NumPy module") as rec:
        m1 = derive.load("franka_panda", generated=GENERATED, cache=tmp_path)
        m2 = derive.load("franka_panda", generated=GENERATED, cache=tmp_path)
    assert m1 is mod and m2 is mod
    assert len([w for w in rec if issubclass(w.category, RuntimeWarning)]) == 1
    monkeypatch.delenv("CC")
    with pytest.warns(RuntimeWarning, match="compiling the extension failed"):
        m3 = derive.load("franka_panda", generated=GENERATED, cache=tmp_path, cflags=["--no-such-flag"])
    assert m3 is mod
    assert not list((tmp_path / "ext").iterdir())  # the failed build left nothing


def test_hostile_name_is_escaped(tmp_path, monkeypatch):
    """A robot name with quotes, a path and C/Python syntax becomes a plain identifier in the
    module and symbol names; generated into the cache ($DERIVE_CACHE) and built from there."""
    monkeypatch.setenv("DERIVE_CACHE", str(tmp_path))
    name = 'x"); abort(); /* ../évil\n'
    arm = derive.robot_from_axes(name, axes=[(0, 0, 1), (0, 1, 0)], points=[(0, 0, 0.1), (0, 0, 0.3)],
                                 home_position=(0.2, 0, 0.3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = derive.load(arm)
    assert m.__name__.isidentifier() and m.__name__.startswith("_derive_x_")
    assert m.BUILD.path.resolve().is_relative_to((tmp_path / "ext").resolve())
    src = list((tmp_path / "src").iterdir())
    assert len(src) == 1 and src[0].name.startswith(arm.c_name + "-") and arm.c_name.isidentifier()
    q = np.array([[0.3, -0.4], [1.0, 2.0]])
    np.testing.assert_allclose(m.fk(q), m.NUMPY.fk(q), atol=1e-12)
    assert np.allclose(m.fk(np.zeros(2))[:3], (0.2, 0, 0.3))

"""``derive.load``: a robot's generated C compiled into a CPython extension on
first use, with the interface of its generated NumPy module.

The C (``<name>.c``, ``<name>.h``) and the NumPy module come from a directory
of generated files (``generated=``) or are generated into the cache.  The
extension is the C file compiled together with ``templates/c/binding.c.j2``
(the glue: arguments, arrays, threads; no kinematics) by the system C
compiler, and is kept in the cache under a key that hashes the C sources, the
glue, the compiler (its command and ``--version``), the flags, Python's and
NumPy's versions and include directories: a change to any of them builds
again.  A build happens in a temporary directory of the cache that is renamed
into place, so two processes building at once both succeed (one of the two
results is kept).  When there is no compiler or the build fails, ``load``
warns once with the reason and returns the NumPy module.

What the extension does itself: ``ik`` and ``fk`` of a C-contiguous native
float64 array (read in place) or a list/tuple of floats, with ``form`` and
``threads``; one pose (7,) goes to the per-formulation C function, a batch
(..., 7) to the batch kernel ``<name>_ik_batch`` (the default formulation;
the others pose by pose), in blocks written straight into the result arrays,
without the GIL, split over ``threads`` POSIX threads when the extension was
built with them.  Everything else (other dtypes and layouts, 4x4 matrices,
``within_limits``, ``seed``, malformed input) goes through the Python
functions below, which normalise the input, call the extension and apply the
NumPy module's own ``within_limits``/``seed`` step, so the results and the
errors are those of the NumPy module.

An arm whose IK is the general 6R method has it in <name>.c as a closed-form
arm does (formulation ``general``, its solutions packed first in eigenvalue
order); ``BUILD.ik`` is ``"c"`` for an arm with IK, None for an FK-only arm.
"""
from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import pickle
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import types
import warnings
from pathlib import Path

import numpy as np

from .robot import Robot, printable
from .version import __version__

#: The environment variable naming the cache directory (default: ``$XDG_CACHE_HOME/derive``
#: or ``~/.cache/derive``).
CACHE_ENV = "DERIVE_CACHE"
#: The default compiler flags (``cflags=`` replaces them); -fPIC -shared and the
#: include directories are always added.
CFLAGS = ("-O2",)
#: Seconds a build may take before it counts as failed.
BUILD_TIMEOUT = 600

_LOADED = {}      # path of the extension -> module (this process)
_WARNED = set()   # fallback reasons already warned about
_IDENT = {}       # compiler command -> its --version text


class BuildError(RuntimeError):
    """The extension could not be built (no compiler, a failed compilation)."""


def cache_dir(cache=None) -> Path:
    """The cache directory: ``cache``, else $DERIVE_CACHE, else ``$XDG_CACHE_HOME/derive``
    (``~/.cache/derive``)."""
    if cache is not None:
        return Path(cache)
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "derive"


def _sha(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        b = p if isinstance(p, bytes) else str(p).encode()
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)
    return h.hexdigest()


_CODE_HASH = []


def _code_hash() -> str:
    """A hash of the package's sources and templates: generated files in the cache
    are keyed by it, so that a changed generator generates again."""
    if not _CODE_HASH:
        from .emit import template_dir
        files = sorted(Path(__file__).parent.rglob("*.py")) + sorted(template_dir().rglob("*.j2"))
        _CODE_HASH.append(_sha(__version__, *(f.read_bytes() for f in files)))
    return _CODE_HASH[0]


def _move_into_place(tmp: Path, final: Path) -> None:
    """Rename the finished directory tmp to final; when another process got there
    first, keep its result and remove tmp."""
    try:
        os.rename(tmp, final)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        if not final.is_dir():
            raise


def _sources(r: Robot, generated, cache: Path, generate) -> Path:
    """The directory of the robot's generated files: ``<generated>/<name>`` as it is,
    or one in the cache that ``generate(robot, out)`` (:func:`derive.generate`) wrote."""
    if generated is not None:
        d = Path(generated) / r.c_name
        for ext in (".py", ".h", ".c"):
            if not (d / f"{r.c_name}{ext}").exists():
                raise FileNotFoundError(f"{d / r.c_name}{ext} does not exist (run `derive {r.name} --out {generated}`)")
        return d
    root = cache / "src"
    d = root / f"{r.c_name[:64]}-{_sha(_code_hash(), pickle.dumps(r))[:16]}"
    if not (d / r.c_name / f"{r.c_name}.c").exists():
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".gen-", dir=root))
        try:
            generate(r, tmp)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        _move_into_place(tmp, d)
    return d / r.c_name


def _compiler(cc) -> tuple:
    """(argv, identification) of the compiler: ``cc``, else $CC, else ``cc``."""
    argv = tuple(shlex.split(cc if cc is not None else os.environ.get("CC") or "cc"))
    if not argv:
        raise BuildError("the compiler command is empty")
    if argv not in _IDENT:
        try:
            proc = subprocess.run([*argv, "--version"], capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError) as e:
            raise BuildError(f"no C compiler: {printable(' '.join(argv))} cannot be run ({e.__class__.__name__}: "
                             f"{printable(e)})") from None
        if proc.returncode != 0:
            raise BuildError(f"no C compiler: {printable(' '.join(argv))} --version exited with {proc.returncode}")
        _IDENT[argv] = proc.stdout
    return argv, _IDENT[argv]


def c_has_ik(c_name: str, h_text: bytes) -> bool:
    """Whether the generated header ``h_text`` of the robot ``c_name`` declares the IK
    (``int <name>_ik(``): every arm with IK (closed form or general 6R) but one generated
    with ``--no-ik``."""
    return f"int {c_name}_ik(".encode() in h_text


def _glue(r: Robot, mod, module: str, c_ik: bool) -> str:
    from .emit import _env
    forms = list(mod.FORMS)
    ik_forms = list(getattr(mod, "IK_FORMS", ())) if c_ik else []
    for f in forms + ik_forms:
        if not f.isidentifier():  # the generator's formulation names; checked as they become C
            raise BuildError(f"unexpected formulation name {printable(f)!r}")
    return _env().get_template("c/binding.c.j2").render(
        module=module, name=r.c_name, NAME=r.c_name.upper(), version=__version__, n_joints=mod.N_JOINTS,
        fk_forms=forms, fk_default=forms.index(mod.DEFAULT_FORM), ik=bool(ik_forms), ik_forms=ik_forms,
        ik_default=ik_forms.index(mod.DEFAULT_IK_FORM) if ik_forms else -1)


def _build_key(glue, c_text, h_text, argv, ident, flags) -> str:
    return _sha(glue, c_text, h_text, "\0".join(argv), ident, "\0".join(flags), sys.version,
                sysconfig.get_paths()["include"], sysconfig.get_config_var("EXT_SUFFIX"),
                np.__version__, np.get_include())


def _threads_flags() -> list:
    return ["-DDERIVE_THREADS", "-pthread"] if os.name == "posix" else []


def _compile(src_dir: Path, glue_name: str, so_name: str, argv, flags) -> None:
    cmd = [*argv, *flags, "-fPIC", "-shared", *_threads_flags(),
           f"-I{src_dir}", f"-I{sysconfig.get_paths()['include']}", f"-I{np.get_include()}",
           str(src_dir / glue_name), "-o", str(src_dir / so_name), "-lm"]
    if sys.platform == "darwin":
        cmd[len(argv):len(argv)] = ["-undefined", "dynamic_lookup"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    except (OSError, subprocess.SubprocessError) as e:
        raise BuildError(f"{printable(argv[0])} failed to run: {printable(e)}") from None
    if proc.returncode != 0 or not (src_dir / so_name).exists():
        first = printable(" ".join((proc.stderr or proc.stdout).strip().splitlines()[:3]), 300)
        raise BuildError(f"compiling the extension failed (exit {proc.returncode}): {first}")


def _extension(r: Robot, src: Path, mod, cache: Path, cc, cflags):
    c_name, h_name = f"{r.c_name}.c", f"{r.c_name}.h"
    c_text, h_text = (src / c_name).read_bytes(), (src / h_name).read_bytes()
    if f"#define {r.c_name.upper()}_N_PARAMETERS ".encode() in h_text:
        raise BuildError("the generated C takes symbolic parameters (p[]); load needs numeric code")
    if f"#define {r.c_name.upper()}_FREE_JOINT ".encode() in h_text:
        raise BuildError("the generated IK takes a free joint (free[], --free); load does not bind it")
    argv, ident = _compiler(cc)
    flags = tuple(CFLAGS if cflags is None else (shlex.split(cflags) if isinstance(cflags, str) else cflags))
    stem = r.c_name[:64]
    c_ik = c_has_ik(r.c_name, h_text)
    probe = _glue(r, mod, "_derive_" + stem, c_ik)
    key = _build_key(probe, c_text, h_text, argv, ident, flags)
    module = f"_derive_{stem}_{key[:16]}"
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    root = cache / "ext"
    final = root / module
    so = final / f"{module}{suffix}"
    if so in _LOADED:
        return _LOADED[so]
    built = False
    if not so.exists():
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=root))
        try:
            (tmp / c_name).write_bytes(c_text)
            (tmp / h_name).write_bytes(h_text)
            (tmp / f"{module}.c").write_text(_glue(r, mod, module, c_ik))
            _compile(tmp, f"{module}.c", so.name, argv, flags)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        _move_into_place(tmp, final)
        built = True
    loader = importlib.machinery.ExtensionFileLoader(module, str(so))
    spec = importlib.util.spec_from_file_location(module, str(so), loader=loader)
    try:
        ext = importlib.util.module_from_spec(spec)
        loader.exec_module(ext)
    except ImportError as e:
        raise BuildError(f"the built extension {printable(so)} does not import: {printable(e)}") from None
    _bind(ext, mod)
    ext.BUILD = types.SimpleNamespace(path=so, key=key, built=built, compiler=argv, flags=flags,
                                      ik="c" if c_ik else None)
    _LOADED[so] = ext
    return ext


def _check_threads(threads):
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= threads <= 64:
        raise ValueError(f"threads must be an integer from 1 to 64, got {threads!r}")
    return int(threads)


def _bind(ext, mod) -> None:
    """The NumPy module's constants on the extension, and its slow paths."""
    for k in dir(mod):
        v = getattr(mod, k)
        if not k.startswith("_") and k not in ("fk", "ik", "fk_matrix") and not isinstance(v, types.ModuleType):
            setattr(ext, k, v)
    ext.NUMPY = mod
    c_fk = ext.fk

    def slow_fk(q, form=None, *, threads=1):
        threads = _check_threads(threads)
        q = np.ascontiguousarray(mod._joints(q), dtype=float)
        return c_fk(q, mod._form(form), threads=threads)

    def fk_matrix(q, form=None, *, threads=1):
        """Tool pose as (..., 4, 4) homogeneous matrices."""
        return mod.pose_to_matrix(c_fk(q, form, threads=threads))

    ext.fk_matrix = fk_matrix
    if not hasattr(ext, "ik"):
        ext._setup(slow_fk)
        return
    c_ik = ext.ik

    def slow_ik(pose, form=None, *, within_limits=False, seed=None, threads=1):
        threads = _check_threads(threads)
        p = np.asarray(pose, dtype=float)
        known = (form is None or form in mod.IK_FORMS)
        matrix = p.ndim >= 2 and p.shape[-2:] == (4, 4)
        if not known or not (matrix or (p.ndim >= 1 and p.shape[-1] == 7)):
            return mod.ik(pose, form, within_limits=within_limits, seed=seed)  # raises its ValueError
        with np.errstate(all="ignore"):
            if matrix:
                one = mod._rigid_matrix_pose_1(p) if p.ndim == 2 else None
                p = one if one is not None else mod._rigid_matrix_pose(p)
            res = c_ik(np.ascontiguousarray(p, dtype=float), form, threads=threads)
            if within_limits or seed is not None:
                res = mod._limits_and_seed(res, within_limits, seed)
        return res

    ext._setup(slow_fk, slow_ik, mod.IKSolutions)


def _warn_once(text: str) -> None:
    if text not in _WARNED:
        _WARNED.add(text)
        warnings.warn(text, RuntimeWarning, stacklevel=3)


def load(r: Robot, *, generate, generated=None, cache=None, cc=None, cflags=None):
    """What :func:`derive.load` returns for the robot ``r``; ``generate`` is
    :func:`derive.generate` (passed in: this module does not import the pipeline)."""
    root = cache_dir(cache)
    src = _sources(r, generated, root, generate)
    mod = import_module(src / f"{r.c_name}.py")
    try:
        return _extension(r, src, mod, root, cc, cflags)
    except (BuildError, OSError) as e:
        _warn_once(f"derive.load({printable(r.name, 80)}): {printable(e, 400)}; using the NumPy module "
                   f"{printable(src / r.c_name)}.py instead")
        return mod


_MODS = {}


def import_module(py_path):
    """Import a generated NumPy module from its file (no bytecode written); once per path."""
    py_path = Path(py_path).resolve()
    if py_path in _MODS:
        return _MODS[py_path]
    modname = f"_derive_generated_{len(_MODS)}_{py_path.stem}"
    spec = importlib.util.spec_from_file_location(modname, py_path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {py_path}")
    mod = importlib.util.module_from_spec(spec)
    old = sys.dont_write_bytecode
    sys.dont_write_bytecode = True
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.dont_write_bytecode = old
    _MODS[py_path] = mod
    return mod


__all__ = ["load", "import_module", "cache_dir", "c_has_ik", "BuildError", "CACHE_ENV", "CFLAGS"]

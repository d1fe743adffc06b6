"""``--emit ikfast``: the IKFast solver file, compiled with g++ against MoveIt's
real ``ikfast.h`` (shared/third_party/ikfast) the way the plugin template
includes it (inside a namespace, after ``#define IKFAST_NO_MAIN``), with a
small driver; FK -> IK round trips for every shipped robot with IK, and
ComputeFk against the numeric reference (tests/reference.py).

One g++ build per robot (a module fixture); the solver's C comes from the
checked-in generated/ (test_golden.py keeps it current), the .cpp is written
by ``derive.emit.write_ikfast`` without a new derivation.
"""
from __future__ import annotations

import math
import re
import shutil
import subprocess

import numpy as np
import pytest

import cbuild
import reference as ref

IK_ROBOTS = ("staubli_tx60", "thesis_arm", "staubli_tx60l", "ur5", "puma560")
CXX = "g++"
CXXFLAGS = ("-std=c++17", "-Wall", "-Wextra", "-Werror", "-O0")
N_SAMPLES = 150

#: What the plugin template has before its ``#include "..._ikfast_solver.cpp"``:
#: the standard headers at the top (rclcpp and MoveIt bring <stdexcept>), then
#: inside its namespace IKFAST_NO_MAIN and the IkParameterizationType enum.
#: The driver reads commands from stdin: "info", "fk q...", "ik t0 t1 t2 r0 ... r8".
DRIVER = r"""
#include <cmath>
#include <list>
#include <vector>
#include <limits>
#include <complex>
#include <stdexcept>
#include <cstdio>
#include <cstring>

namespace plugin_namespace
{
#define IKFAST_NO_MAIN
enum IkParameterizationType
{
  IKP_None = 0,
  IKP_Transform6D = 0x67000001,
};
#include "@SOLVER@"
}  // namespace plugin_namespace

using namespace plugin_namespace;

int main()
{
    char cmd[16];
    const int n = GetNumJoints();
    while (std::scanf("%15s", cmd) == 1) {
        if (std::strcmp(cmd, "info") == 0) {
            std::printf("joints %d free %d freeptr %d type %d realsize %d version %s hash %s\n", n,
                        GetNumFreeParameters(), GetFreeParameters() == nullptr ? 0 : 1,
                        GetIkType() == IKP_Transform6D ? 1 : 0, GetIkRealSize(),
                        GetIkFastVersion(), GetKinematicsHash());
        } else if (std::strcmp(cmd, "fk") == 0) {
            std::vector<IkReal> q(n);
            for (int j = 0; j < n; j++) {
                if (std::scanf("%lf", &q[j]) != 1) return 2;
            }
            IkReal t[3], r[9];
            ComputeFk(q.data(), t, r);
            std::printf("fk");
            for (int k = 0; k < 3; k++) std::printf(" %.17g", t[k]);
            for (int k = 0; k < 9; k++) std::printf(" %.17g", r[k]);
            std::printf("\n");
        } else if (std::strcmp(cmd, "ik") == 0) {
            IkReal t[3], r[9];
            for (int k = 0; k < 3; k++) if (std::scanf("%lf", &t[k]) != 1) return 2;
            for (int k = 0; k < 9; k++) if (std::scanf("%lf", &r[k]) != 1) return 2;
            IkSolutionList<IkReal> solutions;
            bool ok = ComputeIk(t, r, nullptr, solutions);
            std::printf("ik %d %zu", ok ? 1 : 0, solutions.GetNumSolutions());
            for (size_t s = 0; s < solutions.GetNumSolutions(); s++) {
                const IkSolutionBase<IkReal>& sol = solutions.GetSolution(s);
                // as the plugin's getSolution: no free values
                std::vector<IkReal> vfree(sol.GetFree().size());
                std::vector<IkReal> q(n);
                sol.GetSolution(q.data(), vfree.size() > 0 ? vfree.data() : nullptr);
                dynamic_cast<const IkSolution<IkReal>&>(sol).Validate();  // throws if malformed
                std::printf(" | %zu %d", sol.GetFree().size(), sol.GetDOF());
                for (int j = 0; j < n; j++) std::printf(" %.17g", q[j]);
            }
            std::printf("\n");
        }
        std::fflush(stdout);
    }
    return 0;
}
"""


def _ikfast_dir():
    d = ref.shared_dir()
    if d is None or not (d / "third_party" / "ikfast" / "ikfast.h").is_file():
        return None
    return d / "third_party" / "ikfast"


class Driver:
    """The compiled driver, fed all commands at once."""

    def __init__(self, exe):
        self.exe = exe

    def run(self, lines):
        out = subprocess.run([str(self.exe)], input="\n".join(lines) + "\n", capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        return out.stdout.splitlines()

    def fk(self, Q):
        rows = self.run(["fk " + " ".join(repr(float(v)) for v in q) for q in Q])
        vals = np.array([[float(v) for v in r.split()[1:]] for r in rows])
        T = np.tile(np.eye(4), (len(Q), 1, 1))
        T[:, :3, 3] = vals[:, :3]
        T[:, :3, :3] = vals[:, 3:].reshape(-1, 3, 3)  # eerot is row major
        return T

    def ik(self, Ts):
        lines = ["ik " + " ".join(repr(float(v)) for v in [*T[:3, 3], *T[:3, :3].ravel()])
                 for T in Ts]
        out = []
        for row in self.run(lines):
            head, *sols = row.split(" | ")
            _, ok, count = head.split()
            qs = []
            for s in sols:
                nfree, dof, *q = s.split()
                assert int(nfree) == 0, f"a solution with {nfree} free parameters"
                qs.append([float(v) for v in q])
                assert int(dof) == len(q)
            assert int(count) == len(qs)
            out.append((ok == "1", np.array(qs)))
        return out


@pytest.fixture(scope="module", params=IK_ROBOTS)
def solver(request, tmp_path_factory):
    inc = _ikfast_dir()
    if inc is None:
        pytest.skip("shared/third_party/ikfast/ikfast.h not found")
    if shutil.which(CXX) is None:
        pytest.skip(f"{CXX} not found")
    import derive
    from derive.emit import write_ikfast
    name = request.param
    work = tmp_path_factory.mktemp(f"ikfast_{name}")
    cpp = write_ikfast(derive.robot(name), work)
    for ext in (".c", ".h"):
        shutil.copy(ref.REPO / "generated" / name / f"{name}{ext}", cpp.parent)
    drv = work / "driver.cpp"
    drv.write_text(DRIVER.replace("@SOLVER@", cpp.name))
    exe = work / "driver"
    cmd = [CXX, *CXXFLAGS, f"-I{cpp.parent}", f"-I{inc}", "-o", str(exe), str(drv)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and not (proc.stdout + proc.stderr).strip(), \
        f"$ {' '.join(cmd)}\n{proc.stdout}{proc.stderr}"
    return name, ref.load_robot(name), Driver(exe)


def test_compiles_with_ikfast_h_options(tmp_path):
    """ikfast.h's IKFAST_NAMESPACE (the functions in a namespace of their own),
    IKFAST_REAL=float and IKFAST_CLIBRARY (extern "C"), C++14 (older plugin
    CMakeLists): the file still compiles cleanly (syntax only, one arm)."""
    inc = _ikfast_dir()
    if inc is None or shutil.which(CXX) is None:
        pytest.skip("shared/third_party/ikfast/ikfast.h or g++ not found")
    import derive
    from derive.emit import write_ikfast
    cpp = write_ikfast(derive.robot("thesis_arm"), tmp_path)
    for ext in (".c", ".h"):
        shutil.copy(ref.REPO / "generated" / "thesis_arm" / f"thesis_arm{ext}", cpp.parent)
    drv = tmp_path / "driver.cpp"
    head = DRIVER[:DRIVER.index("using namespace plugin_namespace;")].replace("@SOLVER@", cpp.name)
    drv.write_text(head + "int main()\n{\n    namespace k = plugin_namespace::ikns;\n"
                   "    plugin_namespace::IkSolutionList<float> s;\n    float q[6] = {0}, t[3] = {0}, r[9] = {0};\n"
                   "    k::ComputeFk(q, t, r);\n"
                   "    return k::ComputeIk(t, r, nullptr, s) + k::GetNumJoints() + k::GetIkRealSize();\n}\n")
    cmd = [CXX, "-std=c++14", *CXXFLAGS[1:], "-fsyntax-only", "-DIKFAST_NAMESPACE=ikns",
           "-DIKFAST_REAL=float", "-DIKFAST_CLIBRARY", f"-I{cpp.parent}", f"-I{inc}", str(drv)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and not (proc.stdout + proc.stderr).strip(), \
        f"$ {' '.join(cmd)}\n{proc.stdout}{proc.stderr}"


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def test_interface_functions(solver):
    name, robot, drv = solver
    (line,) = drv.run(["info"])
    head, hash_ = line.split(" hash ")
    kv = head.split()
    assert dict(zip(kv[0::2], kv[1::2])) == dict(joints=str(robot.n), free="0", freeptr="0",
                                                 type="1", realsize="8", version="61"), line
    assert re.fullmatch(rf"derive {name} sha256:[0-9a-f]{{64}}", hash_), line


def test_compute_fk_matches_reference(solver):
    """ComputeFk's eetrans and row-major eerot against the reference FK."""
    name, robot, drv = solver
    Q = robot.sample(N_SAMPLES, seed=11)
    T = drv.fk(Q)
    R = robot.fk_matrix(Q)
    assert np.abs(T[:, :3, 3] - R[:, :3, 3]).max() < 1e-12
    assert np.abs(T[:, :3, :3] - R[:, :3, :3]).max() < 1e-12


def test_fk_ik_round_trip(solver):
    """Random q -> reference FK -> ComputeIk: true, q among the solutions, and
    ComputeFk of every solution reproduces the pose."""
    name, robot, drv = solver
    Q = robot.sample(N_SAMPLES, seed=12)
    Ts = robot.fk_matrix(Q)
    results = drv.ik(Ts)
    L = max(np.linalg.norm(robot.M[:3, 3]), max(np.linalg.norm(j.point) for j in robot.joints))
    all_q, owner = [], []
    for k, (ok, qs) in enumerate(results):
        assert ok and len(qs) > 0, f"{name}: no solution for q = {Q[k].tolist()}"
        d = np.abs(_wrap(qs - Q[k])).max(axis=1)
        assert d.min() < 1e-7, (f"{name}: q = {Q[k].tolist()} not among the {len(qs)} "
                                f"solutions (nearest {d.min():.3g} rad)")
        assert len(qs) <= 8
        all_q.append(qs)
        owner += [k] * len(qs)
    F = drv.fk(np.concatenate(all_q))
    owner = np.array(owner)
    assert np.abs(F[:, :3, :3] - Ts[owner, :3, :3]).max() < 1e-9
    assert np.abs(F[:, :3, 3] - Ts[owner, :3, 3]).max() < 1e-9 * L


def test_wrist_singular_poses(solver):
    """q5 = 0 (a wrist singularity of every shipped arm with IK): ComputeIk keeps
    exactly the solutions the generated NumPy module flags valid and exact
    (singular ones included, least-squares ones left out), and ComputeFk of
    each reproduces the pose."""
    from derive.genmod import import_module
    name, robot, drv = solver
    mod = import_module(ref.REPO / "generated" / name / f"{name}.py")
    Q = robot.sample(30, seed=14)
    Q[:, 4] = 0.0
    Ts = robot.fk_matrix(Q)
    sol = mod.ik(Ts)
    assert sol.singular.any(axis=-1).all(), f"{name}: q5 = 0 is not flagged singular"
    results = drv.ik(Ts)
    for k, (ok, qs) in enumerate(results):
        want = sol.q[k][sol.valid[k] & sol.exact[k]]
        assert ok and len(qs) == len(want) > 0, (name, k, len(qs), len(want))
        # C and NumPy round differently; at the UR5's singular wrist that moves
        # joints 2, 4 and 6 by up to 1.4e-8 rad (seed 14)
        assert np.abs(_wrap(qs - want)).max() < 1e-6
        F = drv.fk(qs)
        assert np.abs(F[:, :3, :3] - Ts[k, :3, :3]).max() < 1e-9
        assert np.abs(F[:, :3, 3] - Ts[k, :3, 3]).max() < 1e-9


def test_no_solution_is_false(solver):
    """IKFast's convention: false and an empty list when nothing reaches the
    pose: out of reach (the C's least-squares solutions are left out), a
    matrix that is not a rotation (scaled, a reflection), NaN."""
    name, robot, drv = solver
    T = robot.fk_matrix(robot.sample(1, seed=13))[0]
    far = T.copy()
    far[:3, 3] = [5.0, -4.0, 3.0]
    scaled = T.copy()
    scaled[:3, :3] *= 1.001
    mirror = T.copy()
    mirror[:3, :3] = -mirror[:3, :3]
    nan = T.copy()
    nan[0, 0] = np.nan
    ok = drv.ik([T, far, scaled, mirror, nan])
    assert ok[0][0] and len(ok[0][1]) > 0
    for label, (found, qs) in zip(("far", "scaled", "reflection", "nan"), ok[1:]):
        assert not found and len(qs) == 0, f"{name}: {label}: {len(qs)} solutions"


def test_hash_tells_the_chains_apart():
    import derive
    from derive.printers.ikfast import kinematics_hash
    h = [kinematics_hash(derive.robot(n)) for n in ("staubli_tx60", "staubli_tx60l")]
    assert h[0] != h[1] and h[0] == kinematics_hash(derive.robot("staubli_tx60"))


def test_emit_ikfast_from_the_command_line(tmp_path, capsys):
    """``derive ROBOT --emit ikfast`` writes the .cpp and the C it includes;
    an arm without IK and --symbolic are one-line errors, nothing written."""
    from derive.commands.cli import main
    assert main(["franka_panda", "--emit", "ikfast", "--out", str(tmp_path), "-q"]) == 2
    err = capsys.readouterr().err
    assert "--emit ikfast" in err and "IK plans cover 6-joint arms only" in err and len(err.splitlines()) == 1
    assert main(["thesis_arm", "--symbolic", "--emit", "ikfast", "--out", str(tmp_path), "-q"]) == 2
    assert "IKFast's interface takes no link lengths" in capsys.readouterr().err
    assert main(["thesis_arm", "--no-ik", "--emit", "ikfast", "--out", str(tmp_path), "-q"]) == 2
    assert not any(tmp_path.iterdir())
    assert main(["thesis_arm", "--forms", "poe", "--emit", "ikfast", "--out", str(tmp_path), "-q"]) == 0
    d = tmp_path / "thesis_arm"
    assert sorted(p.name for p in d.iterdir()) == ["thesis_arm.c", "thesis_arm.h", "thesis_arm.py",
                                                   "thesis_arm_ikfast_solver.cpp"]
    text = (d / "thesis_arm_ikfast_solver.cpp").read_text()
    assert '#include "thesis_arm.c"' in text and "--emit ikfast" in text.splitlines()[2]
    # MoveIt's create_ikfast_moveit_plugin.py reads the first '/// ikfast version' line
    # (regex 'ikfast version (.*) generated', int(..., 0) & ~0x10000000) and needs >= 56
    first = next(ln for ln in text.splitlines() if ln.startswith("/// ikfast version"))
    assert int(re.search("ikfast version (.*) generated", first).group(1), 0) & ~0x10000000 == 61


@pytest.mark.parametrize("field", ["name", "source"])
def test_untrusted_names_stay_in_comments(tmp_path, field):
    """A robot name or source that would be code if it left its comment: in
    the .cpp it is comment text only (SECURITY.md); identifiers come from the
    name reduced to letters, digits and underscores."""
    import derive
    from derive.emit import write_ikfast
    payload = "x */ int derive_injected(void) { return 1; } /* ??/"
    text = (ref.SHIPPED_ROBOT_DIR / "thesis_arm.yaml").read_text(encoding="utf-8")
    key = f"{field}: "
    lines = [f'{key}"{payload}"' if ln.startswith(key) else ln for ln in text.splitlines()]
    arm = tmp_path / "arm.yaml"
    arm.write_text("\n".join(lines) + "\n", encoding="utf-8")
    cpp = write_ikfast(derive.robot(str(arm)), tmp_path / "out")
    src = cpp.read_text(encoding="utf-8")
    code = [t for t in cbuild.tokenize_c(src) if t.kind != "comment"]
    assert not any(t.text == "derive_injected" for t in code)
    strings = [t.text for t in code if t.kind == "string"]
    assert all(re.fullmatch(r'"[A-Za-z0-9_ :#]*"', s) for s in strings), strings
    assert "??/" not in src and cpp.parent.name.isidentifier()

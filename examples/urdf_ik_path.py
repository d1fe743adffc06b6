"""A real robot's URDF -> generated solver -> IK along a path, branch by branch.

Loads the UR5 of ur_description (as shipped by the ``example-robot-data``
package, or any URDF given with its base and tip links), generates its NumPy
and C solvers with :func:`derive.generate`, then follows a circle of the tool
(radius 0.1 m, constant orientation) and solves each pose with
``ik(pose, seed=previous)``: the valid solutions come nearest-first, so the
first one continues the previous branch.  Writes ``path.csv`` (per step the
target pose x, y, z, qw, qx, qy, qz, then the six joint angles) into the
output directory.

    python examples/urdf_ik_path.py OUT_DIR [ROBOT.urdf BASE TIP]
"""
import importlib.metadata
import importlib.util
import sys
from pathlib import Path

import numpy as np

import derive


def ur5_urdf() -> Path:
    """ur_description's ur5_robot.urdf inside the installed example-robot-data."""
    try:
        files = importlib.metadata.distribution("example-robot-data").files or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    for f in files:
        if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
            return Path(f.locate())
    sys.exit("example-robot-data is not installed: pip install example-robot-data, "
             "or give a URDF: urdf_ik_path.py OUT ROBOT.urdf BASE TIP")


out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/urdf_ik")
urdf, base, tip = (sys.argv[2:5] if len(sys.argv) >= 5 else (ur5_urdf(), "base_link", "tool0"))

# 1. the chain base -> tip of the URDF, and its solvers (the poe IK only, to be quick)
arm = derive.robot(urdf, base=base, tip=tip, name="ur5_urdf")
files = derive.generate(arm, out, forms=["poe"])
print("wrote", *files)
spec = importlib.util.spec_from_file_location(arm.name, files.file(".py"))
ur5 = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ur5)

# 2. a circle of the tool around its pose at q_start
q_start = np.array([0.3, -1.2, 1.4, -1.6, -1.4, 0.2])
start = ur5.fk(q_start)
t = np.linspace(0.0, 2 * np.pi, 61)
path = np.repeat(start[None, :], len(t), axis=0)
path[:, 1] += 0.1 * np.sin(t)
path[:, 2] += 0.1 * (1 - np.cos(t))

# 3. IK at every step, seeded with the previous solution
qs, q = [], q_start
for pose in path:
    sol = ur5.ik(pose, seed=q)
    if not sol.valid[0]:
        sys.exit(f"no solution at {pose}")
    q = sol.q[0]  # valid solutions first, nearest to the seed first
    qs.append(q)
qs = np.array(qs)
moves = np.abs(np.diff(np.vstack([q_start, qs]), axis=0)).max(axis=1)
err = np.abs(ur5.fk(qs)[:, :3] - path[:, :3]).max()
print(f"{len(path)} poses solved; largest joint move between steps {moves.max():.4f} rad; "
      f"largest position error {err:.2e} m")
np.savetxt(out / "path.csv", np.hstack([path, qs]), delimiter=",", fmt="%.17g",
           header="x,y,z,qw,qx,qy,qz,q1,q2,q3,q4,q5,q6")

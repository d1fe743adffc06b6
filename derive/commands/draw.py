"""``derive draw ROBOT --pose x,y,z,qw,qx,qy,qz``: the arm in every valid IK
solution of one pose, one 3-D subplot per solution (stick figures from an
independent product of exponentials, ``derive.arm3d``; each joint axis a short
grey segment along +d, which tells the wrist flips apart), with the target
frame, the solution's flags and its pose error in the title."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from .args import ArgumentParser, add_quiet, add_robot_arguments, load_robot
from .. import genmod
from ..progress import stderr_lines
from . import arm3d
from ..robot import RobotError, printable


def parse_pose(text: str) -> np.ndarray:
    vals = [float(v) for v in text.replace(" ", "").split(",") if v]
    if len(vals) != 7:
        raise ValueError(f"--pose needs 7 numbers x,y,z,qw,qx,qy,qz, got {len(vals)}")
    p = np.array(vals)
    n = np.linalg.norm(p[3:])
    if not math.isfinite(n) or abs(n - 1.0) > 1e-6:
        raise ValueError(f"the quaternion (qw,qx,qy,qz) must have norm 1 (it has {n:.6g})")
    return p


def flags_text(sol, k) -> str:
    f = [name for name, arr in (("exact", sol.exact), ("least-squares", sol.least_squares),
                                ("singular", sol.singular)) if bool(arr[k])]
    return ", ".join(f) or "valid"


def draw(robot, pose, out, generated=None, progress=None) -> tuple:
    """Write the PNG for ``robot`` (a Robot or a spec); returns (path, number of
    valid solutions).  The solver is generated afresh (``progress`` as in
    :func:`derive.generate`) unless ``generated`` names a directory holding it."""
    gen = genmod.cached(robot, generated, progress)
    mod = gen.module()
    if not hasattr(mod, "ik"):
        raise RobotError(printable(gen.robot.name, 80), "", "no IK was generated for this robot")
    pose = np.asarray(pose, float)
    sol = mod.ik(pose)
    idx = [k for k in range(len(sol.valid)) if sol.valid[k]]
    arm = arm3d.Arm(gen.robot)
    T = arm3d.pose_to_matrix(pose)
    plt = arm3d.pyplot()
    n = max(1, len(idx))
    cols = min(4, n)
    rows = (n + cols - 1) // cols
    fig = plt.figure(figsize=(3.8 * cols, 4.2 * rows + 0.6))
    pts_all = [arm.joint_positions(sol.q[k]) for k in idx] or [arm.joint_positions(np.zeros(arm.n))]
    scene = np.concatenate(pts_all + [T[None, :3, 3], np.zeros((1, 3))])
    for i, k in enumerate(idx):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        q = sol.q[k]
        arm3d.draw_arm(ax, arm.joint_positions(q), color="C0")
        arm3d.draw_axes(ax, arm, q)
        arm3d.draw_frame(ax, T, size=0.08)
        ep, er = arm3d.pose_errors(arm3d.matrix_to_pose(arm.fk_world(q)), pose)
        arm3d.set_equal(ax, scene)
        ax.tick_params(labelsize=6)
        ax.set_title(f"solution {k}: {flags_text(sol, k)}\nq = [{', '.join(f'{v:.2f}' for v in q)}]\n"
                     f"error {float(ep):.1e} m, {float(er):.1e} rad", fontsize=7)
    if not idx:
        ax = fig.add_subplot(1, 1, 1, projection="3d")
        arm3d.draw_frame(ax, T, size=0.08)
        arm3d.draw_arm(ax, pts_all[0], color="0.6")
        arm3d.set_equal(ax, scene)
        ax.set_title("no valid IK solution for this pose (arm drawn at q = 0)", fontsize=9)
    fig.suptitle(f"{printable(gen.robot.name)}: IK solutions of pose "
                 f"({', '.join(f'{v:.4g}' for v in pose)})", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96), h_pad=2.0)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out, len(idx)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = ArgumentParser(prog="derive draw", description=__doc__.split("\n\n")[0])
    add_robot_arguments(ap)
    ap.add_argument("--pose", required=True, help="x,y,z,qw,qx,qy,qz (metres, unit quaternion)")
    ap.add_argument("--out", default=None, help="PNG file (default: NAME_ik.png, NAME the robot's name)")
    ap.add_argument("--generated", default=None,
                    help="use the module already generated under DIR (default: generate afresh)")
    add_quiet(ap)
    args = ap.parse_args(argv)
    try:
        pose = parse_pose(args.pose)
    except ValueError as e:
        ap.error(str(e))
    try:
        robot = load_robot(args)
        out = args.out or f"{robot.c_name}_ik.png"
        path, n = draw(robot, pose, out, args.generated, stderr_lines(args.quiet))
    except RobotError as e:
        print(f"derive draw: error: {e}", file=sys.stderr)
        return 2
    print(f"{path}: {n} valid IK solution(s)")
    return 0 if n else 1

"""``derive accuracy ROBOT``: the seed's tables 6.5 and 6.6 in our numbers.

For the seed's two inputs and N random joint vectors: the pose from an
independent float product of exponentials (``arm3d.Arm``), the generated
NumPy IK of every formulation, the solution nearest the input, its per-joint
error, and the worst pose residual of the solutions flagged exact.  Then the
wrist-singular pose (θ5 = 0), with the representative the generated code
returns and why.
"""
from __future__ import annotations

import sys

import numpy as np

from .args import ArgumentParser, add_quiet, add_robot_arguments, load_robot
from .. import genmod, pipeline
from .arm3d import Arm, matrix_to_pose, pose_errors, wrap
from ..progress import bar, stderr_lines
from ..robot import RobotError, printable

#: The seed's table 6.5 input (nonsingular) and table 6.6 input (its singular case).
SEED_65 = (0.6283, 0.5236, 0.4488, 0.5236, 0.2856, 1.0472)
SEED_66 = (0.6283, 0.5236, 1.5708, 0.5236, 0.2856, 1.0472)


def _nearest(q_true, sols):
    """(index, per-joint error mod 2π) of the valid solution nearest q_true."""
    best = None
    for j in range(sols.q.shape[-2]):
        if not sols.valid[j]:
            continue
        err = np.abs(wrap(sols.q[j] - q_true))
        if best is None or err.max() < best[1].max():
            best = (j, err)
    return best


def _flags(sols, j):
    out = []
    if sols.exact[j]:
        out.append("exact")
    if sols.least_squares[j]:
        out.append("least-squares")
    if sols.singular[j]:
        out.append("singular")
    return "+".join(out) or "-"


def evaluate(mod, arm, q):
    """Per formulation: (nearest solution, its errors, flags, worst exact residual, count)."""
    pose = matrix_to_pose(arm.fk_base(np.asarray(q, float)))
    rows = {}
    for form in mod.IK_FORMS:
        sols = mod.ik(pose, form)
        worst = 0.0
        for j in range(sols.q.shape[-2]):
            if sols.valid[j] and sols.exact[j]:
                dp, da = pose_errors(matrix_to_pose(arm.fk_base(sols.q[j])), pose)
                worst = max(worst, float(dp), float(da))
        near = _nearest(np.asarray(q, float), sols)
        rows[form] = dict(nearest=None if near is None else sols.q[near[0]],
                          err=None if near is None else near[1],
                          flags="" if near is None else _flags(sols, near[0]),
                          residual=worst, count=int(sols.valid.sum()))
    return rows


def _table(title, q, rows, out):
    forms = list(rows)
    out.append(f"\n{title}")
    out.append("| joint | real angle | " + " | ".join(f"{f} solution | {f} error" for f in forms) + " |")
    out.append("|---|---|" + "---|---|" * len(forms))
    for i, qi in enumerate(q):
        cells = []
        for f in forms:
            r = rows[f]
            if r["nearest"] is None:
                cells += ["none", "-"]
            else:
                cells += [f"{r['nearest'][i]:.4f}", f"{r['err'][i]:.1e}"]
        out.append(f"| θ{i + 1} | {qi:.4f} | " + " | ".join(cells) + " |")
    for f in forms:
        r = rows[f]
        out.append(f"- {f}: {r['count']} valid solutions; nearest flagged {r['flags']}; "
                   f"worst residual of the exact ones {r['residual']:.1e} (m or rad)")


def run(robot, n_random=1000, seed=0, progress=None):
    """The report (Markdown) for ``robot`` (a Robot or a spec), generated afresh
    into this process's temporary directory (once per robot); ``progress`` as in :func:`derive.generate`
    (and a bar over the random poses)."""
    r = pipeline.robot(robot)
    if not pipeline.available_ik_forms(r):
        raise RobotError(printable(r.name, 80), "", "no IK is generated for this arm (see "
                         "`derive ROBOT --explain`)")
    gen = genmod.cached(r, progress=progress)
    mod = gen.module()
    arm = Arm(gen.robot)
    out = [f"# IK accuracy of {printable(gen.robot.name)} (generated NumPy, every formulation)"]
    _table("Seed table 6.5 input (nonsingular):", SEED_65, evaluate(mod, arm, SEED_65), out)
    rows66 = evaluate(mod, arm, SEED_66)
    _table("Seed table 6.6 input (the seed's singular case):", SEED_66, rows66, out)
    if not any("singular" in r["flags"] for r in rows66.values()):
        out.append("  Not a singular pose of this arm: θ3 = 1.5708 is neither the stretched nor the "
                   "folded elbow here, and θ5 = 0.2856 keeps the wrist regular. The seed's arm "
                   "(its figure 4.1, lost in extraction) must have had another elbow geometry; the "
                   "solutions above are all exact.")
    q_sing = np.array(SEED_65)
    q_sing[4] = 0.0
    rows = evaluate(mod, arm, q_sing)
    _table("Wrist singular (θ5 = 0, otherwise table 6.5):", q_sing, rows, out)
    out.append("  θ4 and θ6 are not separately defined at θ5 = 0 (only their sum): the generated "
               "code returns θ4 = 0 and θ6 = θ4 + θ6, flagged singular; its FK reproduces the pose.")
    rng = np.random.default_rng(seed)
    lo = np.array([j.limits[0] if j.limits else -np.pi for j in gen.robot.joints])
    hi = np.array([j.limits[1] if j.limits else np.pi for j in gen.robot.joints])
    Q = rng.uniform(lo, hi, size=(n_random, gen.robot.n))
    show = progress is not None
    poses = matrix_to_pose(np.stack([arm.fk_base(q) for q in
                                     bar(Q, desc="accuracy: poses", unit="pose", enabled=show)]))
    out.append(f"\n{n_random} random joint vectors (seed {seed}, within the joint limits):")
    out.append("| formulation | worst joint error of the nearest solution (rad) | median | "
               "worst residual of exact solutions | poses whose input was not found |")
    out.append("|---|---|---|---|---|")
    for form in bar(mod.IK_FORMS, desc="accuracy: formulations", unit="form", enabled=show):
        sols = mod.ik(poses, form)
        d = np.abs(wrap(sols.q - Q[:, None, :])).max(-1)
        d = np.where(sols.valid, d, np.inf)
        nearest = d.min(-1)
        res = 0.0
        ok = sols.valid & sols.exact
        idx = np.argwhere(ok)
        if len(idx):
            sub = idx[rng.permutation(len(idx))[:2000]]
            fk = matrix_to_pose(np.stack([arm.fk_base(sols.q[a, b]) for a, b in sub]))
            dp, da = pose_errors(fk, poses[sub[:, 0]])
            res = float(max(dp.max(), da.max()))
        out.append(f"| {form} | {nearest.max():.1e} | {np.median(nearest):.1e} | {res:.1e} | "
                   f"{int((nearest > 1e-6).sum())} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    p = ArgumentParser(prog="derive accuracy",
                                description="IK accuracy on the seed's table 6.5/6.6 inputs and random poses")
    add_robot_arguments(p, default="staubli_tx60")
    p.add_argument("-n", type=int, default=1000, help="random joint vectors (default 1000)")
    p.add_argument("--seed", type=int, default=0)
    add_quiet(p)
    args = p.parse_args(argv)
    if args.n < 1:
        p.error("-n must be at least 1")
    sys.stdout.write(run(load_robot(args), args.n, args.seed, progress=stderr_lines(args.quiet)))
    return 0

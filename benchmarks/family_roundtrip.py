"""The 10⁴-sample round trip of the generated NumPy IK, per arm (one arm per family).

For each robot (a shipped name or a robot file) the generated NumPy module
OUT/<name>/<name>.py is used (derived first with ``python -m derive ROBOT
--out OUT -q`` when it is not there); N random joint vectors (the reference
robot's sample, seed 1) go through the reference FK (tests/reference.py,
written separately from the generator) and the module's batch ik(P, form) for
every formulation.  Prints one markdown row per arm and form: the family, the
poses whose generating q is among the valid solutions (to 1e-6 rad), the
worst such distance, the exact solutions, the worst residual of an exact one
by the reference FK (max entry of the 4x4 difference) and how many exceed
1e-10, and the histogram of exact counts per pose; for a near-ideal arm
with the per-pose fallback to the general 6R method (derive/ik/near.py
FALLBACK_SIGMA_ANGLE, _DISTANCE) one more column: the poses the fallback
solved.  A 6R arm with no closed-form family is the general 6R method's
(family ``general_6r``).

``--derive-args "ARGS"``: more arguments for ``python -m derive`` (e.g.
``"--near-angle-tol 0.01"`` for the tilted UR5 of tests/test_ik_near.py,
``"--method general"``), also used for the family column.

``--misses``: after the rows, one line per pose whose generating q is not
returned (default formulation), classified against the many-start solve of
tests/ik6r_reference.py (600 starts): how many real solutions the arm has
there (beyond MAX_SOLUTIONS: the slots cannot hold them all), whether two of
the module's exact solutions are one (two branches converged to one
solution, another left without a start), the distance from the generating q
to the nearest other real solution (a pair within ~1e-3 rad: a fold, where
Newton converges linearly), the smallest singular value of the arm's
Jacobian at the generating q (translation rows / L; below 0.01, as for a
tenth of the benchmark's random q of the calibrated UR5 and TX60 of
tests/test_ik_near.py: next to a singularity, e.g. θ5 near 0 or π) and θ3,
θ5 of the generating q; then the counts.

``--reference K``: also the first K poses of each 6R arm against the
independent many-start numeric solve of tests/ik6r_reference.py (all K poses
in one batch): the poses where the module's valid, not least-squares
solutions (default formulation) and the reference's are the same set (each
within 1e-6 rad, mod 2π), and the fewest of the reference's starts that
reached one of its solutions (the smallest basin it sampled).

    python benchmarks/family_roundtrip.py OUT ROBOT [ROBOT ...] [--n N] [--reference K] [--misses] [--derive-args "ARGS"]
"""
from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this checkout's derive
sys.path.insert(0, str(ROOT / "tests"))  # the reference FK

Q_TOL = 1e-6
EXACT_TOL = 1e-10


def module_of(robot: str, out: Path, extra=()):
    from derive.loaders import load
    name = load(robot).c_name
    path = out / name / f"{name}.py"
    if not path.is_file():
        subprocess.run([sys.executable, "-m", "derive", robot, "--out", str(out), "-q", *extra], cwd=ROOT,
                       check=True)
    spec = importlib.util.spec_from_file_location(f"_roundtrip_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return name, mod


def same_sets(r, mod, T, k: int) -> tuple:
    """(how many of the first k poses T have the module's valid, not least-squares
    solutions equal to ik6r_reference.solve_many's set, the fewest starts that reached
    one of the reference's solutions)."""
    import ik6r_reference as r6
    axes = np.array([j.axis for j in r.joints])
    points = np.array([j.point for j in r.joints])
    s = mod.ik(__import__("reference").matrix_to_pose(T[:k]))
    same, fewest = 0, r6.STARTS
    for i, (want, hits) in enumerate(r6.solve_many(axes, points, r.M, T[:k], hits=True)):
        got = s.q[i][s.valid[i] & ~s.least_squares[i]]
        same += (all(r6.contains(got, x) for x in want) and all(r6.contains(want, x) for x in got))
        fewest = min([fewest, *hits])
    return same, fewest


def family_of(robot: str, extra=()) -> str:
    """The IK family (or ``general_6r``) that ``python -m derive ROBOT *extra`` plans."""
    import argparse
    from derive.commands.args import add_robot_arguments, load_robot
    from derive.ik.plan import plan_or_general
    p = add_robot_arguments(argparse.ArgumentParser())
    p.add_argument("--method", default="auto")
    a = p.parse_known_args([robot, *extra])[0]
    return "general_6r" if a.method == "general" else plan_or_general(load_robot(a)).family


def _dist(a, b):
    return np.abs(np.remainder(a - b + math.pi, 2 * math.pi) - math.pi).max(axis=-1)


def misses(r, mod, q, T, found) -> list:
    """The lines of ``--misses`` for the poses where ``found`` is False."""
    import ik6r_reference as r6
    axes = np.array([j.axis for j in r.joints])
    points = np.array([j.point for j in r.joints])
    idx = np.where(~found)[0]
    s = mod.ik(__import__("reference").matrix_to_pose(T[idx]))
    lines, kinds = [], {"more real solutions than MAX_SOLUTIONS": 0, "two exact solutions are one": 0,
                        "another real solution within 1e-2 rad": 0,
                        "sigma_min(J) < 0.01 at q (next to a singularity)": 0, "none of these": 0}
    L = max(1e-3, float(np.max(np.linalg.norm(np.vstack([points, r.M[:3, 3]]), axis=1))))
    J = r6._fk_and_jacobian(axes, points, r.M, q[idx])[2]
    J[:, 3:, :] /= L
    smin = np.linalg.svd(J, compute_uv=False)[:, -1]
    for m, i in enumerate(idx):
        sols = r6.solve_all(axes, points, r.M, T[i], starts=600, seed=int(i))
        ex = s.q[m][s.valid[m] & s.exact[m]]
        dup = sum(int(_dist(ex[a], ex[b]) < Q_TOL) for a in range(len(ex)) for b in range(a + 1, len(ex)))
        others = [x for x in sols if _dist(x, q[i]) > Q_TOL]
        near = min((_dist(x, q[i]) for x in others), default=math.inf)
        k = ("more real solutions than MAX_SOLUTIONS" if len(sols) > mod.MAX_SOLUTIONS else
             "two exact solutions are one" if dup else
             "another real solution within 1e-2 rad" if near < 1e-2 else
             "sigma_min(J) < 0.01 at q (next to a singularity)" if smin[m] < 0.01 else "none of these")
        kinds[k] += 1
        lines.append(f"  pose {i}: θ3 {q[i][2]:+.4f}, θ5 {q[i][4]:+.4f}; real solutions {len(sols)} "
                     f"(q among them: {r6.contains(sols, q[i])}), exact returned {len(ex)}, duplicate pairs "
                     f"{dup}, nearest other solution {near:.2g} rad, sigma_min(J) {smin[m]:.2g}: {k}")
    return lines + [f"  {v} {k}" for k, v in kinds.items()]


def roundtrip(robot: str, out: Path, n: int, k: int = 0, extra=(), show_misses=False) -> list:
    import reference as ref
    name, mod = module_of(robot, out, extra)
    family = family_of(robot, extra)
    r = ref.load_robot(robot)
    q = r.sample(n, 1)
    T = r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    rows = []
    fallback = hasattr(mod, "_fallback")  # a near-ideal arm with the per-pose fallback
    if fallback:  # count the poses the fallback's general method solves (its solve_batch rows)
        solve, redone = mod.solve_batch, []
        mod.solve_batch = lambda C, Qv, *a: (redone.append(len(Qv)), solve(C, Qv, *a))[1]
    for form in mod.IK_FORMS:
        if fallback:
            redone.clear()
        s = mod.ik(P, form)
        d = np.abs(np.remainder(s.q - q[:, None, :] + math.pi, 2 * math.pi) - math.pi).max(axis=-1)
        d = np.where(s.valid, d, np.inf).min(axis=-1)
        ex = s.valid & s.exact
        idx = np.argwhere(ex)
        err = np.abs(r.fk_matrix(s.q[idx[:, 0], idx[:, 1]]) - T[idx[:, 0]]).max(axis=(1, 2))
        hist = np.bincount(ex.sum(axis=-1), minlength=mod.MAX_SOLUTIONS + 1).tolist()
        rows.append(f"| {name} | {family} | {form} | {int((d <= Q_TOL).sum())}/{n} | {d.max():.1e} | "
                    f"{len(err)} | {err.max():.1e} | {int((err > EXACT_TOL).sum())} | {hist} |"
                    + (f" {sum(redone)}/{n} |" if fallback else " |"))
        if show_misses and form == mod.DEFAULT_IK_FORM:
            miss_lines = misses(r, mod, q, T, d <= Q_TOL)
    if show_misses:
        rows += miss_lines
    if k and len(r.joints) == 6:
        same, fewest = same_sets(r, mod, T, k)
        rows.append(f"| {name} | {family} | {mod.DEFAULT_IK_FORM} | solution sets equal to "
                    f"tests/ik6r_reference.py on {same}/{k} poses (fewest starts reaching a solution: "
                    f"{fewest} of {__import__('ik6r_reference').STARTS}) | | | | | | |")
    return rows


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    n = 10_000
    if "--n" in args:
        i = args.index("--n")
        n = int(args[i + 1])
        del args[i:i + 2]
    k = 0
    if "--reference" in args:
        i = args.index("--reference")
        k = int(args[i + 1])
        del args[i:i + 2]
    show = "--misses" in args
    if show:
        args.remove("--misses")
    extra = []
    if "--derive-args" in args:
        i = args.index("--derive-args")
        extra = args[i + 1].split()
        del args[i:i + 2]
    if len(args) < 2:
        print(__doc__)
        return 2
    out = Path(args[0]).resolve()
    print("| arm | family | form | generating q found | worst distance (rad) | exact solutions | "
          "worst exact residual | > 1e-10 | exact solutions per pose (0..MAX_SOLUTIONS) | poses solved by the fallback |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for robot in args[1:]:
        for row in roundtrip(robot, out, n, k, extra, show):
            print(row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

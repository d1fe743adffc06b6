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
1e-10, and the histogram of exact counts per pose.  A 6R arm with no
closed-form family is the general 6R method's (family ``general_6r``).

``--reference K``: also the first K poses of each 6R arm against the
independent many-start numeric solve of tests/ik6r_reference.py (all K poses
in one batch): the poses where the module's valid, not least-squares
solutions (default formulation) and the reference's are the same set (each
within 1e-6 rad, mod 2π), and the fewest of the reference's starts that
reached one of its solutions (the smallest basin it sampled).

    python benchmarks/family_roundtrip.py OUT ROBOT [ROBOT ...] [--n N] [--reference K]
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


def module_of(robot: str, out: Path):
    from derive.loaders import load
    name = load(robot).c_name
    path = out / name / f"{name}.py"
    if not path.is_file():
        subprocess.run([sys.executable, "-m", "derive", robot, "--out", str(out), "-q"], cwd=ROOT, check=True)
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


def roundtrip(robot: str, out: Path, n: int, k: int = 0) -> list:
    import reference as ref
    from derive.ik.plan import plan_or_general
    from derive.loaders import load
    name, mod = module_of(robot, out)
    family = plan_or_general(load(robot)).family
    r = ref.load_robot(robot)
    q = r.sample(n, 1)
    T = r.fk_matrix(q)
    P = ref.matrix_to_pose(T)
    rows = []
    for form in mod.IK_FORMS:
        s = mod.ik(P, form)
        d = np.abs(np.remainder(s.q - q[:, None, :] + math.pi, 2 * math.pi) - math.pi).max(axis=-1)
        d = np.where(s.valid, d, np.inf).min(axis=-1)
        ex = s.valid & s.exact
        idx = np.argwhere(ex)
        err = np.abs(r.fk_matrix(s.q[idx[:, 0], idx[:, 1]]) - T[idx[:, 0]]).max(axis=(1, 2))
        hist = np.bincount(ex.sum(axis=-1), minlength=mod.MAX_SOLUTIONS + 1).tolist()
        rows.append(f"| {name} | {family} | {form} | {int((d <= Q_TOL).sum())}/{n} | {d.max():.1e} | "
                    f"{len(err)} | {err.max():.1e} | {int((err > EXACT_TOL).sum())} | {hist} |")
    if k and len(r.joints) == 6:
        same, fewest = same_sets(r, mod, T, k)
        rows.append(f"| {name} | {family} | {mod.DEFAULT_IK_FORM} | solution sets equal to "
                    f"tests/ik6r_reference.py on {same}/{k} poses (fewest starts reaching a solution: "
                    f"{fewest} of {__import__('ik6r_reference').STARTS}) | | | | | |")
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
    if len(args) < 2:
        print(__doc__)
        return 2
    out = Path(args[0]).resolve()
    print("| arm | family | form | generating q found | worst distance (rad) | exact solutions | "
          "worst exact residual | > 1e-10 | exact solutions per pose (0..MAX_SOLUTIONS) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for robot in args[1:]:
        for row in roundtrip(robot, out, n, k):
            print(row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The four FK formulations' operation counts for an arm described in Python.

The arm below is a KUKA-like 6R arm (shoulder offset a1, elbow offset a2,
spherical wrist), written as screw axes at q = 0 with
:func:`derive.robot_from_axes`; change the axes, points and lengths to
describe yours.  Derives the FK in every formulation, prints their counts
side by side, and generates the NumPy and C code (FK only) into the output
directory, so that the counts can be checked against the emitted C.

    python examples/compare_formulations.py [OUT_DIR]   (default out/...)
"""
import sys
from pathlib import Path

import derive

NAME = "kuka_like"
LENGTHS = {"h": 0.4, "a1": 0.025, "l1": 0.455, "a2": 0.035, "l2": 0.42, "t": 0.08}
AXES = [(0, 0, -1), (0, 1, 0), (0, 1, 0), (-1, 0, 0), (0, 1, 0), (-1, 0, 0)]
POINTS = [(0, 0, 0), ("a1", 0, "h"), ("a1", 0, "h + l1"), (0, 0, "h + l1 + a2"),
          ("a1 + l2", 0, "h + l1 + a2"), ("a1 + l2", 0, "h + l1 + a2")]
HOME = ("a1 + l2 + t", 0, "h + l1 + a2")


def main(out: Path) -> None:
    arm = derive.robot_from_axes(NAME, AXES, POINTS, HOME, parameters=LENGTHS)
    forms = derive.pipeline.available_fk_forms(arm)
    print(f"{arm.name}: FK operation counts")
    print(f"{'form':<11} {'mul':>4} {'add':>4} {'neg':>4} {'div':>4} {'sqrt':>4} {'trig':>4}")
    for form in forms:
        c = derive.fk(arm, form).counts
        print(f"{form:<11} {c.mul:>4} {c.add:>4} {c.neg:>4} {c.div:>4} {c.sqrt:>4} {c.trig:>4}")
    files = derive.generate(arm, out, ik=False, command=["python", "examples/compare_formulations.py"])
    print("wrote", *files)


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "out/formulations"))

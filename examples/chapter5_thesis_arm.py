"""The seed's chapter 5 step by step: the thesis arm with symbolic link lengths.

Derives the forward kinematics of ``thesis_arm`` (spherical wrist, link
lengths l0, l1, l2 kept as symbols), prints the dual-quaternion pose as sympy
expressions and as LaTeX, and the operation counts of every formulation side
by side.  Writes ``pose_dualquat.txt`` (one sympy expression per line: x, y,
z, qw, qx, qy, qz), ``fk_dualquat.tex`` and the generated symbolic solvers
(``thesis_arm/``) into the output directory.

    python examples/chapter5_thesis_arm.py [OUT_DIR]   (default out/...)
"""
import sys
from pathlib import Path

import sympy as sp

import derive

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/chapter5")
out.mkdir(parents=True, exist_ok=True)

# 1. the arm: joints as screw axes, link lengths as parameters l0, l1, l2
arm = derive.robot("thesis_arm")
print(f"{arm.name}: {arm.n} joints, parameters "
      + ", ".join(f"{s} = {v}" for s, v in arm.parameters))

# 2. the dual-quaternion FK with the lengths kept as symbols (seed 5.8.1)
d = derive.fk(arm, "dualquat", symbolic=True)
print("joint symbols:", d.q, " length symbols:", d.parameters)
for label, e in zip(("x", "y", "z", "qw", "qx", "qy", "qz"), d.pose):
    print(f"{label} = {e}")
(out / "pose_dualquat.txt").write_text("".join(f"{sp.sstr(e)}\n" for e in d.pose))

# 3. the same as LaTeX: the chain, its factors and the pose, as --emit latex typesets them
tex = d.latex()
print(tex)
(out / "fk_dualquat.tex").write_text(tex)

# 4. operation counts of each formulation, symbolic and numeric lengths; the
#    symbolic ones from the generated files (out/thesis_arm/thesis_arm.py, .h,
#    .c: the functions take the lengths as arguments)
files = derive.generate(arm, out, symbolic=True, ik=False)
rows = [(form, "symbolic", files.counts[f"fk_{form}"]) for form in files.fk_forms]
rows += [(form, "numeric", derive.fk(arm, form).counts) for form in derive.FK_FORMS]
rows.sort(key=lambda row: derive.FK_FORMS.index(row[0]))  # dh: numeric only (derived table)
print(f"{'form':<11} {'lengths':<9} {'mul':>4} {'add':>4} {'neg':>4} {'div':>4} {'sqrt':>4} {'trig':>4}")
for form, kind, c in rows:
    print(f"{form:<11} {kind:<9} {c.mul:>4} {c.add:>4} {c.neg:>4} {c.div:>4} {c.sqrt:>4} {c.trig:>4}")

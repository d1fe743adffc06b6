"""Which 6-joint chains of example-robot-data get IK from derive.

Every URDF under example-robot-data's robots/ (pip install example-robot-data),
every chain from the root link to a leaf with exactly six movable joints
(revolute, continuous, prismatic; chains with the same movable joints counted
once, the tip taken as the link of the sixth joint's child), planned with
derive.ik.plan.plan (loaded as ``derive ARM.urdf --base ROOT --tip TIP``
does).  Prints one line per chain: the family and the formulations with a
generated IK (derive.ik.derive_ik.available_ik_forms; none: the numeric plan
only), or the reason no family applies (the planner's message).

    python benchmarks/erd_chains.py [--verbose]
"""
from __future__ import annotations

import sys
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # this checkout's derive

MOVABLE = ("revolute", "continuous", "prismatic")


def robots_dir() -> Path:
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"


def chains(urdf: Path):
    """(root, tip) for every root-to-leaf chain with exactly six movable joints."""
    tree = ET.parse(urdf).getroot()
    kids = {}
    parents = set()
    for j in tree.iter("joint"):
        par, ch = j.find("parent"), j.find("child")
        if par is None or ch is None:
            continue
        kids.setdefault(par.get("link"), []).append((j.get("type"), ch.get("link")))
        parents.add(ch.get("link"))
    links = {l.get("name") for l in tree.iter("link")}
    roots = [l for l in links if l not in parents]
    seen, out = set(), []

    def walk(link, moved, root):
        ch = kids.get(link, [])
        if not ch:
            if len(moved) == 6:
                key = tuple(m for m, _ in moved)
                if key not in seen:
                    seen.add(key)
                    out.append((root, moved[-1][1]))
            return
        for typ, c in ch:
            walk(c, moved + [(c, c)] if typ in MOVABLE else moved, root)

    for r in sorted(roots):
        walk(r, [], r)
    return out


def main(argv=None) -> int:
    from derive.ik.derive_ik import available_ik_forms
    from derive.ik.plan import plan
    from derive.loaders import load
    verbose = "--verbose" in (argv or sys.argv[1:])
    base = robots_dir()
    if not base.is_dir():
        print(f"example-robot-data not installed ({base})")
        return 1
    ok = total = gen = 0
    fails = []
    for urdf in sorted(base.rglob("*.urdf")):
        for root, tip in chains(urdf):
            total += 1
            name = f"{urdf.relative_to(base)} {root} -> {tip}"
            try:
                robot = load(str(urdf), base=root, tip=tip)
                pl = plan(robot)
            except Exception as exc:  # noqa: BLE001  every failure is a line of the report
                fails.append((name, f"{type(exc).__name__}: {str(exc).splitlines()[0]}"))
                continue
            ok += 1
            forms = available_ik_forms(robot)
            gen += bool(forms)
            if verbose:
                print(f"IK  {name}: {pl.family}" + (" (near-ideal)" if pl.idealisation is not None else "")
                      + f"; generated: {', '.join(forms) or 'none (numeric plan only)'}")
    for name, why in fails:
        print(f"no IK  {name}: {why[:400]}")
    print(f"{ok} of {total} six-joint chains get an IK plan, {gen} of them generated IK code")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Loaders: robot file (YAML), D-H table (YAML with a ``dh`` section), URDF -> Robot."""
from pathlib import Path

from ..robot import RobotError

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "robots"


def shipped_names():
    return sorted(p.stem for p in SHIPPED_DIR.glob("*.yaml"))


def load(spec: str, base: str = None, tip: str = None, name: str = None):
    """A Robot from a shipped name or a path (.yaml/.yml robot or D-H file, .urdf).

    A URDF needs ``base`` and ``tip`` (there is no default chain); without
    ``name`` its robot is called ``<robot name>_<tip>`` (:func:`chain_name`),
    so that two chains of one file (Baxter's left and right arm) get two
    names, two output directories and two sets of C symbols."""
    spec = str(spec)
    p = Path(spec)
    if not p.exists() and (SHIPPED_DIR / f"{spec}.yaml").exists():
        p = SHIPPED_DIR / f"{spec}.yaml"
    if not p.exists():
        raise RobotError(spec, "", "no such file, and not a shipped robot "
                         f"(shipped: {', '.join(shipped_names())})")
    if p.suffix.lower() == ".urdf":
        from .urdf import load_urdf
        if not base or not tip:
            raise RobotError(str(p), "", "a URDF needs --base and --tip link names")
        robot = load_urdf(p, base, tip, name=name)
        if not name:
            from dataclasses import replace
            from ..robot import validate
            robot = validate(replace(robot, name=chain_name(robot.name, tip)))
    elif p.suffix.lower() in (".yaml", ".yml"):
        from .yaml_file import load_yaml
        robot = load_yaml(p)
    else:
        raise RobotError(str(p), "", f"unknown file type {p.suffix!r} (expected .yaml, .yml or .urdf)")
    from dataclasses import replace
    if name and p.suffix.lower() != ".urdf":  # a URDF takes it above; a robot or D-H file is renamed here
        from ..robot import validate
        robot = validate(replace(robot, name=name))
    args = [spec]
    for opt, v in (("--base", base), ("--tip", tip), ("--name", name)):
        if v:
            args += [opt, v]
    return with_dh(replace(robot, load_args=tuple(args)))


def chain_name(robot_name: str, tip: str) -> str:
    """``<robot>_<tip>``, the default name of a URDF chain; when that is longer
    than a name may be, the robot name cut short and a checksum of the tip
    link (still one name per chain, at most MAX_NAME characters)."""
    import zlib
    from ..robot import MAX_NAME
    name = f"{robot_name}_{tip}"
    if len(name) <= MAX_NAME:
        return name
    return f"{robot_name[:MAX_NAME - 9]}_{zlib.crc32(tip.encode('utf-8')):08x}"


def with_dh(robot):
    """The robot with a D-H table: the one it was given, or one derived from its
    screw axes (checked against them), so the dh formulation applies."""
    if robot.dh is not None:
        return robot
    from dataclasses import replace
    from .dh import dh_from_screws
    table = dh_from_screws(robot)
    return robot if table is None else replace(robot, dh=table)

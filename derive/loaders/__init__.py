"""Loaders: robot file (YAML), D-H table (YAML with a ``dh`` section), URDF -> Robot."""
from pathlib import Path

from ..robot import RobotError

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "robots"


def read_input(path: Path, src: str, max_bytes: int, what: str) -> bytes:
    """The bytes of an input file, at most ``max_bytes``, with one-line errors
    for what the file system says (``what`` names the kind of file expected)."""
    try:
        if path.is_dir():
            raise RobotError(src, "", f"is a directory, not {what}")
        size = path.stat().st_size
        if size > max_bytes:
            raise RobotError(src, "", f"file is {size} bytes (at most {max_bytes})")
        return path.read_bytes()
    except OSError as e:
        raise RobotError(src, "", f"cannot read file ({e.strerror or e})")


def shipped_names():
    return sorted(p.stem for p in SHIPPED_DIR.glob("*.yaml"))


def load(spec: str, base: str = None, tip: str = None, name: str = None,
         exact_geometry: bool = False):
    """A Robot from a shipped name or a path (.yaml/.yml robot or D-H file, .urdf),
    its round-off snapped by the geometry cleaner (derive/geometry.py) unless
    ``exact_geometry``."""
    from .. import geometry
    tol = None if exact_geometry else geometry.ANGLE_TOL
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
        robot = load_urdf(p, base, tip, name=name, angle_tol=tol)
    elif p.suffix.lower() in (".yaml", ".yml"):
        from .yaml_file import load_yaml
        robot = load_yaml(p)
    else:
        raise RobotError(str(p), "", f"unknown file type {p.suffix!r} (expected .yaml, .yml or .urdf)")
    if name:  # a URDF takes it above; a robot or D-H file is renamed here
        from dataclasses import replace
        from ..robot import validate
        robot = validate(replace(robot, name=name))
    if not exact_geometry:
        robot = geometry.clean(robot, tol)
    return with_dh(robot)


def with_dh(robot):
    """The robot with a D-H table: the one it was given, or one derived from its
    screw axes (checked against them), so the dh formulation applies."""
    if robot.dh is not None:
        return robot
    from dataclasses import replace
    from .dh import dh_from_screws
    table = dh_from_screws(robot)
    return robot if table is None else replace(robot, dh=table)

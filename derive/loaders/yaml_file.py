"""Robot files (YAML): screw axes (``joints``) or a D-H table (``dh``).

Schema of a screw-axis file (the one of ``shared/robots/*.yaml``)::

    name: my_arm
    source: where the numbers come from
    parameters: {l0: 0.375, l1: 0.29}      # optional; names usable in values
    joints:
      - {name: j1, type: revolute, axis: [0, 0, 1], point: [0, 0, l0], limits: [-3.14, 3.14]}
    home: {position: [l1, 0, l0], orientation: [1, 0, 0, 0]}   # w, x, y, z

A D-H file has ``dh`` instead of ``joints`` and ``home`` (see ``loaders/dh.py``).
"""
from __future__ import annotations

import keyword
import math
import re
from pathlib import Path

import sympy as sp
import yaml

from ..robot import (JOINT_TYPES, QUAT_NORM_TOL, Joint, Robot, RobotError, as_expr,
                     exact_number, check_finite, normalise_axis, number_problem, printable, validate)
from .common import HOME_KEYS, check_keys, read_input
from .expr import RESERVED as _EXPR_NAMES, parse_expression

#: Largest robot file read (bytes): real robot files are a few kilobytes.
MAX_FILE_BYTES = 1 << 20

#: A parameter name: an identifier of ASCII letters, digits and underscores.
_PARAM_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")
#: Names of the generated code's temporaries and inputs (t0, c1, s1, q1, p0, m0, ...).
_GENERATED_RE = re.compile(r"(?:v|t|u|w|s|c|sh|ch|hq|cs|q|p|m|g)\d.*")
#: Names the generated NumPy and C code, Python or C99 already use.
_C_WORDS = """auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct switch typedef
union unsigned void volatile while _Bool _Complex _Imaginary bool true false NULL size_t
main errno""".split()
_LIBM = """acos asin atan atan2 cos sin tan cosh sinh tanh exp log log10 pow sqrt ceil floor fabs
fmod copysign fmax fmin hypot round trunc nan isnan isinf isfinite signbit cbrt""".split()
_CODE_NAMES = """q p pose m out np math collections flags n bad ok fl qs form forms seed free
within_limits valid exact least_squares singular px py pz qw qx qy qz derive abs float int
object len range min max sum type print fk ik fk_matrix pose_to_matrix matrix_to_pose
IKSolutions batch ndim shape R det finite i orth rejected row what wrong keepdims axis
dtype""".split()
#: Module-level constants of the generated NumPy module (N_JOINTS, IK_FORMS, ...).
_CONSTANT_RE = re.compile(r"[A-Z][A-Z0-9]*_[A-Z0-9_]*|FORMS|PARAMETERS|LIMITS")
RESERVED_PARAMETER_NAMES = frozenset(keyword.kwlist) | frozenset(keyword.softkwlist) \
    | frozenset(_C_WORDS) | frozenset(_LIBM) | frozenset(_CODE_NAMES) | _EXPR_NAMES

#: Known keys of a robot file, by section (a typo is an error naming the nearest key).
TOP_KEYS = ("name", "source", "parameters", "joints", "home", "dh")
JOINT_KEYS = ("name", "type", "axis", "point", "limits")


def check_parameter_name(name, source: str) -> str:
    where = f"parameters.{printable(name, 40)}"
    if not isinstance(name, str) or not _PARAM_RE.fullmatch(name):
        raise RobotError(source, where, "a parameter name must be a letter followed by at most 31 "
                                        "letters, digits or underscores (ASCII)")
    if name in RESERVED_PARAMETER_NAMES or _GENERATED_RE.fullmatch(name) or _CONSTANT_RE.fullmatch(name):
        raise RobotError(source, where, f"the name {name!r} is taken by the generated code, "
                                        "Python, C or the expression syntax; rename the parameter")
    return name


class ValueParser:
    """Numbers and expressions in parameter names, with errors that say where."""

    def __init__(self, source: str, parameters: dict):
        self.source = source
        for name in parameters:
            check_parameter_name(name, source)
        self.symbols = {name: sp.Symbol(name, real=True) for name in parameters}
        self.values = {}
        for name, v in parameters.items():
            where = f"parameters.{name}"
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise RobotError(source, where, f"parameter value must be a number, got "
                                                f"{printable(repr(v), 60)}")
            problem = number_problem(_float(v), repr(v))
            if problem:
                raise RobotError(source, where, f"parameter value: {problem}")
            self.values[self.symbols[name]] = exact_number(v)

    def value(self, v, where: str) -> sp.Expr:
        if isinstance(v, bool):
            raise RobotError(self.source, where, f"expected a number, got {v!r}")
        if isinstance(v, sp.Expr):
            return v
        if isinstance(v, (int, float)):
            problem = number_problem(_float(v), repr(v))
            if problem:
                raise RobotError(self.source, where, problem)
            return exact_number(v)
        if isinstance(v, str):
            e = parse_expression(v, self.symbols, self.values, self.source, where)
            check_finite(e, self.values, self.source, where)
            return e
        raise RobotError(self.source, where, f"expected a number or an expression, got "
                                             f"{printable(repr(v), 60)}")

    def vector(self, v, n: int, where: str) -> tuple:
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise RobotError(self.source, where, f"expected a list of {n} numbers, got "
                                                 f"{printable(repr(v), 60)}")
        return tuple(self.value(x, f"{where}[{i}]") for i, x in enumerate(v))

    def number(self, v, where: str) -> float:
        return check_finite(self.value(v, where), self.values, self.source, where)


def _float(v) -> float:
    try:
        return float(v)
    except OverflowError:  # an int beyond the float range
        return math.inf if v > 0 else -math.inf


def _require(d: dict, key: str, source: str, where: str):
    if not isinstance(d, dict):
        raise RobotError(source, where, f"expected a mapping, got {d!r}")
    if key not in d:
        raise RobotError(source, where, f"missing field {key!r}")
    return d[key]


def load_yaml(path) -> Robot:
    path = Path(path)
    src = str(path)
    text = read_text(path, src)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise RobotError(src, "", f"not valid YAML: {str(e).splitlines()[0]}")
    except RecursionError:
        raise RobotError(src, "", "not valid YAML: nested too deeply")
    return robot_from_mapping(data, src, path.stem)


def robot_from_mapping(data, src: str, default_name: str) -> Robot:
    """A Robot from the parsed contents of a robot or D-H file (the mapping
    ``yaml.safe_load`` returns), checked as the file would be; ``src`` names
    the input in messages."""
    if not isinstance(data, dict):
        raise RobotError(src, "", "expected a mapping at the top level")
    check_keys(data, TOP_KEYS, src, "")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise RobotError(src, "name", f"name must be a non-empty string, got {printable(repr(name), 60)}")
    source = data.get("source", "")
    if not isinstance(source, (str, int, float)) or isinstance(source, bool):
        raise RobotError(src, "source", "source must be text")
    source = str(source)
    params = data.get("parameters") or {}
    if not isinstance(params, dict):
        raise RobotError(src, "parameters", "expected a mapping of name: value")
    vp = ValueParser(src, params)
    parameters = tuple((vp.symbols[k], vp.values[vp.symbols[k]]) for k in params)
    if "dh" in data:
        from .dh import robot_from_dh
        for k in ("joints", "home"):
            if k in data:
                raise RobotError(src, k, f"a D-H file describes the arm in 'dh'; remove {k!r}")
        return robot_from_dh(data["dh"], vp, name=name, source=source,
                             parameters=parameters, origin=src)
    joints_data = _require(data, "joints", src, "")
    if not isinstance(joints_data, list) or not joints_data:
        raise RobotError(src, "joints", "expected a non-empty list of joints")
    joints = []
    for i, jd in enumerate(joints_data, 1):
        jname = jd.get("name", f"joint_{i}") if isinstance(jd, dict) else f"joint_{i}"
        if not isinstance(jname, (str, int)) or isinstance(jname, bool):
            raise RobotError(src, f"joint {i}", "a joint name must be text")
        jname = str(jname)
        where = f"joint {i} ({jname})"
        if isinstance(jd, dict):
            check_keys(jd, JOINT_KEYS, src, where)
        jtype = _require(jd, "type", src, where)
        if not isinstance(jtype, str) or jtype not in JOINT_TYPES:
            raise RobotError(src, where, f"unknown joint type {printable(repr(jtype), 40)} "
                                         f"(expected one of {', '.join(JOINT_TYPES)})")
        axis = vp.vector(_require(jd, "axis", src, where), 3, where + " axis")
        axis = normalise_axis(axis, vp.values, src, where)
        point = vp.vector(_require(jd, "point", src, where), 3, where + " point")
        limits = None
        if jd.get("limits") is not None:
            lv = jd["limits"]
            if not isinstance(lv, (list, tuple)) or len(lv) != 2:
                raise RobotError(src, where, f"limits must be [lower, upper], got {printable(repr(lv), 60)}")
            limits = tuple(vp.number(x, f"{where} limits[{k}]") for k, x in enumerate(lv))
        joints.append(Joint(name=str(jname), type=jtype, axis=axis, point=point, limits=limits))
    home = _require(data, "home", src, "")
    if not isinstance(home, dict):
        raise RobotError(src, "home", "expected {position: [x, y, z], orientation: [w, x, y, z]}")
    check_keys(home, HOME_KEYS, src, "home")
    position = vp.vector(_require(home, "position", src, "home"), 3, "home.position")
    orientation = vp.vector(home.get("orientation", [1, 0, 0, 0]), 4, "home.orientation")
    qn = math.sqrt(sum(vp.number(c, "home.orientation") ** 2 for c in orientation))
    if abs(qn - 1) > QUAT_NORM_TOL:
        raise RobotError(src, "home.orientation",
                         f"quaternion (w, x, y, z) norm is {qn:.9g}, not 1 (tolerance {QUAT_NORM_TOL:g})")
    if sum(c * c for c in orientation) != 1 and not any(as_expr(c).free_symbols for c in orientation):
        orientation = tuple(exact_number(float(c) / qn) for c in orientation)
    robot = Robot(name=name, source=source, joints=tuple(joints),
                  home_position=position, home_orientation=orientation,
                  parameters=parameters, origin=src)
    return validate(robot)


def read_text(path: Path, src: str) -> str:
    """The file's text (UTF-8), with one-line errors for what the file system says."""
    data = read_input(path, src, MAX_FILE_BYTES, "a robot file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise RobotError(src, "", f"not UTF-8 text (byte {e.start})")

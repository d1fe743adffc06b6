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

import math
from pathlib import Path

import sympy as sp
import yaml

from ..robot import (JOINT_TYPES, QUAT_NORM_TOL, Joint, Robot, RobotError, exact_number,
                     check_finite, normalise_axis, validate)

_ALLOWED_FUNCS = {"pi": sp.pi, "sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos}


class ValueParser:
    """Numbers and expressions in parameter names, with errors that say where."""

    def __init__(self, source: str, parameters: dict):
        self.source = source
        self.symbols = {name: sp.Symbol(name, real=True) for name in parameters}
        self.values = {}
        for name, v in parameters.items():
            where = f"parameters.{name}"
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise RobotError(source, where, f"parameter value must be a number, got {v!r}")
            if not math.isfinite(float(v)):
                raise RobotError(source, where, f"parameter value {v!r} is not finite")
            self.values[self.symbols[name]] = exact_number(v)

    def value(self, v, where: str) -> sp.Expr:
        if isinstance(v, bool):
            raise RobotError(self.source, where, f"expected a number, got {v!r}")
        if isinstance(v, sp.Expr):
            return v
        if isinstance(v, (int, float)):
            try:
                return exact_number(v)
            except ValueError as e:
                raise RobotError(self.source, where, str(e))
        if isinstance(v, str):
            local = dict(_ALLOWED_FUNCS)
            local.update(self.symbols)
            try:
                e = sp.sympify(v, locals=local, rational=True)
            except Exception as exc:  # sympify raises many kinds on bad text
                raise RobotError(self.source, where, f"cannot parse {v!r} ({type(exc).__name__})")
            unknown = sorted(str(s) for s in e.free_symbols if s not in self.values)
            if unknown:
                known = ", ".join(sorted(str(s) for s in self.symbols)) or "none"
                raise RobotError(self.source, where,
                                 f"unknown symbol {', '.join(unknown)} in {v!r} (parameters: {known})")
            check_finite(e, self.values, self.source, where)
            return e
        raise RobotError(self.source, where, f"expected a number or an expression, got {v!r}")

    def vector(self, v, n: int, where: str) -> tuple:
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise RobotError(self.source, where, f"expected a list of {n} numbers, got {v!r}")
        return tuple(self.value(x, f"{where}[{i}]") for i, x in enumerate(v))

    def number(self, v, where: str) -> float:
        return check_finite(self.value(v, where), self.values, self.source, where)


def _require(d: dict, key: str, source: str, where: str):
    if not isinstance(d, dict):
        raise RobotError(source, where, f"expected a mapping, got {d!r}")
    if key not in d:
        raise RobotError(source, where, f"missing field {key!r}")
    return d[key]


def load_yaml(path) -> Robot:
    path = Path(path)
    src = str(path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise RobotError(src, "", f"not valid YAML: {str(e).splitlines()[0]}")
    if not isinstance(data, dict):
        raise RobotError(src, "", "expected a mapping at the top level")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise RobotError(src, "name", f"name must be a non-empty string, got {name!r}")
    params = data.get("parameters") or {}
    if not isinstance(params, dict):
        raise RobotError(src, "parameters", "expected a mapping of name: value")
    vp = ValueParser(src, params)
    parameters = tuple((vp.symbols[k], vp.values[vp.symbols[k]]) for k in params)
    if "dh" in data:
        from .dh import robot_from_dh
        return robot_from_dh(data["dh"], vp, name=name, source=str(data.get("source", "")),
                             parameters=parameters, origin=src)
    joints_data = _require(data, "joints", src, "")
    if not isinstance(joints_data, list) or not joints_data:
        raise RobotError(src, "joints", "expected a non-empty list of joints")
    joints = []
    for i, jd in enumerate(joints_data, 1):
        jname = jd.get("name", f"joint_{i}") if isinstance(jd, dict) else f"joint_{i}"
        where = f"joint {i} ({jname})"
        jtype = _require(jd, "type", src, where)
        if jtype not in JOINT_TYPES:
            raise RobotError(src, where, f"unknown joint type {jtype!r} (expected one of {', '.join(JOINT_TYPES)})")
        axis = vp.vector(_require(jd, "axis", src, where), 3, where + " axis")
        axis = normalise_axis(axis, vp.values, src, where)
        point = vp.vector(_require(jd, "point", src, where), 3, where + " point")
        limits = None
        if jd.get("limits") is not None:
            lv = jd["limits"]
            if not isinstance(lv, (list, tuple)) or len(lv) != 2:
                raise RobotError(src, where, f"limits must be [lower, upper], got {lv!r}")
            limits = tuple(vp.number(x, where + " limits") for x in lv)
        joints.append(Joint(name=str(jname), type=jtype, axis=axis, point=point, limits=limits))
    home = _require(data, "home", src, "")
    position = vp.vector(_require(home, "position", src, "home"), 3, "home.position")
    orientation = vp.vector(home.get("orientation", [1, 0, 0, 0]), 4, "home.orientation")
    qn = math.sqrt(sum(vp.number(c, "home.orientation") ** 2 for c in orientation))
    if abs(qn - 1) > QUAT_NORM_TOL:
        raise RobotError(src, "home.orientation",
                         f"quaternion (w, x, y, z) norm is {qn:.9g}, not 1 (tolerance {QUAT_NORM_TOL:g})")
    if sum(c * c for c in orientation) != 1 and not any(sp.sympify(c).free_symbols for c in orientation):
        orientation = tuple(exact_number(float(c) / qn) for c in orientation)
    robot = Robot(name=name, source=str(data.get("source", "")), joints=tuple(joints),
                  home_position=position, home_orientation=orientation,
                  parameters=parameters, origin=src)
    return validate(robot)

"""URDF -> Robot: the serial chain between two named links, as screw axes.

Semantics (CONVENTIONS.md)::

    T_parent_child(q) = Trans(xyz) · Rz(yaw) Ry(pitch) Rx(roll) · Motion(axis, q)

with ``<origin xyz="x y z" rpy="roll pitch yaw"/>`` (missing origin = identity,
missing xyz / rpy = zeros) and ``<axis xyz="..."/>`` in the joint (child) frame,
default ``1 0 0``, normalised on import.  The chain is walked from link ``base``
to link ``tip`` along parent -> child joints; fixed joints only change the
accumulated transform.  Each moving joint becomes a :class:`Joint` whose axis is
its URDF axis rotated into the base frame at q = 0 and whose point is the origin
of its joint frame.  The home pose is the tip link frame at q = 0.

Everything is computed in float64 and converted with :func:`exact_number`
(snaps values within 1e-12 of 0 / ±1, keeps the rest as exact decimals).
Only the standard library XML parser is used.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..robot import (PRISMATIC, REVOLUTE, Joint, Robot, RobotError, exact_number, number_problem,
                     normalise_axis, validate)

#: Largest URDF read (bytes); a URDF with meshes referenced by name is rarely over 1 MB.
MAX_URDF_BYTES = 32 << 20

#: URDF joint type -> Robot joint type (None: fixed, folded into the transform).
_TYPE_MAP = {"revolute": REVOLUTE, "continuous": REVOLUTE, "prismatic": PRISMATIC, "fixed": None}
_UNSUPPORTED = ("floating", "planar")
#: How many link names an error message lists.
_LIST_LINKS = 8


def _local(tag) -> str:
    """Tag name without an XML namespace."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _children(elem, name):
    return [c for c in elem if _local(c.tag) == name]


def _child(elem, name):
    found = _children(elem, name)
    return found[0] if found else None


def _numbers(text, n, src, where, what) -> np.ndarray:
    """``n`` finite floats from a whitespace-separated attribute."""
    parts = text.split()
    if len(parts) != n:
        raise RobotError(src, where, f"malformed {what} {text!r}: expected {n} numbers, got {len(parts)}")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise RobotError(src, where, f"malformed {what} {text!r}: not a list of {n} numbers")
    for v in vals:
        if number_problem(v):
            raise RobotError(src, where, f"{number_problem(v)} in {what} {text!r}")
    return np.array(vals, dtype=float)


def _number(text, src, where, what) -> float:
    try:
        v = float(text.strip())
    except ValueError:
        raise RobotError(src, where, f"malformed {what} {text!r}: not a number")
    if number_problem(v):
        raise RobotError(src, where, f"{what}: {number_problem(v, text)}")
    return v


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) @ Ry(pitch) @ Rx(roll) (URDF fixed-axis roll, pitch, yaw)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp_ = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp_], [0, 1, 0], [-sp_, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _origin(joint_elem, src, where) -> np.ndarray:
    T = np.eye(4)
    o = _child(joint_elem, "origin")
    if o is None:
        return T
    xyz = _numbers(o.get("xyz", "0 0 0"), 3, src, where, "origin xyz")
    rpy = _numbers(o.get("rpy", "0 0 0"), 3, src, where, "origin rpy")
    T[:3, :3] = rpy_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0 (Shepperd)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax([R[0, 0], R[1, 1], R[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(0.0, 1.0 + R[i, i] - R[j, j] - R[k, k]))
        v = [0.0, 0.0, 0.0]
        v[i] = s / 4
        v[j] = (R[j, i] + R[i, j]) / s
        v[k] = (R[k, i] + R[i, k]) / s
        q = [(R[k, j] - R[j, k]) / s] + v
    q = np.array(q, dtype=float)
    q /= np.linalg.norm(q)
    # canonical sign: w >= 0; for w == 0 the first nonzero component positive
    if abs(q[0]) < 1e-12:
        first = next((c for c in q[1:] if abs(c) >= 1e-12), 1.0)
        if first < 0:
            q = -q
    elif q[0] < 0:
        q = -q
    return q


def _exact_vec(v) -> tuple:
    return tuple(exact_number(float(c)) for c in v)


def _parse(path: Path, src: str):
    from .common import read_input
    text = read_input(path, src, MAX_URDF_BYTES, "a URDF")
    if b"<!entity" in text.lower():
        # entity expansion is how XML files grow without bound; URDFs do not use it
        raise RobotError(src, "", "XML entity declarations (<!ENTITY>) are not accepted in a URDF")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise RobotError(src, "", f"not valid XML: {e}")
    except (RecursionError, ValueError):
        raise RobotError(src, "", "not valid XML")
    if _local(root.tag) != "robot":
        raise RobotError(src, "", f"not a URDF: root element is <{_local(root.tag)}>, expected <robot>")
    return root


def _link_list(names) -> str:
    names = sorted(names)
    shown = ", ".join(names[:_LIST_LINKS])
    if len(names) > _LIST_LINKS:
        shown += f", ... ({len(names)} links)"
    return shown or "none"


def load_urdf(path, base: str, tip: str, name: str | None = None) -> Robot:
    path = Path(path)
    src = str(path)
    root = _parse(path, src)

    links = set()
    for i, le in enumerate(_children(root, "link"), 1):
        lname = le.get("name")
        if not lname:
            raise RobotError(src, f"link #{i}", "link without a name")
        links.add(lname)

    # joints by child link (a tree: every link has at most one parent joint)
    parent_joint = {}
    for i, je in enumerate(_children(root, "joint"), 1):
        jname = je.get("name")
        if not jname:
            raise RobotError(src, f"joint #{i}", "joint without a name")
        where = f"joint {jname!r}"
        jtype = je.get("type")
        if not jtype:
            raise RobotError(src, where, "missing joint type")
        ends = {}
        for end in ("parent", "child"):
            e = _child(je, end)
            if e is None or not e.get("link"):
                raise RobotError(src, where, f"missing <{end} link=\"...\"/>")
            if e.get("link") not in links:
                raise RobotError(src, where, f"{end} link {e.get('link')!r} is not a <link> of the file")
            ends[end] = e.get("link")
        child = ends["child"]
        if child in parent_joint:
            raise RobotError(src, where, f"link {child!r} is already the child of joint "
                                         f"{parent_joint[child][0]!r} (a URDF must be a tree)")
        parent_joint[child] = (jname, jtype, ends["parent"], je)

    for which, lname in (("base", base), ("tip", tip)):
        if lname not in links:
            raise RobotError(src, f"{which} link {lname!r}",
                             f"link not found (links: {_link_list(links)})")

    # walk up from the tip until the base
    chain = []
    link, seen = tip, {tip}
    while link != base:
        if link not in parent_joint:
            raise RobotError(src, f"links {base!r} -> {tip!r}",
                             f"no chain: link {tip!r} is not a descendant of link {base!r} "
                             f"(walking up from {tip!r} ends at root {link!r})")
        entry = parent_joint[link]
        chain.append(entry)
        link = entry[2]
        if link in seen:
            raise RobotError(src, f"joint {entry[0]!r}", f"the joints form a loop through link {link!r}")
        seen.add(link)
    chain.reverse()

    T = np.eye(4)  # base -> current link, at q = 0
    joints = []
    for jname, jtype, _parent, je in chain:
        where = f"joint {jname!r}"
        if jtype in _UNSUPPORTED:
            raise RobotError(src, where, f"unsupported joint type {jtype!r} in the chain "
                                         f"(only revolute, continuous, prismatic and fixed)")
        if jtype not in _TYPE_MAP:
            raise RobotError(src, where, f"unknown joint type {jtype!r} (expected revolute, "
                                         f"continuous, prismatic or fixed)")
        if _child(je, "mimic") is not None and _TYPE_MAP[jtype] is not None:
            raise RobotError(src, where, "mimic joints are not supported (not an independent joint)")
        T = T @ _origin(je, src, where)
        kind = _TYPE_MAP[jtype]
        if kind is None:
            continue
        ae = _child(je, "axis")
        axis_local = _numbers(ae.get("xyz", "1 0 0") if ae is not None else "1 0 0", 3, src, where, "axis xyz")
        # zero / non-finite checks and the message style shared with the YAML loader
        normalise_axis(tuple(float(a) for a in axis_local), {}, src, where, strict=False)
        axis_local = axis_local / np.linalg.norm(axis_local)
        axis = T[:3, :3] @ axis_local
        axis = axis / np.linalg.norm(axis)
        limits = None
        if jtype in ("revolute", "prismatic"):
            le = _child(je, "limit")
            if le is not None and (le.get("lower") is not None or le.get("upper") is not None):
                # URDF: a missing lower or upper is 0
                limits = (_number(le.get("lower", "0"), src, where, "limit lower"),
                          _number(le.get("upper", "0"), src, where, "limit upper"))
        joints.append(Joint(name=jname, type=kind, axis=_exact_vec(axis),
                            point=_exact_vec(T[:3, 3]), limits=limits))

    if not joints:
        raise RobotError(src, f"links {base!r} -> {tip!r}", "the chain has no moving joint")

    robot = Robot(name=name or root.get("name") or path.stem,
                  source=f"URDF {path.name} from {base} to {tip}",
                  joints=tuple(joints),
                  home_position=_exact_vec(T[:3, 3]),
                  home_orientation=_exact_vec(matrix_to_quat(T[:3, :3])),
                  origin=src)
    return validate(robot)

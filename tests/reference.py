"""Independent numeric reference for forward kinematics (NumPy only).

This module deliberately does not import ``derive``: it re-reads the robot
files with plain ``yaml.safe_load`` and computes forward kinematics from the
definitions in ``shared/CONVENTIONS.md``:

* product of exponentials ``T(q) = exp(xi_1 q_1) ... exp(xi_n q_n) M`` with
  revolute joints by Rodrigues' formula and prismatic joints as a translation
  along the joint direction;
* D-H chains, standard ``A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)`` and modified
  (Craig) ``A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta) Tz(d)``, with a
  per-joint ``offset`` and ``sign`` (``theta = theta0 + offset + sign*q`` for
  a revolute joint, ``d = d0 + offset + sign*q`` for a prismatic one);
* rotation matrix <-> unit quaternion ``(w, x, y, z)`` (Hamilton, ``w >= 0``);
* pose vectors ``(x, y, z, qw, qx, qy, qz)`` and their comparison up to the
  sign of the quaternion.

Everything is vectorised over leading batch dimensions: ``q`` is ``(..., n)``,
a pose ``(..., 7)`` or ``(..., 4, 4)``.
"""
from __future__ import annotations

import ast
import math
import operator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Optional, Sequence, Union

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
SHIPPED_ROBOT_DIR = REPO / "derive" / "robots"
SHIPPED_ROBOTS = (
    "thesis_arm",
    "staubli_tx60",
    "staubli_tx60l",
    "ur5",
    "puma560",
    "franka_panda",
)

REVOLUTE = "revolute"
PRISMATIC = "prismatic"


def shared_dir() -> Optional[Path]:
    """``shared/`` lies beside the repository (also in CI); None if absent."""
    for cand in (REPO.parent / "shared", Path("/work/shared")):
        if (cand / "robots").is_dir():
            return cand
    return None


# ---------------------------------------------------------------------------
# A tiny safe evaluator for expressions such as 'l1 + l2' or 'pi/2'
# ---------------------------------------------------------------------------

_BINOPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_FUNCS = {
    "sqrt": math.sqrt,
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "atan2": math.atan2,
    "radians": math.radians,
    "deg": math.radians,
}
_CONSTS = {"pi": math.pi, "tau": 2.0 * math.pi}


def safe_eval(value, params: Optional[Mapping[str, float]] = None) -> float:
    """Evaluate a number or an arithmetic string with the file's parameters.

    Allowed: numbers, parameter names, ``pi``/``tau``, ``+ - * / **``, unary
    ``+``/``-``, parentheses and a few math functions.  Anything else raises
    ``ValueError``.
    """
    params = dict(params or {})
    if isinstance(value, bool):
        raise ValueError(f"boolean is not a length or angle: {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise ValueError(f"cannot evaluate {value!r}")
    # the robot file format reads ^ as ** (a power, with the precedence of **)
    tree = ast.parse(value.strip().replace("^", "**"), mode="eval")

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id in params:
                return float(params[node.id])
            if node.id in _CONSTS:
                return _CONSTS[node.id]
            raise ValueError(f"unknown name {node.id!r} in {value!r}")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev0(node.left), ev0(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
            return _UNOPS[type(node.op)](ev0(node.operand))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in _FUNCS and not node.keywords:
            return _FUNCS[node.func.id](*[ev0(a) for a in node.args])
        raise ValueError(f"disallowed expression {ast.dump(node)} in {value!r}")

    def ev0(node):
        # exact arithmetic has no signed zero: -0.0 is 0.0 (atan2(-0.0, -1) would be -pi)
        return ev(node) + 0.0

    return float(ev0(tree))


def _vec(values, params, length=3) -> np.ndarray:
    out = np.array([safe_eval(v, params) for v in values], dtype=float)
    if out.shape != (length,):
        raise ValueError(f"expected {length} values, got {values!r}")
    return out


# ---------------------------------------------------------------------------
# Robot description
# ---------------------------------------------------------------------------

@dataclass
class Joint:
    name: str
    type: str
    axis: np.ndarray          # unit direction in the base frame at q = 0
    point: np.ndarray         # any point on the axis (base frame, q = 0)
    limits: Optional[tuple] = None


@dataclass
class DHRow:
    name: str
    type: str
    d: float
    a: float
    alpha: float
    theta: float = 0.0
    offset: float = 0.0
    sign: float = 1.0
    limits: Optional[tuple] = None


@dataclass
class DHTable:
    convention: str           # 'standard' or 'modified'
    rows: list


@dataclass
class Robot:
    name: str
    joints: list              # list[Joint]: screw axes (always present)
    M: np.ndarray             # home pose g_st(0), 4x4
    params: dict = field(default_factory=dict)
    dh: Optional[DHTable] = None

    @property
    def n(self) -> int:
        return len(self.joints)

    def limits(self) -> np.ndarray:
        """(n, 2) sampling box: the joint limits where given, else [-pi, pi]."""
        out = np.empty((self.n, 2))
        for i, j in enumerate(self.joints):
            out[i] = j.limits if j.limits is not None else (-math.pi, math.pi)
        return out

    def sample(self, count: int, seed: int) -> np.ndarray:
        lim = self.limits()
        rng = np.random.default_rng(seed)
        return rng.uniform(lim[:, 0], lim[:, 1], size=(count, self.n))

    def fk_matrix(self, q) -> np.ndarray:
        """Reference FK: the D-H chain if the file is a D-H table, else PoE."""
        if self.dh is not None:
            return fk_dh(self.dh, q)
        return fk_poe(self.joints, self.M, q)

    def fk(self, q) -> np.ndarray:
        return matrix_to_pose(self.fk_matrix(q))


def _limits(raw, params):
    if raw is None:
        return None
    lo, hi = (safe_eval(v, params) for v in raw)
    if not lo < hi:
        raise ValueError(f"bad limits {raw!r}")
    return (lo, hi)


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    nrm = np.linalg.norm(v)
    if not abs(nrm - 1.0) < 1e-6:
        raise ValueError(f"{what}: axis {v} is not a unit vector")
    return v / nrm


def resolve_robot_path(name_or_path: Union[str, Path]) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return SHIPPED_ROBOT_DIR / f"{name_or_path}.yaml"


def load_robot(name_or_path: Union[str, Path],
               params: Optional[Mapping[str, float]] = None) -> Robot:
    """Load a robot file (screw axes or a D-H table).

    ``params`` overrides values of the file's ``parameters`` block.
    """
    path = resolve_robot_path(name_or_path)
    with open(path, "r", encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    # parameters may refer to earlier parameters
    values: dict = {}
    for key, raw in (data.get("parameters") or {}).items():
        values[key] = safe_eval(raw, values)
    if params:
        unknown = set(params) - set(values)
        if unknown:
            raise ValueError(f"unknown parameters {sorted(unknown)}")
        values.update({k: float(v) for k, v in params.items()})
    name = data["name"]

    if "dh" in data:
        dh_raw = data["dh"]
        convention = dh_raw["convention"]
        if convention not in ("standard", "modified"):
            raise ValueError(f"unknown D-H convention {convention!r}")
        rows = []
        for r in dh_raw["joints"]:
            jt = r.get("type", REVOLUTE)
            if jt not in (REVOLUTE, PRISMATIC):
                raise ValueError(f"unknown joint type {jt!r}")
            rows.append(DHRow(
                name=r.get("name", f"joint_{len(rows) + 1}"),
                type=jt,
                d=safe_eval(r.get("d", 0), values),
                a=safe_eval(r.get("a", 0), values),
                alpha=safe_eval(r.get("alpha", 0), values),
                theta=safe_eval(r.get("theta", 0), values),
                offset=safe_eval(r.get("offset", 0), values),
                sign=safe_eval(r.get("sign", 1), values),
                limits=_limits(r.get("limits"), values),
            ))
        table = DHTable(convention, rows)
        joints, M = dh_screws(table)
        if "home" in data:
            raise ValueError("a D-H file with a separate home pose is not supported")
        return Robot(name=name, joints=joints, M=M, params=values, dh=table)

    joints = []
    for j in data["joints"]:
        jt = j.get("type", REVOLUTE)
        if jt not in (REVOLUTE, PRISMATIC):
            raise ValueError(f"unknown joint type {jt!r}")
        axis = _unit(_vec(j["axis"], values), j.get("name", "?"))
        point = _vec(j.get("point", [0, 0, 0]), values)
        joints.append(Joint(j.get("name", f"joint_{len(joints) + 1}"), jt, axis,
                            point, _limits(j.get("limits"), values)))
    home = data.get("home") or {}
    pos = _vec(home.get("position", [0, 0, 0]), values)
    quat = _vec(home.get("orientation", [1, 0, 0, 0]), values, 4)
    if not abs(np.linalg.norm(quat) - 1.0) < 1e-6:
        raise ValueError(f"home orientation {quat} is not a unit quaternion")
    M = np.eye(4)
    M[:3, :3] = quat_to_matrix(quat / np.linalg.norm(quat))
    M[:3, 3] = pos
    return Robot(name=name, joints=joints, M=M, params=values)


# ---------------------------------------------------------------------------
# Elementary transforms (batched)
# ---------------------------------------------------------------------------

def skew(w) -> np.ndarray:
    w = np.asarray(w, dtype=float)
    K = np.zeros(w.shape[:-1] + (3, 3))
    K[..., 0, 1] = -w[..., 2]
    K[..., 0, 2] = w[..., 1]
    K[..., 1, 0] = w[..., 2]
    K[..., 1, 2] = -w[..., 0]
    K[..., 2, 0] = -w[..., 1]
    K[..., 2, 1] = w[..., 0]
    return K


def rodrigues(axis, theta) -> np.ndarray:
    """Rotation by ``theta`` (shape (...)) about the unit ``axis`` (3,)."""
    theta = np.asarray(theta, dtype=float)
    K = skew(axis)
    s = np.sin(theta)[..., None, None]
    c = np.cos(theta)[..., None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _eye4(batch) -> np.ndarray:
    return np.broadcast_to(np.eye(4), tuple(batch) + (4, 4)).copy()


def rot_x(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    T = _eye4(t.shape)
    c, s = np.cos(t), np.sin(t)
    T[..., 1, 1], T[..., 1, 2] = c, -s
    T[..., 2, 1], T[..., 2, 2] = s, c
    return T


def rot_z(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    T = _eye4(t.shape)
    c, s = np.cos(t), np.sin(t)
    T[..., 0, 0], T[..., 0, 1] = c, -s
    T[..., 1, 0], T[..., 1, 1] = s, c
    return T


def trans(x, y, z) -> np.ndarray:
    x, y, z = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, z)))
    T = _eye4(x.shape)
    T[..., 0, 3], T[..., 1, 3], T[..., 2, 3] = x, y, z
    return T


def screw_exp(joint: Joint, theta) -> np.ndarray:
    """exp(xi * theta) for a revolute (Rodrigues) or prismatic joint."""
    theta = np.asarray(theta, dtype=float)
    T = _eye4(theta.shape)
    if joint.type == REVOLUTE:
        R = rodrigues(joint.axis, theta)
        T[..., :3, :3] = R
        # rotation about the line through p: x -> R (x - p) + p
        T[..., :3, 3] = joint.point - R @ joint.point
    elif joint.type == PRISMATIC:
        T[..., :3, 3] = theta[..., None] * joint.axis
    else:
        raise ValueError(joint.type)
    return T


def fk_poe(joints: Sequence[Joint], M: np.ndarray, q) -> np.ndarray:
    """Space-frame product of exponentials, (..., n) -> (..., 4, 4)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != len(joints):
        raise ValueError(f"q has {q.shape[-1]} joints, robot has {len(joints)}")
    T = _eye4(q.shape[:-1])
    for i, j in enumerate(joints):
        T = T @ screw_exp(j, q[..., i])
    return T @ M


def dh_link(row: DHRow, convention: str, qi) -> np.ndarray:
    qi = np.asarray(qi, dtype=float)
    theta = np.full(qi.shape, row.theta + row.offset)
    d = np.full(qi.shape, row.d)
    if row.type == REVOLUTE:
        theta = theta + row.sign * qi
    else:
        d = d + row.offset + row.sign * qi
        theta = np.full(qi.shape, row.theta)
    zero = np.zeros(qi.shape)
    if convention == "standard":
        return rot_z(theta) @ trans(zero, zero, d) @ trans(row.a + zero, zero, zero) \
            @ rot_x(row.alpha + zero)
    if convention == "modified":
        return rot_x(row.alpha + zero) @ trans(row.a + zero, zero, zero) \
            @ rot_z(theta) @ trans(zero, zero, d)
    raise ValueError(convention)


def fk_dh(table: DHTable, q) -> np.ndarray:
    """D-H chain A_1(q_1) ... A_n(q_n), (..., n) -> (..., 4, 4)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != len(table.rows):
        raise ValueError(f"q has {q.shape[-1]} joints, table has {len(table.rows)}")
    T = _eye4(q.shape[:-1])
    for i, row in enumerate(table.rows):
        T = T @ dh_link(row, table.convention, q[..., i])
    return T


def dh_screws(table: DHTable):
    """Screw axes (base frame, q = 0) and home pose M of a D-H chain."""
    joints = []
    T = np.eye(4)
    for row in table.rows:
        if table.convention == "standard":
            F = T            # joint i moves about/along z_{i-1}
        else:
            F = T @ rot_x(row.alpha) @ trans(row.a, 0.0, 0.0)
        axis = row.sign * F[:3, 2]
        joints.append(Joint(row.name, row.type, axis / np.linalg.norm(axis),
                            F[:3, 3].copy(), row.limits))
        T = T @ dh_link(row, table.convention, 0.0)
    return joints, T


# ---------------------------------------------------------------------------
# Quaternions and pose vectors
# ---------------------------------------------------------------------------

def canonical_quat(qv) -> np.ndarray:
    """Flip the sign so that w >= 0."""
    qv = np.array(qv, dtype=float)
    neg = qv[..., 0] < 0
    qv[neg] = -qv[neg]
    return qv


def quat_to_matrix(qv) -> np.ndarray:
    qv = np.asarray(qv, dtype=float)
    w, x, y, z = (qv[..., i] for i in range(4))
    R = np.empty(qv.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def matrix_to_quat(R) -> np.ndarray:
    """Rotation matrix (..., 3, 3) -> unit quaternion (..., 4), w >= 0.

    Shepperd's method: take the square root of the largest of 4w^2, 4x^2,
    4y^2, 4z^2, the others from off-diagonal sums and differences.
    """
    R = np.asarray(R, dtype=float)
    m = {(i, j): R[..., i, j] for i in range(3) for j in range(3)}
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    diag = np.stack([tr, m[0, 0], m[1, 1], m[2, 2]], axis=-1)
    k = np.argmax(diag, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s0 = 2.0 * np.sqrt(np.maximum(1.0 + tr, 0.0))
        c0 = np.stack([0.25 * s0, (m[2, 1] - m[1, 2]) / s0,
                       (m[0, 2] - m[2, 0]) / s0, (m[1, 0] - m[0, 1]) / s0], -1)
        s1 = 2.0 * np.sqrt(np.maximum(1.0 + m[0, 0] - m[1, 1] - m[2, 2], 0.0))
        c1 = np.stack([(m[2, 1] - m[1, 2]) / s1, 0.25 * s1,
                       (m[0, 1] + m[1, 0]) / s1, (m[0, 2] + m[2, 0]) / s1], -1)
        s2 = 2.0 * np.sqrt(np.maximum(1.0 - m[0, 0] + m[1, 1] - m[2, 2], 0.0))
        c2 = np.stack([(m[0, 2] - m[2, 0]) / s2, (m[0, 1] + m[1, 0]) / s2,
                       0.25 * s2, (m[1, 2] + m[2, 1]) / s2], -1)
        s3 = 2.0 * np.sqrt(np.maximum(1.0 - m[0, 0] - m[1, 1] + m[2, 2], 0.0))
        c3 = np.stack([(m[1, 0] - m[0, 1]) / s3, (m[0, 2] + m[2, 0]) / s3,
                       (m[1, 2] + m[2, 1]) / s3, 0.25 * s3], -1)
    cands = np.stack([c0, c1, c2, c3], axis=-2)                  # (..., 4, 4)
    qv = np.take_along_axis(cands, k[..., None, None], axis=-2)[..., 0, :]
    qv = qv / np.linalg.norm(qv, axis=-1, keepdims=True)
    return canonical_quat(qv)


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product a ⊗ b, (w, x, y, z)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    aw, ax, ay, az = (a[..., i] for i in range(4))
    bw, bx, by, bz = (b[..., i] for i in range(4))
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def quat_conj(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a[..., 1:] = -a[..., 1:]
    return a


def quat_from_axis_angle(axis, theta) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    theta = np.asarray(theta, dtype=float)
    h = 0.5 * theta[..., None]
    return np.concatenate([np.cos(h), np.sin(h) * axis], axis=-1)


def quat_rotate(qv, p) -> np.ndarray:
    """q ⊗ p ⊗ q* for a point p (..., 3)."""
    p = np.asarray(p, dtype=float)
    pq = np.concatenate([np.zeros(p.shape[:-1] + (1,)), p], axis=-1)
    return quat_mul(quat_mul(qv, pq), quat_conj(qv))[..., 1:]


def matrix_to_pose(T) -> np.ndarray:
    """(..., 4, 4) -> (..., 7) = (x, y, z, qw, qx, qy, qz), qw >= 0."""
    T = np.asarray(T, dtype=float)
    return np.concatenate([T[..., :3, 3], matrix_to_quat(T[..., :3, :3])], axis=-1)


def pose_to_matrix(P) -> np.ndarray:
    P = np.asarray(P, dtype=float)
    T = _eye4(P.shape[:-1])
    T[..., :3, :3] = quat_to_matrix(P[..., 3:7])
    T[..., :3, 3] = P[..., :3]
    return T


def pose_errors(a, b):
    """Per-sample (position error, quaternion error up to sign), max-abs norm."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape or a.shape[-1] != 7:
        raise ValueError(f"pose shapes differ or are not (..., 7): {a.shape} {b.shape}")
    pos = np.max(np.abs(a[..., :3] - b[..., :3]), axis=-1)
    qa, qb = a[..., 3:], b[..., 3:]
    rot = np.minimum(np.max(np.abs(qa - qb), axis=-1), np.max(np.abs(qa + qb), axis=-1))
    return pos, rot


def max_pose_error(a, b) -> float:
    pos, rot = pose_errors(a, b)
    err = np.maximum(pos, rot)
    if np.isnan(err).any():
        return float("nan")
    return float(np.max(err)) if err.size else 0.0


def assert_poses_close(actual, expected, tol: float, label: str = "", q=None) -> None:
    """Raise AssertionError naming the worst sample if poses differ > tol."""
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    if actual.shape != expected.shape:
        raise AssertionError(f"{label}: shape {actual.shape} != expected {expected.shape}")
    pos, rot = pose_errors(actual, expected)
    err = np.maximum(pos, rot).reshape(-1)
    bad = np.isnan(err) | (err > tol)
    if bad.any():
        i = int(np.nanargmax(np.where(np.isnan(err), np.inf, err)))
        a = actual.reshape(-1, 7)[i]
        e = expected.reshape(-1, 7)[i]
        msg = (f"{label}: {int(bad.sum())}/{err.size} poses differ by more than {tol:g}; "
               f"max position error {np.nanmax(pos):.3e}, max quaternion error "
               f"{np.nanmax(rot):.3e}; worst sample {i}: got {np.array2string(a, precision=15)}"
               f" expected {np.array2string(e, precision=15)}")
        if q is not None:
            msg += f" at q = {np.array2string(np.asarray(q).reshape(-1, np.asarray(q).shape[-1])[i], precision=17)}"
        raise AssertionError(msg)

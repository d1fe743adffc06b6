"""Numeric product of exponentials for drawing and checking arms, pose helpers,
and matplotlib stick figures.

This is an independent float implementation of the space-frame PoE
``T(q) = exp(xi1 q1) ... exp(xin qn) M`` (CONVENTIONS.md) straight from the
robot's axes (``Robot.numeric_values()``); it does not use the generated code,
so the simulations can check the generated IK against it.
"""
from __future__ import annotations

import math

import numpy as np

from ..robot import quat_to_matrix  # noqa: F401  (part of this module's pose helpers)


# ---------------------------------------------------------------------------
# quaternions (w, x, y, z), Hamilton, and poses (x, y, z, qw, qx, qy, qz)


def qmul(a, b):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def qconj(q):
    q = np.asarray(q, float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qaxis(axis, angle):
    """Unit quaternion of a rotation by ``angle`` about ``axis``."""
    axis = np.asarray(axis, float)
    axis = axis / np.linalg.norm(axis)
    angle = np.asarray(angle, float)
    h = angle[..., None] / 2.0
    return np.concatenate([np.cos(h), np.sin(h) * axis], axis=-1)


def qcanon(q):
    q = np.asarray(q, float)
    return np.where(q[..., :1] < 0, -q, q)


def matrix_to_quat(R):
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4), qw >= 0 (Shepperd)."""
    R = np.asarray(R, float)
    flat = R.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for k, m in enumerate(flat):
        tr = m[0, 0] + m[1, 1] + m[2, 2]
        i = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
        if i == 0:
            s = math.sqrt(1.0 + tr) * 2
            q = [s / 4, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        elif i == 1:
            s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
            q = [(m[2, 1] - m[1, 2]) / s, s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        elif i == 2:
            s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
            q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s]
        else:
            s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
            q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4]
        q = np.array(q)
        out[k] = q / np.linalg.norm(q)
    return qcanon(out).reshape(R.shape[:-2] + (4,))


def pose_to_matrix(pose):
    pose = np.asarray(pose, float)
    T = np.zeros(pose.shape[:-1] + (4, 4))
    T[..., :3, :3] = quat_to_matrix(pose[..., 3:])
    T[..., :3, 3] = pose[..., :3]
    T[..., 3, 3] = 1.0
    return T


def matrix_to_pose(T):
    T = np.asarray(T, float)
    return np.concatenate([T[..., :3, 3], matrix_to_quat(T[..., :3, :3])], axis=-1)


def transform(R=None, t=None):
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if t is not None:
        T[:3, 3] = t
    return T


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def inv_transform(T):
    T = np.asarray(T, float)
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def pose_errors(pose_a, pose_b):
    """Position error (m) and rotation angle error (rad), elementwise over the
    batch; the angle is 2 atan2(|v|, |w|) of qa* qb, accurate near 0."""
    pose_a = np.asarray(pose_a, float)
    pose_b = np.asarray(pose_b, float)
    dp = np.linalg.norm(pose_a[..., :3] - pose_b[..., :3], axis=-1)
    qa = pose_a[..., 3:] / np.linalg.norm(pose_a[..., 3:], axis=-1, keepdims=True)
    qb = pose_b[..., 3:] / np.linalg.norm(pose_b[..., 3:], axis=-1, keepdims=True)
    d = qmul(qconj(qa), qb)
    ang = 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))
    return dp, ang


def wrap(a):
    """Angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, float), 2 * np.pi)


# ---------------------------------------------------------------------------
# the arm


class Arm:
    """A robot's screw axes as floats, placed in the world by ``base`` (4x4)."""

    def __init__(self, robot, base=None):
        self.robot = robot
        self.name = robot.name
        self.axes, self.points, self.M = robot.numeric_values()
        self.revolute = np.array([j.revolute for j in robot.joints])
        self.joint_names = [j.name for j in robot.joints]
        lim = [j.limits if j.limits is not None else (-np.inf, np.inf) for j in robot.joints]
        self.lower = np.array([float(a) for a, _ in lim])
        self.upper = np.array([float(b) for _, b in lim])
        self.base = np.eye(4) if base is None else np.asarray(base, float)
        self.n = len(robot.joints)

    def _exp(self, i, qi):
        """exp(xi_i q_i) for a batch of q_i, (..., 4, 4)."""
        qi = np.asarray(qi, float)
        T = np.zeros(qi.shape + (4, 4))
        T[..., 3, 3] = 1.0
        d = self.axes[i]
        if self.revolute[i]:
            K = np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])
            s, c = np.sin(qi)[..., None, None], np.cos(qi)[..., None, None]
            R = np.eye(3) + s * K + (1 - c) * (K @ K)
            T[..., :3, :3] = R
            T[..., :3, 3] = self.points[i] - np.einsum("...ij,j->...i", R, self.points[i])
        else:
            T[..., :3, :3] = np.eye(3)
            T[..., :3, 3] = qi[..., None] * d
        return T

    def frames(self, q):
        """World transforms (..., n+1, 4, 4): entry i < n is the product of the
        first i exponentials (moves joint i's axis), entry n is the tool pose."""
        q = np.asarray(q, float)
        T = np.broadcast_to(self.base, q.shape[:-1] + (4, 4)).copy()
        out = [T]
        for i in range(self.n):
            T = T @ self._exp(i, q[..., i])
            out.append(T)
        out[-1] = T @ self.M
        return np.stack(out, axis=-3)

    def fk_world(self, q):
        return self.frames(q)[..., -1, :, :]

    def fk_base(self, q):
        """Tool pose in the arm's own base frame, (..., 4, 4)."""
        return inv_transform(self.base) @ self.fk_world(q)

    def joint_positions(self, q):
        """Points of the stick figure (..., n+2, 3) in the world: the base
        origin, each joint's axis point carried by the joints before it, the tool."""
        F = self.frames(q)
        pts = [np.broadcast_to(self.base[:3, 3], F.shape[:-3] + (3,))]
        for i in range(self.n):
            R, t = F[..., i, :3, :3], F[..., i, :3, 3]
            pts.append(np.einsum("...ij,j->...i", R, self.points[i]) + t)
        pts.append(F[..., -1, :3, 3])
        return np.stack(pts, axis=-2)

    def joint_axes(self, q):
        """(points (..., n, 3), unit directions (..., n, 3)) of the joint axes
        in the world at q."""
        F = self.frames(q)
        R, t = F[..., :-1, :3, :3], F[..., :-1, :3, 3]
        pts = np.einsum("...kij,kj->...ki", R, self.points) + t
        dirs = np.einsum("...kij,kj->...ki", R, self.axes)
        return pts, dirs

    def to_base(self, T_world):
        """World poses (..., 4, 4) -> the arm's base frame."""
        return inv_transform(self.base) @ np.asarray(T_world, float)

    def within_limits(self, q, tol=1e-9):
        q = np.asarray(q, float)
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)


# ---------------------------------------------------------------------------
# drawing (matplotlib, Agg)


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def draw_arm(ax, pts, color="C0", alpha=1.0, lw=3.0, label=None):
    """A stick figure from ``Arm.joint_positions`` (n+2, 3); returns the line."""
    (line,) = ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color=color, alpha=alpha, lw=lw,
                      ms=4, label=label)
    return line


def draw_axes(ax, arm, q, size=0.05, color="0.35"):
    """Each joint axis as a short one-sided segment along +d from its point:
    tells apart the wrist flips, which share a stick figure."""
    pts, dirs = arm.joint_axes(q)
    for p, d in zip(pts, dirs):
        e = p + size * d
        ax.plot([p[0], e[0]], [p[1], e[1]], [p[2], e[2]], color=color, lw=1.2)


def draw_frame(ax, T, size=0.06, alpha=1.0):
    lines = []
    for k, c in enumerate(("r", "g", "b")):
        e = T[:3, 3] + size * T[:3, k]
        (l,) = ax.plot([T[0, 3], e[0]], [T[1, 3], e[1]], [T[2, 3], e[2]], color=c, lw=1.5, alpha=alpha)
        lines.append(l)
    return lines


def set_equal(ax, pts, pad=0.05):
    pts = np.asarray(pts, float).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c = (lo + hi) / 2
    r = (hi - lo).max() / 2 + pad
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    try:
        ax.set_box_aspect((1, 1, 1))
    except AttributeError:  # pragma: no cover - very old matplotlib
        pass
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")

"""The simulated tool paths: segments (straight lines, arcs) with orientations,
sampled evenly in s in [0, 1] (a part of :mod:`derive.commands.simulate`)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import arm3d
from .arm3d import qaxis


def slerp(qa, qb, s):
    qa, qb = np.asarray(qa, float), np.asarray(qb, float)
    d = float(np.dot(qa, qb))
    if d < 0:
        qb, d = -qb, -d
    if d > 1 - 1e-12:
        q = qa + s * (qb - qa)
        return q / np.linalg.norm(q)
    th = math.acos(min(1.0, d))
    return (math.sin((1 - s) * th) * qa + math.sin(s * th) * qb) / math.sin(th)


@dataclass
class Segment:
    length: float
    at: object  # callable s -> (p, q)


def line(a, b, qa, qb=None):
    a, b = np.asarray(a, float), np.asarray(b, float)
    qb = qa if qb is None else qb
    return Segment(float(np.linalg.norm(b - a)), lambda s: (a + s * (b - a), slerp(qa, qb, s)))


def arc(center, axis, start, angle, orient):
    """Rotate ``start`` about the line (center, axis) by s * angle; ``orient(s)``."""
    c, st = np.asarray(center, float), np.asarray(start, float)
    r = float(np.linalg.norm(st - c))

    def at(s):
        R = arm3d.quat_to_matrix(qaxis(axis, s * angle))
        return c + R @ (st - c), orient(s)
    return Segment(abs(angle) * r, at)


def sample(segments, n):
    """n samples along the segments, by length, with a smooth (cosine) speed
    profile inside each segment (at rest at the corners)."""
    lengths = np.array([s.length for s in segments])
    counts = np.maximum(2, np.round(lengths / lengths.sum() * (n - 1)).astype(int))
    while counts.sum() > n - 1:
        counts[np.argmax(counts)] -= 1
    while counts.sum() < n - 1:
        counts[np.argmax(lengths / counts)] += 1
    P, Q = [], []
    for seg, c in zip(segments, counts):
        for k in range(c):
            u = k / c
            p, q = seg.at(0.5 - 0.5 * math.cos(math.pi * u))
            P.append(p)
            Q.append(q)
    p, q = segments[-1].at(1.0)
    P.append(p)
    Q.append(q)
    return np.array(P), arm3d.qcanon(np.array(Q))


def frames_from(P, Q):
    T = np.zeros((len(P), 4, 4))
    T[:, :3, :3] = arm3d.quat_to_matrix(Q)
    T[:, :3, 3] = P
    T[:, 3, 3] = 1.0
    return T


# ---------------------------------------------------------------------------
# following a path with the generated IK



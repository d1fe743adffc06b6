"""D-H tables -> Robot (screw axes for every formulation, the table kept for ``dh``).

A D-H file is a YAML robot file with a ``dh`` section instead of ``joints``::

    name: puma560_dh
    dh:
      convention: standard          # standard (distal): A = Rz(theta) Tz(d) Tx(a) Rx(alpha)
                                    # modified (Craig):  A = Rx(alpha) Tx(a) Rz(theta) Tz(d)
      joints:
        - {name: j1, type: revolute, d: 0.67183, a: 0, alpha: pi/2}
        - {name: j2, type: revolute, d: 0, a: 0.4318, alpha: 0, offset: 0, sign: 1}
        - {name: j3, type: prismatic, theta: 0, a: 0, alpha: 0, offset: 0.1}
      base: {position: [0, 0, 0], orientation: [1, 0, 0, 0]}   # optional
      tool: {position: [0, 0, 0], orientation: [1, 0, 0, 0]}   # optional

For a revolute joint theta = sign*q + offset; for a prismatic one d = sign*q + offset
(its fixed theta is given). ``a`` and ``alpha`` of the modified convention are those
of the preceding link (a_{i-1}, alpha_{i-1}), written on row i.
"""
from __future__ import annotations

import sympy as sp

from ..algebra.se3 import dh_matrix, matrix_from_pose
from ..robot import (PRISMATIC, REVOLUTE, DHRow, DHTable, Joint, Robot, RobotError,
                     normalise_axis, printable, validate)

CONVENTIONS = ("standard", "modified")


def _frame(section, vp, src, where):
    if section is None:
        return None
    if not isinstance(section, dict):
        raise RobotError(src, where, "expected {position: [...], orientation: [w, x, y, z]}")
    from .common import HOME_KEYS, check_keys
    check_keys(section, HOME_KEYS, src, where)
    pos = vp.vector(section.get("position", [0, 0, 0]), 3, where + ".position")
    ori = vp.vector(section.get("orientation", [1, 0, 0, 0]), 4, where + ".orientation")
    n2 = sum(vp.number(c, where + ".orientation") ** 2 for c in ori)
    if abs(n2 ** 0.5 - 1) > 1e-6:
        raise RobotError(src, where + ".orientation", f"quaternion norm {n2 ** 0.5:.9g} is not 1")
    M = matrix_from_pose(pos, ori)
    return tuple(tuple(M[i, j] for j in range(4)) for i in range(4))


def robot_from_dh(section, vp, name, source, parameters, origin) -> Robot:
    src = origin
    if not isinstance(section, dict):
        raise RobotError(src, "dh", "expected a mapping with convention and joints")
    from .common import check_keys
    check_keys(section, ("convention", "joints", "base", "tool"), src, "dh")
    conv = section.get("convention")
    if not isinstance(conv, str) or conv not in CONVENTIONS:
        raise RobotError(src, "dh.convention", f"convention must be one of {', '.join(CONVENTIONS)}, "
                                               f"got {printable(repr(conv), 40)}")
    rows_data = section.get("joints")
    if not isinstance(rows_data, list) or not rows_data:
        raise RobotError(src, "dh.joints", "expected a non-empty list of D-H rows")
    rows, names, limits = [], [], []
    for i, rd in enumerate(rows_data, 1):
        if not isinstance(rd, dict):
            raise RobotError(src, f"dh joint {i}", f"expected a mapping, got {printable(repr(rd), 60)}")
        jname = rd.get("name", f"joint_{i}")
        if not isinstance(jname, (str, int)) or isinstance(jname, bool):
            raise RobotError(src, f"dh joint {i}", "a joint name must be text")
        jname = str(jname)
        where = f"dh joint {i} ({jname})"
        jtype = rd.get("type", REVOLUTE)
        if not isinstance(jtype, str) or jtype not in (REVOLUTE, PRISMATIC):
            raise RobotError(src, where, f"unknown joint type {printable(repr(jtype), 40)} "
                                         "(expected revolute or prismatic)")
        fixed = "d" if jtype == REVOLUTE else "theta"
        for key in (fixed, "a", "alpha"):
            if key not in rd:
                raise RobotError(src, where, f"missing field {key!r}")
        check_keys(rd, ("name", "type", "theta", "d", "a", "alpha", "offset", "sign", "limits"), src, where)
        if jtype == REVOLUTE and "theta" in rd:
            raise RobotError(src, where, "a revolute row takes 'offset' for theta, not 'theta'")
        if jtype == PRISMATIC and "d" in rd:
            raise RobotError(src, where, "a prismatic row takes 'offset' for d, not 'd'")
        sign = rd.get("sign", 1)
        if isinstance(sign, bool) or sign not in (1, -1):
            raise RobotError(src, where, f"sign must be 1 or -1, got {printable(repr(sign), 40)}")
        offset = vp.value(rd.get("offset", 0), where + " offset")
        theta = vp.value(rd.get("theta", 0), where + " theta")
        d = vp.value(rd.get("d", 0), where + " d")
        rows.append(DHRow(type=jtype, theta=theta, d=d, a=vp.value(rd["a"], where + " a"),
                          alpha=vp.value(rd["alpha"], where + " alpha"), offset=offset, sign=int(sign)))
        names.append(jname)
        lim = rd.get("limits")
        if lim is not None:
            if not isinstance(lim, (list, tuple)) or len(lim) != 2:
                raise RobotError(src, where, f"limits must be [lower, upper], got {printable(repr(lim), 60)}")
            lim = tuple(vp.number(x, f"{where} limits[{k}]") for k, x in enumerate(lim))
        limits.append(lim)
    table = DHTable(convention=conv, rows=tuple(rows),
                    base=_frame(section.get("base"), vp, src, "dh.base"),
                    tool=_frame(section.get("tool"), vp, src, "dh.tool"))
    joints, M = screw_axes_from_dh(table)
    joints = tuple(Joint(name=n, type=r.type,
                         axis=normalise_axis(ax, vp.values, src, f"dh joint {i} ({n})"),
                         point=pt, limits=lim)
                   for i, (n, r, (ax, pt), lim) in enumerate(zip(names, rows, joints, limits), 1))
    pos = tuple(M[i, 3] for i in range(3))
    try:
        quat = _matrix_to_quat_exact(M[:3, :3])
    except ValueError as e:
        raise RobotError(src, "dh", str(e))
    robot = Robot(name=name, source=source, joints=joints, home_position=pos,
                  home_orientation=quat, parameters=parameters, dh=table, origin=origin)
    return validate(robot)


def dh_variable_values(row: DHRow, q):
    """(theta, d) of a row at joint value q."""
    if row.type == REVOLUTE:
        return row.sign * q + row.offset, row.d
    return row.theta, row.sign * q + row.offset


def screw_axes_from_dh(table: DHTable):
    """[(axis, point)] of each joint in the base frame at q = 0, and the home pose M."""
    T = sp.eye(4) if table.base is None else sp.Matrix(table.base)
    axes = []
    for row in table.rows:
        theta0, d0 = dh_variable_values(row, 0)
        if table.convention == "standard":
            F = T  # joint i moves about z of frame i-1
            T = T * dh_matrix("standard", theta0, d0, row.a, row.alpha)
        else:
            F = T * dh_matrix("modified", 0, 0, row.a, row.alpha)
            T = T * dh_matrix("modified", theta0, d0, row.a, row.alpha)
        axis = tuple(sp.simplify(row.sign * F[i, 2]) for i in range(3))
        point = tuple(sp.simplify(F[i, 3]) for i in range(3))
        axes.append((axis, point))
    if table.tool is not None:
        T = T * sp.Matrix(table.tool)
    return axes, T.applyfunc(sp.simplify)


def _matrix_to_quat_exact(R):
    """Unit quaternion (w, x, y, z), w >= 0, of an exact rotation matrix."""
    R = sp.Matrix(R)
    if R.free_symbols:
        raise ValueError("the home rotation of a D-H chain must not depend on parameters")
    diag = [R[0, 0], R[1, 1], R[2, 2]]
    tr = sum(diag)
    if float(1 + tr) > 0.5:
        w = sp.sqrt(1 + tr) / 2
        q = [w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
             (R[1, 0] - R[0, 1]) / (4 * w)]
    else:  # rotation near pi: start from the largest diagonal element
        i = max(range(3), key=lambda k: float(diag[k]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * sp.sqrt(1 + R[i, i] - R[j, j] - R[k, k])
        v = [0, 0, 0]
        v[i] = s / 4
        v[j] = (R[j, i] + R[i, j]) / s
        v[k] = (R[k, i] + R[i, k]) / s
        q = [(R[k, j] - R[j, k]) / s] + v
    q = [sp.simplify(c) for c in q]
    first = next(float(c) for c in q if float(c) != 0)
    if float(q[0]) < 0 or (float(q[0]) == 0 and first < 0):
        q = [-c for c in q]
    return tuple(q)


# ---------------------------------------------------------------------------
# screw axes -> standard D-H (so the dh formulation applies to every arm)

#: Lines closer than this (relative to the arm's size) intersect; directions
#: closer than this (rad) are parallel; the derived table must reproduce the
#: screw FK to DH_CHECK_TOL at random joint values or it is not used.
DH_LINE_TOL = 1e-9
DH_CHECK_TOL = 1e-9


def _snap_angle(a: float):
    """An angle as k·π/2 exactly when it is one (to 1e-12), else its exact decimal."""
    import math
    from ..robot import exact_number
    k = round(a / (math.pi / 2))
    if abs(a - k * math.pi / 2) < 1e-12:
        return sp.Rational(k, 2) * sp.pi
    return exact_number(a)


def dh_from_screws(robot: Robot):
    """A standard D-H table (with base and tool frames) equivalent to the
    robot's screw axes, or None when the robot keeps symbolic lengths or the
    check against the screw FK fails.  Frame i-1 has z along joint i; x_i runs
    along the common normal from axis i to axis i+1 (for parallel axes the one
    through o_{i-1}, so d_i = 0; for intersecting axes x_i = z_{i-1} × z_i);
    frame 0 sits on axis 1 at the foot of the base origin, x_0 along the base x
    axis where it can."""
    import numpy as np
    from ..robot import exact_number
    axes, points, M = robot.numeric_values()  # parameters at their values
    n = robot.n
    L = robot.length_scale()

    def unit(v):
        return v / np.linalg.norm(v)

    def perp(v, z):
        return v - z * (z @ v)

    def num(v):
        """A derived length as the short decimal it is to round-off (0.29, not
        0.29000000000000004)."""
        short = float(f"{v:.12g}")
        return exact_number(short if abs(short - v) <= 1e-13 * L else v)

    z0 = unit(axes[0])
    o0 = points[0] + z0 * (z0 @ (np.zeros(3) - points[0]))
    x0 = perp(np.array([1.0, 0, 0]), z0)
    if np.linalg.norm(x0) < 1e-6:
        x0 = perp(np.array([0, 1.0, 0]), z0)
    frames = [(unit(x0), z0, o0)]
    for i in range(1, n + 1):
        x_prev, z_prev, o_prev = frames[-1]
        if i == n:
            frames.append((x_prev, z_prev, o_prev))
            break
        z = unit(axes[i])
        p = points[i]
        c = np.cross(z_prev, z)
        if np.linalg.norm(c) < DH_LINE_TOL:  # parallel (or the same line)
            w = perp(p - o_prev, z_prev)
            x = unit(w) if np.linalg.norm(w) > DH_LINE_TOL * L else x_prev
            o = o_prev + perp(p - o_prev, z_prev)
        else:
            nrm = unit(c)
            # feet of the common normal: o_prev + t z_prev and p + u z
            A = np.array([[z_prev @ z_prev, -(z_prev @ z)], [z_prev @ z, -(z @ z)]])
            rhs = np.array([(p - o_prev) @ z_prev, (p - o_prev) @ z])
            t, u = np.linalg.solve(A, rhs)
            f1, f2 = o_prev + t * z_prev, p + u * z
            gap = f2 - f1
            x = unit(gap) if np.linalg.norm(gap) > DH_LINE_TOL * L else nrm
            o = f2
        frames.append((x, z, o))
    # x_0 along x_1 (both are perpendicular to axis 1): θ1's offset is then 0
    frames[0] = (frames[1][0], frames[0][1], frames[0][2])
    rows = []
    for i, jt in enumerate(robot.joints):
        (xa, za, oa), (xb, zb, ob) = frames[i], frames[i + 1]
        d = float(za @ (ob - oa))
        a = float(xb @ (ob - oa))
        theta0 = float(np.arctan2(np.cross(xa, xb) @ za, xa @ xb))
        alpha = float(np.arctan2(np.cross(za, zb) @ xb, za @ zb))
        if jt.revolute:
            rows.append(DHRow(type=REVOLUTE, theta=sp.Integer(0), d=num(d), a=num(a),
                              alpha=_snap_angle(alpha), offset=_snap_angle(theta0)))
        else:
            rows.append(DHRow(type=PRISMATIC, theta=_snap_angle(theta0), d=sp.Integer(0),
                              a=num(a), alpha=_snap_angle(alpha), offset=num(d)))

    def frame_matrix(x, z, o):
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, o
        return T

    B = frame_matrix(*frames[0])
    tool = np.linalg.inv(frame_matrix(*frames[n])) @ M
    def exact(T):
        """Rotation entries snapped (0, ±1) by exact_number, translations shortened
        like the lengths, so that round-off in the last bit of the linear algebra
        does not reach the generated constants."""
        return tuple(tuple(num(float(v)) if j == 3 else exact_number(float(v))
                           for j, v in enumerate(row)) for row in T)
    table = DHTable(convention="standard", rows=tuple(rows), base=exact(B), tool=exact(tool),
                    derived=True)
    # check against the screw FK before trusting the table
    rng = np.random.default_rng(0)
    from ..algebra.se3 import dh_matrix
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, n)
        T = np.array(table.base, dtype=float)
        for row, qi in zip(table.rows, q):
            th, dd = dh_variable_values(row, qi)
            T = T @ np.array(dh_matrix("standard", sp.Float(float(th)), dd, row.a, row.alpha), dtype=float)
        T = T @ np.array(table.tool, dtype=float)
        if np.abs(T - _screw_fk(axes, points, M, [j.revolute for j in robot.joints], q)).max() > DH_CHECK_TOL * max(L, 1):
            return None
    return table


def _screw_fk(axes, points, M, revolute, q):
    import numpy as np
    T = np.eye(4)
    for k, p, rv, qi in zip(axes, points, revolute, q):
        E = np.eye(4)
        if rv:
            K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            R = np.eye(3) + np.sin(qi) * K + (1 - np.cos(qi)) * K @ K
            E[:3, :3], E[:3, 3] = R, (np.eye(3) - R) @ p
        else:
            E[:3, 3] = k * qi
        T = T @ E
    return T @ M

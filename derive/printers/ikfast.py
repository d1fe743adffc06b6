"""The IKFast solver file for MoveIt's IKFast plugin: the template context.

``templates/ikfast/solver.cpp.j2`` lays out ``<name>_ikfast_solver.cpp``, a C++
file with IKFast's interface (``ikfast.h``, ``IKFAST_VERSION`` 61) that wraps
the emitted C99 solver: it includes ``<name>.c`` (which includes ``<name>.h``)
in a namespace of its own, so the C is compiled as C++ inside MoveIt's plugin,
and converts between IKFast's arguments and the C's pose vector with two
printed programs:

* ``<name>_ikfast_pose``: ``eetrans`` (3) and row-major ``eerot`` (9) -> the
  pose ``(x, y, z, qw, qx, qy, qz)`` (Shepperd's method, the quaternion
  normalised) and ``rigid``: 1 when ``eerot`` is a rotation (``RᵀR = I`` to
  ``QUAT_NORM2_TOL`` in every entry, ``det R > 0``), else 0 (NaN included);
* ``<name>_ikfast_matrix``: a pose -> ``eetrans``, row-major ``eerot``.

The frames are the robot's: ``eetrans``/``eerot`` are the tool frame (the
robot file's home frame, or the URDF's ``--tip`` link) in the base frame (the
``--base`` link), metres and radians.

Which solutions reach IKFast: those the C flags exact (bit 0; singular ones
included, as the one representative the C returns); least-squares solutions
(an unreachable pose) are dropped, so ``ComputeIk`` returns false for a pose
with no exact solution, for a rejected pose and for an ``eerot`` that is not a
rotation.  Every solution is fully determined: a 7-joint arm's free joint
(``--free``) is IKFast's one free parameter, its value read from ``pfree[0]``.
"""
from __future__ import annotations

import hashlib

import sympy as sp

from . import text as tx
from .c import CPrinter
from ..opcount import count_program
from ..program import Names, Output, Program, cse

#: IKFast's IkParameterizationType of a 6-D pose (ikfast.h, the MoveIt plugin template).
IKP_TRANSFORM6D = "0x67000001"
#: The ``ikfast.h`` this file is written for.
IKFAST_VERSION = 61
#: IkSingleDOFSolutionBase::jointtype of a revolute and a prismatic joint.
JOINT_TYPE = {True: "0x01", False: "0x11"}


def kinematics_hash(robot) -> str:
    """``GetKinematicsHash()``: the identifier and a SHA-256 of the chain's
    numbers (joint types, axes, points, the home pose, as exact float reprs)."""
    axes, points, home = robot.numeric_values()
    text = ";".join(f"{j.type} {list(map(repr, a.tolist()))} {list(map(repr, p.tolist()))}"
                    for j, a, p in zip(robot.joints, axes, points))
    text += ";home " + repr([repr(v) for v in home.ravel().tolist()])
    return f"derive {robot.c_name} sha256:{hashlib.sha256(text.encode()).hexdigest()}"


def _function(program: Program, names: dict, c_name: str, args: str) -> dict:
    pr = CPrinter(names, own_atan2=False)  # libm's atan2: the file holds no helpers
    return dict(c_name=c_name, args=args, doc=program.doc, body=pr.lines(program),
                ops=count_program(program).line())


def _matrix_input_names(program: Program, eetrans="eetrans", eerot="eerot") -> dict:
    """m[4i + j] (a row-major 4x4) -> eerot[3i + j], m[4i + 3] -> eetrans[i]."""
    (_, m), = program.inputs
    names = {}
    for i in range(3):
        for j in range(3):
            names[m[4 * i + j]] = f"{eerot}[{3 * i + j}]"
        names[m[4 * i + 3]] = f"{eetrans}[{i}]"
    return names


def pose_program(matrix_pose: Program, tol: float) -> Program:
    """IKFast's (eetrans, eerot) -> a unit-quaternion pose and the rigid test,
    from the 4x4 -> pose program ``matrix_pose`` (Shepperd's method)."""
    (_, m), = matrix_pose.inputs
    pose = list(matrix_pose.outputs[0].exprs)
    w, x, y, z = pose[3:]
    inv = 1 / sp.sqrt(w * w + x * x + y * y + z * z)
    R = sp.Matrix(3, 3, lambda i, j: m[4 * i + j])
    E = R.T * R - sp.eye(3)
    conds = [sp.LessThan(sp.Abs(sp.expand(E[i, j])), tol) for i in range(3) for j in range(i, 3)]
    conds.append(sp.StrictGreaterThan(sp.expand(R.det()), 0))
    rigid = sp.Piecewise((1, sp.And(*conds)), (0, True))
    prog = Program("ikfast_pose", matrix_pose.inputs, list(matrix_pose.statements),
                   [Output("pose", pose[:3] + [w * inv, x * inv, y * inv, z * inv]),
                    Output("rigid", [rigid])],
                   doc="IKFast's eetrans and row-major eerot -> pose (x, y, z, qw, qx, qy, qz) "
                       "with a unit quaternion; rigid[0] = 1 if eerot is a rotation, else 0")
    return cse(prog, Names("u"))


def matrix_program(pose_matrix: Program) -> Program:
    """A pose -> IKFast's eetrans and row-major eerot, from the pose -> 3x4
    rows program ``pose_matrix``."""
    rows = pose_matrix.outputs[0].exprs
    return Program("ikfast_matrix", pose_matrix.inputs, list(pose_matrix.statements),
                   [Output("eetrans", [rows[3], rows[7], rows[11]]),
                    Output("eerot", [rows[4 * i + j] for i in range(3) for j in range(3)])],
                   doc="pose (x, y, z, qw, qx, qy, qz) -> IKFast's eetrans and row-major eerot")


def context(robot, banner_lines, to_pose: Program, to_matrix: Program, free: int = None) -> dict:
    """The template context of ``<name>_ikfast_solver.cpp`` for a robot whose
    emitted C has IK (numeric parameters).  ``banner_lines``: the banner as
    plain text (escaped here for a C comment); ``to_pose``, ``to_matrix``: the
    programs of :func:`pose_program` and :func:`matrix_program`; ``free``:
    the 0-based index of the free joint (``--free``), or None."""
    name = robot.c_name
    (_, p), = to_matrix.inputs
    return dict(
        name=name, NAME=name.upper(), n_joints=robot.n,
        banner="/*\n" + "\n".join(" * " + tx.c_comment(line) for line in banner_lines) + "\n */",
        joint_types=[JOINT_TYPE[bool(j.revolute)] for j in robot.joints],
        ik_type=IKP_TRANSFORM6D, ikfast_version=IKFAST_VERSION,
        kinematics_hash=kinematics_hash(robot),
        free=None if free is None else dict(index=free, name=tx.c_comment(repr(robot.joints[free].name))),
        to_pose=_function(to_pose, _matrix_input_names(to_pose), f"{name}_ikfast_pose",
                          "const IkReal eetrans[3], const IkReal eerot[9], double pose[7], "
                          "double rigid[1]"),
        to_matrix=_function(to_matrix, {s: f"pose[{i}]" for i, s in enumerate(p)},
                            f"{name}_ikfast_matrix",
                            "const double pose[7], IkReal eetrans[3], IkReal eerot[9]"),
    )

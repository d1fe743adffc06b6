"""derive: closed-form robot kinematics derived with sympy, emitted as NumPy and C.

The public API (see :mod:`derive.pipeline` for the details)::

    import derive
    arm = derive.robot("staubli_tx60")            # or a .yaml robot/D-H file, or a URDF
    d = derive.fk(arm, "dualquat")                # .q .pose .matrix .program .counts .latex()
    s = derive.ik(arm, "poe")                     # .plan .program .counts .latex()
    paths = derive.generate(arm, "generated")     # <out>/<name>/<name>.py .h .c

:func:`robot`, :func:`robot_from_axes` (an arm described in Python),
:func:`fk`, :func:`ik` and :func:`generate` are the stable names; the command line (``derive ...``, :mod:`derive.commands`) is built on
them.
"""
from .version import __version__
# The stages derive.robot (the model), derive.fk and derive.ik share their names
# with the API functions.  Python sets a package attribute when it first imports
# a submodule, so they are imported here, before the functions are bound:
# afterwards ``derive.robot``, ``derive.fk`` and ``derive.ik`` are the functions,
# and ``from derive.fk import ...`` still reaches the module (through sys.modules).
import importlib as _importlib

for _stage in ("robot", "fk", "ik"):
    _importlib.import_module(f"{__name__}.{_stage}")
from .robot import Robot, RobotError
from .pipeline import (EMIT_KINDS, FK_FORMS, IK_FORMS, Derivation, GeneratedFiles, IKDerivation,
                       explain, fk, generate, ik, load, robot, robot_from_axes)

del _importlib, _stage

__all__ = ["__version__", "robot", "robot_from_axes", "fk", "ik", "generate", "load", "explain", "Robot", "RobotError",
           "Derivation", "IKDerivation", "GeneratedFiles", "FK_FORMS", "IK_FORMS", "EMIT_KINDS"]

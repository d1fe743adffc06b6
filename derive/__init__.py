"""derive: closed-form robot kinematics derived with sympy, emitted as NumPy and C.

The public API (see :mod:`derive.pipeline` for the details)::

    import derive
    arm = derive.robot("staubli_tx60")            # or a .yaml robot/D-H file, or a URDF
    d = derive.fk(arm, "dualquat")                # .q .pose .matrix .program .counts .latex()
    s = derive.ik(arm, "poe")                     # .plan .program .counts .latex()
    paths = derive.generate(arm, "generated")     # <out>/<name>/<name>.py .h .c

:func:`robot`, :func:`fk`, :func:`ik` and :func:`generate` are the stable
names; the command line (``derive ...``, :mod:`derive.commands`) is built on
them.
"""
from .version import __version__
from .pipeline import (EMIT_KINDS, FK_FORMS, IK_FORMS, Derivation, GeneratedFiles, IKDerivation,
                       explain, fk, generate, ik)
# last: the submodule derive.robot (the model) is imported above, and the name
# ``derive.robot`` is the function
from .pipeline import robot
from .robot import Robot, RobotError

__all__ = ["__version__", "robot", "fk", "ik", "generate", "explain", "Robot", "RobotError",
           "Derivation", "IKDerivation", "GeneratedFiles", "FK_FORMS", "IK_FORMS", "EMIT_KINDS"]

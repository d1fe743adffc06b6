"""Write the generated NumPy IK of a general_6r arm (ik/families/general_6r.py):
``<out>/<name>/<name>_ik_general.py``, the fill program (printed like every
other program, op-counted) with the arm's elimination constants and the run
time (ik/general_runtime.py, carried verbatim).  No C is written for this
family yet (the eigen solver and SVD in C are not emitted)."""
from __future__ import annotations

import ast
from pathlib import Path

from .emit import _env, _numpy_function, _py_double, banner_lines, output_dir, write_file
from .ik import general_runtime
from .printers import text as tx


def _numbers(a) -> str:
    return "[" + ", ".join(_py_double(float(x)) for x in a.ravel()) + "]"


def runtime_source() -> str:
    """general_runtime.py without its module docstring and imports (the generated module has its own)."""
    src = Path(general_runtime.__file__).read_text(encoding="utf-8")
    body = ast.parse(src).body
    start = next(n for n in body if not isinstance(n, (ast.Import, ast.ImportFrom))
                 and not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant)))
    return "\n".join(src.splitlines()[start.lineno - 1:]).rstrip() + "\n"


def write_general(robot, pl, fill, out_dir, command=None) -> Path:
    """Write the NumPy general 6R IK of ``robot`` (plan ``pl``, fill Program ``fill``)."""
    from .ik.derive_ik import POSITION_LIMIT, QUAT_NORM2_TOL
    from .ik.families.base import DUPLICATE_TOL, POSE_TOL, SINGULAR_TOL
    from .ik.families.general_6r import MAX_SOLUTIONS
    from .ik.families.general_6r import constants
    out = output_dir(robot, out_dir)
    C = constants(pl)
    el = pl.general
    ctx = dict(
        banner_py='"""' + "\n".join(tx.py_docstring(line) for line in
                                    banner_lines(robot, "NumPy inverse kinematics (general 6R)", command)) + '\n"""',
        runtime=runtime_source(), max_solutions=MAX_SOLUTIONS, pose_tol=repr(POSE_TOL),
        singular_tol=repr(SINGULAR_TOL), duplicate_tol=repr(DUPLICATE_TOL), norm2_tol=repr(QUAT_NORM2_TOL),
        position_limit=repr(POSITION_LIMIT * robot.length_scale()),
        method=f"variable θ{el.variable}, lift {el.lift}",
        P0=_numbers(C["P0"]), K=_numbers(C["K"]), points=_numbers(C["points"]), M=_numbers(C["M"]),
        scale=repr(float(C["scale"])), variable=int(C["variable"]), lift=C["lift"],
        W=_numbers(C["W"]) if C["W"] is not None else "",
        functions=[_numpy_function(fill, "pose")])
    text = _env().get_template("numpy/general_6r.py.j2").render(**ctx)
    return write_file(out / f"{robot.c_name}_ik_general.py", text)

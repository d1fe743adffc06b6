"""Write the generated C IK of a general_6r arm (ik/families/general_6r.py):
``<out>/<name>/<name>_ik_general.h`` and ``.c``: the fill program (printed by
the C printer like every other program, op-counted), the arm's elimination
constants, and the run time (ik/general_runtime.c: QR, Jacobi SVD, LU, the
Hessenberg/Francis QR eigen solver, back-substitution, Newton polish, flags),
carried verbatim as static functions; ``<name>_ik`` and ``<name>_ik_batch``
with the closed-form C's signature and rejection rules."""
from __future__ import annotations

from pathlib import Path

from .emit import _c_body, _c_double, _env, banner_lines, output_dir, write_file
from .printers import text as tx

RUNTIME_C = Path(__file__).resolve().parent / "ik" / "general_runtime.c"


def _c_array(a, fmt=_c_double) -> str:
    return "{" + ", ".join(fmt(x) for x in a.ravel().tolist()) + "}"


def runtime_c_source() -> str:
    """ik/general_runtime.c as the generated file carries it."""
    return RUNTIME_C.read_text(encoding="utf-8")


def write_general_c(robot, pl, fill, out_dir, command=None) -> list:
    """Write the C general 6R IK of ``robot`` (plan ``pl``, fill Program ``fill``): [header, source]."""
    from .ik.derive_ik import POSITION_LIMIT_TEXT, QUAT_NORM2_TOL, position_limit
    from .ik.families.base import DUPLICATE_TOL, POSE_TOL, SINGULAR_TOL
    from .ik.families.general_6r import MAX_SOLUTIONS, constants
    from .ik.general_runtime import _arrange_index
    out = output_dir(robot, out_dir)
    C = constants(pl)
    body, counts, note = _c_body(fill)
    name = robot.c_name
    ctx = dict(
        name=name, NAME=name.upper(), guard=f"DERIVE_{name.upper()}_IK_GENERAL_H",
        banner_c="/*\n" + "\n".join(" * " + tx.c_comment(line) for line in
                                    banner_lines(robot, "C99 inverse kinematics (general 6R)", command)) + "\n */",
        runtime=runtime_c_source(), max_solutions=MAX_SOLUTIONS, method=f"variable θ{C['variable']}, lift {C['lift']}",
        pose_tol=repr(POSE_TOL), singular_tol=repr(SINGULAR_TOL), duplicate_tol=repr(DUPLICATE_TOL),
        norm2_tol=repr(QUAT_NORM2_TOL), position_limit=repr(position_limit(robot)),
        position_factor=POSITION_LIMIT_TEXT,
        P0=_c_array(C["P0"]), perm=_c_array(_arrange_index(C["variable"]), str), K=_c_array(C["K"]),
        points=_c_array(C["points"]), M=_c_array(C["M"]),
        W=_c_array(C["W"]) if C["W"] is not None else "", scale=repr(float(C["scale"])),
        variable=int(C["variable"]), macaulay=int(C["lift"] == "macaulay"),
        fill=dict(name=fill.name, body=body, ops=counts.line() + note))
    env = _env()
    h = write_file(out / f"{name}_ik_general.h", env.get_template("c/general_6r.h.j2").render(**ctx))
    c = write_file(out / f"{name}_ik_general.c", env.get_template("c/general_6r.c.j2").render(**ctx))
    return [h, c]

"""The pipeline as functions: robot model -> derivation -> op counts -> files.

These are the functions ``import derive`` exposes (:func:`robot`, :func:`fk`,
:func:`ik`, :func:`generate`); the ``derive`` command line and every command
that uses a generated solver call them and add only argument parsing and
printing.  Each stage is a module of its own (:mod:`derive.loaders`,
:mod:`derive.fk`, :mod:`derive.ik`, :mod:`derive.program`,
:mod:`derive.opcount`, :mod:`derive.printers`, :mod:`derive.emit`); this module
only chains them; :func:`load` (the generated C as an extension module) is
:mod:`derive.binding`'s.

Naming: the attributes ``derive.robot``, ``derive.fk`` and ``derive.ik`` are
these functions, although ``derive/robot.py`` (the model), ``derive/fk.py``
and ``derive/ik/`` are also modules.  ``from derive.fk import derive_fk`` and
``importlib.import_module("derive.fk")`` reach the module; ``import derive.fk
as m`` gives the function (Python reads that statement as an attribute).

Example (the seed's arm with symbolic link lengths)::

    import derive
    arm = derive.robot("thesis_arm")
    d = derive.fk(arm, "dualquat", symbolic=True)
    d.q, d.parameters      # (q1, ..., q6), (l0, l1, l2)
    d.pose                 # 7 sympy expressions x, y, z, qw, qx, qy, qz
    d.counts.mul           # multiplications of the generated code
    print(derive.ik(arm).plan)
    derive.generate(arm, "out", forms=["poe", "dualquat"])
"""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import Callable, Iterable, Optional, Sequence, Union

from . import loaders
from .derivation import Derivation, GeneratedFiles, IKDerivation, inline
from .fk import FORMS as FK_FORMS
from .ik.derive_ik import IK_FORMS
from .robot import Robot, RobotError, printable

__all__ = ["robot", "robot_from_axes", "fk", "ik", "generate", "load", "explain", "available_fk_forms", "available_ik_forms",
           "regenerate_command", "Derivation", "IKDerivation", "GeneratedFiles", "inline",
           "FK_FORMS", "IK_FORMS", "EMIT_KINDS"]

#: What :func:`generate` can write: ``code`` (NumPy module, C header and source), ``latex``
#: (the derivation as a document), ``listing`` (with it, the programs as an appendix).
EMIT_KINDS = ("code", "latex", "listing", "ikfast")

RobotLike = Union[Robot, str, Path]
Progress = Optional[Callable[[str], None]]


# ---------------------------------------------------------------------------
# the robot


def robot(spec: RobotLike, *, base: str = None, tip: str = None, name: str = None,
          exact_geometry: bool = False, near_angle_tol: float = None,
          near_distance_tol: float = None) -> Robot:
    """Load a robot.

    Args:
        spec: a shipped robot name (``"staubli_tx60"``, ``"ur5"``, ...), the path
            of a robot or D-H file (``.yaml``/``.yml``) or of a URDF (``.urdf``).
            A :class:`~derive.robot.Robot` is returned as it is (renamed when
            ``name`` is given).
        base: the URDF link the chain starts from (required for a URDF).
        tip: the URDF link the chain ends at (required for a URDF): the tool
            frame is this link's frame.
        name: the robot's name, used for the output directory, the file names
            and the C symbols.  Default: the file's ``name``; for a URDF the
            robot's name and the tip link, ``<robot>_<tip>``, so that two chains
            of one file get two names.
        exact_geometry: take the file's numbers as written; by default the
            geometry cleaner (:mod:`derive.geometry`) snaps round-off such as
            ``1.57079632679`` for pi/2 to exact values and records each snap
            in ``Robot.snaps``.
        near_angle_tol: near-ideal IK (:mod:`derive.ik.near`): axes within
            this angle (rad) count as parallel for a family (default 1e-3).
        near_distance_tol: near-ideal IK: axes within this distance, times the
            arm's length scale, count as intersecting (default 1e-3).

    Returns:
        The :class:`~derive.robot.Robot`: joints as screw axes in the base frame
        at q = 0, the home pose, the file's parameters, a D-H table when one was
        given or can be derived from the axes.

    Raises:
        RobotError: bad input (file, chain, names), with a one-line message
            naming the file and the problem.
    """
    if isinstance(spec, Robot):
        r = spec
        if name:
            from .robot import validate
            r = validate(replace(spec, name=name))
    else:
        r = loaders.load(str(spec), base=base, tip=tip, name=name, exact_geometry=exact_geometry)
    if near_angle_tol is not None or near_distance_tol is not None:
        from .ik import near
        tols = (near.ANGLE_TOL if near_angle_tol is None else float(near_angle_tol),
                near.DISTANCE_TOL_REL if near_distance_tol is None else float(near_distance_tol))
        args = list(r.load_args)
        for opt, v in (("--near-angle-tol", near_angle_tol), ("--near-distance-tol", near_distance_tol)):
            if v is not None:
                args += [opt, repr(float(v))]
        r = replace(r, near_tolerances=tols, load_args=tuple(args))
    return r


def robot_from_axes(name: str, axes: Sequence, points: Sequence, home_position: Sequence, *,
                    home_orientation: Sequence = (1, 0, 0, 0), types: Sequence[str] = None,
                    limits: Sequence = None, joint_names: Sequence[str] = None,
                    parameters: dict = None, source: str = "") -> Robot:
    """Describe a robot in Python: its joints as screw axes at q = 0 in the base frame.

    The same description as a robot file (the ``joints`` and ``home`` of
    ``docs/robot-files.md``), checked by the same code: every number may be
    an int, a float or an expression string in the ``parameters``
    (``"l0 + l1"``, ``"pi/2"``, read from its syntax tree, never evaluated).

    Example (the seed's arm)::

        arm = derive.robot_from_axes(
            "my_arm",
            axes=[(0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0)],
            points=[(0, 0, "l0"), (0, 0, "l0"), ("l1", 0, "l0")] + [("l1 + l2", 0, "l0")] * 3,
            home_position=("l1 + l2", 0, "l0"),
            parameters={"l0": 0.375, "l1": 0.29, "l2": 0.31})

    Args:
        name: the robot's name (files and C symbols are named after it).
        axes: one direction per joint (normalised; a norm off 1 by more
            than 1e-6 is an error, as in a robot file).
        points: one point on each joint's axis.
        home_position: the tool frame's origin at q = 0.
        home_orientation: the tool frame's rotation at q = 0, a unit
            quaternion ``(w, x, y, z)``.
        types: ``"revolute"`` or ``"prismatic"`` per joint (default: all revolute).
        limits: ``(lower, upper)`` or None per joint (default: no limits).
        joint_names: the joints' names (default ``joint_1``, ``joint_2``, ...).
        parameters: ``{name: value}``, the link lengths :func:`fk` and
            :func:`generate` keep as symbols with ``symbolic=True``.
        source: where the numbers come from (quoted in the generated files).

    Returns:
        The :class:`~derive.robot.Robot`, with a D-H table derived from the axes
        when there is one (so every formulation applies).  It has no file to
        regenerate it from: :func:`generate` quotes ``derive NAME`` in its
        banners unless it is given ``command=``.

    Raises:
        RobotError: the same one-line errors a robot file with these values gets.
    """
    from .loaders import with_dh
    from .loaders.yaml_file import robot_from_mapping
    n = len(axes)
    for what, seq in (("points", points), ("types", types), ("limits", limits),
                      ("joint_names", joint_names)):
        if seq is not None and len(seq) != n:
            raise RobotError(printable(name, 80), what, f"{len(seq)} entries for {n} axes")

    def value(v):
        return v if isinstance(v, str) else float(v)

    def vec(v):
        return [value(c) for c in v]

    joints = []
    for i in range(n):
        j = {"name": joint_names[i] if joint_names else f"joint_{i + 1}",
             "type": types[i] if types else "revolute",
             "axis": vec(axes[i]), "point": vec(points[i])}
        if limits is not None and limits[i] is not None:
            j["limits"] = vec(limits[i])
        joints.append(j)
    data = {"name": name, "source": source, "joints": joints,
            "home": {"position": vec(home_position), "orientation": vec(home_orientation)}}
    if parameters:
        data["parameters"] = {k: value(v) for k, v in parameters.items()}
    r = robot_from_mapping(data, printable(name, 80) if isinstance(name, str) else "robot", "robot")
    return with_dh(replace(r, origin=""))


def _robot(r: RobotLike) -> Robot:
    return r if isinstance(r, Robot) else robot(r)


def _check_symbolic(r: Robot, symbolic: bool):
    if symbolic and not r.parameters:
        raise RobotError(printable(r.origin) or printable(r.name, 80), "",
                         "--symbolic needs a robot file with 'parameters'")


def available_fk_forms(r: RobotLike, symbolic: bool = False) -> tuple:
    """The FK formulations that apply to the robot (``dh`` needs a D-H table:
    given, or derived from the axes, which is numeric, so not with ``symbolic``)."""
    from .fk import available_forms
    return available_forms(_robot(r), symbolic=symbolic)


def available_ik_forms(r: RobotLike, symbolic: bool = False) -> tuple:
    """The IK formulations generated for the robot: () when it has no IK plan."""
    from .ik.derive_ik import available_ik_forms as forms
    from .ik.plan import plan
    r = _robot(r)
    try:
        plan(r)
    except RobotError:
        return ()
    return forms(r, symbolic=symbolic)


# ---------------------------------------------------------------------------
# forward kinematics


def fk(robot: RobotLike, form: str = "dualquat", *, symbolic: bool = False,
       angle_sums: bool = False) -> Derivation:
    """Derive the forward kinematics of a robot in one formulation.

    Args:
        robot: a :class:`~derive.robot.Robot` or anything :func:`robot` accepts.
        form: ``"dh"`` (product of D-H link matrices), ``"poe"`` (product of
            exponentials, 4x4 matrices), ``"quaternion"`` (rotation quaternion and
            translation vector) or ``"dualquat"`` (unit dual quaternions).
        symbolic: keep the robot file's parameters (link lengths) as symbols.
        angle_sums: rewrite ``c_i c_j - s_i s_j`` and the like as the cosine or
            sine of ``q_i + q_j``: fewer multiplications, more trig calls.

    Returns:
        A :class:`Derivation` with the joint symbols, the pose and matrix as
        sympy expressions, the program, its op counts and its LaTeX.

    Raises:
        RobotError: the formulation does not apply to this robot, or
            ``symbolic`` for a robot without parameters.
    """
    from .fk import available_forms, derive_fk
    r = _robot(robot)
    _check_symbolic(r, symbolic)
    if form not in available_forms(r, symbolic=symbolic):
        raise RobotError(printable(r.name, 80), "", f"formulation {form!r} not available "
                         f"(available: {', '.join(available_forms(r, symbolic=symbolic))})")
    return Derivation(r, form, symbolic, angle_sums,
                      derive_fk(r, form, symbolic=symbolic, angle_sums=angle_sums))


# ---------------------------------------------------------------------------
# inverse kinematics


def ik(robot: RobotLike, form: str = "poe", *, symbolic: bool = False) -> IKDerivation:
    """Derive the closed-form inverse kinematics of a 6R arm in one formulation.

    Args:
        robot: a :class:`~derive.robot.Robot` or anything :func:`robot` accepts.
        form: ``"poe"`` (rotation matrices), ``"quaternion"``, ``"dualquat"``
            (the wrist centre by Plücker lines) or ``"dh"`` (the wrist read off
            the D-H rotation).
        symbolic: keep the robot file's parameters as symbols.

    Returns:
        An :class:`IKDerivation` with the plan, the program and its op counts.

    Raises:
        RobotError: the arm has no closed-form IK plan here (the message says
            why), the formulation does not apply, or ``symbolic`` for a robot
            without parameters.
    """
    from .ik.derive_ik import available_ik_forms as forms, derive_ik
    from .ik.plan import plan
    r = _robot(robot)
    _check_symbolic(r, symbolic)
    pl = plan(r)
    ok = forms(r, symbolic=symbolic)
    if form not in ok:
        raise RobotError(printable(r.name, 80), "", f"IK formulation {form!r} not available "
                         f"(available: {', '.join(ok)})")
    return IKDerivation(r, form, symbolic, pl, derive_ik(r, form, symbolic=symbolic))


def _explain_free(r: Robot, free: str, geometry: str, method: str = "auto") -> str:
    """--explain with --free: the free joint, the family check, the chain's plan (or,
    at an end joint without a closed form, the general method's plan of the chain)."""
    from .ik.free import chain_at, free_chain, free_index, reduce_chain
    try:
        if method == "general":
            raise RobotError(r.name, "--free", "--method general")
        fc = free_chain(r, free)
    except RobotError as e:
        from .ik.families.general_6r import general_reason
        from .ik.plan import plan_general
        from .ik.structure import analyse
        i = free_index(r, free)
        chain = chain_at(reduce_chain(r, i), 0.0)
        if i not in (0, r.n - 1) or general_reason(analyse(chain)) is not None:
            raise
        arm = ", ".join(str(k + 1) for k in range(r.n) if k != i)
        why = "forced by --method general" if method == "general" else e.problem
        return "\n".join([
            f"free joint: {printable(free, 60)} (joint {i + 1}), a run-time input at an end of the chain: the "
            f"other joints' axes do not move with it; their 6R chain (the arm's joints {arm}) is solved by "
            f"the general 6R method for the target moved by it ({why})",
            plan_general(chain).explain(), geometry])
    theta = 0.0 if fc.index in (0, r.n - 1) else fc.samples[1][0]
    from .ik.derive_ik import explain_generated
    from .ik.plan import plan
    arm = ", ".join(str(k + 1) for k in range(r.n) if k != fc.index)
    return "\n".join([fc.explain(), f"the 6R chain's plan at θ{fc.index + 1} = {theta:.4g} (in the chain's "
                      f"joint numbers 1-6: the arm's joints {arm}):",
                      plan(fc.at(theta)).explain(), geometry, explain_generated()])


def _suggest_free(r: Robot) -> str:
    """For a 7-joint arm: each joint as the free one, its chain's family (or
    why none holds), and the suggested joint."""
    from .ik.free import free_chain
    lines, ends, inner = [], [], []
    for i, j in enumerate(r.joints):
        try:
            fc = free_chain(r, j.name)
        except RobotError as e:
            lines.append(f"  --free {printable(j.name, 40)}: {e.problem}")
            continue
        (ends if i in (0, r.n - 1) else inner).append(j.name)
        lines.append(f"  --free {printable(j.name, 40)}: family {fc.family} of the other joints' 6R chain "
                     "at every sampled value")
    if ends or inner:
        best = (ends or inner)[0]
        why = ("a joint at an end of the chain: the other joints' axes do not move with it, the chain's IK is "
               "its family's with the target moved" if ends else
               "no end joint has a family; inside the chain the axes move with it (cos, sin of its half "
               "angle kept as symbols)")
        head = (f"no IK plan without a free joint (7 joints); suggested: --free {printable(best, 40)} "
                f"({why})")
    else:
        from .ik.families.general_6r import general_reason
        from .ik.free import chain_at, reduce_chain
        from .ik.structure import analyse
        head = ("no IK plan (7 joints): no joint, held free, leaves a 6R chain of one closed-form family "
                "with a generated IK")
        end = next((i for i in (r.n - 1, 0) if r.joints[i].revolute
                    and general_reason(analyse(chain_at(reduce_chain(r, i), 0.0))) is None), None)
        if end is not None:
            head += (f"; suggested: --free {printable(r.joints[end].name, 40)} (a joint at an end of the chain: "
                     "the general 6R method solves the other joints' chain, whose axes do not move with it, "
                     "for the target moved by it)")
    return "\n".join([head] + lines)


def explain(robot: RobotLike, method: str = "auto", free: str = None) -> tuple:
    """``(text, has_ik)``: what ``derive ROBOT --explain`` prints, and whether
    the arm has an IK plan (an FK-only arm is explained too: its axis structure
    and why there is no plan).  A 6R arm without a closed-form family (or any
    6R arm with ``method="general"``) is explained with its general_6r plan
    (its elimination is derived for that: seconds)."""
    from .ik.derive_ik import explain_forms, explain_generated
    from .ik.plan import plan
    from .ik.structure import analyse
    r = _robot(robot)
    from .geometry import explain as explain_geometry
    r = replace(r, name=printable(r.name, 80), origin=printable(r.origin))  # printed, one line each
    geometry = ("geometry as written (--exact-geometry): no round-off snapped"
                if "--exact-geometry" in r.load_args else explain_geometry(r))
    if free is not None:
        return _explain_free(r, free, geometry, method), True
    if r.n == 7 and method == "auto":
        return analyse(r).describe() + "\n" + _suggest_free(r) + "\n" + geometry, False
    try:
        if method == "general":
            raise RobotError(r.name, "", "--method general")
        pl = plan(r)
        fallback = near_fallback(r, pl)[1] + "\n" if has_fallback(pl) else ""
        return pl.explain() + "\n" + fallback + geometry + "\n" + explain_forms(r) + "\n" + explain_generated(), True
    except RobotError as e:
        from .ik.families.general_6r import GENERAL_FORM, general_reason
        from .ik.plan import plan_general
        reason = general_reason(analyse(r))
        if reason is None:
            why = "forced by --method general" if method == "general" else f"no closed-form family: {e}"
            return (plan_general(r).explain() + f"\nmethod: general_6r ({why}); generated: ik() in the "
                    f"NumPy module {r.c_name}.py (IK formulation {GENERAL_FORM!r}) and {r.c_name}_ik() (with _ik_batch, "
                    f"_ik_nearest) in the C {r.c_name}.c and .h\n" + geometry), True
        if method == "general":
            e = f"the general method does not apply: {reason}"
        return analyse(r).describe() + f"\nno IK plan: {e}\n" + geometry, False


# ---------------------------------------------------------------------------
# files


def regenerate_command(r: Robot, *, forms=None, symbolic=False, angle_sums=False, ik=True,
                       emit=("code",), method: str = "auto", free: str = None) -> list:
    """The argument vector (without ``--out``) of the ``derive`` command that
    writes these files again: the robot arguments as they were given, then
    the options."""
    cmd = ["derive", *(r.load_args or (r.name,))]
    if forms:
        cmd += ["--forms", ",".join(forms)]
    for flag, on in (("--symbolic", symbolic), ("--angle-sums", angle_sums), ("--no-ik", not ik)):
        if on:
            cmd.append(flag)
    if tuple(emit) != ("code",):
        cmd += ["--emit", ",".join(emit)]
    if method != "auto":
        cmd += ["--method", method]
    if free is not None:
        cmd += ["--free", free]
    return cmd


#: IK methods of :func:`generate` (``derive ROBOT --method``)
METHODS = ("auto", "general")


def _general_or_note(r: Robot, why: RobotError, symbolic: bool, method: str, progress, free=None) -> tuple:
    """``((plan, fill program) or None, note)``: the general 6R IK of ``r`` when no closed-form
    family applies (``why``) or ``method`` is ``"general"``, else why IK is not generated.
    ``free``: (7-joint arm, its free end joint) whose 6R chain ``r`` is (general_fill's)."""
    from .ik.families.general_6r import general_reason
    from .ik.general_check import ROUND_TRIP_MIN, round_trip
    from .ik.plan import plan_general
    from .ik.programs.general_6r import general_fill
    from .ik.structure import analyse
    reason = general_reason(analyse(r))
    closed = "" if method == "general" else f"no closed-form family ({why}); "
    if reason is not None:
        return None, f"IK not generated: {why}" if method != "general" else f"IK not generated: {reason}"
    if symbolic:
        return None, f"IK not generated: {closed}the general 6R method has no --symbolic form"
    t = time.perf_counter()
    try:
        pl = plan_general(r, progress)
    except RobotError as e:  # the elimination failed its generation-time checks: FK only
        return None, f"IK not generated: {closed}general 6R method: {e}"
    found, tried, missed = round_trip(pl, r)
    if found < ROUND_TRIP_MIN * tried:
        return None, (f"IK not generated: {closed}general 6R method: its generation-time round trip "
                      f"returned the generating joint vector for {found} of {tried} random poses only"
                      + (f" (e.g. not for q = {', '.join(f'{x:.4g}' for x in missed)})" if missed is not None
                         else f" (fewer than {ROUND_TRIP_MIN:.0%} of them)")
                      + ": the elimination loses solutions on this arm")
    fill = general_fill(pl, free=free)
    _stage(progress, f"IK general_6r: elimination derived ({pl.general.seconds:.2f} s), fill program, CSE", t)
    note = (f"IK: general_6r method ({closed}variable θ{pl.general.variable}, lift {pl.general.lift}): "
            f"ik() in the NumPy module {r.c_name}.py and {r.c_name}_ik() in the C {r.c_name}.c")
    return (pl, fill), note


def has_fallback(pl, symbolic: bool = False) -> bool:
    """Whether plan ``pl``'s generated IK gets the per-pose fallback to the general 6R
    method (:func:`near_fallback`): a near-ideal arm's, or an exact-geometry
    ``three_parallel`` arm's (its SP6 program, or that of the reversed chain), not symbolic."""
    from .ik.plan import FAMILY_THREE_PARALLEL_SKEW, REVERSED_PREFIX
    return not symbolic and (pl.idealisation is not None or
                             pl.family in (FAMILY_THREE_PARALLEL_SKEW, REVERSED_PREFIX + FAMILY_THREE_PARALLEL_SKEW))


def near_fallback(r: Robot, pl, progress=None) -> tuple:
    """``((general plan, fill program, σ threshold or None) or None, note)``: the per-pose
    fallback of plan ``pl`` of ``r`` (:func:`has_fallback`): the general 6R method of the true
    arm ``r``, gated by its generation-time round trip, for the poses whose closed-form
    solutions are untrusted (general_runtime.untrusted): for a near-ideal plan
    (``pl.idealisation``) the polished ones (near.py FALLBACK_SIGMA_ANGLE,
    FALLBACK_SIGMA_DISTANCE; the σ threshold), for an exact-geometry three_parallel plan
    (σ None) the SP6 program's (a real SP6 root with SP3 reachable that fails the FK check;
    not the count rules: odd counts are a singular pose's, none an unreachable one's); the note says what was generated, or why there is no fallback."""
    from .ik import near
    idl = pl.idealisation
    why = RobotError(r.name, "IK", "near-ideal fallback" if idl is not None else "SP6 fallback")
    found, note = _general_or_note(r, why, False, "general", progress)
    if found is None:
        return None, (f"no per-pose fallback to the general 6R method ({note[len('IK not generated: '):]}): "
                      f"every pose gets the {'polished ' if idl is not None else ''}closed form")
    if idl is None:
        return found + (None,), (
            f"per-pose fallback: a pose whose SP6 solutions are untrusted (a real SP6 root, SP3 reachable, "
            f"that fails the FK check) is solved by the general 6R method of the arm (variable "
            f"θ{found[0].general.variable}, lift {found[0].general.lift}; its generation-time round trip "
            f"passed), up to {found[0].max_solutions} solutions")
    sigma = idl.fallback_sigma
    return found + (sigma,), (
        f"per-pose fallback: a pose whose polished solutions are untrusted (two exact solutions within "
        f"{near.FALLBACK_DUPLICATE_TOL:g} rad, an odd number of exact solutions or none, or one with "
        f"σ_min(J) <= {sigma:.3g}: the larger of {near.FALLBACK_SIGMA_ANGLE:g} × the largest angle "
        f"{idl.size('angle'):.3g} rad and {near.FALLBACK_SIGMA_DISTANCE:g} × the largest distance / L "
        f"{idl.size('distance'):.3g} of the idealisation) is solved by the general 6R method of the true "
        f"arm (variable θ{found[0].general.variable}, lift {found[0].general.lift}; its generation-time "
        f"round trip passed), up to {found[0].max_solutions} solutions")


def _free_general(r: Robot, free: str, why: RobotError, progress) -> tuple:
    """(index of the free joint, (plan, fill program)): the general 6R method for the chain of
    the other joints of the 7-joint ``r`` with its end joint ``free`` free, the fill program
    taking the free joint's angle (the target moved by it); ``why`` raised again when ``free``
    is not at an end of the chain or the method does not apply."""
    from .ik.free import chain_at, free_index, reduce_chain
    i = free_index(r, free)
    if i not in (0, r.n - 1):
        raise why
    chain = chain_at(reduce_chain(r, i), 0.0)
    found, note = _general_or_note(chain, why, False, "general", progress, free=(r, i))
    if found is None:
        # the general method's reason first (the message is shortened at its end)
        raise RobotError(why.source, why.where, f"{note[len('IK not generated: '):]}; and {why.problem}")
    return i, found


def _stage(progress, text, t0):
    if progress is not None:
        progress(f"[derive] {text} ({time.perf_counter() - t0:.2f} s)")


def generate(robot: RobotLike, out: Union[str, Path] = "generated", *,
             forms: Optional[Sequence[str]] = None, symbolic: bool = False,
             emit: Iterable[str] = ("code",), progress: Progress = None,
             angle_sums: bool = False, ik: bool = True, command: Sequence[str] = None,
             method: str = "auto", free: str = None) -> GeneratedFiles:
    """Derive a robot's FK (and IK where it has a plan) and write the solvers.

    Writes ``<out>/<name>/<name>.py`` (NumPy), ``.h`` and ``.c`` (C99) for
    ``emit=("code",)``, and ``<name>.tex`` for ``"latex"``.  This is what the
    ``derive ROBOT`` command runs.

    Args:
        robot: a :class:`~derive.robot.Robot` or anything :func:`robot` accepts.
        out: the output directory; the files go to its subdirectory named
            after the robot (which is checked to stay inside ``out``).
        forms: the formulations to generate, FK and IK alike (default: every
            one that applies).
        symbolic: keep the parameters as symbols: the generated functions take
            them as arguments (NumPy keywords, a C array ``p[]``).
        emit: ``"code"``, ``"latex"`` (``"listing"`` adds the programs to
            it), ``"ikfast"``: ``<name>_ikfast_solver.cpp`` for MoveIt's IKFast
            plugin, with the code files it includes (an arm with IK, numeric
            parameters; else a RobotError before anything is derived).
        progress: called with one line of text per stage (loading, each
            derivation, writing), or None for silence.  With a callable, a
            progress bar over the derivations is also shown on stderr when
            stderr is a terminal.
        angle_sums: as in :func:`fk`.
        ik: generate IK (for arms with a plan); False for FK only.
        command: the argument vector the banners quote as the way to
            regenerate the files (default: the ``derive`` command for these
            arguments, see :func:`regenerate_command`).
        method: ``"auto"``: a closed-form IK family where one applies, else, for
            a 6R arm, the general method (ik/families/general_6r.py: ``ik()``
            in the NumPy module, IK formulation ``"general"``, and ``<name>_ik``,
            ``<name>_ik_general``, ``_ik_batch``, ``_ik_nearest`` in the C
            ``<name>.c``, ``.h``); ``"general"``: the general method
            on any 6R arm instead of the closed form.
        free: the name of a joint of a 7-joint arm whose angle becomes a
            run-time input (ik/free.py): the IK of the other joints' 6R chain
            for every value, with one closed-form family checked at sampled
            values (a RobotError naming the joint when none holds).  NumPy
            ``ik(pose, free, ...)`` and ``ik_sweep``, C ``<name>_ik(pose, free, q,
            flags)``.

    Returns:
        The written paths, a :class:`GeneratedFiles` (a list) that also holds
        the formulations and op counts.

    Raises:
        RobotError: bad input or a formulation that does not apply, before
            anything is written; file-system problems while writing.
    """
    from .emit import check_out, write_ikfast, write_latex, write_robot
    from .fk import available_forms, derive_fk
    from .opcount import count_program
    from .progress import bar
    emit = tuple(e.strip() for e in emit if e.strip())
    unknown = sorted(set(emit) - set(EMIT_KINDS))
    if unknown:
        raise RobotError("--emit", "", f"unknown value(s) {', '.join(unknown)} "
                         f"(expected {', '.join(EMIT_KINDS)})")
    check_out(out)  # before the derivation, not after it
    r = _robot(robot)
    shown = printable(r.name, 80)
    available = available_forms(r, symbolic=symbolic)
    if forms:
        asked = tuple(forms)
        bad = [f for f in asked if f not in available]
        if bad:
            raise RobotError(shown, "", f"formulation(s) {', '.join(bad)} not available "
                             f"(available: {', '.join(available)})")
        use = asked
    else:
        use = available
    _check_symbolic(r, symbolic)
    if method not in METHODS:
        raise RobotError("--method", "", f"unknown method {method!r} (expected {', '.join(METHODS)})")
    ik_forms, ik_note, general, free_chain, free_at, fallback = (), "", None, None, None, None
    if free is not None:
        from .ik.free import free_chain as make_free_chain
        why = ("--no-ik" if not ik else "--symbolic" if symbolic else
               "--emit latex (the document has no free-joint IK yet)" if {"latex", "listing"} & set(emit) else "")
        if why:
            raise RobotError(shown, "--free", f"not with {why}")
        t = time.perf_counter()
        try:
            if method == "general":
                raise RobotError(shown, "--free", "--method general")
            free_chain = make_free_chain(r, free)
        except RobotError as e:
            # no closed form for every value: at an end of the chain the other joints' axes
            # stay put and the general 6R method solves their chain for the moved target
            free_at, general = _free_general(r, free, e, progress)
            ik_note = (f"IK: general_6r method for the 6R chain of the joints other than the free "
                       f"{printable(free, 60)} ({'--method general' if method == 'general' else e.problem})")
            if progress is not None:
                progress(f"[derive] {ik_note}")
        else:
            free_at = free_chain.index
            _stage(progress, f"free joint {printable(free, 60)}: family {free_chain.family} at every sample", t)
            from .ik.derive_ik import IK_FORMS as all_ik
            ik_forms = tuple(f for f in all_ik if f != "dh" and f in use)
            if not ik_forms:
                raise RobotError(shown, "--free", f"none of the formulations {', '.join(use)} has IK for it")
    if ik and free is None:
        from .ik.derive_ik import available_ik_forms as ik_available, has_program
        from .ik.plan import plan
        try:
            if method == "general":
                raise RobotError(shown, "", "--method general")
            pl = plan(r)
            if not has_program(pl):  # a numeric plan only (e.g. SP5 families): the general method generates
                raise RobotError(shown, "IK", f"family {pl.family} has no generated IK yet")
        except RobotError as e:
            general, ik_note = _general_or_note(r, e, symbolic, method, progress)
        else:
            ik_forms = tuple(f for f in ik_available(r, symbolic=symbolic) if f in use)
            if not ik_forms:
                ik_note = (f"IK not generated: none of the formulations {', '.join(use)} has IK "
                           "for this arm")
            elif has_fallback(pl, symbolic):
                fallback, ik_note = near_fallback(r, pl, progress)
        if ik_note and progress is not None:
            progress(f"[derive] {ik_note}")
    if "ikfast" in emit:
        why = ("--no-ik" if not ik else "--symbolic (IKFast's interface takes no link lengths)"
               if symbolic else "the general 6R method has no IKFast wrapper" if general is not None
               else ik_note[len("IK not generated: "):] if ik_note.startswith("IK not generated: ") else "")
        if why:
            raise RobotError(shown, "--emit ikfast", f"needs the arm's IK; not written: {why}")
    stages = [("FK", f) for f in use] + [("IK", f) for f in ik_forms]
    programs, ik_programs = {}, {}
    from .ik.derive_ik import derive_ik
    for kind, form in bar(stages, desc=f"derive {shown}", unit="derivation",
                          enabled=progress is not None):
        t = time.perf_counter()
        if kind == "FK":
            programs[form] = derive_fk(r, form, symbolic=symbolic, angle_sums=angle_sums)
            _stage(progress, f"FK {form}: derived, simplified, CSE", t)
        else:
            ik_programs[form] = derive_ik(r, form, symbolic=symbolic, free=free_chain,
                                          fallback=fallback is not None and pl.idealisation is None)
            _stage(progress, f"IK {form}: derived, CSE", t)
    t = time.perf_counter()
    if command is None:
        command = regenerate_command(r, forms=forms, symbolic=symbolic, angle_sums=angle_sums,
                                     ik=ik, emit=emit, method=method, free=free)
    paths = []
    if "code" in emit or "ikfast" in emit:  # the IKFast file includes <name>.c and .h
        paths += write_robot(r, programs, out, symbolic=symbolic, ik_programs=ik_programs,
                             command=list(command), general=general, free=free_at, fallback=fallback)
    if "ikfast" in emit:
        paths.append(write_ikfast(r, out, command=list(command), free=free_at))
    if "latex" in emit or "listing" in emit:
        paths.append(write_latex(r, programs, out, symbolic=symbolic, ik_programs=ik_programs,
                                 command=list(command), listing="listing" in emit,
                                 general=None if general is None else general[0]))
    _stage(progress, f"wrote {', '.join(printable(p) for p in paths)}", t)
    counts = {f"fk_{f}": count_program(p) for f, p in programs.items()}
    counts.update({f"ik_{f}": count_program(p) for f, p in ik_programs.items()})
    for g in (general, fallback):
        if g is not None:
            counts[g[1].name] = count_program(g[1])
    if general is not None:
        from .ik.families.general_6r import GENERAL_FORM
        ik_forms = (GENERAL_FORM,)  # the NumPy module's IK_FORMS
    return GeneratedFiles(paths, robot=r, directory=Path(out) / r.c_name, fk_forms=use,
                          ik_forms=ik_forms, ik_note=ik_note, counts=counts)


# ---------------------------------------------------------------------------
# the generated C from Python


def load(robot: RobotLike, *, generated: Union[str, Path] = None, cache: Union[str, Path] = None,
         cc: str = None, cflags: Union[str, Sequence[str]] = None):
    """The robot's generated C, compiled on first use, as a module with the
    interface of its generated NumPy module.

    The module has ``fk(q, form=None)``, ``fk_matrix``, ``ik(pose, form=None, *,
    within_limits=False, seed=None)`` (the NumPy module's ``IKSolutions``, the
    solutions in the same slots), ``pose_to_matrix`` and the constants
    (``N_JOINTS``, ``LIMITS``, ``FORMS``, ``IK_FORMS``, ``MAX_SOLUTIONS``, ...);
    ``fk``, ``fk_matrix`` and ``ik`` also take ``threads=`` (1 to 64: a batch split
    over that many threads).  ``NUMPY`` is the NumPy module, ``BUILD`` says where
    the extension is and whether this call built it.  One pose goes to the
    formulation's C function, an array of poses (..., 7) to the batch kernel in
    one call, read in place when it is C-contiguous float64.

    The extension is built with the system C compiler into the cache directory
    (``cache``, else $DERIVE_CACHE, else ``~/.cache/derive``), keyed by a hash of
    the C sources, the compiler and its version, the flags and the Python and
    NumPy versions; a change to any of them builds again, and two processes
    building at once both succeed.  Without a working compiler (or when the
    build fails) a RuntimeWarning says why, once, and the NumPy module is
    returned instead.  ``BUILD.ik`` is ``"c"`` for an arm with IK (a closed-form
    family or the general 6R method), None for an FK-only arm.

    Args:
        robot: a :class:`~derive.robot.Robot` or anything :func:`robot` accepts.
        generated: a directory the robot's files were generated into
            (``<generated>/<name>/<name>.c`` ...), used as they are; by default
            they are generated into the cache (once per robot and derive version).
        cache: the cache directory.
        cc: the compiler command (default: $CC, else ``cc``).
        cflags: the compiler flags (default ``-O2``); ``-fPIC -shared`` and the
            include directories are added.

    Raises:
        RobotError: bad robot input.  FileNotFoundError: ``generated`` does not
            hold the robot's files.
    """
    from . import binding
    return binding.load(_robot(robot), generate=generate, generated=generated, cache=cache, cc=cc,
                        cflags=cflags)

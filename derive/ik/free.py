"""7-joint arms with a free joint: the 6R chain that remains for every value of it.

With joint ``f`` held at θ, ``T = e^{ξ1θ1} … e^{ξfθ} … e^{ξ7θ7} M``; moving
``e^{ξfθ}`` to the tool end through the joints after it,
``e^{ξfθ} e^{ξkθk} = e^{ξk'θk} e^{ξfθ}`` with ``ξk' = Ad(e^{ξfθ}) ξk``, gives
the 6R chain of the other joints, those after ``f`` rotated by θ about axis
``f``, with the home pose ``M' = e^{ξfθ} M``.  θ enters the chain as its half
angle's cosine and sine ``(ĉ, ŝ)`` (the home quaternion needs them), two
parameters written like the link lengths of ``--symbolic``: every axis, point
and home entry of the chain is a polynomial in ĉ, ŝ.

The IK family of that chain is chosen once, for every θ: :func:`free_chain`
plans the chain at FAMILY_SAMPLES values of θ and accepts a family only if
every sample gets it (and the same subproblem sequence); else a RobotError
names the joint and the samples that disagree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import sympy as sp

from ..robot import Joint, Robot, RobotError, printable

#: the free joint's half-angle cosine and sine, the chain's two parameters
FREE_SYMBOLS = (sp.Symbol("free_ch", real=True), sp.Symbol("free_sh", real=True))
#: free-joint values (fractions of its range, or of [-π, π] without limits) the family is checked at
FAMILY_SAMPLES = (0.0, 0.13, 0.29, 0.5, 0.61, 0.83, 1.0)


@dataclass(frozen=True)
class FreeChain:
    """The 6R chain of a 7-joint arm with joint ``index`` (0-based) free."""

    robot: Robot  # the 7-joint arm
    index: int  # the free joint, 0-based
    chain: Robot  # the 6R chain, parameters FREE_SYMBOLS (with placeholder values)
    family: str  # its IK family, the same at every sample
    samples: tuple  # ((θ, family), ...) the samples the family was checked at

    @property
    def symbols(self) -> tuple:
        """(ĉ, ŝ): the symbols of cos(θ/2), sin(θ/2) in ``chain``."""
        return FREE_SYMBOLS

    @property
    def name(self) -> str:
        return self.robot.joints[self.index].name

    def at(self, theta: float) -> Robot:
        """The chain with θ substituted (numeric)."""
        return chain_at(self.chain, theta)

    def explain(self) -> str:
        vals = ", ".join(f"{t:.4g}" for t, _ in self.samples)
        return (f"free joint: {self.name} (joint {self.index + 1}), a run-time input; the 6R chain of "
                f"the other joints (those after it rotated by θ{self.index + 1} about its axis, home "
                f"e^(ξ{self.index + 1} θ{self.index + 1}) M) is of family {self.family} at every sampled "
                f"θ{self.index + 1} ({vals} rad), derived once with cos(θ{self.index + 1}/2), "
                f"sin(θ{self.index + 1}/2) as symbols")


def free_index(robot: Robot, name: str) -> int:
    """The 0-based index of the joint called ``name`` (a RobotError otherwise)."""
    src = robot.origin or robot.name
    names = [j.name for j in robot.joints]
    if name not in names:
        raise RobotError(src, "--free", f"no joint named {printable(name, 60)!r} "
                         f"(joints: {', '.join(printable(n, 40) for n in names)})")
    i = names.index(name)
    if robot.n != 7:
        raise RobotError(src, "--free", f"a free joint needs a 7-joint arm; this one has {robot.n}")
    if not robot.joints[i].revolute:
        raise RobotError(src, "--free", f"joint {printable(name, 60)!r} is prismatic; a free joint is revolute here")
    return i


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _rotate(k, c, s, v):
    """Rodrigues: R(k, θ) v with c = cos θ, s = sin θ."""
    kv = sum(a * b for a, b in zip(k, v))
    kx = _cross(k, v)
    return tuple(sp.expand(c * vi + s * xi + (1 - c) * kv * ki) for vi, xi, ki in zip(v, kx, k))


def reduce_chain(robot: Robot, index: int) -> Robot:
    """The 6R chain of ``robot`` (numeric) with joint ``index`` free, in FREE_SYMBOLS."""
    from ..algebra.quaternion import qmul
    r = robot.numeric()
    ch, sh = FREE_SYMBOLS
    c, s = ch * ch - sh * sh, 2 * ch * sh
    f = r.joints[index]
    k, pf = tuple(f.axis), tuple(f.point)

    def move(p):
        d = tuple(a - b for a, b in zip(p, pf))
        return tuple(sp.expand(a + b) for a, b in zip(_rotate(k, c, s, d), pf))

    joints = []
    for i, j in enumerate(r.joints):
        if i < index:
            joints.append(j)
        elif i > index:
            joints.append(replace(j, axis=_rotate(k, c, s, tuple(j.axis)), point=move(tuple(j.point))))
    home_q = tuple(sp.expand(x) for x in qmul((ch, sh * k[0], sh * k[1], sh * k[2]), tuple(r.home_orientation)))
    chain = replace(r, joints=tuple(joints), home_position=move(tuple(r.home_position)),
                    home_orientation=home_q, dh=None,
                    parameters=((ch, sp.Integer(1)), (sh, sp.Integer(0))))
    return chain


def chain_at(chain: Robot, theta: float) -> Robot:
    """``chain`` at the free value θ, numeric (exact rationals of cos, sin θ/2)."""
    ch, sh = FREE_SYMBOLS
    vals = ((ch, sp.Rational(repr(math.cos(theta / 2)))), (sh, sp.Rational(repr(math.sin(theta / 2)))))
    return replace(chain, parameters=vals).numeric()


def sample_values(joint: Joint) -> tuple:
    lo, hi = joint.sample_range
    return tuple(lo + t * (hi - lo) for t in FAMILY_SAMPLES)


def free_chain(robot: Robot, name: str) -> FreeChain:
    """The free-joint chain of ``robot`` with joint ``name`` free and its family,
    checked at every sample; a RobotError naming the joint when no one family
    with a generated IK holds at all of them."""
    from .derive_ik import has_program
    from .plan import plan
    i = free_index(robot, name)
    chain = reduce_chain(robot, i)
    seen = []
    for theta in sample_values(robot.joints[i]):
        # the family depends on the axes only: the home pose is left at the identity here, which
        # spares the reversed chain the snapping of a home rotation of rational entries (seconds)
        at = replace(chain_at(chain, theta), home_position=(0, 0, 0), home_orientation=(1, 0, 0, 0))
        try:
            pl = plan(at)
            fam = pl.family if has_program(pl) and pl.idealisation is None else (
                f"{pl.family} (no generated IK)" if pl.idealisation is None else f"{pl.family} (near-ideal only)")
        except RobotError as e:
            why = f"{e.where}: {e.problem}" if e.where else e.problem
            fam = f"no family ({why.split('; ')[0]}, ...)"
        seen.append((theta, fam))
    fams = {f for _, f in seen}
    src = robot.origin or robot.name
    if len(fams) != 1 or any(" " in f for f in fams):
        groups = {}
        for t, f in seen:
            groups.setdefault(f, []).append(f"{t:.4g}")
        detail = "; ".join(f"θ = {', '.join(ts)}: {f}" for f, ts in groups.items())
        raise RobotError(src, f"--free {printable(name, 60)}",
                         "no closed-form family with a generated IK holds for every value of the free "
                         f"joint (the 6R chain of the other joints, sampled: {detail})")
    return FreeChain(robot, i, chain, fams.pop(), tuple(seen))

"""``derive simulate KIND [ROBOT]``: the seed's section 6.1 experiments with the
generated solvers of the TX60 (the default; the paths are sized for it, and
any 6R arm with IK whose workspace holds them can take its place).

- ``single``: one TX60 carries a box along straight segments and an arc, the
  tool pointing down and turning with the arc.
- ``cooperative``: two TX60s facing each other (the second base rotated by pi
  about z and moved along x) carry a ball: their tool points stay on opposite
  sides of the ball, which also rolls about the grip axis.
- ``master-slave``: arm 1 (the master, a ball in its gripper) follows a path;
  arm 2 (the slave) is given the master's tool pose, from the FK of the
  master's chosen joints, with an offset across the ball, and follows it.

At every step the generated NumPy ``ik`` (all solutions, one batched call per
arm) gives the candidates; the valid one nearest the previous joint state
(angles compared mod 2 pi, and unwrapped onto the previous state within the
joint limits) is taken.  The pose error is FK of the chosen solution vs the
target, with the generated ``fk`` and with an independent product of
exponentials (``derive.arm3d``), whichever is worse.  A branch switch is a
step with some joint moving more than 0.5 rad; the singular flag of the chosen
solution is watched for changes.  Outputs per experiment in DIR: ``KIND.csv``
(the joint trajectories), ``KIND.png`` (arms at a few instants and the path)
and ``KIND.gif`` (the animation, matplotlib's Pillow writer).
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .args import ArgumentParser, add_quiet, add_robot_arguments, load_robot
from .. import genmod
from ..progress import bar, stderr_lines
from . import arm3d
from .arm3d import Arm, qaxis, qmul, transform, rot_z, wrap
from .simulate_files import write_csv, write_gif, write_png
from .simulate_paths import arc, frames_from, line, sample

KINDS = ("single", "cooperative", "master-slave")
ROBOT = "staubli_tx60"
BRANCH_STEP = 0.5          # rad: a joint step above this is a branch switch
DURATION = 10.0            # s: the simulated time of every experiment
BALL_R = 0.08
BASE2 = transform(rot_z(math.pi), (0.9, 0.0, 0.0))
#: The first step takes the solution nearest this posture (in each arm's own
#: base frame): shoulder facing the work, elbow up, wrist not flipped.
Q_READY = np.array([0.0, 0.5, 1.3, 0.0, 1.2, 0.0])


@dataclass
class Track:
    """One arm's run along its targets (world frame)."""
    label: str
    arm: Arm
    targets: np.ndarray                   # (N, 4, 4) world
    q: np.ndarray = None                  # (N, n)
    singular: np.ndarray = None           # (N,) bool, chosen solution
    n_valid: np.ndarray = None            # (N,) number of valid solutions
    pos_err: np.ndarray = None            # (N,) m
    rot_err: np.ndarray = None            # (N,) rad
    switches: list = field(default_factory=list)        # (step, joint, |dq|)
    singular_events: list = field(default_factory=list)  # (step, before, after)
    limit_steps: list = field(default_factory=list)
    missing_steps: list = field(default_factory=list)


def choose(cands, ref, arm):
    """Index and unwrapped joints of the candidate nearest ``ref`` (revolute
    angles mod 2 pi), preferring candidates within the joint limits."""
    c = cands.copy()
    rev = arm.revolute
    c[:, rev] = ref[rev] + wrap(cands[:, rev] - ref[rev])
    use_raw = ~arm.within_limits(c) & arm.within_limits(cands)
    c[use_raw] = cands[use_raw]
    ok = arm.within_limits(c)
    dist = np.linalg.norm(c - ref, axis=1)
    k = int(np.lexsort((dist, ~ok))[0])
    return k, c[k], bool(ok[k])


def follow(mod, arm, targets_world, label, q_ref=None, show=False):
    """Solve every target with one batched ``ik`` call, then walk the path
    (``show``: a progress bar over the steps when stderr is a terminal)."""
    T_base = arm.to_base(targets_world)
    poses = arm3d.matrix_to_pose(T_base)
    sol = mod.ik(poses)
    N = len(poses)
    tr = Track(label, arm, targets_world)
    tr.q = np.full((N, arm.n), np.nan)
    tr.singular = np.zeros(N, bool)
    tr.n_valid = sol.valid.sum(axis=1)
    prev = (Q_READY if q_ref is None else np.asarray(q_ref, float)).copy()
    for k in bar(range(N), desc=f"simulate: {label}", unit="step", enabled=show):
        idx = np.flatnonzero(sol.valid[k])
        if idx.size == 0:
            tr.missing_steps.append(k)
            tr.q[k] = prev
            continue
        j, qk, ok = choose(sol.q[k][idx], prev, arm)
        if not ok:
            tr.limit_steps.append(k)
        tr.q[k] = qk
        tr.singular[k] = bool(sol.singular[k][idx[j]])
        if k > 0:
            step = np.abs(qk - prev)
            if step.max() > BRANCH_STEP:
                tr.switches.append((k, int(step.argmax()), float(step.max())))
            if tr.singular[k] != tr.singular[k - 1]:
                tr.singular_events.append((k, bool(tr.singular[k - 1]), bool(tr.singular[k])))
        prev = qk
    # pose error: generated FK and the independent PoE, both against the target
    gen = mod.fk(tr.q)
    own = arm3d.matrix_to_pose(arm.fk_base(tr.q))
    e1p, e1r = arm3d.pose_errors(gen, poses)
    e2p, e2r = arm3d.pose_errors(own, poses)
    tr.pos_err = np.maximum(e1p, e2p)
    tr.rot_err = np.maximum(e1r, e2r)
    for k in tr.missing_steps:
        tr.pos_err[k] = tr.rot_err[k] = np.inf
    return tr


# ---------------------------------------------------------------------------
# the three experiments


def _box_edges(T, size=0.08):
    """Edges of a cube hanging below the tool (along its z), NaN-separated."""
    h = size / 2
    corners = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (0.01, 0.01 + size)])
    edges = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]
    pts = []
    for a, b in edges:
        pts += [corners[a], corners[b], [np.nan] * 3]
    pts = np.array(pts)
    return pts @ T[:3, :3].T + T[:3, 3]


def _ball_edges(center, r=BALL_R, R=np.eye(3)):
    t = np.linspace(0, 2 * np.pi, 33)
    rings = []
    for a, b in ((0, 1), (1, 2), (0, 2)):
        ring = np.zeros((33, 3))
        ring[:, a], ring[:, b] = r * np.cos(t), r * np.sin(t)
        rings += [ring, np.full((1, 3), np.nan)]
    return np.concatenate(rings) @ R.T + center


Q_DOWN = qaxis([1, 0, 0], math.pi)          # tool z pointing down
Q_PLUS_X = qaxis([0, 1, 0], math.pi / 2)    # tool z along +x
Q_MINUS_X = qaxis([0, 1, 0], -math.pi / 2)  # tool z along -x


def scenario_single(mod, robot, steps, show=False):
    a0 = math.atan2(-0.20, 0.40)
    yaw = lambda psi: qmul(qaxis([0, 0, 1], psi), Q_DOWN)
    segs = [line((0.40, -0.20, 0.25), (0.40, -0.20, 0.45), yaw(a0)),
            arc((0, 0, 0.45), (0, 0, 1), (0.40, -0.20, 0.45), -2 * a0,
                lambda s: yaw(a0 - 2 * a0 * s)),
            line((0.40, 0.20, 0.45), (0.40, 0.20, 0.25), yaw(-a0))]
    P, Q = sample(segs, steps)
    T = frames_from(P, Q)
    arm = Arm(robot)
    tr = follow(mod, arm, T, "arm1", show=show)
    objects = [[_box_edges(t) for t in tr.targets]]
    return [tr], P[None], objects


def _ball_path(steps):
    c0 = np.array([0.45, -0.15, 0.30])
    roll = -math.pi / 3
    segs = [line(c0, (0.45, -0.15, 0.50), (1.0, 0, 0, 0)),
            arc((0.45, 0, 0.50), (1, 0, 0), (0.45, -0.15, 0.50), -math.pi,
                lambda s: qaxis([1, 0, 0], roll * (0.5 - 0.5 * math.cos(math.pi * s)))),
            line((0.45, 0.15, 0.50), (0.45, 0.15, 0.30), qaxis([1, 0, 0], roll))]
    return sample(segs, steps)


#: The cooperating arms hold the ball from below its equator, each tool
#: axis pointing at the centre and tilted up by this angle (rad): a cradle,
#: and it keeps both wrists away from their singularity (axis 4 along axis 6).
CRADLE = 0.5


def scenario_cooperative(mod, robot, steps, show=False):
    C, Qb = _ball_path(steps)
    Rb = arm3d.quat_to_matrix(Qb)
    q1 = qaxis([0, 1, 0], math.pi / 2 - CRADLE)      # tool z = (cos, 0, sin) CRADLE
    q2 = qaxis([0, 1, 0], -math.pi / 2 + CRADLE)     # tool z = (-cos, 0, sin) CRADLE
    z1 = arm3d.quat_to_matrix(q1)[:, 2]
    z2 = arm3d.quat_to_matrix(q2)[:, 2]
    T1 = frames_from(C - BALL_R * (Rb @ z1), qmul(Qb, q1))
    T2 = frames_from(C - BALL_R * (Rb @ z2), qmul(Qb, q2))
    tr1 = follow(mod, Arm(robot), T1, "arm1", show=show)
    tr2 = follow(mod, Arm(robot, base=BASE2), T2, "arm2", show=show)
    balls = [_ball_edges(c, R=R) for c, R in zip(C, Rb)]
    return [tr1, tr2], np.stack([T1[:, :3, 3], T2[:, :3, 3], C]), [balls]


#: The master's tool axis points at the slave, tilted up by this angle (rad),
#: so that neither wrist passes through its singularity.
TILT = 0.45


def scenario_master_slave(mod, robot, steps, show=False):
    c = np.array([0.35, 0.0, 0.50])
    r = 0.12
    start = c + np.array([0, 0, -r])
    up = qaxis([0, 1, 0], math.pi / 2 - TILT)
    wob = lambda s: qmul(qaxis([0, 0, 1], 0.3 * math.sin(2 * math.pi * s)),
                         qaxis([0, 1, 0], math.pi / 2 - TILT + 0.2 * math.sin(2 * math.pi * s)))
    segs = [line((0.35, -0.15, 0.32), start, up),
            arc(c, (1, 0, 0), start, 2 * math.pi, wob)]
    P, Q = sample(segs, steps)
    T1 = frames_from(P, Q)
    m = Arm(robot)
    tr1 = follow(mod, m, T1, "master", show=show)
    # what the master sends: its tool pose from FK of its chosen joints
    sent = mod.fk_matrix(tr1.q)                        # base 1 = world
    # the slave holds the ball from the far side, below its equator (CRADLE),
    # tool axis through the ball's centre: in the master's tool frame
    a = CRADLE + TILT
    u = np.array([math.sin(a), 0.0, math.cos(a)])
    offset = transform(arm3d.quat_to_matrix(qaxis([0, 1, 0], math.pi + a)),
                       BALL_R * (np.array([0.0, 0.0, 1.0]) + u))
    T2 = sent @ offset
    tr2 = follow(mod, Arm(robot, base=BASE2), T2, "slave", show=show)
    centres = sent[:, :3, 3] + BALL_R * sent[:, :3, 2]
    balls = [_ball_edges(cc, R=t[:3, :3]) for cc, t in zip(centres, sent)]
    return [tr1, tr2], np.stack([P, T2[:, :3, 3]]), [balls]


SCENARIOS = {"single": scenario_single, "cooperative": scenario_cooperative,
             "master-slave": scenario_master_slave}


# ---------------------------------------------------------------------------
# results and outputs


@dataclass
class SimResult:
    kind: str
    steps: int
    t: np.ndarray
    tracks: list
    paths: np.ndarray          # (k, N, 3) world polylines to draw
    objects: list              # per object: N NaN-separated polylines
    csv: Path = None
    png: Path = None
    gif: Path = None
    seconds: float = 0.0
    robot: str = ROBOT         # the arm's name

    @property
    def worst_pos(self):
        return max(float(t.pos_err.max()) for t in self.tracks)

    @property
    def worst_rot(self):
        return max(float(t.rot_err.max()) for t in self.tracks)

    @property
    def switches(self):
        return [(t.label, *s) for t in self.tracks for s in t.switches]

    @property
    def singular_events(self):
        return [(t.label, *s) for t in self.tracks for s in t.singular_events]

    def columns(self):
        many = len(self.tracks) > 1
        return [f"{t.label}.{j}" if many else j for t in self.tracks for j in t.arm.joint_names]

    def report(self) -> str:
        L = [f"{self.kind}: {self.steps} steps over {DURATION:g} s, "
             f"{len(self.tracks)} arm(s), {self.seconds:.1f} s"]
        for t in self.tracks:
            k = int(np.argmax(np.maximum(t.pos_err, t.rot_err)))
            L.append(f"  {t.label}: worst pose error {t.pos_err.max():.2e} m, "
                     f"{t.rot_err.max():.2e} rad (step {k}); valid solutions per step "
                     f"{int(t.n_valid.min())}..{int(t.n_valid.max())}; "
                     f"largest joint step {np.abs(np.diff(t.q, axis=0)).max():.3f} rad")
            for s, j, d in t.switches:
                L.append(f"    branch switch at step {s}: {t.arm.joint_names[j]} moves {d:.3f} rad")
            for s, a, b in t.singular_events:
                L.append(f"    singular flag {'on' if b else 'off'} at step {s}")
            if t.limit_steps:
                L.append(f"    outside the joint limits at {len(t.limit_steps)} steps "
                         f"(first {t.limit_steps[0]})")
            if t.missing_steps:
                L.append(f"    NO valid solution at {len(t.missing_steps)} steps "
                         f"(first {t.missing_steps[0]})")
            if not (t.switches or t.singular_events):
                L.append("    no branch switch, no singular-flag change")
        L.append(f"  wrote {self.csv}, {self.png}, {self.gif}")
        return "\n".join(L)


def run(kind, out_dir="sim", steps=200, frames=36, generated=None, write=True, robot=ROBOT,
        progress=None) -> SimResult:
    """One experiment with ``robot`` (a Robot or a spec; the paths are sized for
    the TX60), its solver generated afresh unless ``generated`` holds it;
    ``progress`` as in :func:`derive.generate` (and bars over the steps and
    the GIF frames)."""
    if kind not in SCENARIOS:
        raise ValueError(f"unknown simulation {kind!r} (one of {', '.join(KINDS)})")
    t0 = time.perf_counter()
    gen = genmod.cached(robot, generated, progress)
    mod = gen.module()
    if not hasattr(mod, "ik"):
        from ..robot import RobotError, printable
        raise RobotError(printable(gen.robot.name, 80), "", "no IK was generated for this robot")
    show = progress is not None
    tracks, paths, objects = SCENARIOS[kind](mod, gen.robot, steps, show=show)
    res = SimResult(kind, len(tracks[0].q), np.linspace(0, DURATION, len(tracks[0].q)),
                    tracks, paths, objects, robot=gen.robot.name)
    if write:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        stem = kind.replace("-", "_")
        res.csv, res.png, res.gif = out / f"{stem}.csv", out / f"{stem}.png", out / f"{stem}.gif"
        write_csv(res, res.csv)
        write_png(res, res.png)
        write_gif(res, res.gif, frames=frames, show=show)
    res.seconds = time.perf_counter() - t0
    return res


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = ArgumentParser(prog="derive simulate",
                        description="The seed's section 6.1 simulations with generated solvers "
                                    "(the paths are sized for the TX60, the default arm)")
    ap.add_argument("kind", choices=KINDS + ("all",))
    add_robot_arguments(ap, default=ROBOT)
    ap.add_argument("--out", default="sim", help="output directory (default: sim)")
    ap.add_argument("--steps", type=int, default=200, help="path samples (default: 200)")
    ap.add_argument("--frames", type=int, default=36, help="GIF frames (default: 36)")
    ap.add_argument("--generated", default=None,
                    help="use DIR/NAME/NAME.py already generated there "
                         "(default: generate afresh into a temporary directory)")
    add_quiet(ap)
    args = ap.parse_args(argv)
    if args.steps < 2:
        ap.error("--steps must be at least 2")
    robot = load_robot(args)
    progress = stderr_lines(args.quiet)
    kinds = KINDS if args.kind == "all" else (args.kind,)
    bad = False
    for k in kinds:
        res = run(k, args.out, args.steps, args.frames, args.generated, robot=robot,
                  progress=progress)
        print(res.report())
        bad |= any(t.missing_steps for t in res.tracks)
    return 1 if bad else 0

"""What ``derive simulate`` writes: the joint trajectories (CSV), the arms at a
few instants (PNG) and the animation (GIF, matplotlib's Pillow writer)."""
from __future__ import annotations

import csv

import numpy as np

from . import arm3d
from ..progress import bar


def write_csv(res, path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "t"] + res.columns())
        Q = np.concatenate([t.q for t in res.tracks], axis=1)
        for k in range(res.steps):
            w.writerow([k, f"{res.t[k]:.6f}"] + [repr(float(v)) for v in Q[k]])


_COLORS = ("C0", "C3")


def _scene(res):
    pts = [t.arm.joint_positions(t.q).reshape(-1, 3) for t in res.tracks]
    pts.append(res.paths.reshape(-1, 3))
    pts.append(np.array([[0, 0, 0.0]]))
    return np.concatenate(pts)


def _draw_static(ax, res):
    for p in res.paths:
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "--", color="0.4", lw=1)
    for t in res.tracks:
        b = t.arm.base[:3, 3]
        ax.scatter([b[0]], [b[1]], [b[2]], marker="s", s=60, color="k")


def write_png(res, path, snapshots=5):
    plt = arm3d.pyplot()
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    _draw_static(ax, res)
    ks = np.linspace(0, res.steps - 1, snapshots).round().astype(int)
    for i, k in enumerate(ks):
        a = 0.25 + 0.75 * i / max(1, len(ks) - 1)
        for t, c in zip(res.tracks, _COLORS):
            arm3d.draw_arm(ax, t.arm.joint_positions(t.q[k]), color=c, alpha=a,
                           label=t.label if i == len(ks) - 1 else None)
        for obj in res.objects:
            o = obj[k]
            ax.plot(o[:, 0], o[:, 1], o[:, 2], color="C2", alpha=a, lw=1)
    arm3d.set_equal(ax, _scene(res))
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{res.kind}: {res.robot}, {res.steps} steps, worst pose error "
                 f"{res.worst_pos:.1e} m / {res.worst_rot:.1e} rad\n"
                 f"branch switches: {len(res.switches)}, singular-flag changes: "
                 f"{len(res.singular_events)}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_gif(res, path, frames=36, fps=12, show=False):
    plt = arm3d.pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    fig = plt.figure(figsize=(5, 4.5))
    ax = fig.add_subplot(projection="3d")
    _draw_static(ax, res)
    arm3d.set_equal(ax, _scene(res))
    ks = np.unique(np.linspace(0, res.steps - 1, min(frames, res.steps)).round().astype(int))
    arms = [arm3d.draw_arm(ax, t.arm.joint_positions(t.q[0]), color=c)
            for t, c in zip(res.tracks, _COLORS)]
    objs = [ax.plot(*o[0].T, color="C2", lw=1)[0] for o in res.objects]
    title = ax.set_title("", fontsize=9)

    def update(k):
        for line_, t in zip(arms, res.tracks):
            p = t.arm.joint_positions(t.q[k])
            line_.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        for line_, o in zip(objs, res.objects):
            line_.set_data_3d(o[k][:, 0], o[k][:, 1], o[k][:, 2])
        title.set_text(f"{res.kind}  t = {res.t[k]:.2f} s  (step {k})")
        return arms + objs + [title]

    anim = FuncAnimation(fig, update, frames=list(ks), blit=False)
    with bar(total=len(ks), desc=f"simulate: {path.name}", unit="frame", enabled=show) as b:
        anim.save(str(path), writer=PillowWriter(fps=fps),
                  progress_callback=lambda i, n: b.update(1))
    plt.close(fig)

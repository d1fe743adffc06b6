"""derive simulate / bench / draw: the seed's section 6.1 experiments and the
timing figures 6.5 and 6.6, regenerated from the emitted solvers.

The simulations run with few steps; their outputs are checked as files (CSV
header and rows, PNG and GIF magic bytes, a GIF with several frames) and as
kinematics: the FK of the joints read back from the CSV, with an independent
product of exponentials, meets every target to 1e-9, and every joint step
above 0.5 rad is one the run reported as a branch switch.
"""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

pytest.importorskip("matplotlib")
PIL = pytest.importorskip("PIL.Image")

from derive.commands import arm3d, bench, simulate  # noqa: E402
from derive.commands.cli import main  # noqa: E402

STEPS = 40
FRAMES = 6
POSE_TOL = 1e-9
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def is_png(path):
    return path.read_bytes()[:8] == PNG_MAGIC


def is_gif(path):
    return path.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


@pytest.fixture(scope="module")
def sims(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    return {k: simulate.run(k, out, steps=STEPS, frames=FRAMES) for k in simulate.KINDS}


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


@pytest.mark.parametrize("kind", simulate.KINDS)
def test_outputs_are_valid_files(sims, kind):
    res = sims[kind]
    for p in (res.csv, res.png, res.gif):
        assert p.exists() and p.stat().st_size > 0, p
    assert is_png(res.png)
    assert is_gif(res.gif)
    with PIL.open(res.gif) as im:
        assert im.n_frames > 1
    header, data = read_csv(res.csv)
    names = [j for t in res.tracks for j in t.arm.joint_names]
    assert header[:2] == ["step", "t"]
    assert [h.split(".")[-1] for h in header[2:]] == names
    assert data.shape == (STEPS, 2 + len(names))
    assert np.array_equal(data[:, 0], np.arange(STEPS))


@pytest.mark.parametrize("kind", simulate.KINDS)
def test_pose_error_along_the_path(sims, kind):
    """Joints read back from the CSV, FK by arm3d's own PoE, vs the targets."""
    res = sims[kind]
    missing = sum(len(t.missing_steps) for t in res.tracks)
    assert not missing, (f"the generated NumPy ik() gave no valid solution at {missing} steps "
                         "(reachable targets: suspect the generated _ik_* stores)\n" + res.report())
    assert res.worst_pos <= POSE_TOL and res.worst_rot <= POSE_TOL, res.report()
    _, data = read_csv(res.csv)
    col = 2
    for t in res.tracks:
        q = data[:, col:col + t.arm.n]
        col += t.arm.n
        T = t.arm.fk_world(q)
        dp, dr = arm3d.pose_errors(arm3d.matrix_to_pose(T), arm3d.matrix_to_pose(t.targets))
        assert dp.max() <= POSE_TOL and dr.max() <= POSE_TOL, (t.label, dp.max(), dr.max())
        assert not t.missing_steps


@pytest.mark.parametrize("kind", simulate.KINDS)
def test_continuity(sims, kind):
    """No joint step above 0.5 rad except at a reported branch switch (and the
    designed paths have none)."""
    res = sims[kind]
    _, data = read_csv(res.csv)
    col = 2
    for t in res.tracks:
        q = data[:, col:col + t.arm.n]
        col += t.arm.n
        big = set(np.flatnonzero(np.abs(np.diff(q, axis=0)).max(axis=1) > 0.5) + 1)
        assert big <= {s for s, _, _ in t.switches}, (t.label, sorted(big), t.switches)
        assert not t.switches, res.report()
        assert not t.limit_steps, res.report()


def test_cooperative_geometry(sims):
    """The two tool points stay on opposite sides of the ball, on its surface,
    and the second base is the first rotated by pi about z and moved along x."""
    res = sims["cooperative"]
    a, b = res.tracks
    assert np.allclose(b.arm.base[:3, :3], arm3d.rot_z(math.pi))
    assert b.arm.base[0, 3] > 0.5
    p1 = a.arm.fk_world(a.q)[:, :3, 3]
    p2 = b.arm.fk_world(b.q)[:, :3, 3]
    centre = res.paths[2]
    r1 = np.linalg.norm(p1 - centre, axis=1)
    r2 = np.linalg.norm(p2 - centre, axis=1)
    assert np.allclose(r1, simulate.BALL_R) and np.allclose(r2, simulate.BALL_R)
    assert np.all(p1[:, 0] < centre[:, 0]) and np.all(p2[:, 0] > centre[:, 0])


def test_master_slave_follows_the_master(sims):
    res = sims["master-slave"]
    m, s = res.tracks
    Tm = m.arm.fk_world(m.q)
    Ts = s.arm.fk_world(s.q)
    rel = arm3d.inv_transform(Tm) @ Ts           # the slave in the master's tool frame
    assert np.abs(rel - rel[0]).max() < 1e-9     # a constant offset
    assert np.linalg.norm(rel[0, :3, 3]) > 0.05


def test_report_and_cli(tmp_path, capsys):
    assert main(["simulate", "single", "--out", str(tmp_path), "--steps", "12",
                 "--frames", "3"]) == 0
    out = capsys.readouterr().out
    assert "worst pose error" in out and "branch switch" in out
    assert is_png(tmp_path / "single.png") and is_gif(tmp_path / "single.gif")


def test_bench_quick(tmp_path, capsys):
    md = tmp_path / "BENCHMARKS.md"
    md.write_text("# Benchmarks\n\nkept text\n\n<!-- derive bench staubli_tx60: begin -->\n"
                  "OLD SECTION\n<!-- derive bench staubli_tx60: end -->\n\n"
                  "<!-- derive bench other: begin -->\nother robot\n<!-- derive bench other: end -->\n")
    out = tmp_path / "bench"
    # opw_kinematics C++ is compiled and checked by tests/test_bench_peers.py; here only its skip note
    assert main(["bench", "staubli_tx60", "--quick", "--out", str(out), "--markdown", str(md),
                 "--opw-include", str(tmp_path / "no-opw"), "-q"]) == 0
    printed = capsys.readouterr().out
    pngs = sorted(out.glob("*.png"))
    assert [p.name for p in pngs] == ["staubli_tx60_fk_times.png", "staubli_tx60_ik_times.png"]
    assert all(is_png(p) for p in pngs)
    text = md.read_text()
    assert "OLD SECTION" not in text and "kept text" in text and "other robot" in text
    assert text.count("<!-- derive bench staubli_tx60: begin -->") == 1
    for row in ("fk_poe", "fk_quaternion", "fk_dualquat", "ik_poe"):
        assert f"| {row} |" in text and row in printed
    for key in ("machine: `", "CPU: ", "compiler: ", "command: `derive bench staubli_tx60 --quick",
                "date: "):
        assert key in text
    # the ops column is the generated C's ops line
    line = next(l for l in text.splitlines() if l.startswith("| fk_dualquat |"))
    assert " mul " in line and " add " in line and " trig" in line
    assert "opw_kinematics C++ headers not found" in text


def test_bench_ops_lines(tmp_path):
    c = tmp_path / "x.c"
    c.write_text("// ops: mul=3 add=2 neg=0 div=0 sqrt=0 trig=2 (sin=1 cos=1) cmp=1\n"
                 "void r_fk_poe(const double q[], double pose[7])\n{\n}\n")
    assert bench.ops_lines(c) == {"r_fk_poe": "mul=3 add=2 neg=0 div=0 sqrt=0 trig=2 (sin=1 cos=1) cmp=1"}
    assert bench.short_ops(bench.ops_lines(c)["r_fk_poe"]) == "3 mul 2 add 2 trig 1 cmp"
    # a static function (the general IK's fill program), one whose ops are not counted, a
    # static function without an ops line (the general run time's)
    c.write_text("// ops: mul=5 add=1 neg=0 div=0 sqrt=0 trig=0\n"
                 "static void r_ik_general_fill(const double pose[7], double qv[126], double T[12])\n{\n}\n"
                 "static int dgr_solve(int n)\n{\n}\n"
                 "// ops: not counted (calls r_ik_general_fill and dgr_solve)\n"
                 "int r_ik_general(const double pose[7], double q[][6], int flags[])\n{\n}\n")
    ops = bench.ops_lines(c)
    assert ops == {"r_ik_general_fill": "mul=5 add=1 neg=0 div=0 sqrt=0 trig=0",
                   "r_ik_general": "not counted (calls r_ik_general_fill and dgr_solve)"}
    assert [bench.short_ops(ops[k]) for k in ops] == ["5 mul 1 add", "not counted"]


def test_draw(tmp_path, capsys):
    png = tmp_path / "d.png"
    assert main(["draw", "staubli_tx60", "--pose", "0.4,0.1,0.5,0,1,0,0", "--out", str(png)]) == 0
    assert is_png(png)
    assert "8 valid IK solution(s)" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["draw", "staubli_tx60", "--pose", "0.4,0.1,0.5,1,1,0,0", "--out", str(png)])

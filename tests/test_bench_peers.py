"""``derive bench --peers`` in quick mode with a few poses: the pose pool is
the C drivers' (compiled from the driver's own generator), the correctness
section holds every derive path and every installed peer with the generating
q recovered and the same solution sets, and with the peers hidden the run
still completes and names each one as skipped."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np

import cbuild
from derive.commands.bench import c_timing
from derive.commands.bench.peers import c_pool
from derive.commands.cli import main

N = 4
GENERATED = Path(__file__).resolve().parents[1] / "generated"
PEER_MODULES = {"eaik": "eaik.IK_HP", "ik-geo": "ik_geo", "py-opw-kinematics": "py_opw_kinematics"}


def test_pool_is_the_c_drivers(tmp_path):
    """c_pool reproduces the C driver's urand() loop (its source, cut out of DRIVER_C)."""
    src = c_timing.DRIVER_C
    start = src.index("static unsigned long long rng_state")
    end = src.index("}", src.index("static double urand")) + 1
    prog = tmp_path / "pool.c"
    prog.write_text("#include <stdio.h>\n" + src[start:end] + "\nint main(void)\n{\n"
                    "    for (int i = 0; i < 5 * 6; i++) printf(\"%.17g\\n\", (2.0 * urand() - 1.0) * 3.0);\n"
                    "    return 0;\n}\n")
    exe = tmp_path / "pool"
    subprocess.run([cbuild.CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(exe), str(prog)],
                   check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    assert np.array_equal(np.array(out, dtype=float).reshape(5, 6), c_pool(5, 6))


def _rows(text):
    """{solver: (generating q cell, same-set cell)} of the correctness table."""
    rows = {}
    for line in text.splitlines():
        m = re.match(r"\| (.+?) \| (\d+/\d+) \| [\d.e+-]+ \| (\d+/\d+) \| \d+ \| \d+ \|$", line)
        if m:
            rows[m.group(1)] = (m.group(2), m.group(3))
    return rows


def _run(tmp_path, *extra):
    tmp_path.mkdir()
    md = tmp_path / "B.md"
    md.write_text("# Benchmarks\n\nkept\n")
    assert main(["bench", "--peers", "--quick", "--poses", str(N), "staubli_tx60", "--markdown", str(md),
                 "--generated", str(GENERATED), "-q", *extra]) == 0
    text = md.read_text()
    assert text.startswith("# Benchmarks\n\nkept\n") and text.count("<!-- derive bench peers: begin -->") == 1
    return text


def test_peers_quick(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DERIVE_CACHE", str(tmp_path / "cache"))  # one build for both runs
    text = _run(tmp_path / "with")
    rows = _rows(text)
    full = f"{N}/{N}"
    from derive.commands.bench.opw_cpp import find
    if find(None)[0] is not None:  # opw_kinematics C++: same solution sets on its driver's 1024 poses
        assert "| opw_kinematics C++ (its own run, the C pool) | 1024/1024 |" in text
        assert "| 8192 | 8192 |" in text.split("opw_kinematics C++ (its own run, the C pool)")[1].splitlines()[0]
    for k in ("derive NumPy module ik(P)", "derive.load ik(pose)", "derive.load ik(P)"):
        assert rows[k] == (full, full), (k, rows)
    installed = []
    for dist, mod in PEER_MODULES.items():
        try:
            __import__(mod)
            installed.append(dist)
        except ImportError:
            pass
    for dist, name in (("eaik", "EAIK"), ("py-opw-kinematics", "py-opw-kinematics")):
        if dist in installed:
            assert rows[name] == (full, full), (name, rows)
    # IK-Geo: in the table when installed (its TX60 solver is checked, not assumed to work)
    assert ("IK-Geo" in rows) == ("ik-geo" in installed)
    assert "NumPy ik one pose ≤ 50 µs:" in text and "memory, 10000 poses" in text

    for mod in PEER_MODULES.values():
        monkeypatch.setitem(sys.modules, mod, None)
    text = _run(tmp_path / "without", "--opw-include", str(tmp_path / "no-such-dir"))
    rows = _rows(text)
    assert set(rows) == {"derive NumPy module ik(P)", "derive.load ik(pose)", "derive.load ik(P)"}
    for dist in ("eaik", "ik-geo", "py-opw-kinematics"):
        assert f"- {dist}: not installed" in text
    assert "opw_kinematics C++ headers not found" in text
    capsys.readouterr()

"""What ``derive bench`` measures, as data: timings, the operation counts read
back from the emitted files, and the machine."""
from __future__ import annotations

import os
import platform
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CC = os.environ.get("CC", "cc")
CFLAGS = ("-O2", "-std=c99")
POOL = 1024

#: py_opw_kinematics' model of the TX2-60 (radians, no offsets or flips):
#: the same chain as staubli_tx60.yaml, q_opw = q and the same 4x4 poses
#: (pinned in tests/test_ik_reference.py).
OPW_MODELS = {"staubli_tx60": dict(a1=0.0, a2=0.0, b=0.02, c1=0.375, c2=0.29, c3=0.31, c4=0.07)}


@dataclass
class Timing:
    median: float          # ns per call (C, NumPy single) or ns per pose (batch)
    minimum: float
    reps: int
    extra: dict = field(default_factory=dict)


@dataclass
class Results:
    robot: str
    fk_forms: list
    ik_forms: list
    c: dict                # ("fk"|"ik", form) -> Timing
    np_single: dict        # ("fk"|"ik", form) -> Timing (ns per call)
    np_batch: dict         # ("fk"|"ik", form) -> Timing (ns per pose)
    ops_c: dict            # ("fk"|"ik", form) -> ops text
    ops_py: dict
    opw: dict              # name -> Timing, empty if not available
    batch: int
    quick: bool
    machine: dict
    command: str
    date: str
    solutions_c: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    reps_c: int = 0
    reps_single: int = 0
    reps_batch: int = 0
    target_ms: float = 0.0
    np_found: dict = field(default_factory=dict)   # form -> valid NumPy solutions on POOL poses
    opw_cpp: object = None   # opw_cpp.OpwCpp: opw_kinematics C++ against the C IK, or None
    opw_cpp_note: str = ""   # why it was not run


# ---------------------------------------------------------------------------
# operation counts from the emitted files

_OPS = re.compile(r"^\s*(?://|#)\s*ops:\s*(.*?)\s*(?:\*/)?\s*$")
_C_DEF = re.compile(r"^(?:static\s+)?(?:void|int)\s+(\w+)\s*\(")
_PY_DEF = re.compile(r"^def\s+(\w+)\s*\(")


def ops_lines(path) -> dict:
    """{function name: the text after 'ops:'} for every function in a
    generated .c or .py file (the ops line just above the definition)."""
    out, last = {}, None
    for line in Path(path).read_text().splitlines():
        m = _OPS.match(line)
        if m:
            last = m.group(1)
            continue
        d = _C_DEF.match(line) or _PY_DEF.match(line)
        if d:
            if last is not None:
                out[d.group(1)] = last
            last = None
    return out


def short_ops(text: str, keys=None) -> str:
    """'mul=64 add=39 neg=4 div=0 sqrt=0 trig=12 (sin=6 cos=6) cmp=1' ->
    '64 mul 39 add 4 neg 12 trig 1 cmp' (zeros dropped; only ``keys`` if given);
    'not counted (...)' -> 'not counted'."""
    if text.startswith("not counted"):
        return "not counted"
    main = re.sub(r"\([^)]*\)", " ", text)
    parts = [f"{v} {k}" for k, v in re.findall(r"(\w+)=(\d+)", main)
             if v != "0" and (keys is None or k in keys)]
    return " ".join(parts) if parts else "0"


# ---------------------------------------------------------------------------
# machine description


def machine_info() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        uname = subprocess.run(["uname", "-a"], capture_output=True, text=True).stdout.strip()
    except OSError:
        uname = " ".join(platform.uname())
    try:
        cc = subprocess.run([CC, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        cc = CC
    try:
        load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        load = "?"
    return dict(uname=uname, cpu=cpu, ncpu=os.cpu_count(), cc=cc, cflags=" ".join(CFLAGS),
                python=platform.python_version(), numpy=np.__version__, load=load)



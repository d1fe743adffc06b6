"""The committed solvers in generated/<name>/ are exactly what the generator
produces now: regenerate every shipped robot and compare byte for byte."""
from __future__ import annotations

import difflib
from pathlib import Path

import pytest

import reference as ref

GOLDEN = ref.REPO / "generated"


def _files(root: Path) -> list:
    return sorted(p.relative_to(root) for p in root.rglob("*")
                  if p.is_file() and "__pycache__" not in p.parts)


def _first_diff(a: bytes, b: bytes, name: str) -> str:
    try:
        al, bl = a.decode().splitlines(), b.decode().splitlines()
    except UnicodeDecodeError:
        return f"{name}: binary contents differ"
    diff = list(difflib.unified_diff(bl, al, f"generated/{name}", f"regenerated/{name}",
                                     lineterm="", n=1))
    return "\n".join(diff[:12])


@pytest.mark.parametrize("name", ref.SHIPPED_ROBOTS)
def test_golden_files_are_up_to_date(name, tmp_path):
    from derive.commands.cli import main
    rc = main([name, "--out", str(tmp_path)])
    assert rc == 0, f"derive {name} --out {tmp_path} returned {rc}"
    new_dir = tmp_path / name
    assert new_dir.is_dir(), f"derive {name} wrote no {name}/ directory"
    old_dir = GOLDEN / name
    new_files = _files(new_dir)
    assert new_files, f"derive {name} wrote no files"
    missing, differing, diffs = [], [], []
    for rel in new_files:
        old = old_dir / rel
        if not old.is_file():
            missing.append(str(rel))
            continue
        a, b = (new_dir / rel).read_bytes(), old.read_bytes()
        if a != b:
            differing.append(str(rel))
            diffs.append(_first_diff(a, b, f"{name}/{rel}"))
    msg = []
    if missing:
        msg.append(f"missing from generated/{name}/: {missing}")
    if differing:
        msg.append(f"differ from generated/{name}/: {differing}")
        msg.extend(diffs)
    assert not msg, (f"generated/{name} is stale (regenerate with "
                     f"'derive {name} --out generated'):\n" + "\n".join(msg))

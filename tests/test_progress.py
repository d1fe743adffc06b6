"""Progress on stderr: stage lines unless -q; a tqdm bar only on a terminal."""
from __future__ import annotations

import io

from derive import progress
from derive.commands.cli import main


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_bar_is_off_when_stderr_is_not_a_terminal(capsys):
    b = progress.bar(range(3), desc="x", enabled=True)
    assert b.disable and list(b) == [0, 1, 2]
    assert capsys.readouterr().err == ""


def test_bar_draws_on_a_terminal_unless_disabled(monkeypatch):
    term = FakeTerminal()
    monkeypatch.setattr("sys.stderr", term)
    assert list(progress.bar(range(3), desc="work", enabled=True)) == [0, 1, 2]
    assert "\rwork:" in term.getvalue() and "/3 [" in term.getvalue()  # drawn, then cleared (leave=False)
    term2 = FakeTerminal()
    monkeypatch.setattr("sys.stderr", term2)
    assert list(progress.bar(range(3), desc="work", enabled=False)) == [0, 1, 2]
    assert term2.getvalue() == ""


def test_derive_prints_stages_and_no_bar_to_a_pipe(tmp_path, capsys):
    assert main(["thesis_arm", "--forms", "dualquat", "--no-ik", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "[derive] FK dualquat: derived" in err and "[derive] wrote " in err
    assert "\r" not in err and "derivation/s" not in err


def test_quiet_is_silent_on_a_terminal(tmp_path, capsys, monkeypatch):
    term = FakeTerminal()
    monkeypatch.setattr("sys.stderr", term)
    assert main(["thesis_arm", "--forms", "dualquat", "--no-ik", "--out", str(tmp_path), "-q"]) == 0
    assert term.getvalue() == ""
    term2 = FakeTerminal()
    monkeypatch.setattr("sys.stderr", term2)
    assert main(["thesis_arm", "--forms", "dualquat", "--no-ik", "--out", str(tmp_path)]) == 0
    assert "[derive] FK dualquat" in term2.getvalue() and "derive thesis_arm" in term2.getvalue()

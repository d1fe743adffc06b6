"""--emit latex: the derivation as a LaTeX document that pdflatex compiles."""
import shutil
import subprocess

import pytest

from derive.commands.cli import main


@pytest.fixture(scope="module")
def thesis_tex(tmp_path_factory):
    out = tmp_path_factory.mktemp("tex")
    assert main(["thesis_arm", "--symbolic", "--emit", "latex", "--out", str(out), "-q"]) == 0
    return out / "thesis_arm" / "thesis_arm.tex"


def test_document_holds_symbolic_fk_and_ik_steps(thesis_tex):
    text = thesis_tex.read_text()
    for form in ("poe", "quaternion", "dualquat"):
        assert f"Forward kinematics, {form} formulation" in text
        assert f"Inverse kinematics, {form} formulation" in text
    assert "SP3 for $\\theta_3$" in text and "SP2 for $\\theta_1, \\theta_2$" in text
    # link lengths stay symbols: l_{0}, l_{1}, l_{2} appear in the equations
    for sym in ("l_{0}", "l_{1}", "l_{2}"):
        assert sym in text
    assert "0.29" not in text.split("\\section*{Joint axes")[1]  # no substituted length


@pytest.mark.skipif(shutil.which("pdflatex") is None,
                    reason="pdflatex not installed (Debian texlive-latex-base; .ci/run installs it)")
def test_pdflatex_compiles(thesis_tex):
    proc = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", thesis_tex.name],
                          cwd=thesis_tex.parent, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:]
    pdf = thesis_tex.with_suffix(".pdf")
    assert pdf.exists() and pdf.read_bytes()[:5] == b"%PDF-"

"""The documentation (mkdocs.yml, docs/) builds in strict mode: a broken link,
anchor or API reference fails the build, and so this test."""
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def build(config_dir: Path, site: Path):
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(site)],
                          cwd=config_dir, capture_output=True, text=True, timeout=300)


def test_docs_build_strict(tmp_path):
    proc = build(REPO, tmp_path / "site")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    api = (tmp_path / "site" / "reference" / "api" / "index.html").read_text()
    # the reference is the docstrings: every public function of derive is there
    import derive
    for name in ("robot", "robot_from_axes", "fk", "ik", "generate", "explain"):
        assert f'id="derive.pipeline.{name}"' in api, name
        first = getattr(derive, name).__doc__.strip().splitlines()[0]
        assert first.split("(")[0].split("``")[0].strip()[:30] in api, name


def test_docs_build_fails_on_a_broken_reference(tmp_path):
    copy = tmp_path / "repo"
    shutil.copytree(REPO / "docs", copy / "docs")
    shutil.copy(REPO / "mkdocs.yml", copy / "mkdocs.yml")
    shutil.copytree(REPO / "derive", copy / "derive", ignore=shutil.ignore_patterns("__pycache__"))
    with open(copy / "docs" / "reference" / "api.md", "a") as f:
        f.write("\n::: derive.pipeline.no_such_function\n")
    proc = build(copy, tmp_path / "site")
    assert proc.returncode != 0 and "no_such_function" in proc.stdout + proc.stderr


def test_robot_file_examples_load(tmp_path):
    """The YAML examples of docs/robot-files.md are robot files derive loads;
    the commented screw-axis one is the shipped thesis_arm with joint 6 limited."""
    import re

    import derive
    text = (REPO / "docs" / "robot-files.md").read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", text, re.S)
    assert len(blocks) == 2
    robots = []
    for i, block in enumerate(blocks):
        path = tmp_path / f"example{i}.yaml"
        path.write_text(block)
        robots.append(derive.robot(path))
    shipped = derive.robot("thesis_arm")
    assert robots[0].joints[:5] == shipped.joints[:5]
    assert robots[0].joints[5].limits == (-3.14, 3.14)
    assert robots[0].home_position == shipped.home_position
    assert robots[1].dh is not None and robots[1].n == 3

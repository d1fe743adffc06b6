"""derive accuracy: the seed's tables 6.5 / 6.6 inputs and random poses."""
import re

from derive.commands.accuracy import SEED_65, run


def test_accuracy_report_recovers_seed_inputs():
    text = run("thesis_arm", n_random=50, seed=1)
    assert "Seed table 6.5 input" in text and "Seed table 6.6 input" in text
    table65 = text.split("Seed table 6.5 input")[1].split("Seed table 6.6 input")[0]
    # every per-joint error of every formulation, in the 6.5 table, is below 1e-9
    rows = [l for l in table65.splitlines() if l.startswith("| θ")]
    assert len(rows) == 6
    for row, q in zip(rows, SEED_65):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert float(cells[1]) == q
        errors = [float(c) for c in cells[3::2]]
        assert errors and max(errors) < 1e-9, row
    # the random-pose summary: every input found
    summary = text.split("random joint vectors")[1]
    found = re.findall(r"\| (\w+) \| ([0-9.e+-]+) \| ([0-9.e+-]+) \| ([0-9.e+-]+) \| (\d+) \|", summary)
    assert {f for f, *_ in found} == {"dh", "poe", "quaternion", "dualquat"}  # D-H derived from the axes
    for form, worst, median, residual, missing in found:
        assert float(worst) < 1e-9 and float(residual) < 1e-9 and int(missing) == 0, form
    assert "θ4 = 0 and θ6 = θ4 + θ6" in text

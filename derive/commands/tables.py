"""The seed's operation-count tables (6.2, 6.3, section 6.2) in literal mode, next
to the derived counts of the generated solvers (``derive tables``).

The literal counts are computed in :mod:`derive.seed_tables` (shared with the
LaTeX document's tables); this module adds the robots' derived counts and
renders the rows.
"""
from __future__ import annotations

import csv
import io

from ..opcount import Counts
from ..seed_tables import (  # re-exported: tests and callers use these names from here
    NOTES, SEED_62, SEED_63, agree, dual_quaternion_product, homogeneous_product, literal_chain,
    product_rows, quaternion_product, rotation_matrix_product, seed_chain)

__all__ = ["NOTES", "SEED_62", "SEED_63", "dual_quaternion_product", "homogeneous_product", "literal_chain",
           "quaternion_product", "rotation_matrix_product", "seed_chain", "rows", "render", "COLUMNS"]


def rows(robots=None, n_values=range(1, 9)):
    """Table rows as dicts with the CSV columns."""
    out = []

    def row(table, operation, formulation, n, storage, c: Counts, seed=(None, None), note=""):
        out.append(dict(table=table, operation=operation, formulation=formulation, n=n,
                        storage=storage, mul=c.mul, add=c.add, neg=c.neg, div=c.div,
                        sqrt=c.sqrt, trig=c.trig, seed_mul=seed[0], seed_add=seed[1], note=note))

    out.extend(product_rows())
    for form in ("dh", "poe", "quaternion", "dualquat"):
        for n in n_values:
            pm, pa, om, oa = seed_chain(form, n)
            c = literal_chain(form, n)
            row("6.2-section", "fk chain, literal", form, n, "", c, (pm, pa), agree(c, pm, pa, form))
            out.append(dict(table="6.2-section", operation="fk chain, seed 'optimised'",
                            formulation=form, n=n, storage="", mul="", add="", neg="", div="",
                            sqrt="", trig="", seed_mul=om, seed_add=oa,
                            note="the seed's formula; it gives no derivation to count"))
    from .. import pipeline
    for robot_name in robots or ():
        robot = pipeline.robot(robot_name)
        for form in pipeline.available_fk_forms(robot):
            c = pipeline.fk(robot, form).counts
            pm, pa, om, oa = seed_chain(form, robot.n)
            row("derived", f"fk {robot.name}", form, robot.n, "", c, (om, oa),
                "generated code after specialisation and CSE; seed column: its 'optimised' formula")
        for form in pipeline.available_ik_forms(robot):  # none without a closed-form IK plan
            c = pipeline.ik(robot, form).counts
            row("derived", f"ik {robot.name}", form, robot.n, "", c, (None, None),
                "generated code, all 8 branches; the seed prints no IK operation counts")
    return out


COLUMNS = ["table", "operation", "formulation", "n", "storage", "mul", "add", "neg", "div",
           "sqrt", "trig", "seed_mul", "seed_add", "note"]


def render(rs, fmt="markdown"):
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rs:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in COLUMNS})
        return buf.getvalue()
    cols = ["table", "operation", "formulation", "n", "mul", "add", "seed_mul", "seed_add", "note"]
    cell = lambda v: "" if v is None else str(v)
    if fmt == "latex":
        lines = ["\\begin{tabular}{llll rr rr l}", " & ".join(cols).replace("_", "\\_") + " \\\\ \\hline"]
        for r in rs:
            lines.append(" & ".join(cell(r[k]).replace("_", "\\_").replace("'", "") for k in cols) + " \\\\")
        lines.append("\\end{tabular}")
        return "\n".join(lines) + "\n"
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rs:
        lines.append("| " + " | ".join(cell(r[k]) for k in cols) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """``derive tables``: the tables on stdout."""
    import sys
    from .args import ArgumentParser
    p = ArgumentParser(prog="derive tables",
                       description="The seed's op-count tables 6.2, 6.3 and section 6.2, "
                                   "literal counts beside the seed's, and derived counts")
    p.add_argument("--format", choices=("markdown", "csv", "latex"), default="markdown")
    p.add_argument("--robots", default="thesis_arm,staubli_tx60,staubli_tx60l,ur5,puma560,franka_panda",
                   help="comma-separated robots whose derived counts are listed ('' for none)")
    args = p.parse_args(argv)
    robots = [r for r in args.robots.split(",") if r]
    sys.stdout.write(render(rows(robots=robots), args.format))
    return 0

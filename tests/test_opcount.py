"""Counting rules (shared/CONVENTIONS.md) and the literal counts of the seed's tables."""
import pytest
import sympy as sp

from derive.commands import tables
from derive.opcount import count_literal

x, y, z, w = sp.symbols("x y z w", real=True)


@pytest.mark.parametrize("expr,expect", [
    (x * y, dict(mul=1)),
    (x ** 2, dict(mul=1)),
    (x ** 3 * y, dict(mul=3)),
    (x - y, dict(add=1)),
    (x + y - z, dict(add=2)),
    (-x, dict(neg=1)),
    (-x - y, dict(neg=1, add=1)),
    (x / y, dict(div=1)),
    (0.5 * x, dict(mul=1)),
    (-0.5 * x, dict(mul=1)),  # the sign folds into the literal
    (2 * x, dict(add=1)),  # printed x + x
    (sp.sqrt(x + y), dict(sqrt=1, add=1)),
    (sp.sin(x) * sp.cos(y), dict(mul=1, trig=2)),
    (sp.atan2(y, x), dict(trig=1)),
    (x * y - z * w, dict(mul=2, add=1)),
])
def test_counting_rules(expr, expect):
    c = count_literal([expr])
    got = dict(mul=c.mul, add=c.add, neg=c.neg, div=c.div, sqrt=c.sqrt, trig=c.trig)
    want = dict(mul=0, add=0, neg=0, div=0, sqrt=0, trig=0)
    want.update(expect)
    assert got == want, f"{expr}: {c.line()}"


def test_trig_named_in_line():
    c = count_literal([sp.sin(x) + sp.cos(x) + sp.cos(y)])
    assert c.line().endswith("trig=3 (sin=1 cos=2)")


def test_table_6_2_and_6_3_literal_counts():
    assert (tables.rotation_matrix_product().mul, tables.rotation_matrix_product().add) == (27, 18)
    assert (tables.quaternion_product().mul, tables.quaternion_product().add) == (16, 12)
    assert (tables.homogeneous_product().mul, tables.homogeneous_product().add) == (64, 48)
    # the seed prints 48 / 34; written out the product has 48 / 40
    assert (tables.dual_quaternion_product().mul, tables.dual_quaternion_product().add) == (48, 40)


@pytest.mark.parametrize("form,mul,add", [
    ("dh", 320, 240), ("poe", 384, 288), ("quaternion", 432, 354), ("dualquat", 336, 280)])
def test_literal_six_link_chains(form, mul, add):
    c = tables.literal_chain(form, 6)
    assert (c.mul, c.add) == (mul, add)
    seed_mul, seed_add, _, _ = tables.seed_chain(form, 6)
    assert c.mul == seed_mul  # multiplications agree with the seed's section 6.2 for n = 6


def test_seed_formulas_give_printed_n6_values():
    printed = {"dh": (320, 240, 240, 180), "poe": (384, 288, 288, 216),
               "quaternion": (432, 335, 200, 156), "dualquat": (336, 238, 280, 168)}
    for form, vals in printed.items():
        assert tables.seed_chain(form, 6) == vals


def test_tables_csv_columns_and_rows():
    text = tables.render(tables.rows(robots=["staubli_tx60"], n_values=[6]), "csv")
    header = text.splitlines()[0]
    assert header == ",".join(tables.COLUMNS)
    assert "6.2,rotation matrix product" in text and "6.3,dual quaternion product" in text
    assert any(l.startswith("derived,fk staubli_tx60,dualquat,6") for l in text.splitlines())

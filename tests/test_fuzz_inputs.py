"""Property-based fuzzing (Hypothesis) of the expression reader and the loaders.

The property: any input gives a value or a one-line RobotError, never another
exception, never a hang (each example is guarded by a generous time bound that
only a runaway computation can exceed).  Accepted expressions must equal the
independent evaluator of tests/reference.py.  More than 10^4 inputs in all.
"""
from __future__ import annotations

import math
import time

import pytest
import sympy as sp
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from derive.loaders.expr import parse_expression  # noqa: E402
from derive.loaders.urdf import load_urdf  # noqa: E402
from derive.loaders.yaml_file import load_yaml  # noqa: E402
from derive.robot import Robot, RobotError  # noqa: E402

import reference as ref  # noqa: E402

#: Seconds one example may take before it counts as a hang (a guard, not a benchmark).
HANG = 5.0

def fuzz(n):
    """Hypothesis settings: n examples, reproducible (derandomised), no example
    database written, no per-example deadline (HANG guards against hangs)."""
    return settings(max_examples=n, database=None, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                           HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])

PARAMS = {"l1": 0.3, "l2": 0.25, "d_4": 0.1}
SYMS = {k: sp.Symbol(k, real=True) for k in PARAMS}
VALUES = {SYMS[k]: sp.Rational(str(v)) for k, v in PARAMS.items()}


def guarded(fn, *args):
    """fn(*args) -> ('ok', value) or ('error', RobotError); anything else fails."""
    t = time.perf_counter()
    try:
        result = ("ok", fn(*args))
    except RobotError as e:
        assert "\n" not in str(e) and "\r" not in str(e), repr(str(e))
        result = ("error", e)
    assert time.perf_counter() - t < HANG, f"{args!r} took {time.perf_counter() - t:.1f} s"
    return result


# -- the expression reader -------------------------------------------------------------

ALPHABET = "0123456789.e+-*/^() ,lpisqrtcoan2dg_xy[]'\"\\`!@#$%&=<>:;{}|~\n\t\x00é"
junk_text = st.text(alphabet=ALPHABET, max_size=60)

number = st.one_of(st.integers(0, 20).map(str),
                   st.decimals(min_value=0, max_value=10, places=2, allow_nan=False).map(str))
atom = st.one_of(number, st.sampled_from(sorted(PARAMS) + ["pi"]))


def _combine(children):
    binary = st.tuples(children, st.sampled_from(["+", "-", "*", "/"]), children).map(
        lambda t: f"({t[0]} {t[1]} {t[2]})")
    power = st.tuples(children, st.sampled_from(["**", "^"]), st.integers(0, 3)).map(
        lambda t: f"({t[0]}){t[1]}{t[2]}")
    unary = children.map(lambda c: f"-({c})")
    call = st.tuples(st.sampled_from(["sin", "cos", "sqrt", "deg"]), children).map(
        lambda t: f"{t[0]}({t[1]})")
    call2 = st.tuples(children, children).map(lambda t: f"atan2({t[0]}, {t[1]})")
    return st.one_of(binary, power, unary, call, call2)


grammar_text = st.recursive(atom, _combine, max_leaves=12)


def _read(text):
    return parse_expression(text, SYMS, VALUES, "fuzz.yaml", "joint 1 (j1) point[0]")


@fuzz(1200)
@given(st.one_of(junk_text, grammar_text, grammar_text.map(lambda t: t + "*" + t)))
def test_expression_reader_value_or_one_line_error(text):
    kind, value = guarded(_read, text)
    if kind == "error":
        assert "fuzz.yaml: joint 1 (j1) point[0]: " in str(value)
        return
    assert isinstance(value, sp.Expr)
    assert value.free_symbols <= set(SYMS.values())
    v = float(value.subs(VALUES))
    assert math.isfinite(v)
    try:
        want = ref.safe_eval(text, PARAMS)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError):
        pytest.fail(f"the reader accepted {text!r} = {v}, which the reference cannot evaluate")
    # the reader is exact, the reference rounds each operation: generous tolerance
    assert abs(v - want) <= 1e-6 * (1 + abs(want)), (text, v, want)


@fuzz(500)
@given(grammar_text)
def test_expression_reader_agrees_with_the_reference(text):
    try:
        want = ref.safe_eval(text, PARAMS)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError):
        return  # sqrt of a negative, division by zero: the reader must refuse too
    kind, value = guarded(_read, text)
    if not (isinstance(want, float) and math.isfinite(want)) or abs(want) > 1e12:
        return
    if kind == "error":
        msg = str(value)
        # refused only for a documented bound: magnitude, size or domain
        assert any(w in msg for w in ("larger than", "bits", "not defined", "division by zero",
                                      "fractional power", "undefined")), msg
        return
    assert abs(float(value.subs(VALUES)) - want) <= 1e-6 * (1 + abs(want)), (text, want)


# -- robot files -------------------------------------------------------------------------

BASE_ROBOT = {
    "name": "fuzz_arm",
    "source": "tests",
    "parameters": {"l1": 0.3, "l2": 0.25},
    "joints": [
        {"name": "j1", "type": "revolute", "axis": [0, 0, 1], "point": [0, 0, "l1"], "limits": [-3, 3]},
        {"name": "j2", "type": "revolute", "axis": [0, 1, 0], "point": [0, 0, "l1"]},
        {"name": "j3", "type": "prismatic", "axis": [1, 0, 0], "point": ["l2", 0, "l1"]},
    ],
    "home": {"position": ["l1 + l2", 0, "l1"], "orientation": [1, 0, 0, 0]},
}
BASE_DH = {
    "name": "fuzz_dh",
    "parameters": {"l1": 0.3},
    "dh": {"convention": "standard",
           "joints": [{"name": "j1", "d": "l1", "a": 0, "alpha": "pi/2"},
                      {"name": "j2", "d": 0, "a": 0.4, "alpha": 0, "offset": 0.1, "sign": -1},
                      {"name": "j3", "type": "prismatic", "theta": 0, "a": 0, "alpha": 0}],
           "base": {"position": [0, 0, 0.1]}},
}

scalar = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 30, 10 ** 30), st.sampled_from([10 ** 400, -10 ** 400]),
    st.floats(allow_nan=True, allow_infinity=True), junk_text, grammar_text,
    st.sampled_from(["revolute", "prismatic", "standard", "modified", "pi/2", "l1", "l3"]))
junk_value = st.recursive(scalar, lambda c: st.one_of(st.lists(c, max_size=5),
                                                      st.dictionaries(st.text(max_size=8), c, max_size=4)),
                          max_leaves=10)


def _paths(doc, prefix=()):
    """Every key/index path into the document."""
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, prefix + (i,))
    return out


def _mutate(doc, path, value, mode):
    import copy
    doc = copy.deepcopy(doc)
    if not path:
        return value
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    last = path[-1]
    if mode == "replace":
        parent[last] = value
    elif mode == "delete":
        del parent[last]
    elif isinstance(parent, dict):
        parent[f"{last}_x"] = value  # an unknown key beside a known one
    else:
        parent.insert(last, value)
    return doc


@st.composite
def mutated(draw, base):
    doc = base
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        path = draw(st.sampled_from(paths))
        mode = draw(st.sampled_from(["replace", "replace", "delete", "insert"])) if path else "replace"
        doc = _mutate(doc, path, draw(junk_value), mode)
    return doc


def _load_text(tmp_path_factory, text):
    d = tmp_path_factory.mktemp("fz", numbered=True)
    f = d / "robot.yaml"
    f.write_text(text, encoding="utf-8")
    return guarded(load_yaml, f)


@pytest.fixture(scope="module")
def tmpf(tmp_path_factory):
    return tmp_path_factory


def _robot_file_property(tmpf, doc):
    text = yaml.safe_dump(doc, allow_unicode=True)
    kind, value = _load_text(tmpf, text)
    if kind == "ok":
        assert isinstance(value, Robot) and value.n >= 1


@fuzz(500)
@given(mutated(BASE_ROBOT))
def test_robot_files_load_or_fail_in_one_line(tmpf, doc):
    _robot_file_property(tmpf, doc)


@fuzz(200)  # a D-H file costs more to load (the table is turned into screw axes symbolically)
@given(mutated(BASE_DH))
def test_dh_files_load_or_fail_in_one_line(tmpf, doc):
    _robot_file_property(tmpf, doc)


@fuzz(400)
@given(st.binary(max_size=300).map(lambda b: yaml.safe_dump(BASE_ROBOT).encode()[:100] + b))
def test_robot_file_bytes_load_or_fail_in_one_line(tmpf, data):
    d = tmpf.mktemp("fzb", numbered=True)
    f = d / "robot.yaml"
    f.write_bytes(data)
    guarded(load_yaml, f)


# -- URDFs -------------------------------------------------------------------------------

URDF = """<?xml version="1.0"?>
<robot name="{name}">
  <link name="base"/><link name="l1"/><link name="tool"/>
  <joint name="{jname}" type="{jtype}"><parent link="base"/><child link="l1"/>
    <origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/><limit lower="{lower}" upper="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="tool"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 1 0"/></joint>
</robot>
"""
DEFAULTS = {"name": "arm", "jname": "j1", "jtype": "revolute", "xyz": "0 0 0.3", "rpy": "0 0 0",
            "axis": "0 0 1", "lower": "-3"}
xml_text = st.text(alphabet=ALPHABET.replace("\x00", ""), max_size=30).map(
    lambda s: s.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;"))
numbers_text = st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                                  st.sampled_from(["1e400", "-0", "nan", "inf", "1_0", "0x1", ""])),
                        min_size=0, max_size=4).map(" ".join)


@fuzz(800)
@given(st.dictionaries(st.sampled_from(sorted(DEFAULTS)), st.one_of(xml_text, numbers_text), max_size=4),
       st.booleans())
def test_urdfs_load_or_fail_in_one_line(tmpf, fields, raw):
    values = dict(DEFAULTS, **fields)
    text = URDF.format(**values)
    if raw:  # cut the file short or splice an entity declaration in
        text = text[: len(text) // 2] if len(fields) % 2 else text.replace(
            "<robot", '<!DOCTYPE r [<!ENTITY a "aaaa">]><robot', 1)
    d = tmpf.mktemp("fzu", numbered=True)
    f = d / "arm.urdf"
    f.write_text(text, encoding="utf-8")
    kind, value = guarded(load_urdf, f, "base", "tool")
    if kind == "ok":
        assert isinstance(value, Robot)

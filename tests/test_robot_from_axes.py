"""derive.robot_from_axes: an arm described in Python is the robot its robot
file describes, gets the robot file's errors, and its FK matches the reference."""
import numpy as np
import pytest

import derive
import reference as ref

THESIS = dict(
    axes=[(0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0)],
    points=[(0, 0, "l0"), (0, 0, "l0"), ("l1", 0, "l0")] + [("l1 + l2", 0, "l0")] * 3,
    home_position=("l1 + l2", 0, "l0"),
    parameters={"l0": 0.375, "l1": 0.29, "l2": 0.31})


def test_same_robot_as_the_file():
    arm = derive.robot_from_axes("thesis_arm", **THESIS)
    t = derive.robot("thesis_arm")
    assert arm.joints == t.joints and arm.home_position == t.home_position
    assert arm.home_orientation == t.home_orientation and arm.parameters == t.parameters
    assert arm.dh == t.dh


def test_fk_against_reference():
    r = ref.load_robot("thesis_arm")
    arm = derive.robot_from_axes("py_arm", types=["revolute"] * 6, limits=[(-3, 3)] + [None] * 5,
                                 joint_names=[f"a{i}" for i in range(6)], **THESIS)
    assert arm.joints[0].limits == (-3.0, 3.0) and arm.joints[1].limits is None
    d = derive.fk(arm, "dualquat")
    import sympy as sp
    f = sp.lambdify([d.q], list(d.pose), "numpy")
    for q in r.sample(5, seed=1):
        got = np.array(f(q), dtype=float)
        ref.assert_poses_close(got[None], r.fk(q[None]), 1e-12, "py_arm", q=q[None])


@pytest.mark.parametrize("change, message", [
    (dict(axes=[(0, 0, 2)] + THESIS["axes"][1:]), "not unit"),
    (dict(points=THESIS["points"][:5]), "5 entries for 6 axes"),
    (dict(parameters={"q": 1.0}), "q"),
    (dict(home_position=("l9", 0, 0)), "l9"),
])
def test_errors(change, message):
    with pytest.raises(derive.RobotError, match=message):
        derive.robot_from_axes("bad_arm", **{**THESIS, **change})

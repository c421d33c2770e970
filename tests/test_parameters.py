"""The preset file and the validation of Robot and Step."""

import math

import numpy as np
import pytest

import ocp
from ocp.checks import check_choice, check_flag, check_int, check_real
from ocp.parameters import check_reachable, cost_weights, load_preset


def test_paper_preset_matches_model_md(robot, step):
    # docs/model.md §1: the values of the paper (and the inferred pinion radius).
    assert (robot.mass, robot.gravity, robot.zmp_limit) == (1.75, 9.81, 0.040)
    assert (robot.leg_length_max, robot.height_min, robot.friction_force) == (0.40, 0.100, 12.0)
    assert robot.pinion_radius == 0.04 and robot.friction == "paper"
    assert robot.friction_smoothing == 1e-3
    assert (step.length, step.duration) == (0.07, 0.8)


def test_vector_follows_parameter_order(robot):
    vector = robot.vector()
    assert vector.shape == (len(ocp.parameters.ROBOT_PARAMETERS),)
    for value, name in zip(vector, ocp.parameters.ROBOT_PARAMETERS):
        assert value == getattr(robot, name)


def test_overrides_and_replace_are_validated(robot):
    assert ocp.Robot.paper(pinion_radius=0.02).pinion_radius == 0.02
    assert robot.replace(friction="joint").friction == "joint"
    with pytest.raises(ValueError, match="Robot.pinion_radius"):
        robot.replace(pinion_radius=-0.01)


def test_load_preset_returns_a_copy():
    first = load_preset("paper")
    first["robot"]["mass"] = 99.0
    assert load_preset("paper")["robot"]["mass"] == 1.75
    with pytest.raises(ValueError, match="nonexistent"):
        load_preset("nonexistent")


@pytest.mark.parametrize("field, value, allowed", [
    ("mass", 0.0, "(0, 1000] kg"),
    ("mass", -1.0, "(0, 1000] kg"),
    ("mass", math.nan, "(0, 1000] kg"),
    ("mass", 1e300, "(0, 1000] kg"),
    ("gravity", 0.0, "(0, 100] m/s^2"),
    ("gravity", 1e300, "(0, 100] m/s^2"),
    ("zmp_limit", 0.0, "(0, 1] m"),
    ("zmp_limit", 1e20, "(0, 1] m"),
    ("leg_length_max", -0.4, "(0, 10] m"),
    ("leg_length_max", 1e300, "(0, 10] m"),
    ("height_min", 0.5, "(0, 0.4) m"),
    ("height_min", 0.0, "(0, 0.4) m"),
    ("friction_force", -1.0, "[0, 10000] N"),
    ("friction_force", 1e300, "[0, 10000] N"),
    ("pinion_radius", 0.0, "(0, 1] m"),
    ("pinion_radius", 1e300, "(0, 1] m"),
    ("friction_smoothing", 0.0, "(0, 10] m/s"),
    ("friction_smoothing", math.inf, "(0, 10] m/s"),
    ("mass", "heavy", "(0, 1000] kg"),
    ("mass", True, "(0, 1000] kg"),
])
def test_robot_rejects_out_of_range(robot, field, value, allowed):
    with pytest.raises(ValueError) as error:
        robot.replace(**{field: value})
    message = str(error.value)
    assert f"Robot.{field}" in message and repr(value) in message and allowed in message


@pytest.mark.parametrize("value", [np.float32(0.07), np.float64(0.07), np.int64(1)])
def test_numpy_numbers_are_numbers(value):
    step = ocp.Step.paper(length=value)
    assert type(step.length) is float and step.length == pytest.approx(float(value))
    assert type(ocp.Robot.paper(pinion_radius=value).pinion_radius) is float


def test_robot_rejects_unknown_friction(robot):
    with pytest.raises(ValueError, match=r"Robot.friction = 'viscous'.*'paper', 'joint', 'none'"):
        robot.replace(friction="viscous")
    with pytest.raises(ValueError, match=r"Robot.friction = \['paper'\] is not allowed"):
        robot.replace(friction=["paper"])


def test_cost_weights_select_one_cost():
    assert cost_weights("energy") == (1.0, 0.0)
    assert cost_weights("torque_change") == (0.0, 1.0)
    assert set(ocp.COSTS) == {"energy", "torque_change"}
    with pytest.raises(ValueError, match=r"cost = 'time' is not allowed: use one of"):
        cost_weights("time")


@pytest.mark.parametrize("call, message", [
    (lambda: check_real("a", 0.0, 0.0, 1.0, low_open=True, unit="m"),
     r"a = 0.0 is out of range: allowed \(0, 1\] m$"),
    (lambda: check_real("a", np.nan, 0.0), r"a = nan is out of range: allowed \[0, inf\)"),
    (lambda: check_int("n", 2.0, 2), r"n = 2.0 is out of range: allowed integers >= 2"),
    (lambda: check_int("n", True, 0, 3), r"allowed integers 0 to 3"),
    (lambda: check_flag("f", 1), r"f = 1 is not allowed: use True or False"),
    (lambda: check_choice("c", "x", ("a", "b")),
     r"c = 'x' is not allowed: use one of \('a', 'b'\)"),
    (lambda: check_choice("c", np.zeros(2), ("a",)), r"c = array"),
])
def test_checks_name_the_value_and_the_allowed_range(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_checks_return_plain_python_values():
    assert type(check_real("a", np.float32(0.5))) is float
    assert type(check_int("n", np.int64(3), 0)) is int
    assert check_flag("f", np.True_) is True
    assert check_choice("c", "a", ("a",)) == "a"


@pytest.mark.parametrize("field, value", [("length", 0.0), ("length", 3.0), ("duration", -0.8),
                                          ("duration", 11.0), ("duration", math.inf)])
def test_step_rejects_out_of_range(step, field, value):
    with pytest.raises(ValueError, match=f"Step.{field} = {value!r} is out of range"):
        step.replace(**{field: value})


def test_step_must_be_reachable(robot):
    check_reachable(ocp.Step(0.7, 0.8), robot)
    with pytest.raises(ValueError, match=r"Step.length = 0.8 .*leg_length_max = 0.4"):
        check_reachable(ocp.Step(0.8, 0.8), robot)


def test_as_dict_round_trip(robot, step):
    assert ocp.Robot(**robot.as_dict()) == robot
    assert ocp.Step(**step.as_dict()) == step
    assert np.allclose(step.vector(), [0.07, 0.8])

"""The symbolic model against hand-derived physics (docs/model.md §2-3)."""

import numpy as np
import pytest

import ocp

M, G, FC, R = 1.75, 9.81, 12.0, 0.04


def state(x=0.0, y=0.15, xd=0.0, yd=0.0, xdd=0.0, ydd=0.0):
    return np.array([[x, y, xd, yd, xdd, ydd]]).T


def evaluate(robot, s, friction=None, exact=False, jerk=None):
    model = ocp.model.model(friction or robot.friction, exact)
    return model.evaluate(s, jerk, robot)


def test_mass_at_rest_over_the_ankle(robot):
    out = evaluate(robot, state(x=0.0, y=0.2))
    assert out["ankle_torque"][0] == pytest.approx(0.0, abs=1e-15)
    assert out["prismatic_force"][0] == pytest.approx(M * G)
    assert out["prismatic_torque"][0] == pytest.approx(M * G * R)
    assert out["zmp"][0] == pytest.approx(0.0, abs=1e-15)
    assert out["energy_rate"][0] == pytest.approx(0.5 * (M * G * R) ** 2)
    assert out["torque_change_rate"][0] == pytest.approx(0.0, abs=1e-15)


def test_rising_over_the_ankle_adds_coulomb_friction(robot):
    # Rising at constant speed over the ankle: f = m g + F_c (exact sign), and nearly so smoothed.
    exact = evaluate(robot, state(y=0.2, yd=0.05), exact=True)
    assert exact["prismatic_force"][0] == pytest.approx(M * G + FC)
    smooth = evaluate(robot, state(y=0.2, yd=0.05))
    assert smooth["prismatic_force"][0] == pytest.approx(M * G + FC * np.tanh(0.05 / 1e-3))
    sinking = evaluate(robot, state(y=0.2, yd=-0.05), exact=True)
    assert sinking["prismatic_force"][0] == pytest.approx(M * G - FC)


def test_static_offset_mass(robot):
    # At rest at x ahead of the ankle: τ = −m g x, ZMP under the mass, f = m g cos θ.
    x, y = 0.03, 0.2
    out = evaluate(robot, state(x=x, y=y))
    length = np.hypot(x, y)
    assert out["ankle_torque"][0] == pytest.approx(-M * G * x)
    assert out["zmp"][0] == pytest.approx(x)
    assert out["prismatic_force"][0] == pytest.approx(M * G * y / length)
    assert out["leg_length"][0] == pytest.approx(length)


def test_zmp_identity_on_random_states(robot):
    rng = np.random.default_rng(1)
    s = np.vstack([rng.uniform(-0.05, 0.05, 200), rng.uniform(0.1, 0.35, 200),
                   rng.normal(0, 0.3, (2, 200)), rng.normal(0, 3.0, (2, 200))])
    out = evaluate(robot, s)
    x, y, xdd, ydd = s[0], s[1], s[4], s[5]
    assert np.allclose(out["zmp"], -out["ankle_torque"] / (M * (ydd + G)), rtol=1e-12)
    assert np.allclose(out["zmp"], x - y * xdd / (ydd + G), rtol=1e-10, atol=1e-14)
    # Paper eq. (1) in its printed form: m l cos θ ẍ − m l sin θ ÿ − m g l sin θ.
    assert np.allclose(out["ankle_torque"], M * (y * xdd - x * ydd - G * x), rtol=1e-12)


@pytest.mark.parametrize("friction, expected", [
    ("paper", [1, -1, 0, 0]),   # sgn(ẏ cos θ): horizontal motion alone has no friction
    ("joint", [1, -1, 1, -1]),  # sgn(l̇), l̇ = ẋ sin θ + ẏ cos θ
    ("none", [0, 0, 0, 0]),
])
def test_friction_sign_of_each_model(robot, friction, expected):
    s = np.hstack([state(x=0.02, yd=0.1), state(x=0.02, yd=-0.1),
                   state(x=0.02, xd=0.1), state(x=0.02, xd=-0.1)])
    out = evaluate(robot, s, friction=friction, exact=True)
    assert np.allclose(out["friction_force"], FC * np.array(expected))


def test_joint_velocity_is_the_rate_of_the_leg_length(robot):
    x, y, xd, yd = 0.02, 0.15, 0.1, -0.04
    out = evaluate(robot, state(x=x, y=y, xd=xd, yd=yd))
    h = 1e-6
    rate = (np.hypot(x + h * xd, y + h * yd) - np.hypot(x - h * xd, y - h * yd)) / (2 * h)
    assert out["joint_velocity"][0] == pytest.approx(rate, rel=1e-8)


def test_torque_change_rate_matches_finite_differences(robot):
    # A polynomial path: τ̇ and τ̇_f from the chain rule equal the numerical time derivative.
    t = np.linspace(0.1, 0.7, 601)
    x, xd, xdd, xddd = 0.1 * t**3 - 0.035, 0.3 * t**2, 0.6 * t, 0.6 + 0 * t
    y, yd, ydd, yddd = 0.15 + 0.02 * t**3, 0.06 * t**2, 0.12 * t, 0.12 + 0 * t
    s = np.vstack([x, y, xd, yd, xdd, ydd])
    out = evaluate(robot.replace(friction_smoothing=0.05), s, jerk=np.vstack([xddd, yddd]))
    tau_rate = np.gradient(out["ankle_torque"], t)
    motor_rate = np.gradient(out["prismatic_torque"], t)
    numeric = 0.5 * (tau_rate**2 + motor_rate**2)
    assert np.allclose(out["torque_change_rate"][5:-5], numeric[5:-5], rtol=1e-4)


def test_constraints_signs(robot):
    inside = evaluate(robot, state(x=0.01, y=0.15))["constraints"][:, 0]
    assert np.all(inside < 0)
    # ZMP 5 cm ahead of the ankle (static mass at x = 0.05): front limit violated by 0.01 (ÿ+g).
    ahead = evaluate(robot, state(x=0.05, y=0.15))["constraints"][:, 0]
    names = ocp.CONSTRAINTS
    assert ahead[names.index("zmp_front")] == pytest.approx(0.01 * G)
    assert ahead[names.index("zmp_back")] < 0
    falling = evaluate(robot, state(ydd=-2 * G))["constraints"][:, 0]
    assert falling[names.index("contact")] == pytest.approx(G)
    low_long = evaluate(robot, state(x=0.39, y=0.09))["constraints"][:, 0]
    assert low_long[names.index("height")] == pytest.approx(0.01)
    assert low_long[names.index("leg_length")] == pytest.approx(np.hypot(0.39, 0.09) - 0.4)


def test_lipm_at_constant_height_has_zero_ankle_torque(robot):
    # x = A sinh(ω t), y = h, ẍ = ω² x with ω² = g / h: the linear inverted pendulum needs no
    # ankle torque and keeps the ZMP at the ankle.
    h = 0.12
    omega = np.sqrt(G / h)
    t = np.linspace(-0.4, 0.4, 101)
    x = 0.002 * np.sinh(omega * t)
    s = np.vstack([x, h + 0 * t, 0.002 * omega * np.cosh(omega * t), 0 * t, omega**2 * x, 0 * t])
    out = evaluate(robot, s)
    assert np.allclose(out["ankle_torque"], 0.0, atol=1e-14)
    assert np.allclose(out["zmp"], 0.0, atol=1e-14)


def test_models_are_built_once():
    assert ocp.model.model("joint") is ocp.model.model("joint")
    assert ocp.model.model("joint").mapped(7) is ocp.model.model("joint").mapped(7)
    assert ocp.model.model("joint") is not ocp.model.model("joint", exact_sign=True)


def test_model_input_errors(robot):
    with pytest.raises(ValueError, match="friction = 'dry'"):
        ocp.model.model("dry")
    with pytest.raises(ValueError, match=r"state has shape \(5, 1\)"):
        ocp.model.model("paper").evaluate(np.zeros((5, 1)), None, robot)
    with pytest.raises(ValueError, match=r"jerk has shape \(2, 3\): expected \(2, 1\)"):
        ocp.model.model("paper").evaluate(state(), np.zeros((2, 3)), robot)

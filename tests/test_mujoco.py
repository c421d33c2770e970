"""Walks replayed in MuJoCo, the physics engine nobody here wrote: the still robot's torques,
stiction, a flight phase, the 100 mm walk followed, the command, every error path."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import ocp
from compare.cli import main
from ocp.mujoco_model import EngineSettings, build_model, mujoco_xml
from ocp.mujoco_replay import Tolerances, replay

mujoco = pytest.importorskip("mujoco")


class Still:
    """A plan at rest at ``(x, y)`` over the ankle: τ = −m g x, f = m g cos θ (+ nothing else)."""

    def __init__(self, robot: ocp.Robot, x: float, y: float, duration: float = 0.5) -> None:
        self.robot, self.x, self.y = robot, x, y
        self.step = ocp.Step(0.07, duration)
        self.energy = 0.5 * duration * ((robot.mass * robot.gravity * x) ** 2 + (
            robot.pinion_radius * robot.mass * robot.gravity * y / math.hypot(x, y)) ** 2)

    def states_at(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        state = np.zeros((6, t.size))
        state[0], state[1] = self.x, self.y
        return state, np.zeros((2, t.size))


@pytest.mark.parametrize("friction", ["none", "paper", "joint"])
def test_a_still_robot_holds_its_weight_with_the_models_static_torques(friction):
    robot = ocp.Robot.paper().replace(friction=friction)
    x, y = 0.02, 0.15
    walk = replay(Still(robot, x, y))
    late = walk.t > 0.25
    weight = robot.mass * robot.gravity
    # hand-derived: the ankle holds the lean, the leg the weight's component along it; to
    # 2e-3, since with stiction the slide sticks a hair off the plan and the PD holds it there
    assert np.mean(walk.ankle_torque[late]) == pytest.approx(-weight * x, rel=2e-3)
    along = weight * y / math.hypot(x, y)
    leg_force = walk.prismatic_torque[late] / robot.pinion_radius
    if friction == "joint":     # a resting slide: any force within ±F_c of the load holds it
        assert np.all(np.abs(leg_force - along) <= robot.friction_force)
    else:
        assert np.mean(leg_force) == pytest.approx(along, rel=1e-3)
    assert walk.max_hip_error < 5e-4 and walk.passed          # it sticks a hair off the plan
    # the floor carries the robot and its foot, at the ZMP of the hip's load: x_zmp = x
    foot = walk.settings.foot_mass * robot.gravity
    assert np.mean(walk.normal_force[late]) == pytest.approx(weight + foot, rel=1e-3)
    assert np.mean(walk.cop_x[late]) == pytest.approx(x, abs=1e-4)
    assert walk.energy == pytest.approx(walk.plan_energy, rel=2e-3)


def _hold_upright(force_below_weight: float, seconds: float = 0.5) -> float:
    """The slide's travel [m] of an upright leg (its angle held) pushed with its weight less
    ``force_below_weight`` [N]: the joint's friction ``F_c`` must make up the rest."""
    robot = ocp.Robot.consistent()
    model = build_model(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = [0.0, 0.0, 0.0, 0.0, 0.2]
    mujoco.mj_forward(model, data)
    inertia = robot.mass * 0.2 ** 2
    for _ in range(round(seconds / model.opt.timestep)):
        lean, rate = data.qpos[2] + data.qpos[3], data.qvel[2] + data.qvel[3]
        data.ctrl[:] = (-inertia * (625 * lean + 50 * rate),
                        robot.mass * robot.gravity - force_below_weight)
        mujoco.mj_step(model, data)
    return float(data.qpos[4] - 0.2)


def test_a_joint_force_below_the_friction_does_not_move_a_resting_slide():
    friction = ocp.Robot.consistent().friction_force
    # stiction holds: in 0.5 s a creep of micrometres (MuJoCo's dry friction is soft)
    assert abs(_hold_upright(0.5 * friction)) < 1e-5
    assert abs(_hold_upright(0.9 * friction)) < 2e-5
    assert _hold_upright(1.1 * friction) < -0.05            # above it the leg sinks
    assert _hold_upright(1.5 * friction) < -0.3


def test_the_100mm_walk_replayed_with_feed_forward_follows_the_plan(paper_solutions):
    walk = replay(paper_solutions["height_100mm"])
    assert walk.passed and not walk.flies
    assert walk.max_hip_error < 5e-4 and walk.max_pitch < 1e-3 and walk.max_slip < 1e-4
    assert walk.rms_cop_error < 1e-3                    # the ZMP the plan asks for
    assert walk.friction_needed < 1.0                   # the floor's friction suffices
    assert walk.energy == pytest.approx(walk.plan_energy, rel=0.01)
    # the paper's ZMP law with feed-forward, made by the joints, walks it too
    law = replay(paper_solutions["height_100mm"], feedback="zmp")
    assert law.passed and law.max_hip_error < 5e-4
    assert law.energy == pytest.approx(walk.energy, rel=0.01)
    # the torques alone: the inverted pendulum drifts away from the plan
    alone = replay(paper_solutions["height_100mm"], feedback="none")
    assert alone.max_hip_error > 10 * walk.max_hip_error


def test_a_walk_with_a_flight_phase_is_reported_as_leaving_the_floor(paper_solutions):
    free = paper_solutions["energy"]
    walk = replay(free)
    assert walk.flies and walk.min_load < 0.01
    samples = free.sample(4001)
    planned = np.mean(samples["ydd"] + free.robot.gravity < 0.01 * free.robot.gravity)
    # the engine's longest unloaded stretch is the plan's flight
    assert walk.flight_time == pytest.approx(planned * free.step.duration, rel=0.1)


def test_the_hip_is_recorded_at_its_own_time(paper_solutions):
    walk = replay(paper_solutions["height_100mm"])
    # the first sample is the plan's start; the next one has moved by the plan's speed
    assert walk.hip_x[0] == pytest.approx(walk.plan_x[0], abs=1e-12)
    travel = abs(walk.plan_x[1] - walk.plan_x[0])            # one engine step's, at the start
    assert abs(walk.hip_x[1] - walk.hip_x[0]) == pytest.approx(travel, rel=0.05)
    # a record one step late would be off the plan by a step's travel at the start
    assert walk.max_hip_error < 0.5 * travel


def test_a_diverging_engine_is_reported_and_fails():
    # a foot 17,500 times lighter than the hip: MuJoCo's soft contact blows up at once
    walk = replay(Still(ocp.Robot.consistent(), 0.02, 0.15),
                  settings=EngineSettings(foot_mass=1e-4))
    assert walk.diverged_at is not None and walk.diverged_at < 0.1
    assert not walk.passed and walk.failures[0].startswith("the engine diverged at t = ")
    assert np.isnan(walk.hip_x[-1])          # nothing recorded after the divergence


def test_the_model_is_generated_from_the_robot():
    robot = ocp.Robot.consistent().replace(mass=2.5, zmp_limit=0.03)
    model = build_model(robot, EngineSettings(floor_friction=0.4))
    hip = model.body("hip").id
    assert model.body_mass[hip] == pytest.approx(2.5)
    sole = model.geom("sole").id
    assert model.geom_size[sole][0] == pytest.approx(0.03)
    assert model.dof_frictionloss[model.joint("slide").dofadr[0]] == pytest.approx(12.0)
    assert model.geom_friction[model.geom("floor").id][0] == pytest.approx(0.4)
    # the paper's friction of ẏ cos θ is not the joint's: the replay applies it, not MuJoCo
    paper = build_model(ocp.Robot.paper())
    assert paper.dof_frictionloss[paper.joint("slide").dofadr[0]] == 0.0


@pytest.mark.parametrize("call, message", [
    (lambda: replay(3.0), "trajectory = float"),
    (lambda: replay(Still(ocp.Robot.paper(), 0.0, 0.2), feedback="pid"), "feedback = 'pid'"),
    (lambda: replay(Still(ocp.Robot.paper(), 0.0, 0.2), settings={}), "settings = {}"),
    (lambda: replay(Still(ocp.Robot.paper(), 0.0, 0.2), tolerances=1), "tolerances = 1"),
    (lambda: EngineSettings(timestep=0.0), r"EngineSettings.timestep = 0.0 is out of range"),
    (lambda: EngineSettings(floor_friction=-1), "EngineSettings.floor_friction = -1"),
    (lambda: EngineSettings(timestep=1e-3, contact_time_constant=1e-3),
     "EngineSettings.contact_time_constant = 0.001 is out of range"),
    (lambda: EngineSettings(noslip_iterations=-1), "EngineSettings.noslip_iterations = -1"),
    (lambda: Tolerances(hip_error=0.0), "Tolerances.hip_error = 0.0 is out of range"),
    (lambda: mujoco_xml("robot"), "robot = 'robot'"),
    (lambda: replay(Still(ocp.Robot.paper(), 0.0, 0.2, duration=0.005)),
     r"step.duration = 0.005 s is too short to replay: at least 0.01 s"),
    (lambda: replay(Still(ocp.Robot.paper(), 0.0, 0.2),
                    settings=EngineSettings(timestep=5e-4)),
     r"EngineSettings.timestep = 0.0005 s is out of range for the paper's friction law"),
])
def test_bad_input_is_refused_before_the_engine_runs(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_without_mujoco_one_line_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ImportError, match=r"needs the mujoco package: pip install mujoco \(from a "
                                          r"checkout of this project: pip install '.\[mujoco\]'\)"):
        replay(Still(ocp.Robot.paper(), 0.0, 0.2))
    assert main(["mujoco", str(tmp_path / "none.h5")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install '.[mujoco]'" in err[0]


@pytest.fixture(scope="module")
def solved_file(tmp_path_factory):
    """A results file of ``biped solve --height 0.1``: one walk to replay."""
    path = tmp_path_factory.mktemp("mujoco") / "solve.h5"
    assert main(["solve", "--height", "0.1", "--out", str(path)]) == 0
    return path


def test_biped_mujoco_replays_a_results_file(solved_file, tmp_path, capsys):
    path = solved_file
    capsys.readouterr()
    figure = tmp_path / "engine.png"
    assert main(["mujoco", str(path), "--figure", str(figure)]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("collocation/height_100mm"))
    cells = row.split()
    assert cells[1] == "yes"                              # passes
    assert float(cells[6]) < 0.5                          # hip within 0.5 mm of the plan
    assert float(cells[-1]) == pytest.approx(1.0, abs=0.01)   # the energy the plan spends
    assert "1 of 1 walks pass; no hip flies" in out
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, message", [
    (["--floor-friction", "0"], "--floor-friction = 0.0 is out of range"),
    (["--run", "ga/nothing"], "--run 'ga/nothing' is not in"),
    (["--figure", "x.pdf"], "the figure is a PNG"),
])
def test_biped_mujoco_errors_are_one_line(argv, message, solved_file, capsys):
    capsys.readouterr()
    assert main(["mujoco", str(solved_file), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]

"""A planned walk replayed in MuJoCo, the physics engine nobody here wrote (docs/model.md §13).

The robot of :mod:`ocp.mujoco_model` starts at the walk's state at ``t = 0`` with its foot flat
on the floor at the origin; each engine step applies the plan's ankle torque ``τ`` and leg force
``f = τ_f / r`` at the step's midpoint as feed-forward, with, by default, joint-space PD on
top (``feedback="pd"``): for the angle ``k = m l² ω²``, ``d = 2 ζ m l² ω``, for the length
``k = m ω²``, ``d = 2 ζ m ω``, the natural frequency and damping of :meth:`ocp.Gains.tuned`
(25 rad/s, 1), on the leg's angle from the vertical (as an inclinometer reads it: the foot's
pitch included) and the joint's length. ``feedback="none"``
replays the torques alone (the inverted pendulum then drifts away from the plan: a check of
the torques, not a walk).

What the replay reports is what a point-mass model cannot show: whether the foot stays flat and
put (its pitch, slip and lift), the floor's normal force (lift-off), where its centre of pressure
is against the planned ZMP, the smallest floor friction coefficient the walk needs, whether the
joint rests where the plan rests (stiction), and the energy ``½ ∫ (τ² + τ_f²) dt`` the engine's
actuators spend against the plan's ``J_CE``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .checks import check_choice, check_real
from .mujoco_model import EngineSettings, build_model, import_mujoco
from .parameters import Robot
from .simulation import Gains
from .trajectory import FLIGHT_FRACTION, outputs_at

FEEDBACKS = ("pd", "zmp", "none")
"""The replay's feedback: joint-space PD on the feed-forward, the paper's ZMP law with the plan's
accelerations fed forward, or the feed-forward alone."""

REST_SPEED = 1e-3
"""A joint slower than this [m/s] rests (the plan's and the engine's; MuJoCo's stiction is soft)."""

LOADED_SHARE = 0.05
"""The centre of pressure and the friction ratio count where the hip loads the floor with more
than this share of the robot's weight."""

SETTLING_TIME_CONSTANTS = 5
"""The floor's forces count after this many contact time constants: the foot starts exactly on
the floor, unloaded, and its soft contact takes that long to carry the load."""


@dataclass(frozen=True)
class Tolerances:
    """When a replayed walk passes: the foot flat and put, the hip on the plan.

    Parameters
    ----------
    foot_pitch : float
        Largest pitch of the foot [rad]; 0.01 rad lifts the sole's end by 0.4 mm.
    foot_slip : float
        Largest horizontal travel of the foot [m].
    foot_lift : float
        Largest rise of the foot [m].
    hip_error : float
        Largest distance of the hip from the plan's [m].
    """

    foot_pitch: float = 0.01
    foot_slip: float = 1e-3
    foot_lift: float = 1e-3
    hip_error: float = 2e-3

    def __post_init__(self) -> None:
        for name in ("foot_pitch", "foot_slip", "foot_lift", "hip_error"):
            check_real(f"Tolerances.{name}", getattr(self, name), 0.0, 1.0, low_open=True)


@dataclass(frozen=True)
class EngineReplay:
    """One walk replayed in MuJoCo: the series at every engine step and what they show.

    Series (arrays of one value per engine step, SI units): ``t``; the hip ``hip_x``, ``hip_y``
    and the plan's ``plan_x``, ``plan_y`` (the ankle's start at the origin); the foot's
    ``foot_x``, ``foot_z``, ``foot_pitch``; the floor's ``normal_force`` and
    ``tangential_force`` on the foot [N] and the centre of pressure of the hip's load ``cop_x``
    (the floor's, less the foot's weight at the foot's middle) against the plan's ``plan_zmp``
    (``nan`` where the plan loads the floor with less than :data:`LOADED_SHARE` of its weight);
    the joint's ``leg_velocity`` against ``plan_leg_velocity``; the actuators' ``ankle_torque``
    [N m] and ``prismatic_torque`` (``r`` times the leg force) [N m] against the plan's.
    ``diverged_at`` is the time [s] where MuJoCo's integration diverged (its accelerations,
    velocities or positions blew up; the series are ``nan`` from there), else ``None``: such a
    replay does not pass.
    """

    t: np.ndarray
    hip_x: np.ndarray
    hip_y: np.ndarray
    plan_x: np.ndarray
    plan_y: np.ndarray
    foot_x: np.ndarray
    foot_z: np.ndarray
    foot_pitch: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    cop_x: np.ndarray
    plan_zmp: np.ndarray
    leg_velocity: np.ndarray
    plan_leg_velocity: np.ndarray
    ankle_torque: np.ndarray
    prismatic_torque: np.ndarray
    plan_ankle_torque: np.ndarray
    plan_prismatic_torque: np.ndarray
    plan_energy: float
    robot: Robot
    feedback: str
    settings: EngineSettings = field(default_factory=EngineSettings)
    tolerances: Tolerances = field(default_factory=Tolerances)
    diverged_at: float | None = None

    @property
    def max_pitch(self) -> float:
        """Largest ``|pitch|`` of the foot [rad]."""
        return float(np.nanmax(np.abs(self.foot_pitch)))

    @property
    def max_slip(self) -> float:
        """Largest ``|x|`` travel of the foot [m]."""
        return float(np.nanmax(np.abs(self.foot_x - self.foot_x[0])))

    @property
    def max_lift(self) -> float:
        """Largest rise of the foot above where it started [m]."""
        return float(np.nanmax(self.foot_z - self.foot_z[0]))

    def _settled(self) -> np.ndarray:
        """The steps after the contact's settling (:data:`SETTLING_TIME_CONSTANTS`)."""
        return self.t >= SETTLING_TIME_CONSTANTS * self.settings.contact_time_constant

    def _loaded(self) -> np.ndarray:
        """The settled steps where the hip loads the floor (:data:`LOADED_SHARE`)."""
        load = self.normal_force - self.settings.foot_mass * self.robot.gravity
        return self._settled() & (load > LOADED_SHARE * self.robot.mass * self.robot.gravity)

    @property
    def min_normal_force(self) -> float:
        """Smallest normal force of the floor on the foot once settled [N], the foot's own
        weight (``foot_mass g``) included."""
        return float(np.nanmin(self.normal_force[self._settled()]))

    @property
    def min_load(self) -> float:
        """Smallest share of the robot's weight ``m g`` that the hip puts on the floor once
        settled (the normal force less the foot's weight); near 0 the hip flies."""
        load = self.normal_force - self.settings.foot_mass * self.robot.gravity
        return float(np.nanmin(load[self._settled()]) / (self.robot.mass * self.robot.gravity))

    @property
    def flight_time(self) -> float:
        """The longest time the hip leaves the floor unloaded once settled [s]: its load below
        ``ocp.trajectory.FLIGHT_FRACTION`` of its weight (the share of the plans' loophole
        check) for that many steps in a row."""
        load = self.normal_force - self.settings.foot_mass * self.robot.gravity
        unloaded = self._settled() & (load < FLIGHT_FRACTION * self.robot.mass
                                      * self.robot.gravity)
        edges = np.diff(np.concatenate(([0], unloaded.astype(np.int8), [0])))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        longest = int(np.nanmax(ends - starts)) if starts.size else 0
        return float(longest * self.settings.timestep)

    @property
    def flies(self) -> bool:
        """The hip flies: unloaded for longer than the contact's settling time
        (:data:`SETTLING_TIME_CONSTANTS` time constants); a plan's force step can make the
        floor's force ring through zero for a step or two, which is not a flight."""
        return self.flight_time > SETTLING_TIME_CONSTANTS * self.settings.contact_time_constant

    @property
    def max_hip_error(self) -> float:
        """Largest distance of the hip from the plan [m]."""
        return float(np.nanmax(np.hypot(self.hip_x - self.plan_x, self.hip_y - self.plan_y)))

    @property
    def max_cop_error(self) -> float:
        """Largest distance of the hip load's centre of pressure from the planned ZMP where
        the hip loads the floor [m]."""
        loaded = self._loaded() & np.isfinite(self.plan_zmp)
        return (float(np.nanmax(np.abs(self.cop_x - self.plan_zmp)[loaded])) if loaded.any()
                else math.nan)

    @property
    def rms_cop_error(self) -> float:
        """Root mean square of the same distance [m]: a plan's force steps (the friction's
        switches between rest and sliding) make the floor's force ring for a few steps, which
        the largest distance shows and this one averages."""
        loaded = self._loaded() & np.isfinite(self.plan_zmp)
        return (float(np.sqrt(np.nanmean((self.cop_x - self.plan_zmp)[loaded] ** 2)))
                if loaded.any() else math.nan)

    @property
    def friction_needed(self) -> float:
        """The smallest floor friction coefficient the walk needs: the largest ``|F_t| / N``
        where the hip loads the floor."""
        loaded = self._loaded()
        return float(np.nanmax(np.abs(self.tangential_force[loaded]) / self.normal_force[loaded])
                     ) if loaded.any() else math.nan

    @property
    def plan_rest_share(self) -> float:
        """Share of the step where the plan's joint rests (``|l̇| <`` :data:`REST_SPEED`)."""
        return float(np.nanmean(np.abs(self.plan_leg_velocity) < REST_SPEED))

    @property
    def engine_rest_share(self) -> float:
        """Share of the step where the engine's joint rests."""
        return float(np.nanmean(np.abs(self.leg_velocity) < REST_SPEED))

    @property
    def rest_agreement(self) -> float:
        """Share of the step where the engine's joint rests exactly when the plan's does."""
        plan = np.abs(self.plan_leg_velocity) < REST_SPEED
        return float(np.nanmean(plan == (np.abs(self.leg_velocity) < REST_SPEED)))

    @property
    def energy(self) -> float:
        """``½ ∫ (τ² + τ_f²) dt`` of the engine's actuators [N² m² s]."""
        return float(0.5 * np.nansum(self.ankle_torque ** 2 + self.prismatic_torque ** 2)
                     * self.settings.timestep)

    @property
    def failures(self) -> tuple[str, ...]:
        """What keeps the walk from passing (:class:`Tolerances`), in words; empty if it does."""
        tol = self.tolerances
        checks = (("foot tips", self.max_pitch, tol.foot_pitch, "rad"),
                  ("foot slips", self.max_slip, tol.foot_slip, "m"),
                  ("foot lifts", self.max_lift, tol.foot_lift, "m"),
                  ("hip leaves the plan", self.max_hip_error, tol.hip_error, "m"))
        if self.diverged_at is not None:
            return (f"the engine diverged at t = {self.diverged_at:.4f} s",)
        words = tuple(f"{name} ({value:.3g} {unit} > {limit:g})"
                      for name, value, limit, unit in checks if not value <= limit)
        return words

    @property
    def passed(self) -> bool:
        """The foot stayed flat and put and the hip followed the plan (:class:`Tolerances`),
        without divergence; a flight (:attr:`flies`) does not fail it: it is reported apart."""
        return not self.failures


def _contact(mujoco: Any, model: Any, data: Any, buffer: np.ndarray) -> tuple[float, float, float]:
    """The floor's force on the foot: normal [N], tangential along x [N], centre of pressure x
    [m] (``nan`` without load)."""
    normal = tangential = moment = 0.0
    for k in range(data.ncon):
        contact = data.contact[k]
        mujoco.mj_contactForce(model, data, k, buffer)
        frame = contact.frame.reshape(3, 3)
        world = buffer[:3] @ frame                  # rows: the normal and two tangents
        if world[2] < 0:                            # the force on the foot points up
            world = -world
        normal += world[2]
        tangential += world[0]
        moment += world[2] * contact.pos[0]
    return normal, tangential, (moment / normal if normal > 0 else math.nan)


def replay(trajectory: Any, *, feedback: str = "pd", settings: EngineSettings | None = None,
           tolerances: Tolerances | None = None) -> EngineReplay:
    """Replay a planned walk in MuJoCo (module docstring).

    Parameters
    ----------
    trajectory : Solution, ga.Result, or object with ``states_at(t)``, ``.step``, ``.robot``
        The plan: its state, torques and forces over ``[0, step.duration]``, with its own
        friction sign where it has one.
    feedback : {"pd", "zmp", "none"}
        Joint-space PD on the feed-forward (default); the paper's ZMP law with the plan's
        accelerations fed forward (``ocp.simulate(feed_forward=True)``'s law, gains
        ``Gains.tuned``), its forces on the hip made by the ankle and the leg; or the
        feed-forward alone.
    settings : EngineSettings, optional
        The engine's timestep, floor friction, contact and stiction softness, foot.
    tolerances : Tolerances, optional
        When the walk passes.

    Returns
    -------
    EngineReplay
        The series and the checks.

    Raises
    ------
    ValueError
        Bad input, before the engine runs, naming the parameter, its value and what is allowed.
    ImportError
        Without the ``mujoco`` package, in one line that says how to install it.
    """
    feedback = check_choice("feedback", feedback, FEEDBACKS)
    settings = EngineSettings() if settings is None else settings
    tolerances = Tolerances() if tolerances is None else tolerances
    if not isinstance(settings, EngineSettings):
        raise ValueError(f"settings = {settings!r} is not allowed: pass an ocp.mujoco_model."
                         f"EngineSettings")
    if not isinstance(tolerances, Tolerances):
        raise ValueError(f"tolerances = {tolerances!r} is not allowed: pass an "
                         f"ocp.mujoco_replay.Tolerances")
    robot = getattr(trajectory, "robot", None)
    step = getattr(trajectory, "step", None)
    if not isinstance(robot, Robot) or step is None or not callable(getattr(trajectory,
                                                                            "states_at", None)):
        raise ValueError(f"trajectory = {type(trajectory).__name__}: pass a walk with "
                         f"states_at(t), .step and .robot (an ocp.Solution or a ga.Result)")
    shortest = 2 * SETTLING_TIME_CONSTANTS * settings.contact_time_constant
    if step.duration < shortest:
        raise ValueError(f"step.duration = {step.duration!r} s is too short to replay: at least "
                         f"{shortest:g} s (twice the contact's settling, "
                         f"{SETTLING_TIME_CONSTANTS} × EngineSettings.contact_time_constant)")
    if robot.friction == "paper" and robot.friction_force > 0:
        stable = 2 * robot.mass * robot.friction_smoothing / robot.friction_force
        if settings.timestep >= stable:
            raise ValueError(f"EngineSettings.timestep = {settings.timestep!r} s is out of range "
                             f"for the paper's friction law, applied explicitly with the slope "
                             f"F_c / ε: allowed below 2 m ε / F_c = {stable:.3g} s")
    mujoco = import_mujoco()
    model = build_model(robot, settings)
    data = mujoco.MjData(model)
    # MuJoCo's own warning handler prints and appends to MUJOCO_LOG.TXT in the working folder;
    # the replay reads the warnings' counters instead (divergence) and writes no file
    handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda message: None)
    try:
        return _run(mujoco, model, data, trajectory, step, robot, feedback, settings, tolerances)
    finally:
        mujoco.set_mju_user_warning(handler)


def _run(mujoco: Any, model: Any, data: Any, trajectory: Any, step: Any, robot: Robot,
         feedback: str, settings: EngineSettings, tolerances: Tolerances) -> EngineReplay:
    """The replay's loop and its record (:func:`replay`, whose arguments these are)."""
    dt = model.opt.timestep
    steps = max(1, round(step.duration / dt))
    t = np.arange(steps) * dt
    _, _, plan = outputs_at(trajectory, np.minimum(t + dt / 2, step.duration))
    feed = np.vstack([plan["ankle_torque"], plan["prismatic_force"]])
    ref, _, ref_out = outputs_at(trajectory, t)
    x, y, xd, yd = ref[0], ref[1], ref[2], ref[3]
    length = np.hypot(x, y)
    angle = np.arctan2(x, y)
    angle_rate = (y * xd - x * yd) / length ** 2
    length_rate = (x * xd + y * yd) / length

    pd = feedback == "pd"
    gains = Gains.tuned(robot)        # the PD's loops and the ZMP law's: m ω², 2 ζ m ω
    accelerations = (ref[4], ref[5])
    friction = ref_out["friction_force"]
    slide_dof, ankle_dof = 4, 3
    data.qpos[:] = [0.0, 0.0, 0.0, angle[0], length[0]]
    data.qvel[:] = [0.0, 0.0, 0.0, angle_rate[0], length_rate[0]]
    mujoco.mj_forward(model, data)
    paper_friction = robot.friction == "paper" and robot.friction_force > 0
    unstable = [int(getattr(mujoco.mjtWarning, name)) for name in
                ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS")]
    diverged_at = None
    rows = np.full((steps, 11), math.nan)
    buffer = np.zeros(6)
    for k in range(steps):
        slide_rate = data.qvel[slide_dof]
        lean = data.qpos[2] + data.qpos[ankle_dof]          # the leg's angle from the vertical
        lean_rate = data.qvel[2] + data.qvel[ankle_dof]
        hip = _hip_over_ankle(data.qpos[slide_dof], slide_rate, lean, lean_rate)
        torque, force = feed[0, k], feed[1, k]
        if pd:     # on the leg's own angle (the foot's pitch included) and on the joint's length
            torque += length[k] ** 2 * (gains.k_px * (angle[k] - lean)
                                        + gains.k_vx * (angle_rate[k] - lean_rate))
            force += (gains.k_py * (length[k] - data.qpos[slide_dof])
                      + gains.k_vy * (length_rate[k] - slide_rate))
        elif feedback == "zmp":   # the law's forces on the hip, made by the ankle and the leg
            torque, force = _zmp_law(hip, lean, k, x, y, xd, yd, accelerations, gains, robot,
                                     friction[k])
        if paper_friction:     # the paper's friction of ẏ cos θ, ẏ the hip's, the foot's too
            data.qfrc_applied[slide_dof] = -robot.friction_force * math.tanh(
                (data.qvel[1] + hip[3]) * math.cos(lean) / robot.friction_smoothing)
        data.ctrl[:] = (torque, force)
        # the hip from the joints at t_k (data.xpos would be the kinematics of the last step)
        rows[k, :5] = (data.qpos[0] + hip[0], data.qpos[1] + hip[1],
                       data.qpos[0], data.qpos[1], data.qpos[2])
        rows[k, 5] = slide_rate
        mujoco.mj_step(model, data)          # forces and contacts of the state at t_k
        if any(data.warning[code].number for code in unstable):
            diverged_at = float(t[k])        # MuJoCo resets a diverging state: stop here
            rows[k] = math.nan
            break
        rows[k, 6:8] = (data.actuator_force[0], data.actuator_force[1] * robot.pinion_radius)
        rows[k, 8:11] = _contact(mujoco, model, data, buffer)
    zmp = np.where(ref_out["normal_acceleration"] > LOADED_SHARE * robot.gravity,
                   ref_out["zmp"], math.nan)
    # the centre of pressure of the hip's load: the floor's, less the foot's weight at its middle
    foot_weight = settings.foot_mass * robot.gravity
    with np.errstate(invalid="ignore", divide="ignore"):
        cop = ((rows[:, 10] * rows[:, 8] - foot_weight * rows[:, 2])
               / (rows[:, 8] - foot_weight))
    return EngineReplay(
        t=t, hip_x=rows[:, 0], hip_y=rows[:, 1], plan_x=x, plan_y=y, foot_x=rows[:, 2],
        foot_z=rows[:, 3], foot_pitch=rows[:, 4], normal_force=rows[:, 8],
        tangential_force=rows[:, 9], cop_x=cop, plan_zmp=zmp,
        leg_velocity=rows[:, 5], plan_leg_velocity=ref_out["joint_velocity"],
        ankle_torque=rows[:, 6], prismatic_torque=rows[:, 7],
        plan_ankle_torque=ref_out["ankle_torque"], plan_prismatic_torque=ref_out["prismatic_torque"],
        plan_energy=float(getattr(trajectory, "energy", math.nan)), robot=robot,
        feedback=feedback, settings=settings, tolerances=tolerances, diverged_at=diverged_at)


def _hip_over_ankle(length: float, length_rate: float, lean: float, lean_rate: float
                    ) -> tuple[float, float, float, float]:
    """The hip's ``x, y`` [m] and ``ẋ, ẏ`` [m/s] over the ankle from the joint's length and the
    leg's angle from the vertical, with their rates."""
    sin, cos = math.sin(lean), math.cos(lean)
    return (length * sin, length * cos, length_rate * sin + length * cos * lean_rate,
            length_rate * cos - length * sin * lean_rate)


def _zmp_law(hip: tuple[float, float, float, float], lean: float, k: int, x: np.ndarray,
             y: np.ndarray, xd: np.ndarray, yd: np.ndarray,
             accelerations: tuple[np.ndarray, np.ndarray], gains: Gains, robot: Robot,
             friction: float) -> tuple[float, float]:
    """The ankle torque and leg force that make the paper's ZMP law with feed-forward
    (:func:`ocp.simulate` with ``feed_forward=True``, docs/model.md §6) act on the hip: the
    law's horizontal force ``F = m ẍ_ref − k_px e_x − k_vx ė_x`` and normal force
    ``N = m (g + ÿ_ref) − k_py e_y − k_vy ė_y``, from the hip's position over the ankle and its
    velocity as the joints give them (:func:`_hip_over_ankle`), become ``τ = y F − x N`` and
    ``f = F sin θ + N cos θ`` plus the plan's joint friction."""
    hip_x, hip_y, hip_xd, hip_yd = hip
    horizontal = (robot.mass * accelerations[0][k] - gains.k_px * (hip_x - x[k])
                  - gains.k_vx * (hip_xd - xd[k]))
    normal = (robot.mass * (robot.gravity + accelerations[1][k]) - gains.k_py * (hip_y - y[k])
              - gains.k_vy * (hip_yd - yd[k]))
    return (hip_y * horizontal - hip_x * normal,
            horizontal * math.sin(lean) + normal * math.cos(lean) + friction)


__all__ = ["EngineReplay", "FEEDBACKS", "LOADED_SHARE", "REST_SPEED", "Tolerances", "replay"]

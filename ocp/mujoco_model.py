"""The robot as a MuJoCo model, generated from an :class:`ocp.Robot` (docs/model.md §13).

MuJoCo is a physics engine that nobody here wrote: rigid bodies, a floor with soft contact and
Coulomb friction, and joint friction with stiction. The model is the robot of docs/model.md §1
given what the point-mass model leaves out: a foot that can slip, lift and tip.

- the floor: a plane with the friction coefficient ``floor_friction``;
- the foot: a box whose sole spans ``±zmp_limit`` about the ankle (the sole of the ZMP
  constraint), free in the sagittal plane (joints ``foot_x``, ``foot_z``, ``foot_pitch``), of
  mass ``foot_mass``; the ankle sits at the middle of the sole's underside, so the hip's height
  above the ankle is the model's ``y``;
- the leg: the ankle hinge ``ankle`` (its angle is θ, positive leaning forward, as in §1) and the
  prismatic joint ``slide`` along the leg (its position is ``l``), massless but for
  a millionth of ``m`` at the ankle, which MuJoCo needs;
- the hip: the point mass ``m`` at the end of the slide;
- the actuators: ``ankle_torque`` [N m] on the hinge and ``leg_force`` [N] on the slide, the
  model's ``τ`` and ``τ_f / r``;
- the joint's friction: with ``Robot.friction == "joint"`` (the friction of ``l̇``) MuJoCo's own
  dry friction, ``frictionloss = F_c`` on the slide, with stiction; with ``"paper"`` (the paper's
  friction of ``ẏ cos θ``, which has no joint to live on) the replay applies
  ``−F_c tanh(ẏ cos θ / ε)`` on the slide from the engine's state each step (:mod:`ocp.mujoco_replay`);
  with ``"none"`` nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .checks import check_int, check_real
from .parameters import Robot

INSTALL_HINT = "pip install mujoco (from a checkout of this project: pip install '.[mujoco]')"
"""How to get the optional physics engine."""


def import_mujoco() -> Any:
    """The ``mujoco`` module, or an ``ImportError`` that says in one line how to install it."""
    try:
        import mujoco
    except ImportError:
        raise ImportError(f"the MuJoCo replay needs the mujoco package: {INSTALL_HINT}") from None
    return mujoco


@dataclass(frozen=True)
class EngineSettings:
    """How the engine models what the point-mass model leaves out.

    Parameters
    ----------
    timestep : float
        The integration step [s], in (0, 1e-3]; MuJoCo's ``implicitfast`` integrator.
    floor_friction : float
        The floor's Coulomb friction coefficient, in (0, 10]; a walk that needs more slips.
    contact_time_constant : float
        The floor's contact stiffness as a time constant [s] (MuJoCo's ``solref``, damping
        ratio 1), at least twice ``timestep``: the sole sinks about ``g τ²`` under its load.
    friction_time_constant : float
        The same for the joint's dry friction (``solreffriction``).
    stiction : float
        The impedance of the joint's dry friction (MuJoCo's ``solimpfriction``), in
        [0.9, 0.99999]: how hard it holds a resting slide. MuJoCo's soft dry friction lets a
        resting slide creep: at its default 0.9, 3.4 mm/s under half of ``F_c``; at the
        default 0.9999, 3 µm/s; above ``F_c`` it slides.
    noslip_iterations : int
        Iterations of MuJoCo's no-slip solver after the main one, on every friction constraint
        (the joint's and the floor's), from 0 (default) to 1000: it stops the creep, but with
        the joint's friction it makes the floor's force ring (the contact lost for a step every
        7 ms under a resting leg).
    foot_mass : float
        The foot's mass [kg], in (0, 1], added to the robot's (the model's legs are massless;
        the paper's weigh 0.16 kg each). A foot much lighter than the hip rattles on MuJoCo's
        soft contact (0.02 kg does at the default timestep).
    sole_width : float
        The sole's width across the plane of walking [m], in (0, 1]; the contact is two lines
        of corners, so the width only spreads them.
    sole_thickness : float
        The box's height above the sole [m], in (0, 0.1].
    """

    timestep: float = 2e-4
    floor_friction: float = 1.0
    contact_time_constant: float = 1e-3
    friction_time_constant: float = 1e-3
    stiction: float = 0.9999
    noslip_iterations: int = 0
    foot_mass: float = 0.1
    sole_width: float = 0.06
    sole_thickness: float = 0.01

    def __post_init__(self) -> None:
        check_real("EngineSettings.timestep", self.timestep, 0.0, 1e-3, low_open=True, unit="s")
        check_real("EngineSettings.floor_friction", self.floor_friction, 0.0, 10.0, low_open=True)
        for name in ("contact_time_constant", "friction_time_constant"):
            check_real(f"EngineSettings.{name}", getattr(self, name), 2 * self.timestep, 1.0,
                       unit="s")
        check_real("EngineSettings.stiction", self.stiction, 0.9, 0.99999)
        check_int("EngineSettings.noslip_iterations", self.noslip_iterations, 0, 1000)
        check_real("EngineSettings.foot_mass", self.foot_mass, 0.0, 1.0, low_open=True,
                   unit="kg")
        check_real("EngineSettings.sole_width", self.sole_width, 0.0, 1.0, low_open=True,
                   unit="m")
        check_real("EngineSettings.sole_thickness", self.sole_thickness, 0.0, 0.1,
                   low_open=True, unit="m")


JOINTS = ("foot_x", "foot_z", "foot_pitch", "ankle", "slide")
"""The model's joints, in the order of ``qpos`` and ``qvel``."""

ACTUATORS = ("ankle_torque", "leg_force")
"""The model's actuators, in the order of ``ctrl``."""


def mujoco_xml(robot: Robot, settings: EngineSettings | None = None) -> str:
    """The MJCF text of the robot on its floor (module docstring).

    Parameters
    ----------
    robot : Robot
        Mass, gravity, sole (``zmp_limit``), joint friction ``F_c`` and its law.
    settings : EngineSettings, optional
        What the engine adds; default :class:`EngineSettings()`.

    Returns
    -------
    str
        An MJCF document, for ``mujoco.MjModel.from_xml_string``.
    """
    if not isinstance(robot, Robot):
        raise ValueError(f"robot = {robot!r} is not allowed: pass an ocp.Robot")
    settings = EngineSettings() if settings is None else settings
    if not isinstance(settings, EngineSettings):
        raise ValueError(f"settings = {settings!r} is not allowed: pass an "
                         f"ocp.mujoco_model.EngineSettings")
    half = settings.sole_thickness / 2
    contact = f'solref="{settings.contact_time_constant:.17g} 1" solimp="0.99 0.999 0.0001"'
    dry = (robot.friction_force if robot.friction == "joint" else 0.0)
    tiny = 1e-6 * robot.mass
    return f"""<mujoco model="prismatic biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{settings.timestep:.17g}" gravity="0 0 {-robot.gravity:.17g}"
          integrator="implicitfast" cone="elliptic"
          noslip_iterations="{settings.noslip_iterations}"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 1 0.01" {contact}
          friction="{settings.floor_friction:.17g} 0.005 0.0001"/>
    <body name="foot">
      <joint name="foot_x" type="slide" axis="1 0 0"/>
      <joint name="foot_z" type="slide" axis="0 0 1"/>
      <joint name="foot_pitch" type="hinge" axis="0 1 0"/>
      <geom name="sole" type="box" pos="0 0 {half:.17g}" {contact}
            size="{robot.zmp_limit:.17g} {settings.sole_width / 2:.17g} {half:.17g}"
            mass="{settings.foot_mass:.17g}"/>
      <body name="leg">
        <joint name="ankle" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{tiny:.17g}" diaginertia="{tiny * 1e-6:.17g} {tiny * 1e-6:.17g} {tiny * 1e-6:.17g}"/>
        <body name="hip">
          <joint name="slide" type="slide" axis="0 0 1" frictionloss="{dry:.17g}"
                 solreffriction="{settings.friction_time_constant:.17g} 1"
                 solimpfriction="{settings.stiction:.17g} {settings.stiction:.17g} 0.001"/>
          <inertial pos="0 0 0" mass="{robot.mass:.17g}" diaginertia="1e-9 1e-9 1e-9"/>
          <geom name="mass" type="sphere" size="0.01" contype="0" conaffinity="0" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="ankle_torque" joint="ankle"/>
    <motor name="leg_force" joint="slide"/>
  </actuator>
</mujoco>
"""


def build_model(robot: Robot, settings: EngineSettings | None = None) -> Any:
    """The compiled ``mujoco.MjModel`` of :func:`mujoco_xml`."""
    mujoco = import_mujoco()
    return mujoco.MjModel.from_xml_string(mujoco_xml(robot, settings))


__all__ = ["ACTUATORS", "EngineSettings", "INSTALL_HINT", "JOINTS", "build_model",
           "import_mujoco", "mujoco_xml"]

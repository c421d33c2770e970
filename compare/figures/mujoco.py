"""The figure of ``biped mujoco --figure PATH``: planned walks against their MuJoCo replays.

One column per replayed walk (up to three), five rows over the step's time [s]: the hip's
distance from the plan [mm]; the ankle torque and the prismatic motor torque, engine (solid)
against plan (dashed) [N m]; the centre of pressure of the hip's load against the planned ZMP
and the sole ``±zmp_limit`` [mm]; the joint's velocity, engine against plan [mm/s], where a flat
line at zero is the joint resting; and the gait drawn from the engine's states (the leg at nine
times, the foot, the hip's path). Matplotlib's object API, written as a PNG atomically
(:func:`compare.figures.common.save`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ocp.mujoco_replay import EngineReplay

from .common import MM, save

DPI = 110

MOST_WALKS = 3
"""Most walks one figure sets side by side."""


def engine_figure(walks: Sequence[tuple[str, EngineReplay]]) -> Figure:
    """The figure of ``walks``: ``(title, replay)`` pairs, one column each (module docstring)."""
    if not 1 <= len(walks) <= MOST_WALKS:
        raise ValueError(f"walks has {len(walks)} entries: the figure sets 1 to {MOST_WALKS} "
                         f"side by side")
    figure = Figure(figsize=(4.4 * len(walks), 12.5), layout="constrained")
    grid = figure.subplots(5, len(walks), squeeze=False)
    for column, (title, walk) in enumerate(walks):
        error, torques, pressure, joint, gait = grid[:, column]
        t = walk.t
        error.plot(t, MM * np.hypot(walk.hip_x - walk.plan_x, walk.hip_y - walk.plan_y),
                   color="C0")
        error.axhline(MM * walk.tolerances.hip_error, color="0.6", ls=":", lw=1,
                      label="tolerance")
        error.set(title=f"{title}\n{'passes' if walk.passed else 'fails: ' + '; '.join(walk.failures)}",
                  ylabel="hip off the plan [mm]")
        error.legend(loc="upper left", fontsize=8)
        for series, plan, color, label in (
                (walk.ankle_torque, walk.plan_ankle_torque, "C1", "ankle τ"),
                (walk.prismatic_torque, walk.plan_prismatic_torque, "C2", "prismatic τ_f")):
            torques.plot(t, series, color=color, lw=1, label=f"{label}, engine")
            torques.plot(t, plan, color=color, lw=1, ls="--", label=f"{label}, plan")
        torques.set(ylabel="torque [N m]")
        torques.legend(loc="best", fontsize=7)
        sole = MM * walk.robot.zmp_limit
        pressure.axhspan(-sole, sole, color="0.93")
        pressure.plot(t, MM * walk.cop_x, color="C3", lw=1, label="engine: centre of pressure")
        pressure.plot(t, MM * walk.plan_zmp, color="k", lw=1, ls="--", label="plan: ZMP")
        pressure.set(ylabel="x [mm]", ylim=(-1.6 * sole, 1.6 * sole))
        pressure.legend(loc="best", fontsize=7)
        joint.plot(t, MM * walk.leg_velocity, color="C4", lw=1, label="engine l̇")
        joint.plot(t, MM * walk.plan_leg_velocity, color="k", lw=1, ls="--", label="plan l̇")
        joint.set(ylabel="joint velocity [mm/s]", xlabel="t [s]")
        joint.legend(loc="best", fontsize=7)
        _gait(gait, walk)
    return figure


def _gait(axes, walk: EngineReplay) -> None:
    """The leg at nine times of the step from the engine's states, the foot and the hip's path."""
    times = np.linspace(0, walk.t.size - 1, 9).round().astype(int)
    for shade, k in zip(np.linspace(0.75, 0.0, times.size), times):
        ankle = MM * walk.foot_x[k]
        axes.plot([ankle, MM * walk.hip_x[k]], [MM * walk.foot_z[k], MM * walk.hip_y[k]],
                  color=str(shade), lw=1.5)
        axes.plot(MM * walk.hip_x[k], MM * walk.hip_y[k], "o", color=str(shade), ms=5)
    axes.plot(MM * walk.plan_x, MM * walk.plan_y, color="C0", ls="--", lw=1, label="plan")
    axes.plot(MM * walk.hip_x, MM * walk.hip_y, color="C3", lw=1, label="engine")
    sole = MM * walk.robot.zmp_limit
    axes.plot([-sole, sole], [0, 0], color="k", lw=4, solid_capstyle="butt")
    axes.set(xlabel="x [mm]", ylabel="y [mm]", aspect="equal", adjustable="datalim")
    axes.legend(loc="lower right", fontsize=7)


def write_engine_figure(path: str | Path, walks: Sequence[tuple[str, EngineReplay]]) -> Path:
    """Render :func:`engine_figure` as a PNG and write it to ``path`` atomically."""
    save(engine_figure(walks), Path(path), dpi=DPI)
    return Path(path)


__all__ = ["MOST_WALKS", "engine_figure", "write_engine_figure"]

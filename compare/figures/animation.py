"""A walk moving: the leg, the sole, the ZMP under it, the hip's path, the clock and the joint's
state, as an animated GIF (:func:`walk_gif`; ``biped animate``).

Each panel is one walk: the leg a line from the ankle at ``(0, 0)`` to the hip (the point mass)
at ``(x, y)``, the sole ``±zmp_limit`` about the ankle, the planned ZMP a mark on it, the hip's
path over the step faint behind, and in the title the time and whether the prismatic joint
slides or rests. Frames are drawn with matplotlib's Agg canvas and written by Pillow (which
matplotlib depends on), in memory, then atomically.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocp.trajectory import duration_of, outputs_at

FRAMES = 40
"""Frames per step, at equal time spacing from ``t = 0`` to ``T``."""

FRAME_SECONDS = 0.05
"""How long each frame shows [s] (20 frames a second)."""

REST_SPEED = 1e-3
"""``|l̇|`` [m/s] below which the joint is shown resting (and at most the robot's ``ε``)."""

COMMENT = b"prismatic-biped walk"
"""The GIF comment that marks an animation of this tool (:func:`is_animation`)."""


def _frames_of(walk: Any, times: np.ndarray) -> dict[str, np.ndarray]:
    state, _, values = outputs_at(walk, times)
    return {"x": state[0], "y": state[1], "zmp": values["zmp"],
            "joint_velocity": values["joint_velocity"]}


def walk_gif(walks: Sequence[tuple[str, Any]], frames: int = FRAMES) -> bytes:
    """The animation of one or more walks side by side, as GIF bytes.

    Parameters
    ----------
    walks : sequence of (label, trajectory)
        Each a walk with ``states_at(t)``, ``.step`` and ``.robot`` (``ocp.Solution``,
        ``ga.Result``, a library's lookup); one to three.
    frames : int
        Frames over the step (2 to 400).

    Returns
    -------
    bytes
        An animated GIF, looping, with the comment :data:`COMMENT`.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    from ocp.checks import check_int

    frames = check_int("frames", frames, 2, 400)
    if not 1 <= len(walks) <= 3:
        raise ValueError(f"walks has {len(walks)} entries: animate one to three side by side")
    figure = Figure(figsize=(3.0 * len(walks), 3.0), dpi=80, layout="constrained")
    canvas = FigureCanvasAgg(figure)
    panels = []
    for k, (label, walk) in enumerate(walks):
        duration = duration_of(walk, f"walks[{k}]")
        times = np.linspace(0.0, duration, frames)
        path = _frames_of(walk, np.linspace(0.0, duration, 201))
        axes = figure.add_subplot(1, len(walks), k + 1)
        limit = walk.robot.zmp_limit
        axes.plot(path["x"], path["y"], color="0.75", lw=1)
        axes.plot([-limit, limit], [0, 0], color="k", lw=4, solid_capstyle="butt")
        reach = float(np.max(np.hypot(path["x"], path["y"])))
        axes.set(xlim=(-0.6 * reach, 0.6 * reach), ylim=(-0.03, 1.1 * reach), aspect="equal",
                 xlabel="x [m]", ylabel="y [m]")
        leg, = axes.plot([], [], color="tab:blue", lw=2)
        hip, = axes.plot([], [], "o", color="tab:blue", ms=8)
        zmp, = axes.plot([], [], "v", color="tab:red", ms=7)
        title = axes.set_title(f"{label}\nt = 0.00 s, joint slides", fontsize="small")
        rest = min(REST_SPEED, max(float(walk.robot.friction_smoothing), 1e-9))
        panels.append((label, times, _frames_of(walk, times), leg, hip, zmp, title, rest))
    canvas.draw()
    figure.set_layout_engine("none")        # the layout of the first draw, kept for every frame
    images = []
    for frame in range(frames):
        for label, times, values, leg, hip, zmp, title, rest in panels:
            x, y = values["x"][frame], values["y"][frame]
            leg.set_data([0.0, x], [0.0, y])
            hip.set_data([x], [y])
            zmp.set_data([values["zmp"][frame]], [0.0])
            state = "rests" if abs(values["joint_velocity"][frame]) < rest else "slides"
            title.set_text(f"{label}\nt = {times[frame]:.2f} s, joint {state}")
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3]).convert(
            "P", palette=Image.Palette.ADAPTIVE, colors=64))
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=int(1000 * FRAME_SECONDS), loop=0, optimize=True, comment=COMMENT)
    return buffer.getvalue()


def is_animation(path: str | os.PathLike) -> bool:
    """Whether the regular file ``path`` is a GIF this tool wrote (its comment)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(4096)
    except OSError:
        return False
    return head.startswith(b"GIF89a") and COMMENT in head


def write_gif(path: str | os.PathLike, walks: Sequence[tuple[str, Any]], *,
              frames: int = FRAMES, overwrite: bool = False) -> Path:
    """:func:`walk_gif` written to ``path`` atomically; an existing file only if this tool wrote
    it (:func:`is_animation`) or with ``overwrite`` (:func:`compare.atomic.check_replaceable`)."""
    from ..atomic import atomic_write_bytes, check_replaceable

    target = check_replaceable(path, is_animation, overwrite=overwrite, name="path")
    return atomic_write_bytes(target, walk_gif(walks, frames))


__all__ = ["COMMENT", "FRAMES", "FRAME_SECONDS", "is_animation", "walk_gif", "write_gif"]

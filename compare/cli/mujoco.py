"""``biped mujoco``: the walks of a results file replayed in MuJoCo, a physics engine nobody here
wrote: a header that says what each column is, one table per problem with a summary line, and
an optional figure of the plan against the engine (:mod:`compare.figures.mujoco`)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from .common import chosen_runs, figure_file, part_heading, results_with_walks, wrapped
from .errors import CommandError

MUJOCO_COLUMNS = (
    ("run", 26, "METHOD/NAME of the results file"),
    ("pass", 5, "yes: the foot stayed flat (pitch <= {pitch:g} rad) and put (slip and lift <= "
                "{slip:g} mm), the hip within {hip:g} mm of the plan and the engine did not "
                "diverge; a flight (below) does not fail a walk"),
    ("pitch [mrad]", 12, "largest pitch of the foot"),
    ("slip [mm]", 10, "largest horizontal travel of the foot"),
    ("load [%]", 9, "smallest share of the weight m g the hip puts on the floor (the floor's "
                    "force less the foot's weight)"),
    ("flight [ms]", 11, "the longest the load stays below 1 %: the hip flies, the foot stays "
                        "by its own weight (a flight counts when longer than {settle:g} ms; "
                        "shorter ones are the floor's force ringing after a force step of the "
                        "plan)"),
    ("hip [mm]", 9, "largest distance of the hip from the plan"),
    ("CoP [mm]", 9, "root mean square distance of the hip load's centre of pressure from the "
                    "planned ZMP, where the hip loads the floor"),
    ("mu", 6, "the smallest floor friction coefficient the walk needs (largest |F_t| / N)"),
    ("rests [%]", 10, "share of the step the joint rests (|l̇| < 1 mm/s), plan/engine"),
    ("E [J_CE]", 9, "½∫(τ² + τ_f²) dt of the engine's actuators over the plan's J_CE"),
)
"""Columns of ``biped mujoco``: title (with units), width, what it is (the header)."""


def _header(settings: Any, tolerances: Any, feedback: str) -> list[str]:
    """What ``biped mujoco`` computed and what each column is."""
    from ocp.mujoco_replay import SETTLING_TIME_CONSTANTS

    law = {"pd": "the plan's torques as feed-forward with joint-space PD on top (ω = 25 rad/s, "
                 "ζ = 1, on the leg's angle from the vertical and the joint's length)",
           "zmp": "the paper's ZMP law with the plan's accelerations fed forward (ω = 25 rad/s, "
                  "ζ = 1, docs/model.md §6), its forces on the hip made by the ankle and the "
                  "leg, with the plan's joint friction",
           "none": "the plan's torques alone, no feedback"}[feedback]
    lines = wrapped("", "  ", f"biped mujoco: each walk replayed in MuJoCo (docs/model.md "
                               f"§13) from its state at t = 0, foot flat on a floor of friction "
                               f"{settings.floor_friction:g}, timestep "
                               f"{1e3 * settings.timestep:g} ms, a {settings.foot_mass:g} kg "
                               f"foot; {law}.")
    values = {"pitch": tolerances.foot_pitch, "slip": 1e3 * tolerances.foot_slip,
              "hip": 1e3 * tolerances.hip_error,
              "settle": 1e3 * SETTLING_TIME_CONSTANTS * settings.contact_time_constant}
    for title, _, text in MUJOCO_COLUMNS:
        lines += wrapped(f"  {title:<14}", " " * 16, text.format(**values))
    return lines


def _row(key: tuple[str, str], walk: Any) -> str:
    """One line of the table."""
    cells = (f"{key[0] + '/' + key[1]:<26}", f"{'yes' if walk.passed else 'no':<5}",
             f"{1e3 * walk.max_pitch:12.3f}", f"{1e3 * walk.max_slip:10.4f}",
             f"{100 * walk.min_load:9.1f}", f"{1e3 * walk.flight_time:11.1f}",
             f"{1e3 * walk.max_hip_error:9.3f}",
             f"{1e3 * walk.rms_cop_error:9.3f}", f"{walk.friction_needed:6.3f}",
             f"{100 * walk.plan_rest_share:4.0f}/{100 * walk.engine_rest_share:<4.0f} ",
             f"{walk.energy / walk.plan_energy:9.4f}")
    return " ".join(cells)


def _summary(walks: list[tuple[tuple[str, str], Any]]) -> str:
    """One line: how many walks pass, fly, and the energies against the plans'."""
    passed = sum(walk.passed for _, walk in walks)
    flying = [f"{key[0]}/{key[1]}" for key, walk in walks if walk.flies]
    ratios = [walk.energy / walk.plan_energy for _, walk in walks]
    text = f"  {passed} of {len(walks)} walks pass"
    text += f"; the hip flies in {', '.join(flying)}" if flying else "; no hip flies"
    return text + f"; engine energy / J_CE from {min(ratios):.4f} to {max(ratios):.4f}"


def command_mujoco(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped mujoco FILE``: every walk of a results file replayed in MuJoCo."""
    from ocp.mujoco_model import EngineSettings, import_mujoco
    from ocp.mujoco_replay import Tolerances, replay

    from ..progress import progress_bar

    try:
        import_mujoco()
    except ImportError as error:
        raise CommandError(str(error)) from None
    figure = figure_file(args.figure)
    try:
        settings = EngineSettings(floor_friction=args.floor_friction)
    except ValueError as error:
        raise CommandError(str(error).replace("EngineSettings.floor_friction",
                                              "--floor-friction")) from None
    tolerances = Tolerances()
    results = results_with_walks(args.file, "replay")
    chosen = chosen_runs(results, args.run, args.file)
    count = sum(len(runs) for _, _, runs in chosen)
    if figure is not None:
        from ..figures.mujoco import MOST_WALKS      # matplotlib only for a figure

        if count > MOST_WALKS:
            raise CommandError(f"--figure draws 1 to {MOST_WALKS} walks and {count} would be "
                               f"replayed: pick one with --run")
    parts = []
    with progress_bar(count, "mujoco", unit="walk") as bar:
        for title, where, runs in chosen:
            walks = []
            for key in sorted(runs):
                walks.append((key, replay(runs[key], feedback=args.feedback, settings=settings,
                                          tolerances=tolerances)))
                bar.update(1)
            parts.append((title, where, runs, walks))
    for line in _header(settings, tolerances, args.feedback):
        print(line)
    for title, where, runs, walks in parts:
        for line in part_heading(title, where, runs, MUJOCO_COLUMNS):
            print(line)
        for key, walk in walks:
            print(_row(key, walk))
            if not walk.passed:
                print(f"{'':27}{'; '.join(walk.failures)}")
        print(_summary(walks))
    if figure is not None:
        from ..figures.mujoco import write_engine_figure

        shown = [(f"{where}{key[0]}/{key[1]}", walk) for _, where, _, walks in parts
                 for key, walk in walks]
        print(f"wrote {write_engine_figure(figure, shown)}")
    return 0


__all__ = ["MUJOCO_COLUMNS", "command_mujoco"]

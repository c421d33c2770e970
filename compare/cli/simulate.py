"""``biped simulate``: the walks of a results file tracked in closed loop, with a header that
says what each column is and what a negative margin means, one table per problem (the paper's
and the consistent one, each run with its own robot) and an optional figure."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .common import (chosen_runs, figure_file, part_heading, problem_title,
                     results_with_walks, wrapped)
from .errors import CommandError

SIMULATE_COLUMNS = (
    ("run", 28, "METHOD/NAME: ga (the paper's GA) or collocation; energy = min CE, torque_change "
                "= min TC, height_100mm = min CE at the constant height 100 mm"),
    ("law", 13, "paper (eqs. 8-9 as published) or feed-forward (--feed-forward)"),
    ("max error [mm]", 15, "largest distance of the mass from the plan, |(x, y) - (x_ref, y_ref)|"),
    ("ZMP margin [mm]", 16, "{sole} mm minus the largest |ZMP| while the foot is loaded; < 0: the "
                            "ZMP left the sole by that much"),
    ("left sole [s]", 14, "first time |ZMP| > {sole} mm: the foot would tip over toe or heel "
                          "('-': never)"),
    ("lost contact [s]", 17, "first time the normal force N = y u < 0: the ground would have to "
                             "pull ('-': never)"),
)
"""Columns of ``biped simulate``: title (with units), width, what it is (the header; ``{sole}``
is the half sole length ``zmp_limit`` [mm])."""


@dataclass(frozen=True)
class _SimulatedPart:
    """One table of ``biped simulate``: the runs of one problem of the results file."""

    title: str
    where: str
    runs: dict[tuple[str, str], Any]
    simulations: list[tuple[tuple[str, str], Any]]


def _simulate_header(parts: list[_SimulatedPart], feed_forward: bool,
                     offset: tuple[float, ...] | None) -> list[str]:
    """What ``biped simulate`` computed, each column and what its values mean."""
    from ocp.simulation import DEFAULT_DAMPING, DEFAULT_FREQUENCY

    simulations = [simulation for part in parts for _, simulation in part.simulations]
    gains = "; ".join(f"k_p = {kp:g} N/m, k_v = {kv:g} N s/m for m = {mass:g} kg"
                      for mass, kp, kv in sorted({(s.robot.mass, s.gains.k_px, s.gains.k_vx)
                                                  for s in simulations}))
    sole = "/".join(f"{1e3 * limit:g}" for limit in sorted({s.robot.zmp_limit
                                                           for s in simulations}))
    start = ("from the plan's exact initial state" if offset is None else
             "from the plan's initial state offset by dx, dy = {:g}, {:g} m, dxd, dyd = {:g}, "
             "{:g} m/s".format(*offset))
    law = ("feed-forward = eqs. 8-9 plus the plan's acceleration m ẍ_ref, m ÿ_ref, damping "
           "ẋ - ẋ_ref, ẏ - ẏ_ref" if feed_forward else
           "paper = eqs. 8-9 as published: PD on the position error, damping on ẋ, ẏ "
           "themselves, no feed-forward")
    lines = wrapped("", "  ", f"biped simulate: each walk tracked in closed loop by the "
                               f"paper's ZMP controller (eqs. 6-9, docs/model.md §6) {start} "
                               f"over its step; sole |ZMP| <= {sole} mm.")
    lines += wrapped("law ", "  ", f"{law}; gains (ω = {DEFAULT_FREQUENCY:g} rad/s, "
                                    f"ζ = {DEFAULT_DAMPING:g}) {gains}.")
    for title, _, text in SIMULATE_COLUMNS:
        lines += wrapped(f"  {title:<18}", " " * 20, text.format(sole=sole))
    if feed_forward and offset is not None:
        lines += wrapped("", "", f"With feed-forward the start error decays as a damped "
                                  f"oscillator (ω = {DEFAULT_FREQUENCY:g} rad/s, ζ = "
                                  f"{DEFAULT_DAMPING:g}); while it does, the correcting force "
                                  f"moves the ZMP off the plan's, and out of the sole when the "
                                  f"margin is negative.")
        return lines
    if feed_forward:
        lines += wrapped("", "", "With feed-forward the tracking from the exact start is "
                                  "exact and the ZMP is the plan's own: a negative margin is "
                                  "then the plan's, where it barely loads the foot (N ≈ 0 makes "
                                  "ZMP = x - y F / N round-off: a free min-CE plan's flight, "
                                  "docs/model.md §8). Without it, the paper's law loses balance "
                                  "on these walks from t = 0.")
        return lines
    lines += wrapped("", "", "A negative margin means the ZMP left the support polygon: from "
                              "the exact start the paper's law loses balance. That is a finding "
                              "of this project, not a bug: the law damps ẋ itself (not ẋ - "
                              "ẋ_ref) and feeds no acceleration forward, so at t = 0 it brakes "
                              "the plan's start speed and throws the ZMP out of the sole (left "
                              "sole 0.0000); margins of metres are N → 0 in ZMP = x - y F / N "
                              "after a start that asks for N < 0 (lost contact 0.0000).")
    lines.append("--feed-forward (+ m ẍ_ref, m ÿ_ref; damps ẋ - ẋ_ref) tracks exactly: the plan's "
                 "ZMP, in the sole but where N ≈ 0.")
    return lines


def _simulate_summary(part: _SimulatedPart) -> str:
    """One line: how many runs of a table left the sole and lost contact."""
    simulations = [simulation for _, simulation in part.simulations]
    done = [s for s in simulations if s.success]
    left = [s for s in done if s.left_sole_at is not None]
    at_start = sum(s.left_sole_at == s.t[0] for s in left)
    lost = sum(s.lost_contact_at is not None for s in done)
    text = (f"  {len(left)} of {len(simulations)} runs left the sole ({at_start} at t = 0), "
            f"{lost} lost contact")
    if done:
        text += (f"; max error {1e3 * max(s.max_tracking_error for s in done):.3f} mm, "
                 f"min margin {1e3 * min(s.zmp_margin for s in done):.2f} mm")
    failed = len(simulations) - len(done)
    return text + (f"; {failed} failed to integrate" if failed else "")


def _simulated_parts(results: Any, run: str | None, file: str) -> list[_SimulatedPart]:
    """The tables to simulate: the file's runs and those of its consistent part, if any, each
    with the runs ``--run`` picks (``METHOD/NAME`` in every part, ``consistent/METHOD/NAME``
    only there)."""
    return [_SimulatedPart(title, group, runs, [])
            for title, group, runs in chosen_runs(results, run, file)]


def command_simulate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped simulate FILE``: every walk of a results file tracked by the ZMP controller."""
    import dataclasses

    import ocp

    from ..progress import progress_bar

    figure = figure_file(args.figure)
    results = results_with_walks(args.file, "simulate")
    offset = tuple(args.offset) if args.offset else None
    parts = []
    chosen = _simulated_parts(results, args.run, args.file)
    total = sum(len(part.runs) for part in chosen)
    try:  # every run first, so that an offset out of range fails before any output
        with progress_bar(total, "simulate", unit="run") as bar:
            for part in chosen:
                simulations = []
                for key in sorted(part.runs):             # each with its own robot
                    simulations.append((key, ocp.simulate(
                        part.runs[key], feed_forward=args.feed_forward, initial_offset=offset)))
                    bar.update(1)
                robots = {simulation.robot for _, simulation in simulations}
                parts.append(dataclasses.replace(part, title=part.title or problem_title(robots),
                                                 simulations=simulations))
    except ValueError as error:
        raise CommandError(str(error).replace("initial_offset", "--offset", 1)) from None
    for line in _simulate_header(parts, args.feed_forward, offset):
        print(line)
    for part in parts:
        for line in part_heading(part.title, part.where, part.runs, SIMULATE_COLUMNS):
            print(line)
        for key, simulation in part.simulations:
            left = "-" if simulation.left_sole_at is None else f"{simulation.left_sole_at:.4f}"
            lost = ("-" if simulation.lost_contact_at is None else
                    f"{simulation.lost_contact_at:.4f}")
            failed = "" if simulation.success else f"  (integrator failed: {simulation.status})"
            print(f"{key[0] + '/' + key[1]:<28} "
                  f"{'feed-forward' if args.feed_forward else 'paper':<13} "
                  f"{1e3 * simulation.max_tracking_error:15.3f} {1e3 * simulation.zmp_margin:16.2f} "
                  f"{left:>14} {lost:>17}{failed}")
        print(_simulate_summary(part))
    if figure is not None:
        from ..figures.simulation import SimulatedProblem, write_simulation_figure

        problems = [SimulatedProblem(f"{part.title} ({part.where})", part.simulations)
                    for part in parts]
        print(f"wrote {write_simulation_figure(figure, problems)}")
    return 0


__all__ = ["SIMULATE_COLUMNS", "command_simulate"]

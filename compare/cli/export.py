"""``biped export`` and ``biped animate``: one stored walk (or a gait library's walk at a step)
as CSV at a rate, or walks side by side as an animated GIF."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from .common import chosen_runs, out_file, run_choices, run_parts
from .errors import CommandError


def _walk_of_results(results: Any, run: str | None, file: str) -> Any:
    """The run ``--run`` names in a results file (:func:`compare.cli.common.chosen_runs`;
    ``METHOD/NAME`` in the file's own runs first)."""
    if run is None:
        raise CommandError(f"--run is needed for {file}: choose from "
                           f"{run_choices(run_parts(results))}")
    _, _, runs = chosen_runs(results, run, file)[0]
    return next(iter(runs.values()))


def command_export(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped export``: the walk's joint trajectories, torques, forces and ZMP at ``--rate``."""
    from ..export import MAX_RATE, is_export, walk_table, write_csv
    from ..library import is_library, load_library
    from ..store import load
    from ocp.checks import check_real

    out = out_file(args.out, args.force, owned=is_export)   # --out is required
    try:
        check_real("--rate", args.rate, 0.0, MAX_RATE, low_open=True, unit="Hz")
    except ValueError as error:
        raise CommandError(str(error)) from None
    if is_library(args.file):
        if args.step is None:
            raise CommandError(f"{args.file} is a gait library: give --step L T, the step to "
                               f"look up")
        length, duration = args.step
        library = load_library(args.file)
        try:
            walk = library.trajectory(length, duration, args.cost)
        except ValueError as error:
            raise CommandError(str(error)) from None
        label = f"the library's walk at L = {length:g} m, T = {duration:g} s"
    else:
        walk = _walk_of_results(load(args.file), args.run, args.file)
        label = f"{args.run}"
    table = walk_table(walk, args.rate)
    write_csv(out.path, table, overwrite=True)   # --out checked before (written_by_us, --force)
    print(f"wrote {out.path}: {label}, {table['t'].size} rows at {args.rate:g} Hz, "
          f"{len(table)} columns")
    return 0


def command_animate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped animate``: up to three runs of a results file side by side, as a GIF."""
    from ..figures.animation import is_animation, write_gif
    from ..store import load

    from ocp.checks import check_int

    out = out_file(args.out, args.force, owned=is_animation)   # --out is required
    runs = args.run or []
    if not 1 <= len(runs) <= 3:
        raise CommandError(f"give one to three --run, not {len(runs)}")
    try:
        check_int("--frames", args.frames, 2, 400)
    except ValueError as error:
        raise CommandError(str(error)) from None
    results = load(args.file)
    walks = [(run, _walk_of_results(results, run, args.file)) for run in runs]
    try:
        write_gif(out.path, walks, frames=args.frames, overwrite=True)
    except ValueError as error:
        raise CommandError(str(error)) from None
    print(f"wrote {out.path}: {', '.join(runs)}, {args.frames} frames")
    return 0

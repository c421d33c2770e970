"""The argument parser of ``biped``: its subcommands, their flags and help texts."""

from __future__ import annotations

import argparse
from typing import NoReturn

from .common import FORCE_HELP, PROGRAM
from .errors import CommandError
from .solve import command_crossval, command_ga, command_reproduce, command_solve
from .show import command_show
from .studies import MAX_GRID_POINTS, command_calibrate, command_library
from .export import command_animate, command_export
from ..version import package_version
from .mujoco import command_mujoco
from .simulate import command_simulate


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (:class:`CommandError`), no usage dump."""

    def error(self, message: str) -> NoReturn:  # one line, no usage dump
        raise CommandError(f"{message} (see '{self.prog} --help')")


def problem_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of the step and robot (``--consistent``, ``--length`` ...); their help shows
    the paper preset's values."""
    from ocp.parameters import FRICTION_MODELS, load_preset

    preset = load_preset("paper")
    robot, step = preset["robot"], preset["step"]
    group = parser.add_argument_group("step and robot (default: the paper's preset)")
    group.add_argument("--consistent", action="store_true",
                       help="the physically consistent problem (data/consistent.toml: joint "
                            "friction with its exact sign, normal force >= 0.1 m g, actuator "
                            "limits, ẏ(0) = ẏ(T)) instead of the paper's")
    group.add_argument("--length", type=float, help=f"step length L [m] (preset {step['length']})")
    group.add_argument("--duration", type=float,
                       help=f"step time T [s] (preset {step['duration']})")
    group.add_argument("--friction", choices=FRICTION_MODELS,
                       help=f"Coulomb friction argument (preset {robot['friction']!r}; 'paper' is "
                            f"sgn(ẏ cos θ) as printed, 'joint' sgn(l̇))")
    group.add_argument("--pinion-radius", type=float,
                       help=f"pinion radius r [m] (preset {robot['pinion_radius']}, not published)")
    group.add_argument("--smoothing", type=float,
                       help=f"friction smoothing ε [m/s] (preset {robot['friction_smoothing']})")


def cost_arguments(parser: argparse.ArgumentParser) -> None:
    """``--cost``."""
    parser.add_argument("--cost", choices=("energy", "torque_change"), default="energy",
                        help="minimize J_CE (energy, default) or J_TC (torque_change)")


SEED_HELP = "seed of the GA's random generator: same seed, same run (default 0)"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``biped`` and its subcommands."""
    parser = Parser(prog=PROGRAM, description="Optimal walking of a prismatic-joint biped "
                     "(Capi et al. 2002): the paper's GA and direct collocation on one model.")
    parser.add_argument("--version", action="version",
                        version=f"{PROGRAM} (prismatic-biped) {package_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True

    solve = sub.add_parser("solve", help="one step by direct collocation and Ipopt")
    cost_arguments(solve)
    solve.add_argument("--height", type=float, help="constant height y ≡ H [m]")
    solve.add_argument("--intervals", type=int, default=40, help="mesh intervals (default 40)")
    solve.add_argument("--degree", type=int, default=3,
                       help="collocation points per interval (default 3)")
    solve.add_argument("--scheme", choices=("legendre", "radau"), default="legendre",
                       help="collocation points: Gauss-Legendre (default) or Radau")
    solve.add_argument("--periodic", action="store_true", help="impose ẏ(0) = ẏ(T)")
    solve.add_argument("--friction-sign", choices=("smooth", "exact"),
                       help="tanh(v/eps), or phases of exact sign with free switch times "
                            "(default: the preset's; exact with --consistent)")
    solve.add_argument("--starts", type=int, default=1,
                       help="solve from this many starts (spread constant heights) and keep the "
                            "best (default 1)")
    solve.add_argument("--tol", type=float,
                       help="refine the mesh until the estimated relative state error is below TOL")
    solve.add_argument("--max-rounds", type=int, default=6, help="refinement rounds (default 6)")
    solve.add_argument("--out", help="write the solution to this HDF5 file")
    solve.add_argument("--force", action="store_true", help=FORCE_HELP)
    problem_arguments(solve)
    solve.set_defaults(handler=command_solve)

    genetic = sub.add_parser("ga", help="the paper's genetic algorithm (GAOT, Table 1)")
    cost_arguments(genetic)
    genetic.add_argument("--height", type=float, help="constant height y ≡ H [m]")
    genetic.add_argument("--seed", type=int, default=0, help=SEED_HELP)
    genetic.add_argument("--population", type=int, help="population size (default: [ga] of the "
                         "preset)")
    genetic.add_argument("--generations", type=int, help="generations (default: [ga] of the "
                         "preset)")
    genetic.add_argument("--out", help="write the result to this HDF5 file")
    genetic.add_argument("--force", action="store_true", help=FORCE_HELP)
    problem_arguments(genetic)
    genetic.set_defaults(handler=command_ga)

    crossval = sub.add_parser("crossval", help="check the GA's optimum against gradient-based ones")
    cost_arguments(crossval)
    crossval.add_argument("--seed", type=int, default=0, help=SEED_HELP)
    crossval.add_argument("--intervals", type=int, default=40,
                          help="mesh intervals of the collocation solves (default 40)")
    crossval.add_argument("--out", help="write the report to this HDF5 file")
    crossval.add_argument("--force", action="store_true", help=FORCE_HELP)
    problem_arguments(crossval)
    crossval.set_defaults(handler=command_crossval)

    reproduce = sub.add_parser("reproduce", help="the paper's comparison by both methods, "
                               "cross-validation, sensitivity, HDF5 and figures (the main job)")
    reproduce.add_argument("--out", default="results.h5", help="HDF5 file (default results.h5)")
    reproduce.add_argument("--force", action="store_true", help=FORCE_HELP)
    reproduce.add_argument("--figures", default="figures", help="PNG folder (default figures)")
    reproduce.add_argument("--seed", type=int, default=0, help=SEED_HELP)
    reproduce.add_argument("--intervals", type=int, default=40,
                           help="mesh intervals of the collocation solves (default 40)")
    reproduce.add_argument("--no-sensitivity", action="store_true",
                           help="skip the sensitivity study")
    reproduce.add_argument("--no-consistent", action="store_true",
                           help="skip the comparison on the physically consistent problem")
    reproduce.add_argument("--workers", type=int,
                           help="worker processes (default one per core; 1: in this process)")
    problem_arguments(reproduce)
    reproduce.set_defaults(handler=command_reproduce)

    calibration = sub.add_parser("calibrate", help="search the unpublished values for the set "
                                 "closest to the paper's observables (data/calibration.toml)")
    calibration.add_argument("--budget", type=int, default=160,
                             help="evaluations, each 8 GA runs per seed (default 160)")
    calibration.add_argument("--workers", type=int, default=1,
                             help="worker processes (default 1: in this process)")
    calibration.add_argument("--scheduler", help="a Dask scheduler's address tcp://HOST:PORT, or "
                             "'local' for a LocalCluster of --workers processes")
    calibration.add_argument("--seed", type=int, default=0, help="seed of the search")
    calibration.add_argument("--out", required=True,
                             help="HDF5 file; an unfinished study in it is resumed")
    calibration.add_argument("--force", action="store_true", help=FORCE_HELP)
    calibration.add_argument("--figures", help="write calibration.png into this folder")
    calibration.set_defaults(handler=command_calibrate)
    library = sub.add_parser("library", help="optimal steps over a grid of step lengths and "
                             "durations (warm-started sweep, resumable; the lookup's table)")
    library.add_argument("--lengths", default="0.02:0.12:11", metavar="START:STOP:COUNT",
                         help="step lengths L [m] (default 0.02:0.12:11)")
    library.add_argument("--durations", default="0.4:1.2:9", metavar="START:STOP:COUNT",
                         help="step durations T [s] (default 0.4:1.2:9)")
    library.add_argument("--cost", choices=("energy", "torque_change", "both"),
                         help="which optima (default both; energy with --consistent, where "
                              "minimum TC is degenerate)")
    library.add_argument("--intervals", type=int, default=40, help="mesh intervals (default 40)")
    library.add_argument("--workers", type=int, default=1,
                         help="local worker processes, or Dask workers with --scheduler local")
    library.add_argument("--scheduler", help="a Dask scheduler tcp://HOST:PORT, or 'local' for "
                         "a LocalCluster of --workers (needs the [distributed] extra)")
    library.add_argument("--out", required=True,
                         help="HDF5 file; an existing library of the same grid is resumed")
    library.add_argument("--force", action="store_true", help=FORCE_HELP)
    library.add_argument("--figures", help="also write the library's PNG figures here")
    library.add_argument("--consistent", action="store_true",
                         help="the physically consistent problem (exact friction; slower)")
    library.add_argument("--yes", action="store_true",
                         help=f"sweep a grid of more than {MAX_GRID_POINTS:,} points per cost "
                              f"(refused without it; compare.library.sweep in Python has no "
                              f"such cap)")
    library.set_defaults(handler=command_library)

    show = sub.add_parser("show", help="the summary table of a results file")
    show.add_argument("file", help="a results, gait library or calibration file (HDF5)")
    show.set_defaults(handler=command_show)

    export = sub.add_parser("export", help="one stored walk (or a library's walk at a step) as "
                            "CSV: joint angles and rates, torques, forces, ZMP at --rate")
    export.add_argument("file", help="a results file (HDF5) or a gait library")
    export.add_argument("--run", help="the walk, as METHOD/NAME (e.g. collocation/energy), or "
                        "consistent/METHOD/NAME")
    export.add_argument("--step", type=float, nargs=2, metavar=("L", "T"),
                        help="a gait library's walk at step length L [m] and duration T [s]")
    export.add_argument("--cost", choices=("energy", "torque_change"),
                        help="a library's sweep (default: its only one, else energy)")
    export.add_argument("--rate", type=float, default=1000.0,
                        help="samples a second [Hz] (default 1000)")
    export.add_argument("--out", required=True, help="the CSV file")
    export.add_argument("--force", action="store_true", help=FORCE_HELP)
    export.set_defaults(handler=command_export)

    animate = sub.add_parser("animate", help="stored walks side by side as an animated GIF: "
                             "the leg, the sole, the ZMP, the hip's path, the joint's state")
    animate.add_argument("file", help="a results file (HDF5)")
    animate.add_argument("--run", action="append", help="a walk, METHOD/NAME or "
                         "consistent/METHOD/NAME; up to three --run side by side")
    animate.add_argument("--frames", type=int, default=40, help="frames over the step "
                         "(default 40, 20 a second)")
    animate.add_argument("--out", required=True, help="the GIF file")
    animate.add_argument("--force", action="store_true", help=FORCE_HELP)
    animate.set_defaults(handler=command_animate)

    simulate = sub.add_parser("simulate", help="track the trajectories of a results file with "
                              "the paper's ZMP controller")
    _walks_arguments(simulate, "simulated")
    simulate.add_argument("--figure", metavar="PATH.png",
                          help="also write tracking error and ZMP against the sole over time "
                               "(PNG)")
    simulate.add_argument("--feed-forward", action="store_true",
                          help="add the reference acceleration (off: the paper's law)")
    simulate.add_argument("--offset", type=float, nargs=4, metavar=("DX", "DY", "DXD", "DYD"),
                          help="perturbed start [m, m, m/s, m/s]")
    simulate.set_defaults(handler=command_simulate)

    engine = sub.add_parser("mujoco", help="replay the walks of a results file in the MuJoCo "
                            "physics engine: foot, floor, joint friction with stiction")
    _walks_arguments(engine, "replayed")
    engine.add_argument("--feedback", choices=("pd", "zmp", "none"), default="pd",
                        help="joint-space PD on the plan's torques (default), the paper's ZMP "
                             "law with the plan's accelerations fed forward, or the torques "
                             "alone")
    engine.add_argument("--floor-friction", type=float, default=1.0,
                        help="the floor's friction coefficient (default 1)")
    engine.add_argument("--figure", metavar="PATH.png",
                        help="also write the plan against the engine over time and the "
                             "engine's gait, for one to three walks (PNG)")
    engine.set_defaults(handler=command_mujoco)
    return parser


def _walks_arguments(command: argparse.ArgumentParser, done: str) -> None:
    """The ``FILE`` and ``--run`` of a command that takes the walks of a results file."""
    command.add_argument("file", help=f"a results file with runs (HDF5); the runs of its "
                         f"consistent part are {done} too, with their own robot")
    command.add_argument("--run", help="one run, as METHOD/NAME (e.g. collocation/energy) in "
                         "each problem of the file, or consistent/METHOD/NAME")

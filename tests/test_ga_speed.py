"""The fused, compiled fitness: the same numbers as the numpy fitness and the same seeded runs.

``ga_reference.npz`` holds three seeded runs' first generations (genes and costs), and evolved
populations used as test genes.
"""

import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import ga
import ocp
from ga import compiled as compiled_module
from ga.compiled import cache_directory, compiled, compiler
from ga.fitness import Fitness, FitnessValues, evaluate_model
from ga.genes import GeneBounds, interpolation_conditions, interpolation_systems, polynomials
from ga.kernel import derivative_coefficients
from ocp.model import model

REFERENCE = np.load(Path(__file__).with_name("ga_reference.npz"))
RUNS = {"paper_energy_0": ("paper", "energy", 0),
        "paper_torque_change_1": ("paper", "torque_change", 1),
        "consistent_torque_change_0": ("consistent", "torque_change", 0)}


def random_genes(preset, count, seed):
    """Random genes in the preset's box, and 20 of a GA's last population (mostly feasible)."""
    bounds = GeneBounds.from_ranges(ga.GASettings.preset(preset).gene_ranges, ocp.Step.preset(preset))
    rng = np.random.default_rng(seed)
    evolved = REFERENCE[f"{preset}_{'energy' if preset == 'paper' else 'torque_change'}_0"
                        "_population"][:20]
    return np.vstack([bounds.lower + rng.random((count, 8)) * (bounds.upper - bounds.lower),
                      evolved])


def numpy_fitness(fitness, genes):
    """The fitness as it was computed before the kernel: numpy grid, mapped model, np.sum."""
    poly = polynomials(genes, fitness.step, fitness.periodic_vertical_velocity)
    t, w = fitness.grid(poly)
    state, jerk = poly.states(t)
    rates = evaluate_model(model(fitness.robot.friction, False), state, jerk, fitness.robot,
                           ("energy_rate", "torque_change_rate", "constraints"))
    if fitness.exact_sign:
        rates.update(evaluate_model(model(fitness.robot.friction, True), state, jerk,
                                    fitness.robot, ("energy_rate",)))
    integrals = {name: np.sum(rates[f"{name}_rate"] * w, axis=1) for name in ocp.COSTS}
    violated = np.sum(rates["constraints"] > 0, axis=1)
    penalty = 0.5 * fitness.penalty * np.sum(violated * w, axis=1)
    return FitnessValues(cost=integrals[fitness.cost] + penalty, **integrals, penalty=penalty,
                         violation=rates["constraints"].max(axis=(1, 2)),
                         custom=np.zeros_like(penalty))


CASES = [(preset, exact, periodic) for preset in ("paper", "consistent")
         for exact in (False, True) for periodic in (False, True)]


@pytest.mark.parametrize("preset, exact, periodic", CASES)
def test_kernel_is_the_numpy_fitness_bit_for_bit(preset, exact, periodic):
    step, robot = ocp.Step.preset(preset), ocp.Robot.preset(preset)
    fitness = Fitness.from_config(step, robot, "energy", ocp.parameters.load_preset(preset)["ga"], exact,
                                  periodic)
    genes = random_genes(preset, 60, seed=7)
    new, old = fitness.evaluate(genes, compile_=False), numpy_fitness(fitness, genes)
    for name in ("cost", "energy", "torque_change", "penalty", "violation"):
        assert np.array_equal(getattr(new, name), getattr(old, name)), name
    assert np.any(new.penalty > 0) and np.any(new.penalty == 0)        # both kinds were seen


@pytest.mark.parametrize("preset, exact, periodic", CASES)
def test_compiled_and_interpreted_fitness_agree_to_1e_12(preset, exact, periodic):
    step, robot = ocp.Step.preset(preset), ocp.Robot.preset(preset)
    fitness = Fitness.from_config(step, robot, "torque_change", ocp.parameters.load_preset(preset)["ga"],
                                  exact, periodic)
    genes = random_genes(preset, 40, seed=8)
    if compiler() is not None and cache_directory() is not None:
        from ga.kernel import _single

        # the "compiled" side must be machine code, or the comparison is the VM with itself
        # (every argument as the fitness passes them: the cache keys them as given)
        assert _single(robot.friction, exact, periodic, fitness.rule.points, fitness.rule.detect,
                       True, fitness.terms, fitness.rule.torque_change_cells).is_a("External")
    machine, virtual = fitness.evaluate(genes, compile_=True), fitness.evaluate(genes, False)
    for name in ("energy", "torque_change", "penalty", "cost"):
        a, b = getattr(machine, name), getattr(virtual, name)
        assert np.all(np.abs(a - b) <= 1e-12 * np.abs(b)), name
    assert np.array_equal(machine.violation > 0, virtual.violation > 0)


def test_the_kernel_is_compiled_where_there_is_a_compiler():
    if compiler() is None or cache_directory() is None:
        pytest.skip("no C compiler, or compilation switched off: the VM is the documented path")
    from ga.kernel import _single
    assert _single("paper", False, False, 10, 64, True).is_a("External")
    assert not _single("paper", False, False, 10, 64, False).is_a("External")


@pytest.mark.parametrize("key", list(RUNS))
def test_a_seeded_first_generation_is_the_recorded_one(key):
    """The first population comes from the seeded generator alone (bit for bit on every machine);
    its costs are the fitness of fixed genes, to 1e-12 (the libm of another platform may round a
    last bit differently; nothing after the first generation is pinned, since selection turns
    one bit into another run)."""
    preset, cost, seed = RUNS[key]
    result = ga.optimize(ocp.Problem.preset(preset, robot=ocp.Robot.preset(preset), step=ocp.Step.preset(preset), cost=cost), ga.GASettings.preset(preset, generations=1), seed=seed)
    assert np.array_equal(result.population, REFERENCE[f"{key}_first_population"])
    recorded = REFERENCE[f"{key}_first_costs"]
    assert np.all(np.abs(result.population_costs - recorded) <= 1e-12 * np.abs(recorded))
    assert result.evaluations == len(recorded)


def test_a_seeded_run_repeats_bit_for_bit_on_this_machine():
    """The README's promise: the same seed, the same run, bit for bit, on one machine."""
    step, robot = ocp.Step.preset("consistent"), ocp.Robot.preset("consistent")
    runs = [ga.optimize(ocp.Problem.preset("consistent", robot=robot, step=step, cost="energy"), ga.GASettings.preset("consistent", generations=15), seed=3)
            for _ in range(2)]
    for name in ("population", "population_costs", "genes", "history"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name)), name
    assert runs[0].energy == runs[1].energy and runs[0].evaluations == runs[1].evaluations


def test_interpolation_systems_are_the_stacked_interpolation_conditions():
    for preset in ("paper", "consistent"):
        step = ocp.Step.preset(preset)
        genes = random_genes(preset, 30, seed=2)
        for periodic in (False, True):
            x_rows, x_values, y_rows, y_values = interpolation_conditions(tuple(genes.T), step,
                                                                          periodic)
            for coordinate, rows, values in (("x", x_rows, x_values), ("y", y_rows, y_values)):
                matrix = np.stack([np.stack(np.broadcast_arrays(*row), axis=-1)
                                   for row in rows], axis=1)
                right = np.stack(np.broadcast_arrays(*values), axis=-1)[..., None]
                got = interpolation_systems(genes, step, periodic, coordinate)
                assert np.array_equal(got[0], matrix) and np.array_equal(got[1], right)


def test_derivative_coefficients_are_polyder():
    coefficients = np.random.default_rng(1).standard_normal((10, 6))
    expected = np.concatenate([np.polynomial.polynomial.polyder(coefficients, k, axis=1)
                               for k in range(4)], axis=1)
    assert np.array_equal(derivative_coefficients(coefficients), expected)


def test_fitness_rejects_genes_of_the_wrong_shape():
    fitness = Fitness.from_config(ocp.Step.paper(), ocp.Robot.paper(), "energy",
                                  ocp.parameters.load_preset()["ga"])
    with pytest.raises(ValueError, match=r"genes has shape \(2, 7\): expected \(P, 8\)"):
        fitness(np.zeros((2, 7)))


# The disk cache, on a function that compiles in a fraction of a second.

def tiny():
    x = ca.SX.sym("x", 2)
    return ca.Function("tiny_cache_test", [x], [ca.sin(x[0]) * x[1]])


needs_compiler = pytest.mark.skipif(compiler() is None, reason="no C compiler")


@needs_compiler
def test_compiled_once_cached_and_reused(tmp_path, monkeypatch):
    monkeypatch.setenv("PRISMATIC_BIPED_CACHE", str(tmp_path))
    function = tiny()
    first = compiled(function)
    assert first.is_a("External")
    files = sorted(path for path in tmp_path.iterdir() if not path.name.endswith(".lock"))
    assert len(files) == 2 and files[0].name.startswith("tiny_cache_test-")
    assert files[0].suffix == ".so"                              # no temporary file left
    assert files[1].name == files[0].name + ".sha256"                  # the library's digest
    assert [path.name for path in tmp_path.glob(".*.lock")] == [f".{files[0].name}.lock"]
    stamp = files[0].stat().st_mtime_ns
    calls = []
    monkeypatch.setattr(compiled_module, "_compile", lambda *a: calls.append(a))
    again = compiled(function)
    assert calls == [] and files[0].stat().st_mtime_ns == stamp       # not compiled again
    assert float(again([0.5, 2.0])) == pytest.approx(np.sin(0.5) * 2.0, rel=1e-15)


@needs_compiler
def test_a_compile_holds_the_library_lock(tmp_path, monkeypatch):
    """Worker processes on a cold cache wait for one compile: while it runs, another process
    (here another open file description of the library's lock file) cannot take the lock, while
    another library's lock is free; a waiter then finds the library intact and does not compile
    it again."""
    fcntl = pytest.importorskip("fcntl")
    monkeypatch.setenv("PRISMATIC_BIPED_CACHE", str(tmp_path))
    original, seen = compiled_module._compile, []

    def probe(path):
        other = os.open(path, os.O_RDONLY | os.O_CREAT)
        try:
            fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return "free"
        except BlockingIOError:
            return "held"
        finally:
            os.close(other)

    def compile_and_probe(code, target, command):
        seen.append(probe(target.with_name(f".{target.name}.lock")))
        seen.append(probe(target.with_name(".another_kernel.so.lock")))  # compiles beside it
        original(code, target, command)

    monkeypatch.setattr(compiled_module, "_compile", compile_and_probe)
    assert compiled(tiny()).is_a("External") and seen == ["held", "free"]
    # a process that waited: the library is intact once it holds the lock, no second compile
    library = next(tmp_path.glob("*.so"))
    answers = iter([False, True, True])    # missing before the lock, intact once it is held
    monkeypatch.setattr(compiled_module, "_intact", lambda path: next(answers))
    compiled_module._load.cache_clear()
    assert compiled(tiny()).is_a("External") and seen == ["held", "free"]
    assert library.exists()


@pytest.mark.parametrize("damage", ["truncate", "garbage", "no digest"])
def test_a_damaged_cached_library_is_compiled_again_not_loaded(tmp_path, monkeypatch, damage):
    """A truncated library handed to the dynamic loader kills the process (SIGBUS): the digest
    is checked first, and a damaged file is replaced by a new compile."""
    if compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("PRISMATIC_BIPED_CACHE", str(tmp_path))
    function = tiny()
    compiled(function)
    library = next(tmp_path.glob("*.so"))
    good = library.read_bytes()
    damaged = tmp_path / "damaged"              # a new file: the loaded library's pages stay
    if damage == "truncate":
        damaged.write_bytes(good[:4096])
        os.replace(damaged, library)
    elif damage == "garbage":
        damaged.write_bytes(b"\x7fELF" + bytes(range(256)) * 8)
        os.replace(damaged, library)
    else:
        library.with_name(library.name + ".sha256").unlink()
    compiled_module._load.cache_clear()
    again = compiled(function)
    assert again.is_a("External")
    assert compiled_module._intact(library) and len(library.read_bytes()) > 4096
    assert float(again([0.5, 2.0])) == pytest.approx(np.sin(0.5) * 2.0, rel=1e-15)


def test_switched_off_or_failing_compiler_falls_back_to_the_vm(tmp_path, monkeypatch):
    function = tiny()
    monkeypatch.setenv("PRISMATIC_BIPED_CACHE", "off")
    assert cache_directory() is None and compiled(function) is function
    monkeypatch.setenv("PRISMATIC_BIPED_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "false")                     # a "compiler" that always fails
    assert compiler() == ["false"]
    assert compiled(function) is function
    assert [path.name for path in tmp_path.iterdir()           # the failed compile left nothing
            if not path.name.endswith(".lock")] == []


def test_default_cache_directory_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("PRISMATIC_BIPED_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_directory() == tmp_path / "prismatic-biped"


@needs_compiler
def test_an_interrupted_compile_leaves_no_file(tmp_path, monkeypatch):
    monkeypatch.setenv("PRISMATIC_BIPED_CACHE", str(tmp_path))

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(compiled_module.subprocess, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        compiled(tiny())
    assert [path.name for path in tmp_path.iterdir() if not path.name.endswith(".lock")] == []

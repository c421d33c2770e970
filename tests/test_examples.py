"""Every script of examples/ runs as a user runs it, and says what it should."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# each script starts its own Python and solves: end-to-end checks, run by `pytest -m slow`
pytestmark = [pytest.mark.skipif(not EXAMPLES.is_dir(), reason="no examples/ beside the tests"),
              pytest.mark.slow]


def run(name: str, *arguments: str, cwd: Path) -> str:
    """The script's standard output; it must exit 0."""
    done = subprocess.run([sys.executable, str(EXAMPLES / name), *arguments], cwd=cwd,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MPLBACKEND": "Agg",
                               "PYTHONPATH": os.pathsep.join(sys.path)})
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_every_example_has_a_test():
    tested = {"solve_your_step.py", "own_cost.py", "library_lookup.py",
              "ga_against_collocation.py", "replay_a_walk.py"}
    assert {path.name for path in EXAMPLES.glob("*.py")} == tested


def test_solve_your_step(tmp_path):
    out = run("solve_your_step.py", "--paper", "--length", "0.07", "--duration", "0.8",
              "--figure", "step.png", cwd=tmp_path)
    energy = float(re.search(r"J_CE = ([0-9.]+) N\^2 m\^2 s, success = False", out).group(1))
    assert 0.02 < energy < 0.05                        # the paper's free minimum CE, ~0.031
    # feasible, but its J is its quadrature's and not its walk's: the script says so
    assert "not a success: Ipopt converged and the constraints hold, but the reported J" in out
    assert "loopholes: flies" in out                   # the paper's problem lets it fly
    assert (tmp_path / "step.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_own_cost_by_both_methods(tmp_path):
    out = run("own_cost.py", "--generations", "5", cwd=tmp_path)
    found = re.search(r"collocation: J = ([0-9.]+), success = (True|False)", out)
    collocation = float(found.group(1))
    assert (found.group(2) == "False") == ("  not a success: " in out)   # a failure says why
    genetic = float(re.search(r"GA: +J = ([0-9.]+)", out).group(1))
    assert 0 < collocation < genetic                   # the collocation's space holds the GA's


def test_library_lookup(tmp_path):
    out = run("library_lookup.py", "--out", "library.h5", cwd=tmp_path)
    assert "library: 9 of 9 points solved" in out
    looked_up = re.search(r"T: ([0-9., ]+) m", out).group(1)
    solved = re.search(r"solved directly: +([0-9., ]+) m", out).group(1)
    for a, b in zip(looked_up.split(","), solved.split(",")):
        assert float(a) == pytest.approx(float(b), abs=2e-3)     # interpolated against solved
    assert (tmp_path / "library.h5").exists()


def test_ga_against_collocation_on_a_robot_of_your_own(tmp_path):
    out = run("ga_against_collocation.py", "--mass", "2.5", "--sole", "0.03",
              "--generations", "10", cwd=tmp_path)
    assert "robot: m = 2.5 kg, sole ±0.03 m" in out
    for cost in ("energy", "torque_change"):
        block = out.split(f"minimum {cost}:")[1]
        genetic = float(re.search(r"GA: +J = ([0-9.e+-]+)", block).group(1))
        collocation = float(re.search(r"collocation: J = ([0-9.e+-]+)", block).group(1))
        assert 0 < collocation <= genetic        # started from the GA's walk, it ends below it
        success = re.search(r"collocation: .* success = (True|False)", block).group(1)
        # a failure says why, a success says nothing more
        assert (success == "False") == ("not a success:" in block.split("minimum")[0])


def test_replay_a_walk(tmp_path):
    out = run("replay_a_walk.py", "--push", "0.005", cwd=tmp_path)
    assert "success = True" in out.splitlines()[0]
    rows = {tuple(part.strip() for part in line.split(":")[0].split(",")): line
            for line in out.splitlines()[1:] if not line.startswith("MuJoCo")}
    on_plan = rows[("feed-forward", "plan's start")]
    pushed = rows[("feed-forward", "pushed 5 mm")]
    error = [float(re.search(r"tracking error +([0-9.]+) mm", row).group(1))
             for row in (on_plan, pushed)]
    assert error[0] < 1e-3 and error[1] == pytest.approx(5.0, abs=1e-3)  # exact, then the push
    assert on_plan.endswith("foot flat = True") and pushed.endswith("foot flat = True")
    # the paper's law without the plan's accelerations lets the ZMP leave the sole
    assert rows[("paper's law", "plan's start")].endswith("foot flat = False")
    # the physics engine walks it (the test extra installs MuJoCo)
    engine = re.search(r"MuJoCo: passes = True, hip ([0-9.]+) mm off the plan.* energy "
                       r"([0-9.]+) of J_CE", out)
    assert float(engine.group(1)) < 0.5 and abs(float(engine.group(2)) - 1) < 0.01

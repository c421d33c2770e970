"""The friction law named, and what friction at rest saves (``ocp.resting.resting_share``)."""

from __future__ import annotations

import h5py
import pytest

import compare
import ocp
from ocp.resting import resting_share


@pytest.fixture(scope="module")
def constant_height():
    """The paper's minimum CE at 0.125 m (its friction argument ẏ cos θ is 0: always at rest)
    and the same with joint friction (l̇ = ẋ sin θ: sliding)."""
    method = ocp.DirectCollocation(intervals=16)
    paper = ocp.Problem.paper(height=0.125)
    joint = paper.replace(robot=paper.robot.replace(friction="joint"))
    return ocp.solve(paper, method), ocp.solve(joint, method)


def test_without_a_threshold_nothing_is_at_rest_and_the_energy_is_the_solutions(constant_height):
    for solution in constant_height:
        share = resting_share(solution, 0.0)
        assert share.energy == pytest.approx(solution.energy, rel=1e-12)
        assert share.energy_without_rest_friction == share.energy and share.share == 0.0


def test_a_walk_whose_friction_velocity_is_zero_rests_all_the_step(constant_height):
    paper, joint = constant_height
    share = resting_share(paper)
    assert share.rest_fraction == pytest.approx(1.0)        # ẏ ≡ 0: at rest everywhere
    assert share.energy_without_rest_friction == pytest.approx(share.energy, rel=1e-12)
    sliding = resting_share(joint)                           # tanh(0) = 0 carried no friction
    assert sliding.rest_fraction < 0.2
    with pytest.raises(ValueError, match="rest_speed = -1.0 is out of range"):
        resting_share(paper, -1.0)


def test_the_friction_law_is_named_in_words():
    assert ocp.Problem.paper().friction_law.startswith("Coulomb, smoothed: F_c tanh(v / eps)")
    law = ocp.Problem.consistent().friction_law
    assert "at rest any friction within +-F_c" in law and "v = ldot" in law
    none = ocp.Problem.paper(robot=ocp.Robot.paper(friction="none"))
    assert none.friction_law == "no friction"


def test_the_results_file_names_the_law_and_the_share_of_each_run(constant_height, tmp_path):
    path = tmp_path / "runs.h5"
    compare.save(path, constant_height[0])
    with h5py.File(path, "r") as handle:
        (group,) = handle["runs/collocation"].values()
        assert group.attrs["friction_law"].startswith("Coulomb, smoothed")
        assert group.attrs["rest_fraction"] == pytest.approx(1.0)
        assert group.attrs["energy_without_rest_friction"] == pytest.approx(group.attrs["energy"])

"""The five demonstrators: each one's signature, in real closed-loop simulations (slow)."""

from __future__ import annotations

import numpy as np
import pytest

from nauts_drake.run import Simulate
from nauts_drake.spec.diagram import LoadDiagramSpec
from tests.conftest import DIAGRAMS


def _Run(diagram: str, policy: str, *overrides: str, duration: float | None = None):
    spec = LoadDiagramSpec(DIAGRAMS / f"{diagram}.yaml", [f"controller=!{policy} {{}}",
                                                          *overrides])
    return Simulate(spec, duration=duration)


def _Speed(result) -> np.ndarray:
    """True planar speed between log samples (m/s)."""
    pose, t = result.logs["true_pose"], result.logs["t"]
    return np.hypot(np.diff(pose[:, 0]), np.diff(pose[:, 1])) / np.diff(t)


def _Cruising(result, after: float = 2.0) -> np.ndarray:
    return result.logs["t"][1:] > after


@pytest.mark.slow
def test_max_speed_drives_at_top_speed_on_concrete():
    result = _Run("concrete", "MaxSpeed")
    assert result.reached_goal and result.privileged
    assert np.mean(_Speed(result)[_Cruising(result)]) >= 0.9


@pytest.mark.slow
def test_min_steering_holds_0_75_and_turns_gentler_than_obstacle_avoidance():
    gentle = _Run("forest_train", "MinSteering")
    avoiding = _Run("forest_train", "ObstacleAvoidance")
    assert gentle.reached_goal and avoiding.reached_goal
    commanded = gentle.logs["twist_command"][:, 0]
    assert np.all(np.abs(commanded[gentle.logs["t"] > 0.2] - 0.75) <= 0.05)
    # The ground itself does not slow it on concrete (the forest floor does: about 0.67 m/s).
    flat = _Run("concrete", "MinSteering", duration=10.0)
    assert np.median(_Speed(flat)[_Cruising(flat)]) == pytest.approx(0.75, abs=0.05)
    peak_gentle = np.max(np.abs(gentle.logs["twist_command"][:, 1]))
    peak_avoiding = np.max(np.abs(avoiding.logs["twist_command"][:, 1]))
    assert peak_gentle < peak_avoiding


@pytest.mark.slow
def test_adaptive_maneuvers_is_slower_on_large_rocks_than_on_concrete():
    concrete = _Run("concrete", "AdaptiveManeuvers", duration=12.0)
    rocks = _Run("large_rocks", "AdaptiveManeuvers", duration=12.0)
    v_concrete = np.median(concrete.logs["twist_command"][concrete.logs["t"] > 2, 0])
    v_rocks = np.median(rocks.logs["twist_command"][rocks.logs["t"] > 2, 0])
    assert v_concrete >= 0.9 and v_rocks <= 0.4
    assert np.median(_Speed(rocks)[_Cruising(rocks)]) < 0.6 * np.median(
        _Speed(concrete)[_Cruising(concrete)])


@pytest.mark.slow
def test_obstacle_avoidance_goes_around_tall_grass_that_max_speed_drives_through():
    through = _Run("tall_grass", "MaxSpeed", duration=25.0)
    around = _Run("tall_grass", "ObstacleAvoidance", duration=40.0)

    def in_grass(result) -> np.ndarray:
        pose = result.logs["true_pose"]
        return np.asarray(result.world.terrain_type_at(pose[:, 0], pose[:, 1])) == "tall_grass"

    assert in_grass(through).mean() > 0.2
    assert not in_grass(around).any()
    assert np.ptp(around.logs["true_pose"][:, 1]) > 2.0  # it swung wide


@pytest.mark.slow
def test_no_bias_mixes_styles_and_still_reaches_the_goal():
    result = _Run("short_grass", "NoBias")
    assert result.reached_goal
    v = result.logs["twist_command"][result.logs["t"] > 2, 0]
    assert np.std(v) > 0.05  # neither one fixed speed nor noiseless

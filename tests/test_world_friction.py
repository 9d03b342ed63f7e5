"""Friction and softness by terrain type show up in the driving: under the same straight
accelerate-and-brake command the wheels slip more on wet leaf litter than on concrete, and soft
ground's rolling resistance pushes back on the robot."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.systems.analysis import Simulator

from nauts_drake.diagram import BuildDiagram
from nauts_drake.spec.controllers import ScriptedTwist, TwistSegment
from nauts_drake.spec.diagram import DiagramSpec
from nauts_drake.spec.estimation import GroundTruthState
from nauts_drake.spec.sensors import CameraConfig, SensorsConfig
from nauts_drake.spec.world import PatchworkTerrain, ScenarioConfig
from nauts_drake.world.husky import HUSKY, WHEEL_SIDE
from nauts_drake.world.terrain_types import TERRAIN_TYPES

COMMAND = [TwistSegment(2.5, 1.0, 0.0), TwistSegment(1.5, 0.0, 0.0)]


def _drive(ground: str) -> dict[str, np.ndarray]:
    """Drives COMMAND on a level patch of `ground`; samples every 0.02 s the mean |slip| of the
    four wheels (rim speed minus the wheel centre's forward speed, m/s), the forward speed and
    the rolling-resistance force."""
    terrain = PatchworkTerrain(size_x=20.0, size_y=10.0, center=[6.0, 0.0], resolution=0.25,
                               base=ground)
    spec = DiagramSpec(scenario=ScenarioConfig(terrain=terrain, goal=[100.0, 0.0]),
                       controller=ScriptedTwist(segments=COMMAND), estimator=GroundTruthState(),
                       sensors=SensorsConfig(camera=CameraConfig(enabled=False)))
    built = BuildDiagram(spec)
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.SetInitialState(context)
    plant_context = built.plant.GetMyContextFromRoot(context)
    rolling = built.world.rolling_resistance
    y_wheel = np.asarray(WHEEL_SIDE) * HUSKY.track / 2
    out = {"slip": [], "speed": [], "resistance": []}
    for t in np.arange(0.02, sum(s.duration for s in COMMAND), 0.02):
        simulator.AdvanceTo(t)
        x = built.plant.GetPositionsAndVelocities(plant_context, built.husky)
        q, v = x[:11], x[11:]
        R = Quaternion(q[:4] / np.linalg.norm(q[:4])).rotation()
        forward = R[:, 0] @ v[3:6]
        yaw_rate = (R.T @ v[:3])[2]
        rim = HUSKY.wheel_radius * v[6:10]
        out["slip"].append(np.mean(np.abs(rim - (forward - yaw_rate * y_wheel))))
        out["speed"].append(forward)
        force = rolling.GetMyContextFromRoot(context).get_discrete_state_vector().get_value()
        out["resistance"].append(np.linalg.norm(force))
    return {k: np.asarray(v) for k, v in out.items()}


@pytest.mark.slow
def test_wheels_slip_more_on_leaf_litter_than_on_concrete():
    concrete, litter = _drive("concrete"), _drive("leaf_litter")
    assert litter["slip"].mean() > 2.0 * concrete["slip"].mean()
    assert concrete["speed"].max() > 0.9 and litter["speed"].max() > 0.8  # both still drive
    # Rolling resistance: coefficient x weight while moving (soft litter 6x concrete's).
    moving = concrete["speed"] > 0.5
    weight = 9.81 * (46.034 + 4 * 2.637)
    assert np.median(concrete["resistance"][moving]) == pytest.approx(
        TERRAIN_TYPES["concrete"].rolling_resistance * weight, rel=0.05)
    moving = litter["speed"] > 0.5
    assert np.median(litter["resistance"][moving]) == pytest.approx(
        TERRAIN_TYPES["leaf_litter"].rolling_resistance * weight, rel=0.05)

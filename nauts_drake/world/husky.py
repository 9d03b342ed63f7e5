"""The Husky-like robot: loading the model and the facts other blocks need about it.

The model file is `models/husky/husky.sdf` (see the model card beside it). Wheel order, used by
every port that carries per-wheel values: front_left, front_right, rear_left, rear_right.
"""

from __future__ import annotations

import dataclasses as dc

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, PdControllerGains

from nauts_drake.shipped import ShippedPath

HUSKY_SDF = ShippedPath("models/husky/husky.sdf")

WHEEL_NAMES = ("front_left", "front_right", "rear_left", "rear_right")
WHEEL_EFFORT_LIMIT = 60.0
"""Torque bound of each wheel motor, N*m (the SDF's joint effort limit)."""
WHEEL_SIDE = (+1.0, -1.0, +1.0, -1.0)
"""+1 for left wheels, -1 for right wheels (y of the wheel in base_link)."""


@dc.dataclass(frozen=True)
class HuskyGeometry:
    """Figures from Clearpath's public husky_description and the A200 manual."""

    wheel_radius: float = 0.1651
    track: float = 0.5708
    wheelbase: float = 0.512
    axle_height: float = 0.1651
    """Height of base_link's origin above flat ground when resting on its wheels, metres."""


HUSKY = HuskyGeometry()


@dc.dataclass(frozen=True)
class HuskyLimits:
    """Clearpath husky_control limits (the port contract clips commands to these)."""

    max_speed: float = 1.0
    """|v| bound, m/s."""
    max_yaw_rate: float = 2.0
    """|omega| bound, rad/s."""
    max_acceleration: float = 3.0
    """|dv/dt| bound, m/s^2."""
    max_yaw_acceleration: float = 6.0
    """|domega/dt| bound, rad/s^2."""


HUSKY_LIMITS = HuskyLimits()


def AddHusky(plant: MultibodyPlant, wheel_damping_gain: float = 30.0,
             model_name: str = "husky") -> ModelInstanceIndex:
    """Adds the Husky to `plant` and returns its model instance.

    Each wheel actuator gets implicit-PD gains p = 0, d = `wheel_damping_gain` (N*m*s/rad): the
    plant's desired-state input then acts as a wheel-rate servo evaluated inside the discrete
    (SAP) solver, with the actuator's effort limit respected.
    """
    if not HUSKY_SDF.exists():
        raise FileNotFoundError(f"Husky model missing: {HUSKY_SDF}")
    parser = Parser(plant, model_name)
    (instance,) = parser.AddModels(str(HUSKY_SDF))
    for name in WHEEL_NAMES:
        # The SDF parser makes one actuator per joint with an effort limit, named as the joint.
        actuator = plant.GetJointActuatorByName(f"{name}_wheel_joint", instance)
        if actuator.effort_limit() != WHEEL_EFFORT_LIMIT:
            raise ValueError(f"{HUSKY_SDF}: {name}_wheel_joint effort limit "
                             f"{actuator.effort_limit()} N*m, expected {WHEEL_EFFORT_LIMIT}")
        actuator.set_controller_gains(PdControllerGains(p=0.0, d=wheel_damping_gain))
    return instance

"""GPS: a noisy horizontal position fix at a few Hz, with scheduled or random dropouts.

`GpsSensor` samples the position of base_link's origin (where the antenna is taken to be)
every `GpsConfig.period` and reports

- normally: the true [x, y] plus white noise of std `noise_std` per axis, `valid = 1`;
- inside a scheduled `GpsDropout` window, or when a fix is lost at random
  (`dropout_probability`): NaN position and `valid = 0` -- no fix, which the EKF must skip;
- inside a `GpsOutlier` window: the noisy fix shifted by the window's offset (fault injection).

Noise comes from `NoiseStream`s seeded by the scenario seed and the sensor name; the sample
counter is discrete state (see `nauts_drake.sensors.noise`).

Outputs (held between fixes; state output ports)
- `gps` (4): [x, y (m, world frame), valid (1 or 0), t_sample (s)]; before the first fix
  [NaN, NaN, 0, NaN].
- `gps_valid` (1): the valid flag alone (for the logs).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, RigidBody
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues, LeafSystem
from pydrake.systems.primitives import MatrixGain

from nauts_drake.sensors.mount import SensorMount
from nauts_drake.sensors.noise import NoiseStream
from nauts_drake.signals import GPS, GPS_VALID
from nauts_drake.spec.sensors import GpsConfig


class GpsSensor(LeafSystem):
    """Input `position` (3): the true position of the antenna (base_link's origin) in the world
    frame, metres. Outputs `gps`, `gps_valid`: see the module docstring."""

    def __init__(self, config: GpsConfig, seed: int, name: str = GPS):
        super().__init__()
        if config.period <= 0:
            raise ValueError(f"GPS period must be positive, got {config.period}")
        if not 0.0 <= config.dropout_probability <= 1.0:
            raise ValueError("GPS dropout_probability must lie in [0, 1], got "
                             f"{config.dropout_probability}")
        for outlier in config.outliers:
            if len(outlier.offset) != 2:
                raise ValueError(f"GPS outlier offset must be [dx, dy], got {outlier.offset}")
        self._config = config
        self._noise = NoiseStream(seed, f"{name}/white", 2)
        self._loss = NoiseStream(seed, f"{name}/loss", 1)

        self.DeclareVectorInputPort("position", 3)
        self._counter = self.DeclareDiscreteState(1)
        self._fix = self.DeclareDiscreteState(np.array([np.nan, np.nan, 0.0, np.nan]))
        self._valid = self.DeclareDiscreteState(1)
        self.DeclareStateOutputPort(GPS, self._fix)
        self.DeclareStateOutputPort(GPS_VALID, self._valid)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._Sample)

    @property
    def period(self) -> float:
        return self._config.period

    def HasFix(self, t: float, k: int) -> bool:
        """Whether fix number k, taken at time t, is delivered (not in a dropout, not lost)."""
        if any(d.start <= t < d.start + d.duration for d in self._config.dropouts):
            return False
        p = self._config.dropout_probability
        return not (p > 0.0 and self._loss.Uniform(k)[0] < p)

    def _Sample(self, context: Context, discrete_state: DiscreteValues) -> None:
        t = context.get_time()
        k = int(context.get_discrete_state(self._counter).GetAtIndex(0))
        discrete_state.set_value(self._counter, [k + 1])
        if not self.HasFix(t, k):
            discrete_state.set_value(self._fix, [np.nan, np.nan, 0.0, t])
            discrete_state.set_value(self._valid, [0.0])
            return
        xy = (self.get_input_port(0).Eval(context)[:2]
              + self._config.noise_std * self._noise.Normal(k))
        for outlier in self._config.outliers:
            if outlier.start <= t < outlier.start + outlier.duration:
                xy = xy + np.asarray(outlier.offset, float)
        discrete_state.set_value(self._fix, [xy[0], xy[1], 1.0, t])
        discrete_state.set_value(self._valid, [1.0])


def BasePositionSelector(plant: MultibodyPlant, instance: ModelInstanceIndex,
                         body: RigidBody) -> np.ndarray:
    """The 3 x (nq + nv) matrix that picks the world position of floating `body`'s origin out of
    `plant.get_state_output_port(instance)`."""
    if not body.is_floating_base_body():
        raise ValueError(f"GPS body {body.name()} must be a floating body")
    nq, nv = plant.num_positions(instance), plant.num_velocities(instance)
    marker = np.full(plant.num_positions(), -1.0)
    plant.SetPositionsInArray(instance, np.arange(nq, dtype=float), marker)
    # A quaternion floating joint's positions are [qw, qx, qy, qz, x, y, z].
    start = body.floating_positions_start() + 4
    selector = np.zeros((3, nq + nv))
    for row in range(3):
        selector[row, int(marker[start + row])] = 1.0
    return selector


def AddGps(builder: DiagramBuilder, mount: SensorMount, config: GpsConfig, seed: int,
           name: str = GPS) -> GpsSensor:
    """Adds a `GpsSensor` that fixes the origin of `body` (the floating base of `instance`),
    fed by a C++ MatrixGain that picks its position out of the instance's state."""
    plant, instance, body = mount.plant, mount.robot, mount.base
    selector = builder.AddNamedSystem(f"{name}_antenna_position", MatrixGain(
        BasePositionSelector(plant, instance, body)))
    builder.Connect(plant.get_state_output_port(instance), selector.get_input_port())
    gps = builder.AddNamedSystem(name, GpsSensor(config, seed, name))
    builder.Connect(selector.get_output_port(), gps.GetInputPort("position"))
    return gps

"""The diagram YAML schema: the shared vocabulary of every block's configuration.

A diagram spec (`diagrams/*.yaml`) is one `DiagramSpec`. Blocks that can be swapped are tagged
variants: the YAML names the block by its class, e.g. `controller: !GoToGoal {cruise_speed: 0.8}`
or `terrain: !RoughTerrain {...}`; the builder in `nauts_drake.diagram` maps each tag to its
system. Drake's own config structs (`MultibodyPlantConfig`, `SimulatorConfig`) are used as they
are. `LoadDiagramSpec` checks every field against this schema first, so a wrong field is reported
with the file, line and dotted field name.

Units: SI throughout (metres, seconds, radians, m/s, rad/s); world frame W with z up.
"""


import dataclasses as dc
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from nauts_drake.schema_check import SpecError, check_yaml_against_schema

# --- Terrain --------------------------------------------------------------------------------

@dc.dataclass
class FlatTerrain:
    """A flat square of ground at z = 0 (still a rigid-hydroelastic mesh)."""

    size_x: float = 40.0
    """Extent along world x, metres (centred on `center`)."""
    size_y: float = 40.0
    """Extent along world y, metres."""
    center: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    """Centre of the patch in the world frame [x, y], metres."""
    friction: float = 0.8
    """Coulomb friction coefficient (static = dynamic) of the ground."""
    color: list[float] = dc.field(default_factory=lambda: [0.55, 0.55, 0.52, 1.0])
    """Diffuse RGBA of the ground."""


@dc.dataclass
class RoughTerrain:
    """A seeded random heightfield: a sum of sinusoidal bumps over a band of wavelengths.

    The field is scaled so that its largest |height| over the patch equals `bump_amplitude`.
    Heights ramp to zero within `flat_radius_start` of `flat_center` so the robot starts level.
    """

    size_x: float = 30.0
    size_y: float = 20.0
    center: list[float] = dc.field(default_factory=lambda: [7.5, 0.0])
    resolution: float = 0.2
    """Grid spacing of the mesh, metres (triangle count = 2 * (size_x/res) * (size_y/res))."""
    bump_amplitude: float = 0.12
    """Largest |height| of the bumps, metres."""
    wavelengths: list[float] = dc.field(default_factory=lambda: [1.5, 3.0, 6.0])
    """Wavelengths of the bump components, metres; shorter ones get proportionally less height."""
    components_per_wavelength: int = 6
    """Random directions (and phases) summed per wavelength."""
    flat_center: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    flat_radius: float = 1.0
    """Heights fade to zero inside this radius around `flat_center` (the start pose), metres."""
    friction: float = 0.8
    color: list[float] = dc.field(default_factory=lambda: [0.42, 0.36, 0.26, 1.0])


TerrainConfig = FlatTerrain | RoughTerrain
"""Tagged variant in the diagram YAML: `terrain: !FlatTerrain {}` or `!RoughTerrain {...}`."""


# --- Scenario -------------------------------------------------------------------------------


@dc.dataclass
class ScenarioConfig:
    """Where the robot starts, where it must go, and what decides the random world."""

    terrain: TerrainConfig = dc.field(default_factory=RoughTerrain)
    start: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Start pose [x, y, yaw] in the world frame (m, m, rad); z comes from the terrain."""
    goal: list[float] = dc.field(default_factory=lambda: [15.0, 0.0])
    """Goal [x, y] in the world frame, metres."""
    goal_radius: float = 1.0
    """The goal counts as reached within this planar distance, metres."""
    time_limit: float = 60.0
    """A trial that has not reached the goal by then fails with "timeout", seconds."""
    seed: int = 0
    """The one seed that decides the random world (terrain, later grass, rocks and noise)."""


# --- Controller blocks (all honour the port contract in nauts_drake.control.contract) --------


@dc.dataclass
class GoToGoal:
    """Heading-proportional pursuit of the goal, using only `estimated_state` and `goal`."""

    period: float = 0.1
    """Control update period, seconds."""
    cruise_speed: float = 0.8
    """Forward speed far from the goal when heading straight at it, m/s."""
    heading_gain: float = 1.5
    """omega = heading_gain * heading error (rad/s per rad), then clipped."""
    max_yaw_rate: float = 1.0
    """Clip on the commanded yaw rate, rad/s."""
    turn_in_place_angle: float = 1.2
    """Above this |heading error| (rad) the block turns in place (v = 0)."""
    slow_radius: float = 2.0
    """Speed ramps down linearly inside this distance to the goal, metres."""
    min_speed: float = 0.2
    """Speed floor while approaching (so the robot does not stall before the goal), m/s."""
    stop_radius: float = 0.3
    """Within this distance of the goal the block commands zero twist, metres."""


@dc.dataclass
class TwistSegment:
    """One piece of a scripted twist sequence: hold [v, omega] for `duration` seconds."""

    duration: float = 1.0
    v: float = 0.0
    omega: float = 0.0


@dc.dataclass
class ScriptedTwist:
    """A timed sequence of twists (open loop; for tests and demos). Zero twist after the end."""

    period: float = 0.05
    segments: list[TwistSegment] = dc.field(
        default_factory=lambda: [TwistSegment(duration=5.0, v=0.8, omega=0.0)])


ControllerConfig = GoToGoal | ScriptedTwist
"""Tagged variant: `controller: !GoToGoal {...}` or `!ScriptedTwist {...}`."""


# --- Estimation ------------------------------------------------------------------------------


@dc.dataclass
class GroundTruthState:
    """DEBUG / interim estimator: publishes the plant's *true* state as `estimated_state`.

    It reads privileged ground truth. It stands in until the EKF lands and afterwards stays only
    as a debugging option; a diagram that uses it says so in its summary.
    """


EstimatorConfig = GroundTruthState
"""Tagged variant: `estimator: !GroundTruthState {}` (the EKF joins here)."""


# --- Observation, driver, failures, logging, recording --------------------------------------


@dc.dataclass
class ObservationConfig:
    """Shape of the `observation` vector: a channels x height x width tensor, flattened C-order.

    Until the camera lands the diagram feeds a zero observation of this size.
    """

    channels: int = 4
    height: int = 24
    width: int = 32

    @property
    def size(self) -> int:
        return self.channels * self.height * self.width


@dc.dataclass
class DriverConfig:
    """Skid-steer driver: twist command -> wheel-rate targets for the plant's implicit PD."""

    period: float = 0.02
    """Driver update period, seconds (the wheel servo itself runs inside the plant step)."""
    wheel_damping_gain: float = 30.0
    """Implicit-PD d gain of each wheel motor, N*m*s/rad (p = 0: a wheel-rate servo)."""
    yaw_rate_kp: float = 1.0
    """Proportional gain of the yaw-rate loop on the estimated yaw rate (dimensionless)."""
    yaw_rate_ki: float = 4.0
    """Integral gain of the yaw-rate loop, 1/s."""
    yaw_rate_integral_limit: float = 3.0
    """Anti-windup bound on the integral term's contribution, rad/s."""
    max_wheel_rate: float = 12.0
    """Clip on each wheel's target rate, rad/s (the SDF's joint velocity limit)."""


@dc.dataclass
class FailureConfig:
    """When a trial counts as failed (paper Sec. IV: failures per 10 trials)."""

    flip_angle: float = 1.0
    """|roll| or |pitch| beyond this (rad, about 57 deg) is "flipped"."""
    stuck_window: float = 10.0
    """Seconds over which progress is measured for "stuck"."""
    stuck_distance: float = 0.3
    """Less planar displacement than this (m) over the window is "stuck"."""


@dc.dataclass
class LoggingConfig:
    period: float = 0.05
    """Sample period of every logged signal, seconds."""


@dc.dataclass
class RecordingConfig:
    """Headless Meshcat recording (exported as one self-contained HTML file)."""

    publish_rate: float = 20.0
    """Frames per simulated second in the recording; lower makes smaller files."""


# --- The whole diagram -----------------------------------------------------------------------


def _default_plant() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(time_step=0.005, discrete_contact_approximation="sap",
                                contact_model="hydroelastic_with_fallback")


@dc.dataclass
class DiagramSpec:
    """One simulation: the world, the blocks, and how to run and record it."""

    scenario: ScenarioConfig = dc.field(default_factory=ScenarioConfig)
    controller: ControllerConfig = dc.field(default_factory=GoToGoal)
    estimator: EstimatorConfig = dc.field(default_factory=GroundTruthState)
    observation: ObservationConfig = dc.field(default_factory=ObservationConfig)
    driver: DriverConfig = dc.field(default_factory=DriverConfig)
    failure: FailureConfig = dc.field(default_factory=FailureConfig)
    logging: LoggingConfig = dc.field(default_factory=LoggingConfig)
    recording: RecordingConfig = dc.field(default_factory=RecordingConfig)
    plant: MultibodyPlantConfig = dc.field(default_factory=_default_plant)
    simulator: SimulatorConfig = dc.field(default_factory=SimulatorConfig)


CONTROLLER_TAGS: dict[str, type] = {cls.__name__.lower(): cls for cls in (GoToGoal, ScriptedTwist)}
"""Lower-case YAML tag -> controller config class (for `--controller`, case-insensitive)."""


def ControllerConfigFromTag(tag: str) -> ControllerConfig:
    """The default config of the controller block whose YAML tag is `tag` (case-insensitive)."""
    cls = CONTROLLER_TAGS.get(tag.lower().lstrip("!"))
    if cls is None:
        known = ", ".join(c.__name__ for c in CONTROLLER_TAGS.values())
        raise SpecError(f"unknown controller block {tag!r}; known blocks: {known}")
    return cls()


def LoadDiagramSpec(path: str | Path) -> DiagramSpec:
    """Reads a diagram YAML; any unknown, missing-tag or ill-typed field raises `SpecError`
    naming the file, the line and the dotted field."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SpecError(f"{path}: cannot read diagram spec: {e.strerror}") from e
    check_yaml_against_schema(text, DiagramSpec, str(path))
    try:
        return yaml_load_typed(schema=DiagramSpec, data=text)
    except Exception as e:  # the check above should have caught it; still name the file
        raise SpecError(f"{path}: {e}") from e

"""The whole diagram spec: the families' configs composed, loaded from YAML and checked.

A diagram spec (`diagrams/*.yaml`) is one `DiagramSpec`. Blocks that can be swapped are tagged
variants: the YAML names the block by its class, e.g. `controller: !GoToGoal {cruise_speed: 0.8}`
or `terrain: !RoughTerrain {...}`. The unions are composed here from the configs each family's
spec module registers (as Drake's hardware_sim composes its scenario): importing this module
imports every family's spec, so the block registry is complete. Drake's own config structs
(`MultibodyPlantConfig`, `SimulatorConfig`) are used as they are. `LoadDiagramSpec` checks every
field against this schema first, so a wrong field is reported with the file, line and dotted
field name; then every config's own range checks (`nauts_drake.spec.checks`).

Units: SI throughout (metres, seconds, radians, m/s, rad/s); world frame W with z up.
"""

import copy as copy_module
import dataclasses as dc
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

# isort: off
# The family spec modules register their blocks when imported, in this order (the order
# `nauts-drake blocks` lists them): the project's own blocks, the baselines, the demonstrators.
from nauts_drake.spec import controllers, baselines, demonstrators  # noqa: F401
# isort: on
from nauts_drake.shipped import ModelPathResolver
from nauts_drake.spec.checks import Problem, Problems, ResolveModelFiles, SpecProblems
from nauts_drake.spec.controllers import GoToGoal
from nauts_drake.spec.estimation import Ekf
from nauts_drake.spec.faults import FaultsConfig
from nauts_drake.spec.registry import ConfigUnion, EntryFromTag, UnknownBlockError
from nauts_drake.spec.run import (
    DriverConfig,
    FailureConfig,
    LoggingConfig,
    RecordingConfig,
    RecoveryConfig,
    VideoConfig,
)
from nauts_drake.spec.sensors import ObservationConfig, SensorsConfig
from nauts_drake.spec.world import ScenarioConfig
from nauts_drake.spec.yaml_document import (
    ApplyOverrides,
    CheckAgainstSchema,
    DumpDocument,
    FieldLocations,
    Overrides,
    ReadSpecBytes,
    ReadYamlDocument,
    SpecError,
)

ControllerConfig = ConfigUnion("controller", first=GoToGoal)
"""Tagged variant of every registered controller block: `controller: !GoToGoal {...}`, ...
(`nauts-drake blocks` lists them)."""
EstimatorConfig = ConfigUnion("estimator", first=Ekf)
"""Tagged variant: `estimator: !Ekf {...}` (the default) or `!GroundTruthState {}` (debug)."""

USABLE_CONTACT_APPROXIMATIONS = ("sap", "lagged")
"""The wheel servos are Drake's implicit PD, which only these discrete solvers honour."""


def _default_plant() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(time_step=0.005, discrete_contact_approximation="sap",
                                contact_model="hydroelastic_with_fallback")


@dc.dataclass
class DiagramSpec:
    """One simulation: the world, the blocks, and how to run and record it."""

    scenario: ScenarioConfig = dc.field(default_factory=ScenarioConfig)
    controller: ControllerConfig = dc.field(default_factory=GoToGoal)
    estimator: EstimatorConfig = dc.field(default_factory=Ekf)
    sensors: SensorsConfig = dc.field(default_factory=SensorsConfig)
    observation: ObservationConfig = dc.field(default_factory=ObservationConfig)
    driver: DriverConfig = dc.field(default_factory=DriverConfig)
    recovery: RecoveryConfig = dc.field(default_factory=RecoveryConfig)
    """The stall recovery between controller and driver (off by default)."""
    failure: FailureConfig = dc.field(default_factory=FailureConfig)
    logging: LoggingConfig = dc.field(default_factory=LoggingConfig)
    recording: RecordingConfig = dc.field(default_factory=RecordingConfig)
    faults: FaultsConfig = dc.field(default_factory=FaultsConfig)
    """Injected sensor and actuator faults (none by default; nauts_drake.sensors.faults)."""
    video: VideoConfig = dc.field(default_factory=VideoConfig)
    """The chase-camera video, made only with `simulate --video` (nauts_drake.video)."""
    plant: MultibodyPlantConfig = dc.field(default_factory=_default_plant)
    simulator: SimulatorConfig = dc.field(default_factory=SimulatorConfig)

    def Problems(self) -> list[Problem]:
        """What spans families: the camera's size against the observation's, and Drake's own
        plant and simulator configs (checked against Drake's lists)."""
        problems = Problems()
        problems.Inside("sensors.camera", self.observation.CameraProblems(self.sensors.camera))
        plant = self.plant
        problems.Need(plant.time_step > 0, "plant.time_step",
                      f"must be positive (a discrete plant; SAP runs only discrete), got "
                      f"{plant.time_step}")
        problems.extend(_DrakePlantProblems(plant))
        problems.Need(plant.discrete_contact_approximation in USABLE_CONTACT_APPROXIMATIONS
                      or any(f == "plant.discrete_contact_approximation" for f, _ in problems),
                      "plant.discrete_contact_approximation",
                      f"must be one of {', '.join(USABLE_CONTACT_APPROXIMATIONS)} (the wheel "
                      f"servos are implicit PD, which other solvers ignore), got "
                      f"{plant.discrete_contact_approximation!r}")
        schemes = _IntegrationSchemes()
        problems.Need(self.simulator.integration_scheme in schemes,
                      "simulator.integration_scheme",
                      f"unknown integration scheme {self.simulator.integration_scheme!r}; "
                      f"Drake's schemes: " + ", ".join(schemes))
        return problems


def ControllerConfigFromTag(tag: str) -> ControllerConfig:
    """The default config of the controller block whose YAML tag is `tag` (case-insensitive)."""
    try:
        return EntryFromTag("controller", tag).config()
    except UnknownBlockError as e:
        raise SpecError(str(e)) from e


def LoadDiagramSpec(path: str | Path,
                    overrides: Overrides = None) -> DiagramSpec:
    """Reads a diagram YAML, with `overrides` layered on top, and checks it.

    `overrides` are dotted fields with YAML values, as `nauts-drake --set` takes them
    (`["scenario.goal=[30, 5]", "controller.cruise_speed=0.5"]`), or a mapping of dotted
    fields to Python values (`{"scenario.seed": 3}`); a field inside a tagged block keeps the
    block (`controller.cruise_speed` changes the document's controller), a value with a tag
    swaps it (`controller=!ScriptedTwist {}`).

    Raises `SpecError`, naming the file and line (or the override) and the dotted field, for an
    unreadable, binary, empty or malformed file, a duplicate key, an unknown, ill-typed or
    wrongly tagged field, and a value out of range (`SpecProblems`).
    """
    path = Path(path)
    filename = str(path)
    data = ReadSpecBytes(path)
    root = ApplyOverrides(ReadYamlDocument(data, filename), overrides)
    CheckAgainstSchema(root, DiagramSpec, filename)
    try:
        spec = yaml_load_typed(schema=DiagramSpec, data=DumpDocument(root))
    except Exception as e:  # the checks above should have caught it; still name the file
        raise SpecError(f"{path}: {e}") from e
    problems = SpecProblems(spec) or ResolveModelFiles(spec, ModelPathResolver(path))
    if problems:
        field, message = problems[0]
        where = FieldLocations(root, filename).get(field, f"{filename} (default value)")
        raise SpecError(f"{where}: field '{field}': {message}")
    return spec


def _DrakePlantProblems(plant: MultibodyPlantConfig) -> list[tuple[str, str]]:
    """Drake's own verdict on the plant config's enumerated strings: it builds an empty plant,
    which parses them (about 0.1 ms)."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.framework import DiagramBuilder

    try:
        AddMultibodyPlant(_WithPositiveStep(plant), DiagramBuilder())
    except RuntimeError as e:
        message = str(e)
        for field in ("contact_model", "discrete_contact_approximation",
                      "contact_surface_representation"):
            if field in message:
                return [(f"plant.{field}", f"{message} (Drake 1.51 knows: "
                         f"{_DRAKE_PLANT_CHOICES[field]})")]
        return [("plant", message)]
    return []


_DRAKE_PLANT_CHOICES = {
    "contact_model": "point, hydroelastic, hydroelastic_with_fallback",
    "discrete_contact_approximation": "tamsi, sap, similar, lagged",
    "contact_surface_representation": "triangle, polygon",
}


def _WithPositiveStep(plant: MultibodyPlantConfig) -> MultibodyPlantConfig:
    copy = copy_module.copy(plant)
    # Judged on their own above; only the strings are parsed here (and Drake warns on tamsi).
    if not copy.time_step > 0:
        copy.time_step = 1e-3
    if copy.discrete_contact_approximation == "tamsi":
        copy.discrete_contact_approximation = "sap"
    return copy


def _IntegrationSchemes() -> list[str]:
    from pydrake.systems.analysis import GetIntegrationSchemes

    return list(GetIntegrationSchemes())

"""The block registry: one entry per swappable block, from which everything else is derived.

A swappable block (a controller, an estimator, a terrain) is one `BlockEntry`: its *kind*, its
config dataclass (whose class name is the block's YAML tag, `!GoToGoal`), the `AddXxx` builder
that adds it to a `DiagramBuilder`, and whether it reads privileged ground truth. The YAML union
of a kind (`ControllerConfig` in `nauts_drake.spec.diagram`), `--controller TAG`, the CLI's
`nauts-drake blocks` list and the diagram builder's dispatch are all read from here, so adding a
block is its config class with a `@RegisterBlock(...)` line above it plus its builder.

The registry is passive: a config registers when its module is imported, and this module imports
none of them. `nauts_drake.spec.diagram` imports the family spec modules (that is where the
unions are composed), so every entry exists once a `DiagramSpec` can be loaded.

The builder is named as `"module:function"` and imported only when a diagram is built: the
config classes live on the spec floor and the builders on higher floors (`nauts_drake.control`,
`nauts_drake.baselines`, `nauts_drake.policies`), which the spec floor must not import.

Builder signature by kind (each returns the system it added; any `System`, a Diagram too):
- controller: `AddXxx(builder, config, setup: ControllerSetup) -> System` with the contract
  ports of `nauts_drake.control.contract` (`setup.world` is given to privileged blocks only);
- estimator: `AddXxx(builder, config, inputs: EstimatorInputs) -> EstimatorBlock`;
- terrain: `AddXxx(builder, plant, scene_graph, scenario, cache_dir) -> World`
  (`nauts_drake.world.world`).
"""

from __future__ import annotations

import dataclasses as dc
import functools
import importlib
import typing
from collections.abc import Callable

KINDS = ("controller", "estimator", "terrain")
"""The kinds of swappable block, in the order `nauts-drake blocks` lists them."""
KIND_FIELDS = {"controller": "controller", "estimator": "estimator",
               "terrain": "scenario.terrain"}
"""The diagram-spec field that names a block of each kind."""


class UnknownBlockError(ValueError):
    """A block tag that no registry entry has (the message lists the known tags)."""


@dc.dataclass(frozen=True)
class BlockEntry:
    kind: str
    """One of KINDS."""
    config: type
    """The config dataclass; `config.__name__` is the YAML tag."""
    builder: str
    """"module:function" of the `AddXxx` builder (imported when a diagram is built)."""
    privileged: bool = False
    """The block reads the plant's true state or privileged world knowledge (demonstrators,
    the debug `GroundTruthState`): results obtained with it say so in their summary."""
    fixed_speed: bool = False
    """A controller that drives at one fixed forward speed (BADGR, LaND, MinSteering): its
    adaptation time AT is "—" in campaign tables, as the paper reports."""
    reads_camera: bool = False
    """A controller that steers by the camera observation (NAUTS, the baselines): built on a
    diagram whose camera is off, it drives blind (the observation is zeros), and the build says
    so."""

    @property
    def tag(self) -> str:
        return self.config.__name__

    @property
    def summary(self) -> str:
        """The first line of the config's docstring."""
        doc = (self.config.__doc__ or "").strip()
        return doc.splitlines()[0] if doc else ""

    def Builder(self) -> Callable:
        """The `AddXxx` function, imported on first use."""
        return _Resolve(self.builder)


_ENTRIES: dict[str, dict[str, BlockEntry]] = {kind: {} for kind in KINDS}


def RegisterBlock(kind: str, builder: str, privileged: bool = False,
                  fixed_speed: bool = False,
                  reads_camera: bool = False) -> Callable[[type], type]:
    """Class decorator: registers a config dataclass as a block of `kind` built by `builder`."""
    if kind not in KINDS:
        raise ValueError(f"unknown block kind {kind!r}; kinds: {', '.join(KINDS)}")
    _CheckBuilderName(builder)

    def register(config: type) -> type:
        if not dc.is_dataclass(config):
            raise TypeError(f"{config.__name__}: a block config must be a dataclass")
        entries = _ENTRIES[kind]
        if config.__name__ in entries:
            raise ValueError(f"{kind} block {config.__name__} is registered twice")
        entries[config.__name__] = BlockEntry(kind, config, builder, privileged, fixed_speed,
                                               reads_camera)
        return config

    return register


def Entries(kind: str) -> list[BlockEntry]:
    """The registered blocks of `kind`, in registration order."""
    return list(_ENTRIES[kind].values())


def ConfigUnion(kind: str, first: type | None = None) -> typing.Any:
    """`A | B | ...` of the kind's config classes registered so far; `first` (what an untagged
    YAML reads) leads, the others follow in registration order."""
    configs = tuple(entry.config for entry in Entries(kind))
    if not configs:
        raise ValueError(f"no {kind} block is registered")
    if first is not None:
        if first not in configs:
            raise ValueError(f"{first.__name__} is not a registered {kind} block")
        configs = (first, *(c for c in configs if c is not first))
    return functools.reduce(lambda a, b: a | b, configs)


def EntryFor(config: object) -> BlockEntry:
    """The registry entry of a config instance (any kind)."""
    for entries in _ENTRIES.values():
        entry = entries.get(type(config).__name__)
        if entry is not None and entry.config is type(config):
            return entry
    raise UnknownBlockError(f"{type(config).__name__} is not a registered block config")


def EntryFromTag(kind: str, tag: str) -> BlockEntry:
    """The entry whose tag is `tag`: case-insensitive, a leading "!" and underscores allowed
    (`MaxSpeed`, `maxspeed`, `max_speed`)."""
    wanted = tag.strip().lstrip("!").lower().replace("_", "")
    for entry in Entries(kind):
        if entry.tag.lower() == wanted:
            return entry
    known = ", ".join(entry.tag for entry in Entries(kind))
    raise UnknownBlockError(f"unknown {kind} block {tag!r}; known blocks: {known}")


def _CheckBuilderName(builder: str) -> None:
    if ":" not in builder:
        raise ValueError(f"builder must be 'module:function', got {builder!r}")


@functools.cache
def _Resolve(builder: str) -> Callable:
    module_name, _, function = builder.partition(":")
    return getattr(importlib.import_module(module_name), function)


# --- Sensors ----------------------------------------------------------------------------------
# A sensor is part of the robot, not a swappable block: each field of `SensorsConfig` is one
# sensor, and its config class names the builder that mounts it.

_SENSOR_BUILDERS: dict[type, str] = {}


def RegisterSensor(builder: str) -> Callable[[type], type]:
    """Class decorator: the sensor config's `AddXxx(builder, mount, config, seed)`, named as
    "module:function" (`nauts_drake.sensors.suite.AddSensors` mounts every field of
    `SensorsConfig` with it)."""
    _CheckBuilderName(builder)

    def register(config: type) -> type:
        _SENSOR_BUILDERS[config] = builder
        return config

    return register


def SensorBuilder(config: object) -> Callable:
    """The `AddXxx` of a sensor config instance, imported on first use."""
    builder = _SENSOR_BUILDERS.get(type(config))
    if builder is None:
        raise UnknownBlockError(f"{type(config).__name__} is not a registered sensor config")
    return _Resolve(builder)

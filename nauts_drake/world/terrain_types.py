"""The terrain types: physical parameters and looks of each kind of ground.

The paper's robot learns on concrete, short grass, gravel, medium rocks, large rocks and forest,
and is tested in tall grass and in an unseen forest. Each `TerrainType` here is one kind of
ground; `category` names which of the paper's seven types it belongs to (the unseen forest's
leaf litter and wood chips are "forest" ground the training forest does not have).

What each parameter does in the simulation:

- `friction`: Coulomb coefficient (static = dynamic) of the type's ground mesh. Drake combines
  it with the tyre's 0.8 as 2 mu_a mu_b / (mu_a + mu_b); `EffectiveFriction` gives the result.
- `rolling_resistance`: soft ground. The ground is a *rigid* hydroelastic open mesh (an open
  surface cannot carry a hydroelastic modulus; a closed or volume mesh made contact about 12x
  slower), and on it SAP's contact dissipation (relaxation time) had no measurable effect on a
  compliant body (probe: rebound and settling identical for 0 to 0.5 s). So softness is a
  rolling-resistance force, coefficient x normal load, opposing the robot's motion
  (`nauts_drake.world.soft_ground`), plus the type's bumps.
- `bump_amplitude`, `bump_wavelengths`: the ground's relief, band-limited random heights whose
  largest |height| is the amplitude (patchwork terrain blends the types' bumps at borders).
- `look`: the texture (`nauts_drake.world.textures`) of the ground's visual mesh.

Frames and units: SI; heights along world z.
"""

from __future__ import annotations

import dataclasses as dc

from nauts_drake.spec.world import TERRAIN_TYPE_NAMES
from nauts_drake.world.textures import MeanColor

TYRE_FRICTION = 0.8
"""Coulomb friction of the Husky's tyres (models/husky/husky.sdf)."""

CATEGORIES = ("concrete", "short_grass", "gravel", "medium_rocks", "large_rocks", "forest",
              "tall_grass")
"""The paper's seven terrain types."""
EXTRA_CATEGORIES = ("mud",)
"""Types beyond the paper's seven, unseen in training: the benchmark's courses
(`nauts_drake.world.courses`) use them to test ground whose physics no training terrain has."""


@dc.dataclass(frozen=True)
class TerrainType:
    name: str
    category: str
    """One of `CATEGORIES` or `EXTRA_CATEGORIES`."""
    friction: float
    """Ground's Coulomb friction coefficient (before combination with the tyre's)."""
    rolling_resistance: float
    """Rolling-resistance coefficient (force / normal load), dimensionless."""
    bump_amplitude: float
    """Largest |height| of the type's bumps, metres."""
    bump_wavelengths: tuple[float, float]
    """[shortest, longest] wavelength of the bumps, metres."""
    look: str
    """Texture of the ground (a name in `nauts_drake.world.textures.LOOKS`)."""
    training_scenario: str = ""
    """The training scenario (`diagrams/<name>.yaml`) that teaches this ground; "" for the
    unseen types, which no training scenario contains (tall grass, the unseen forest's)."""
    description: str = ""

    @property
    def in_training(self) -> bool:
        return bool(self.training_scenario)

    @property
    def color(self) -> tuple[float, float, float]:
        """Mean RGB of the look, in [0, 1]."""
        return MeanColor(self.look)

    @property
    def effective_friction(self) -> float:
        return EffectiveFriction(self.friction)


def EffectiveFriction(ground: float, tyre: float = TYRE_FRICTION) -> float:
    """Drake's combined Coulomb coefficient of a tyre on this ground."""
    return 2.0 * ground * tyre / (ground + tyre)


TERRAIN_TYPES: dict[str, TerrainType] = {t.name: t for t in (
    TerrainType("concrete", "concrete", friction=1.0, rolling_resistance=0.015,
                bump_amplitude=0.004, bump_wavelengths=(2.0, 6.0), look="concrete",
                training_scenario="concrete",
                description="light grey slabs with joints; grippy, hard, nearly flat"),
    TerrainType("short_grass", "short_grass", friction=0.7, rolling_resistance=0.05,
                bump_amplitude=0.03, bump_wavelengths=(1.0, 4.0), look="short_grass",
                training_scenario="short_grass",
                description="mown lawn: green, slightly soft, gentle bumps"),
    TerrainType("gravel", "gravel", friction=0.5, rolling_resistance=0.07,
                bump_amplitude=0.025, bump_wavelengths=(0.3, 0.9), look="gravel",
                training_scenario="gravel",
                description="grey pebbles: short, high-frequency bumps (needs a <= 0.1 m grid), "
                            "lower friction"),
    TerrainType("medium_rocks", "medium_rocks", friction=0.75, rolling_resistance=0.04,
                bump_amplitude=0.04, bump_wavelengths=(1.0, 3.0), look="medium_rocks",
                training_scenario="medium_rocks",
                description="brown dirt; scenarios scatter 10-20 cm rocks on it"),
    TerrainType("large_rocks", "large_rocks", friction=0.75, rolling_resistance=0.04,
                bump_amplitude=0.06, bump_wavelengths=(1.5, 5.0), look="large_rocks",
                training_scenario="large_rocks",
                description="dark stony dirt; scenarios scatter 20-35 cm rocks on it"),
    TerrainType("forest", "forest", friction=0.6, rolling_resistance=0.07,
                bump_amplitude=0.06, bump_wavelengths=(1.0, 5.0), look="forest",
                training_scenario="forest_train",
                description="training forest floor: dark soil and pine needles; trees, logs"),
    TerrainType("tall_grass", "tall_grass", friction=0.5, rolling_resistance=0.08,
                bump_amplitude=0.04, bump_wavelengths=(1.0, 4.0), look="tall_grass",
                description="ground under tall grass: straw, soft, a little slippery"),
    TerrainType("leaf_litter", "forest", friction=0.22, rolling_resistance=0.09,
                bump_amplitude=0.03, bump_wavelengths=(0.8, 3.0), look="leaf_litter",
                description="unseen forest: wet autumn leaves, slippery and soft"),
    TerrainType("wood_chips", "forest", friction=0.45, rolling_resistance=0.10,
                bump_amplitude=0.03, bump_wavelengths=(0.6, 2.0), look="wood_chips",
                description="unseen forest: a wood-chip trail, soft"),
    TerrainType("mud", "mud", friction=0.3, rolling_resistance=0.2,
                bump_amplitude=0.05, bump_wavelengths=(0.5, 2.0), look="mud",
                description="unseen, the benchmark's: wet clay with ruts; slippery (0.44 with "
                            "the tyres) and the softest ground (rolling resistance 0.2)"),
)}
"""Every terrain type, by name."""
if tuple(TERRAIN_TYPES) != TERRAIN_TYPE_NAMES:  # the schema's list and this table are one list
    raise ImportError(f"terrain types {tuple(TERRAIN_TYPES)} differ from the schema's "
                      f"TERRAIN_TYPE_NAMES {TERRAIN_TYPE_NAMES}")

TRAINING_TYPES = tuple(t.name for t in TERRAIN_TYPES.values() if t.in_training)
"""The ground types the training scenarios teach; every other type is *unseen* (tall_grass,
leaf_litter, wood_chips): the one list of them."""
TRAINING_SCENARIOS = tuple(dict.fromkeys(
    t.training_scenario for t in TERRAIN_TYPES.values() if t.in_training))
"""The training scenarios (diagram names), one per training ground, in the paper's order."""


def GetTerrainType(name: str) -> TerrainType:
    """The type called `name`; ValueError listing the known names otherwise."""
    found = TERRAIN_TYPES.get(name)
    if found is None:
        raise ValueError(f"unknown terrain type {name!r}; known types: "
                         + ", ".join(TERRAIN_TYPES))
    return found

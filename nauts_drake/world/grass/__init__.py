"""Tall grass: tufts that bend when the robot's hull pushes them and spring back.

**Design (bounded cost).** A jointed multibody stalk costs about 1.2 ms per simulated second
(benchmarks/terrain_rtf.py: 500 of them take the robot from RTF 7.4 to 1.2, 2000 to 0.07), and
a band that looks like tall grass needs thousands, so the grass is *not* part of the multibody
plant. Instead one `TallGrass` system owns every tuft of a field:

- *Bending.* Each tuft (several blades around one base) is a rod of height h hinged at its
  base, with a bend vector beta (world x/y components: tilt angle times tilt direction). A free
  tuft springs back as a damped oscillator (`natural_frequency`, `damping_ratio`, exact
  discretization). The robot's hull -- a box from the bumper to the rear, the width of the
  wheels, its underside at the chassis' height c above the tuft's base -- is a one-sided
  constraint: a tuft whose base is e metres inside the hull's leading face must lean forward by
  at least atan(e / c) (it passes under the front edge), capped at acos(c / h) (lying flat
  under the chassis), and stays flat until the hull has left it by h sin(acos(c / h)). Only the
  tufts near the robot or still moving are updated (vectorized numpy), every `update_period`.
- *Resistance.* A tuft the leading face pushes pushes back: its base moment M(theta) = k theta
  up to `yield_angle` (past it the blades buckle and M falls to a fifth, `BendingMoment`)
  over an effective lever of at least a third of its height, horizontally against the push,
  at the face's middle height. Tufts lying flat under the chassis carry no load (they lie
  under the wheels); lift is neglected (a probe that applied the normal force at the
  underside's edge pitched the robot's nose up by 30 degrees in a dense band). The sum is one
  `ExternallyAppliedSpatialForce` on base_link, held between updates.
- *Drawing (level of detail).* Once a camera renders the scene, every movable render object
  costs about 4 us per plant step (SceneGraph re-poses it in the renderer at every step;
  measured), and VTK about 35-60 us per object per frame. So resting grass is drawn as one
  merged mesh per `cell_size` cell, and a cell with a tuft that is bent, still moving, or
  within `wake_margin` of the hull is drawn instead tuft by tuft, from a fixed pool of
  `max_awake_tufts` tuft geometries (each a tuft's blade mesh, posed by its bend); when the
  pool is short, the nearest cells win and the others show their resting mesh. Hidden geometry
  is parked far below the terrain. The poses go out as a `FramePoseVector` to SceneGraph (this
  system is a geometry source); each update rewrites only the frames that changed (a
  generation counter per frame, checked against a sentinel frame in the output).

The camera (perception role) and recordings (illustration role) see the same tufts; recordings
get a third of the blades in a plain colour (a recording embeds every mesh and texture). The
tufts have no collision geometry: nothing but the hull model above touches them (rocks hidden
in the grass are ordinary rigid obstacles).

Measured costs and the return time are in docs/performance.md and docs/scenarios.md.

Frames: world W, z up; base_link B (x forward, y left). Units SI.

The package: `layout` (where tufts stand), `dynamics` (how a tuft bends, numpy), `drawing` (the
meshes), `system` (the `TallGrass` LeafSystem that joins them).
"""

from nauts_drake.world.grass.dynamics import HULL, BendingMoment, BendRotation, ReturnTime
from nauts_drake.world.grass.layout import GrassLayout, PlaceGrass
from nauts_drake.world.grass.system import TallGrass

__all__ = ["HULL", "BendingMoment", "BendRotation", "GrassLayout", "PlaceGrass", "ReturnTime",
           "TallGrass"]

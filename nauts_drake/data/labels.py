"""Labels computed from recorded episodes: the collision label of the event models.

The collector labels each sample with `FootprintTouches` (the footprint against the world's
obstacles as discs in the plane); `EpisodeCollisions` recomputes the label of a recorded shard
from its `spec_yaml` (the obstacles re-placed by `nauts_drake.world.world.PatchworkObstacles`,
no plant), so that another label (BADGR's `front`) needs no new collection.
"""

from __future__ import annotations

import math

import numpy as np

from nauts_drake.data.shards import Shard

COLLISION_CLEARANCE = 0.05
"""A footprint within this distance (m) of an obstacle counts as a collision."""

COLLIDING_ROCK_HEIGHT = 0.12
"""Rocks at least this tall above the ground (m) count as obstacles for the collision label."""

FOOTPRINT = (0.495, 0.335)
"""Half length and half width of the Husky's footprint (bumpers, wheels), metres."""

FRONT_ZONE = 0.1
"""A front contact (BADGR's `front` collision label) has the obstacle's centre at most this far
behind the footprint's front edge (m): the bumper and the front wheels' leading half."""


def FootprintTouches(obstacles, planar: np.ndarray, front_only: bool = False) -> np.ndarray:
    """(S,) whether the footprint at each [x, y, yaw] is within COLLISION_CLEARANCE of a tree,
    a log or a rock taller than COLLIDING_ROCK_HEIGHT (discs in the plane). `front_only`: only
    contacts at the front (the obstacle's centre ahead of the footprint's front edge less
    FRONT_ZONE): what the forward camera sees coming, not a trunk brushed by the flank or a rock
    under the body."""
    discs = [(t.position[0], t.position[1], t.radius) for t in obstacles.trees]
    for log in obstacles.logs:
        c, s = math.cos(log.yaw), math.sin(log.yaw)
        for u in np.linspace(-log.length / 2, log.length / 2, max(2, int(log.length / 0.1))):
            discs.append((log.center[0] + c * u, log.center[1] + s * u, log.radius))
    discs += [(r.center[0], r.center[1], max(r.semi_axes[0], r.semi_axes[1]))
              for r in obstacles.rocks if r.height_above_ground >= COLLIDING_ROCK_HEIGHT]
    if not discs or len(planar) == 0:
        return np.zeros(len(planar), bool)
    d = np.asarray(discs)  # (D, 3)
    dx = d[None, :, 0] - planar[:, None, 0]
    dy = d[None, :, 1] - planar[:, None, 1]
    c, s = np.cos(planar[:, 2])[:, None], np.sin(planar[:, 2])[:, None]
    ahead, beside = c * dx + s * dy, -s * dx + c * dy  # disc centre in the body frame
    gap = np.hypot(np.maximum(np.abs(ahead) - FOOTPRINT[0], 0.0),
                   np.maximum(np.abs(beside) - FOOTPRINT[1], 0.0))
    touching = gap - d[None, :, 2] <= COLLISION_CLEARANCE
    if front_only:
        touching &= ahead >= FOOTPRINT[0] - FRONT_ZONE
    return np.any(touching, axis=1)


def EpisodeCollisions(shard: Shard, front_only: bool) -> np.ndarray:
    """A recorded episode's collision label recomputed from its spec (the world rebuilt from the
    shard's `spec_yaml`, without a plant) and its true poses."""
    from pydrake.common.yaml import yaml_load_typed

    from nauts_drake.spec.diagram import DiagramSpec
    from nauts_drake.world.world import PatchworkObstacles

    spec = yaml_load_typed(schema=DiagramSpec, data=shard.meta.spec_yaml)
    if "keep_clear_mode" not in shard.meta.spec_yaml and hasattr(spec.scenario.terrain,
                                                                  "keep_clear_mode"):
        # written before the field existed (every field is dumped): its world was re-drawn
        spec.scenario.terrain.keep_clear_mode = "redraw"
    planar = shard.arrays["true_pose"][:, [0, 1, 5]].astype(np.float64)
    return FootprintTouches(PatchworkObstacles(spec.scenario), planar, front_only)

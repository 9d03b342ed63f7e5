"""The `TallGrass` system: one field's tufts bent by the hull, the force they push back with, and
their drawing (level of detail); the design is in `nauts_drake.world.grass`.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    IllustrationProperties,
    Mesh,
    PerceptionProperties,
    SceneGraph,
    SourceId,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem
from scipy.linalg import expm

from nauts_drake.signals import HUSKY_STATE, HUSKY_STATE_SIZE
from nauts_drake.world.grass.drawing import (
    GRASS_MATERIAL,
    HIDE_Z,
    ILLUSTRATION_BLADES,
    BladeColors,
    FewerBlades,
    TuftMesh,
)
from nauts_drake.world.grass.dynamics import (
    HULL,
    REST_ANGLE,
    BendRotation,
    BinIndex,
    HullConstraint,
    HullWrench,
    QuatToMatrix,
    YawMatrices,
)
from nauts_drake.world.grass.layout import VARIANTS, GrassLayout
from nauts_drake.world.meshes import ObjBuilder, WorldCacheDir, WriteObj
from nauts_drake.world.patchwork import Rng


class TallGrass(LeafSystem):
    """One field of tall grass: tuft bending, the force it puts on the robot, and its drawing.

    Input `husky_state` (21): the Husky instance's state (see `nauts_drake.world.ground_truth`).

    Outputs
    - `spatial_forces`: list with one `ExternallyAppliedSpatialForce` on base_link (the grass
      pushing back), for the plant's applied-spatial-force input; held between updates.
    - `geometry_pose`: `FramePoseVector` of this geometry source's frames, for SceneGraph.

    Call `SetRobotBody(index)` before simulating (the base_link's BodyIndex).
    """

    def __init__(self, layout: GrassLayout, scene_graph: SceneGraph, cache_dir=None,
                 seed: int = 0, name: str = "tall_grass"):
        super().__init__()
        self.layout = layout
        cfg = layout.config
        if not 0.0 < cfg.damping_ratio < 1.0 or cfg.natural_frequency <= 0:
            raise ValueError("grass needs 0 < damping_ratio < 1 and natural_frequency > 0")
        self._cfg = cfg
        n, C = len(layout), len(layout.cell_center)
        self._n, self._C = n, C
        self._dt = cfg.update_period
        self._k, self._yield = cfg.stiffness, cfg.yield_angle
        self._h = layout.height
        self._robot_body: BodyIndex | None = None
        w, z = cfg.natural_frequency, cfg.damping_ratio
        self._Phi = expm(np.array([[0.0, 1.0], [-w * w, -2 * z * w]]) * self._dt)
        self._bins = BinIndex(layout.base[:, :2], 1.0)
        self._reach = np.sqrt(max(HULL.front, -HULL.rear) ** 2 + HULL.half_width ** 2) \
            + float(np.max(self._h, initial=0.0)) + cfg.tuft_radius + cfg.wake_margin + 0.2

        # --- Geometry: merged cells, the pool of individual tufts, one sentinel frame.
        directory = WorldCacheDir(cache_dir, "grass")
        rng = Rng(seed, "grass", 100)
        tufts = [TuftMesh(cfg, float(h), rng) for h in layout.variant_height]
        self.source_id: SourceId = scene_graph.RegisterSource(name)
        self._cell_frames, self._slot_frames = [], []
        self._members = [np.nonzero(layout.cell == c)[0] for c in range(C)]
        self._cell_variants = np.array([np.bincount(layout.variant[m], minlength=VARIANTS)
                                        for m in self._members]).reshape(C, VARIANTS)
        # Recordings get a third of the blades (they embed every mesh; the camera gets all).
        light = [FewerBlades(t, ILLUSTRATION_BLADES) for t in tufts]
        for c in range(C):
            frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame(f"{name}_cell_{c}"))
            origin = np.append(layout.cell_center[c], 0.0)
            for role, meshes in (("perception", tufts), ("illustration", light)):
                mesh = ObjBuilder()
                for i in self._members[c]:
                    v, f, normals, uv = meshes[layout.variant[i]]
                    R = YawMatrices(layout.yaw[i])
                    mesh.Add(GRASS_MATERIAL, v @ R.T + layout.base[i] - origin, f,
                             normals @ R.T, uv)
                self._Register(scene_graph, frame, WriteObj(mesh, "grass_cell", directory,
                                                            BladeColors(role)),
                               f"{name}_cell_{c}_{role}", role)
            self._cell_frames.append(frame)
        variant_files = []
        for k in range(VARIANTS):
            files = {}
            for role, meshes in (("perception", tufts), ("illustration", light)):
                mesh = ObjBuilder()
                mesh.Add(GRASS_MATERIAL, *meshes[k])
                files[role] = WriteObj(mesh, "grass_tuft", directory, BladeColors(role))
            variant_files.append(files)
        self._per_variant = int(np.ceil(max(cfg.max_awake_tufts, 0) / VARIANTS))
        self._slot_variant = np.repeat(np.arange(VARIANTS), self._per_variant)
        for j, k in enumerate(self._slot_variant):
            frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame(f"{name}_slot_{j}"))
            for role, path in variant_files[k].items():
                self._Register(scene_graph, frame, path, f"{name}_slot_{j}_{role}", role)
            self._slot_frames.append(frame)
        self._K = len(self._slot_frames)
        self._sentinel = scene_graph.RegisterFrame(self.source_id,
                                                   GeometryFrame(f"{name}_generation"))
        self._frames = self._cell_frames + self._slot_frames

        # --- State: one vector (see _Slices).
        self._s = _Slices(n, self._K, C)
        x0 = np.zeros(self._s.size)
        x0[self._s.slot] = -1.0
        x0[self._s.direction] = 1.0
        self._state = self.DeclareDiscreteState(x0)
        self._husky = self.DeclareVectorInputPort(HUSKY_STATE, HUSKY_STATE_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._Update)
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._CalcForces, prerequisites_of_calc={self.xd_ticket()})
        model = FramePoseVector()
        for X, frame in zip(self._Poses(x0, np.arange(len(self._frames))), self._frames,
                            strict=True):
            model.set_value(frame, X)
        model.set_value(self._sentinel, RigidTransform([0.0, 0.0, 0.0]))
        self.DeclareAbstractOutputPort("geometry_pose", lambda: AbstractValue.Make(model),
                                       self._CalcPoses, prerequisites_of_calc={self.xd_ticket()})

    def _Register(self, scene_graph: SceneGraph, frame, path, name: str, role: str) -> None:
        instance = GeometryInstance(RigidTransform(), Mesh(str(path)), name)
        if role == "perception":
            instance.set_perception_properties(PerceptionProperties())
        else:
            instance.set_illustration_properties(IllustrationProperties())
        scene_graph.RegisterGeometry(self.source_id, frame, instance)

    # --- Public helpers -----------------------------------------------------------------------

    def SetRobotBody(self, body_index: BodyIndex) -> None:
        """The body the grass pushes on (the Husky's base_link)."""
        self._robot_body = body_index

    def Deflections(self, context: Context) -> np.ndarray:
        """|beta| of every tuft (rad) in this system's context."""
        beta = self._Beta(context.get_discrete_state(self._state).get_value())
        return np.linalg.norm(beta, axis=1)

    def Force(self, context: Context) -> np.ndarray:
        """[torque (3), force (3)] the grass applies to base_link, world frame, about its
        origin (N*m, N)."""
        return context.get_discrete_state(self._state).get_value()[self._s.wrench].copy()

    def Held(self, context: Context) -> np.ndarray:
        """Whether the hull holds each tuft bent (as of the last update)."""
        return context.get_discrete_state(self._state).get_value()[self._s.held] > 0.5

    def AwakeTufts(self, context: Context) -> np.ndarray:
        """Indices of the tufts currently drawn individually."""
        slot = context.get_discrete_state(self._state).get_value()[self._s.slot]
        return np.sort(slot[slot >= 0].astype(int))

    @property
    def num_tufts(self) -> int:
        return self._n

    @property
    def num_render_objects(self) -> int:
        return len(self._frames)

    # --- Update -------------------------------------------------------------------------------

    def _Beta(self, x: np.ndarray) -> np.ndarray:
        return x[self._s.beta].reshape(-1, 2)

    def _Update(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = context.get_discrete_state(self._state).get_value().copy()
        s = self._s
        beta = x[s.beta].reshape(-1, 2)
        rate = x[s.rate].reshape(-1, 2)
        q = self._husky.Eval(context)
        R_WB = QuatToMatrix(q[:4] / np.linalg.norm(q[:4]))
        p_WB = q[4:7]
        v_forward = float(R_WB[:, 0] @ q[14:17])
        direction = x[s.direction][0]
        if abs(v_forward) > 0.02:
            direction = 1.0 if v_forward > 0 else -1.0
        x[s.direction] = direction

        near = self._bins.Query(p_WB[:2], self._reach)
        moving = np.nonzero(np.any(beta != 0, axis=1) | np.any(rate != 0, axis=1))[0]
        active = np.union1d(near, moving)
        wrench = np.zeros(6)
        changed = np.zeros(0, int)
        imminent = np.zeros(0, int)
        if len(active):
            b0, r0 = beta[active], rate[active]
            # Free spring-back (exact for the linear oscillator), then the hull constraint.
            b = self._Phi[0, 0] * b0 + self._Phi[0, 1] * r0
            r = self._Phi[1, 0] * b0 + self._Phi[1, 1] * r0
            theta_req, u, lever, held, close, contact_B = HullConstraint(
                self.layout.base[active], self._h[active], self._cfg, R_WB, p_WB, direction)
            proj = np.einsum("ij,ij->i", b, u)
            lacking = held & (proj < theta_req)
            b[lacking] += (theta_req[lacking] - proj[lacking])[:, None] * u[lacking]
            r_proj = np.einsum("ij,ij->i", r, u)
            fix = lacking & (r_proj < 0)
            r[fix] -= r_proj[fix][:, None] * u[fix]
            norm = np.linalg.norm(b, axis=1)
            over = norm > np.pi / 2
            b[over] *= (np.pi / 2 / norm[over])[:, None]
            rest = ((np.linalg.norm(b, axis=1) < REST_ANGLE)
                    & (np.linalg.norm(r, axis=1) < REST_ANGLE) & ~held)
            b[rest], r[rest] = 0.0, 0.0
            beta[active], rate[active] = b, r
            changed = active[np.any(b != b0, axis=1)]
            imminent = active[close]
            pushing = held & (lever > 0)
            wrench = HullWrench(theta_req[pushing], u[pushing], lever[pushing],
                                contact_B[pushing], R_WB, self._k, self._yield)
        x[s.beta] = beta.ravel()
        x[s.rate] = rate.ravel()
        x[s.wrench] = wrench
        x[s.held] = 0.0
        if len(active):
            x[s.held.start + active[held]] = 1.0
        self._UpdateDrawing(x, p_WB, changed, imminent)
        discrete_state.set_value(self._state, x)

    # --- Level of detail ----------------------------------------------------------------------

    def _UpdateDrawing(self, x: np.ndarray, p_WB: np.ndarray, changed: np.ndarray,
                       imminent: np.ndarray) -> None:
        """Wakes and sleeps cells, assigns pool slots, and stamps the generation of every frame
        whose pose changes."""
        s = self._s
        generation = x[s.generation][0] + 1.0
        frame_gen = x[s.frame_gen]
        slot = x[s.slot].astype(int)
        awake = x[s.awake] > 0.5
        beta = x[s.beta].reshape(-1, 2)
        rate = x[s.rate].reshape(-1, 2)
        half = max(self._cfg.cell_size, 0.5) / 2
        d = np.hypot(np.maximum(np.abs(self.layout.cell_center[:, 0] - p_WB[0]) - half, 0),
                     np.maximum(np.abs(self.layout.cell_center[:, 1] - p_WB[1]) - half, 0))
        wanted = np.zeros(self._C, bool)
        moving = np.any(beta != 0, axis=1) | np.any(rate != 0, axis=1)
        wanted[self.layout.cell[moving]] = True
        wanted[self.layout.cell[imminent]] = True
        # The cells to draw tuft by tuft: wanted ones, nearest first, while the pool lasts.
        target = np.zeros(self._C, bool)
        left = np.full(VARIANTS, self._per_variant)
        for c in np.nonzero(wanted)[0][np.argsort(d[wanted])]:
            need = self._cell_variants[c]
            if np.all(need <= left):
                target[c] = True
                left -= need
        tuft_slot = np.full(self._n, -1)
        tuft_slot[slot[slot >= 0]] = np.nonzero(slot >= 0)[0]
        for c in np.nonzero(awake & ~target)[0]:  # back to the merged mesh
            members = self._members[c]
            freed = tuft_slot[members]
            freed = freed[freed >= 0]
            slot[freed] = -1
            frame_gen[self._C + freed] = generation
            tuft_slot[members] = -1
            frame_gen[c] = generation
        free = [list(np.nonzero((slot < 0) & (self._slot_variant == k))[0][::-1])
                for k in range(VARIANTS)]
        for c in np.nonzero(target & ~awake)[0]:  # from the merged mesh to single tufts
            for i in self._members[c]:
                j = free[self.layout.variant[i]].pop()
                slot[j] = i
                tuft_slot[i] = j
                frame_gen[self._C + j] = generation
            frame_gen[c] = generation
        awake = target
        # Drawn tufts that moved.
        if len(changed):
            moved = tuft_slot[changed]
            frame_gen[self._C + moved[moved >= 0]] = generation
        x[s.slot] = slot
        x[s.awake] = awake
        x[s.frame_gen] = frame_gen
        x[s.generation] = generation

    def _Poses(self, x: np.ndarray, frames: np.ndarray) -> list[RigidTransform]:
        """Poses of the frames (indices into cells then slots) in state `x`."""
        s = self._s
        frames = np.asarray(frames, int)
        p = np.zeros((len(frames), 3))
        R = np.tile(np.eye(3), (len(frames), 1, 1))
        cells = frames < self._C
        cell_idx = frames[cells]
        p[cells, :2] = self.layout.cell_center[cell_idx]
        p[cells, 2] = np.where(x[s.awake][cell_idx] > 0.5, HIDE_Z, 0.0)
        tuft = x[s.slot].astype(int)[frames[~cells] - self._C]
        slot_p = np.tile([0.0, 0.0, HIDE_Z], (len(tuft), 1))
        slot_R = np.tile(np.eye(3), (len(tuft), 1, 1))
        used = tuft >= 0
        if np.any(used):
            i = tuft[used]
            beta = x[s.beta].reshape(-1, 2)[i]
            slot_R[used] = BendRotation(beta) @ YawMatrices(self.layout.yaw[i])
            slot_p[used] = self.layout.base[i]
        p[~cells], R[~cells] = slot_p, slot_R
        return [RigidTransform(RotationMatrix(Rk), pk) for Rk, pk in zip(R, p, strict=True)]

    def _CalcPoses(self, context: Context, output: AbstractValue) -> None:
        x = context.get_discrete_state(self._state).get_value()
        poses: FramePoseVector = output.get_mutable_value()
        generation = x[self._s.generation][0]
        written = (poses.value(self._sentinel).translation()[0]
                   if poses.has_id(self._sentinel) else -1.0)
        frame_gen = x[self._s.frame_gen]
        if written < 0 or written > generation:
            frames = np.arange(len(self._frames))
        else:
            frames = np.nonzero(frame_gen > written)[0]
        for f, X in zip(frames, self._Poses(x, frames), strict=True):
            poses.set_value(self._frames[f], X)
        poses.set_value(self._sentinel, RigidTransform([generation, 0.0, 0.0]))

    def _CalcForces(self, context: Context, output: AbstractValue) -> None:
        if self._robot_body is None:
            raise RuntimeError("TallGrass.SetRobotBody() was not called")
        wrench = context.get_discrete_state(self._state).get_value()[self._s.wrench]
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._robot_body
        force.p_BoBq_B = np.zeros(3)
        force.F_Bq_W = SpatialForce(wrench[:3], wrench[3:])
        output.set_value([force])


@dc.dataclass(frozen=True)
class _Slices:
    """Layout of the grass state vector: bends (2N), bend rates (2N), slot -> tuft (K, -1
    free), cell awake flags (C), frame generations (C + K), generation (1), push direction
    (1, +1 forward / -1 backward), wrench on the robot (6), held by the hull flags (N)."""

    n: int
    k: int
    c: int

    @property
    def beta(self) -> slice:
        return slice(0, 2 * self.n)

    @property
    def rate(self) -> slice:
        return slice(2 * self.n, 4 * self.n)

    @property
    def slot(self) -> slice:
        return slice(4 * self.n, 4 * self.n + self.k)

    @property
    def awake(self) -> slice:
        start = 4 * self.n + self.k
        return slice(start, start + self.c)

    @property
    def frame_gen(self) -> slice:
        start = 4 * self.n + self.k + self.c
        return slice(start, start + self.c + self.k)

    @property
    def generation(self) -> slice:
        start = 4 * self.n + 2 * (self.k + self.c)
        return slice(start, start + 1)

    @property
    def direction(self) -> slice:
        start = 4 * self.n + 2 * (self.k + self.c) + 1
        return slice(start, start + 1)

    @property
    def wrench(self) -> slice:
        start = 4 * self.n + 2 * (self.k + self.c) + 2
        return slice(start, start + 6)

    @property
    def held(self) -> slice:
        start = 4 * self.n + 2 * (self.k + self.c) + 8
        return slice(start, start + self.n)

    @property
    def size(self) -> int:
        return 5 * self.n + 2 * (self.k + self.c) + 8

"""Tall grass: tufts bend under the hull and spring back within the documented time, the robot
pushes through a band, a rock hidden in grass is invisible to the camera yet stops or lifts
the robot, and the drawing's level of detail stays within its pool.

Documented bound (docs/scenarios.md): a released tuft is back within 0.1 rad of upright within
`ReturnTime` (0.72 s with the defaults: 4 rad/s, damping ratio 0.7).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from pydrake.geometry import FramePoseVector, SceneGraph
from pydrake.systems.analysis import Simulator

from nauts_drake.diagram import BuildDiagram
from nauts_drake.run import Simulate
from nauts_drake.sensors.camera import CameraPose
from nauts_drake.spec.controllers import ScriptedTwist, TwistSegment
from nauts_drake.spec.diagram import DiagramSpec
from nauts_drake.spec.estimation import GroundTruthState
from nauts_drake.spec.sensors import CameraConfig, SensorsConfig
from nauts_drake.spec.world import (
    PatchworkTerrain,
    RockField,
    ScenarioConfig,
    TallGrassField,
    TerrainPatch,
)
from nauts_drake.world.grass import (
    HULL,
    BendingMoment,
    BendRotation,
    PlaceGrass,
    ReturnTime,
    TallGrass,
)
from nauts_drake.world.husky import HUSKY
from nauts_drake.world.patchwork import MakeTerrainMap
from nauts_drake.world.views import WorldViewer

BAND_X = (5.0, 8.0)
BAND = PatchworkTerrain(
    size_x=20.0, size_y=8.0, center=[7.0, 0.0], resolution=0.25, base="short_grass",
    patches=[TerrainPatch(type="tall_grass", center=[sum(BAND_X) / 2, 0.0],
                          size=[BAND_X[1] - BAND_X[0], 8.0])],
    grass=[TallGrassField()])
FIELD = BAND.grass[0]


def _spec(terrain: PatchworkTerrain, start, segments, seed: int = 3) -> DiagramSpec:
    return DiagramSpec(
        scenario=ScenarioConfig(terrain=terrain, start=list(start), goal=[100.0, 0.0],
                                time_limit=60.0, seed=seed),
        controller=ScriptedTwist(segments=segments), estimator=GroundTruthState(),
        sensors=SensorsConfig(camera=CameraConfig(enabled=False)))


# --- Pieces -------------------------------------------------------------------------------------


def test_bend_rotation_tilts_up_towards_beta():
    beta = np.array([[0.3, 0.0], [0.0, -0.7], [0.5, 0.5]])
    R = BendRotation(beta)
    for Rk, b in zip(R, beta, strict=True):
        assert np.allclose(Rk @ Rk.T, np.eye(3), atol=1e-12)
        tip = Rk @ [0.0, 0.0, 1.0]
        theta = np.linalg.norm(b)
        assert tip[2] == pytest.approx(np.cos(theta))
        assert tip[:2] == pytest.approx(np.sin(theta) * b / theta)
    assert np.allclose(BendRotation(np.zeros((1, 2)))[0], np.eye(3))


def test_bending_moment_yields_then_buckles():
    m = BendingMoment(np.array([0.0, 0.25, 0.5, 0.75, 1.0, 1.5]), 60.0, 0.5)
    assert m == pytest.approx([0.0, 15.0, 30.0, 18.0, 6.0, 6.0])


def test_return_time_is_what_the_dynamics_give():
    t_return = ReturnTime(FIELD)
    assert 0.5 < t_return < 1.0
    tmap = MakeTerrainMap(BAND, 3)
    layout = PlaceGrass(FIELD, 0, tmap, 3, [])
    system = TallGrass(layout, SceneGraph())
    system.SetRobotBody(0)
    context = system.CreateDefaultContext()
    far = np.zeros(21)
    far[0], far[4], far[6] = 1.0, -50.0, HUSKY.axle_height  # robot far away, at rest
    system.get_input_port().FixValue(context, far)
    x = context.get_discrete_state_vector().get_value().copy()
    x[0] = np.pi / 2  # tuft 0 flat along +x, released
    context.SetDiscreteState(x)
    t = 0.0
    while system.Deflections(context)[0] >= 0.1 or t < 0.2:
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context).get_vector()
                                 .get_value())
        t += FIELD.update_period
        assert t < 5.0
    assert t <= t_return + 1e-9
    for _ in range(200):  # settles for good: every frame back on its merged cell
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context).get_vector()
                                 .get_value())
    assert np.all(system.Deflections(context) == 0.0)
    assert len(system.AwakeTufts(context)) == 0
    poses = system.GetOutputPort("geometry_pose").Eval(context)
    assert isinstance(poses, FramePoseVector)


def test_hull_bends_tufts_ahead_and_under_it_only():
    """A robot standing over the band: tufts under its hull lean forward, ones beside it do not;
    the push direction follows the motion; the force opposes it."""
    tmap = MakeTerrainMap(BAND, 3)
    dense = dc.replace(FIELD, density=10.0)
    layout = PlaceGrass(dense, 0, tmap, 3, [])
    system = TallGrass(layout, SceneGraph())
    system.SetRobotBody(0)
    context = system.CreateDefaultContext()
    state = np.zeros(21)
    x_robot = 6.0
    state[0], state[4] = 1.0, x_robot
    state[6] = tmap.field.height(x_robot, 0.0) + HUSKY.axle_height
    state[14] = 0.8  # moving forward
    system.get_input_port().FixValue(context, state)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context).get_vector()
                             .get_value())
    bend = system.Deflections(context)
    dx = layout.base[:, 0] - x_robot
    dy = np.abs(layout.base[:, 1])
    under = (dx > HULL.rear + 0.1) & (dx < HULL.front - 0.3) & (dy < HULL.half_width - 0.05)
    beside = dy > HULL.half_width + FIELD.tuft_radius + 0.2
    assert np.count_nonzero(under) >= 3
    assert np.all(bend[under] > 0.5)
    assert np.all(bend[beside] == 0.0)
    beta = context.get_discrete_state_vector().get_value()[:2 * len(layout)].reshape(-1, 2)
    assert np.all(beta[under, 0] > 0)  # leaning forward (+x)
    force = system.Force(context)[3:]
    assert force[0] < 0 and abs(force[2]) < 1e-9
    assert len(system.AwakeTufts(context)) <= dense.max_awake_tufts


# --- End to end ---------------------------------------------------------------------------------


@pytest.mark.slow
def test_husky_pushes_through_a_grass_band_and_the_grass_springs_back():
    spec = _spec(BAND, [0.0, 0.0, 0.0], [TwistSegment(16.0, 0.8, 0.0)])
    built = BuildDiagram(spec)
    grass = built.world.grass[0]
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.SetInitialState(context)
    grass_context = grass.GetMyContextFromRoot(context)
    times, bends, held, xs, forces, awake = [], [], [], [], [], []
    for t in np.arange(0.05, 16.0, 0.05):
        simulator.AdvanceTo(t)
        pose = built.true_pose.get_output_port().Eval(built.true_pose.GetMyContextFromRoot(
            context))
        times.append(t)
        xs.append(pose[0])
        bends.append(grass.Deflections(grass_context))
        held.append(grass.Held(grass_context))
        forces.append(grass.Force(grass_context)[3])
        awake.append(len(grass.AwakeTufts(grass_context)))
    times, xs, bends, held, forces = map(np.asarray, (times, xs, bends, held, forces))
    base = built.world.grass_layouts[0].base
    path = np.abs(base[:, 1]) < 0.25
    aside = np.abs(base[:, 1]) > 1.3
    assert np.count_nonzero(path) >= 4
    # Stalks in the path deflect while the robot passes (lie nearly flat under it)...
    assert np.all(bends[:, path].max(axis=0) > 1.0)
    assert np.all(bends[:, aside].max(axis=0) == 0.0)
    # ... and are back within 0.1 rad of upright within the documented time of release
    # (plus one sample and one grass update).
    limit = ReturnTime(FIELD) + 0.05 + FIELD.update_period
    for k in np.nonzero(path)[0]:
        released = np.nonzero(held[:, k])[0][-1] + 1
        back = released + np.nonzero(bends[released:, k] < 0.1)[0][0]
        assert times[back] - times[released - 1] <= limit, (k, times[back] - times[released])
    assert np.all(bends[-1] == 0.0)
    assert awake[-1] == 0 and max(awake) <= FIELD.max_awake_tufts
    # The robot got through, slowed by the grass's push.
    assert xs[-1] > BAND_X[1] + 2.0
    inside = (xs > BAND_X[0] + 0.5) & (xs < BAND_X[1] - 0.5)
    speed = np.diff(xs)[inside[1:]] / 0.05
    assert 0.35 < speed.mean() < 0.8
    assert 10.0 < -forces[inside].mean() < 150.0


HIDDEN = PatchworkTerrain(
    size_x=16.0, size_y=10.0, center=[6.0, 0.0], resolution=0.2, base="short_grass",
    keep_clear=0.0,
    patches=[TerrainPatch(type="tall_grass", center=[6.0, 0.0], size=[5.0, 6.0])],
    rocks=[RockField(ground="tall_grass", density=1 / 30, diameter=[0.34, 0.36], buried=0.3,
                     inset=2.0)],
    grass=[TallGrassField()])


def _hidden_rock_and_start(seed: int = 2):
    viewer = WorldViewer(ScenarioConfig(terrain=HIDDEN, start=[0, 0, 0], goal=[20, 0],
                                        seed=seed), CameraPose(CameraConfig()))
    (rock,) = viewer.world.obstacles.rocks
    x, y = rock.center[:2]
    start = (2.3, y, 0.0)
    return rock, start


def _camera_frame(terrain: PatchworkTerrain, start, seed: int = 2) -> np.ndarray:
    camera = CameraConfig()
    viewer = WorldViewer(ScenarioConfig(terrain=terrain, start=list(start), goal=[20, 0],
                                        seed=seed), CameraPose(camera), camera.width,
                         camera.height, camera.fov_y)
    viewer.PlaceRobot(*start)
    return viewer.RobotImage().astype(int)


def _changed_pixels(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.sum(np.max(np.abs(a - b), axis=2) > 24))


def test_rock_hidden_in_grass_is_absent_from_the_camera_image():
    """Renders of the real 64 x 48 camera with and without the rock agree; with the grass
    removed the same rock shows (over seeds 1-8, 4 of 111 rock pixels leaked through >= 2 m of
    grass; seed 2: none)."""
    rock, start = _hidden_rock_and_start()
    assert rock.height_above_ground > 0.15
    assert rock.center[0] - start[0] > 3.0  # well inside the band, ahead
    hidden = _changed_pixels(_camera_frame(HIDDEN, start),
                             _camera_frame(dc.replace(HIDDEN, rocks=[]), start))
    bare = dc.replace(HIDDEN, grass=[])
    shown = _changed_pixels(_camera_frame(bare, start),
                            _camera_frame(dc.replace(bare, rocks=[]), start))
    assert shown >= 8  # control: without grass the rock is plainly in view
    assert hidden <= 0.15 * shown


@pytest.mark.slow
def test_hidden_rock_stops_or_lifts_the_robot():
    rock, start = _hidden_rock_and_start()
    drive = [TwistSegment(12.0, 0.6, 0.0)]
    hit = Simulate(_spec(HIDDEN, start, drive, seed=2))
    clear = Simulate(_spec(dc.replace(HIDDEN, rocks=[]), start, drive, seed=2))
    pose, free_pose = hit.logs["true_pose"], clear.logs["true_pose"]
    assert free_pose[-1, 0] > rock.center[0] + 1.0  # without the rock it drives on
    stopped = pose[-1, 0] < rock.center[0]
    lifted = (np.max(pose[:, 2]) - np.max(free_pose[:, 2]) > 0.05
              or np.max(np.abs(pose[:, 4])) > np.max(np.abs(free_pose[:, 4])) + 0.1)
    assert stopped or lifted

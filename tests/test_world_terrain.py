"""Terrain types and patchwork terrain: looks tell the types apart, `terrain_type_at` agrees
with the geometry registered, and the seed alone decides the world."""

from __future__ import annotations

import dataclasses as dc
import itertools
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from nauts_drake.spec.world import (
    PatchworkTerrain,
    RockField,
    ScenarioConfig,
    TallGrassField,
    TerrainPatch,
    TreeField,
)
from nauts_drake.world.husky import AddHusky
from nauts_drake.world.meshes import ObjBuilder, VertexNormals
from nauts_drake.world.patchwork import MakeTerrainMap, TypeCollisionMesh, TypeCollisionObj
from nauts_drake.world.terrain_types import (
    CATEGORIES,
    TERRAIN_TYPES,
    TRAINING_SCENARIOS,
    EffectiveFriction,
)
from nauts_drake.world.textures import LOOKS, MakeTexture
from nauts_drake.world.world import AddWorld, ConnectWorld

REPO = Path(__file__).resolve().parents[1]

MIXED = PatchworkTerrain(
    size_x=16.0, size_y=10.0, center=[6.0, 0.0], resolution=0.25, base="short_grass",
    patches=[
        TerrainPatch(type="gravel", center=[3.0, 2.0], size=[4.0, 3.0], edge_noise=0.3),
        TerrainPatch(type="tall_grass", center=[9.0, -1.0], size=[3.0, 6.0], yaw=0.3,
                     center_jitter=[0.5, 0.5]),
        TerrainPatch(type="leaf_litter", shape="ellipse", center=[6.0, 3.0], size=[3.0, 2.0],
                     count=2, center_jitter=[3.0, 1.0]),
        TerrainPatch(type="medium_rocks", center=[12.0, 3.0], size=[3.0, 3.0]),
        TerrainPatch(type="forest", center=[2.0, -3.0], size=[3.0, 3.0]),
    ],
    rocks=[RockField(ground="medium_rocks", density=1.0, diameter=[0.1, 0.2])],
    trees=[TreeField(ground="forest", density=0.3, min_spacing=1.0)],
    grass=[TallGrassField(density=2.0)],
)
SCENARIO = ScenarioConfig(terrain=MIXED, start=[0.0, 0.0, 0.0], goal=[12.0, 0.0], seed=5)


def _build(scenario: ScenarioConfig):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=0.005, discrete_contact_approximation="sap"), builder)
    world = AddWorld(builder, plant, scene_graph, scenario)
    husky = AddHusky(plant)
    plant.Finalize()
    ConnectWorld(builder, world, plant, husky)
    diagram = builder.Build()
    return world, plant, scene_graph, diagram


def _parse_obj(text: str):
    verts, faces = [], []
    for line in text.splitlines():
        if line.startswith("v "):
            verts.append([float(v) for v in line.split()[1:4]])
        elif line.startswith("f "):
            faces.append([int(tok.split("/")[0]) - 1 for tok in line.split()[1:]])
    return np.array(verts), np.array(faces)


def test_the_seven_paper_types_are_all_there():
    assert {t.category for t in TERRAIN_TYPES.values()} == set(CATEGORIES) | {"mud"}
    for t in TERRAIN_TYPES.values():
        assert t.look in LOOKS
        assert 0 < t.friction <= 1.0 and t.rolling_resistance >= 0
    unseen = {t.name for t in TERRAIN_TYPES.values() if not t.in_training}
    assert unseen == {"tall_grass", "leaf_litter", "wood_chips", "mud"}
    assert TRAINING_SCENARIOS == ("concrete", "short_grass", "gravel", "medium_rocks",
                                  "large_rocks", "forest_train")
    assert all((REPO / "diagrams" / f"{name}.yaml").exists() for name in TRAINING_SCENARIOS)
    # Slippery and grippy grounds as the docs say (effective = combined with the tyre).
    assert EffectiveFriction(TERRAIN_TYPES["leaf_litter"].friction) < 0.4
    assert EffectiveFriction(TERRAIN_TYPES["concrete"].friction) > 0.85
    assert TERRAIN_TYPES["gravel"].friction < TERRAIN_TYPES["short_grass"].friction


def test_looks_tell_the_types_apart():
    """Mean colour or grain (pixel spread) of every two ground looks differ clearly."""
    stats = {}
    for name, t in TERRAIN_TYPES.items():
        image = MakeTexture(t.look).astype(float) / 255
        stats[name] = (image.reshape(-1, 3).mean(axis=0), image.std())
    for (a, (ma, sa)), (b, (mb, sb)) in itertools.combinations(stats.items(), 2):
        assert np.linalg.norm(ma - mb) > 0.06 or abs(sa - sb) > 0.03, (a, b)


def test_textures_tile_seamlessly():
    for look in ("gravel", "short_grass", "leaf_litter"):
        image = MakeTexture(look).astype(float)
        inner = np.abs(np.diff(image, axis=1)).mean()
        seam = np.abs(image[:, 0] - image[:, -1]).mean()
        assert seam < 2.5 * inner, look


def test_terrain_type_at_agrees_with_each_collision_mesh():
    tmap = MakeTerrainMap(MIXED, 5)
    assert set(tmap.type_names) == {"short_grass", "gravel", "tall_grass", "leaf_litter",
                                    "medium_rocks", "forest"}
    rng = np.random.default_rng(0)
    for k, name in enumerate(tmap.type_names):
        verts, faces = _parse_obj(TypeCollisionObj(tmap, k))
        assert len(faces) == tmap.type_counts()[name]
        for face in faces[rng.choice(len(faces), min(200, len(faces)), replace=False)]:
            w = rng.dirichlet([1.0, 1.0, 1.0])
            p = w @ verts[face]
            assert tmap.terrain_type_at(p[0], p[1]) == name
            assert tmap.field.height(p[0], p[1]) == pytest.approx(p[2], abs=1e-3)
    total = sum(tmap.type_counts().values())
    assert total == tmap.field.triangle_count()


def test_registered_friction_and_objects_match_the_map():
    world, plant, scene_graph, _ = _build(SCENARIO)
    inspector = scene_graph.model_inspector()
    found = set()
    for gid in inspector.GetAllGeometryIds(Role.kProximity):
        name = inspector.GetName(gid)
        if "terrain_" not in name:
            continue
        ground = name.split("terrain_")[-1]
        props = inspector.GetProximityProperties(gid)
        mu = props.GetProperty("material", "coulomb_friction")
        assert mu.static_friction() == pytest.approx(TERRAIN_TYPES[ground].friction)
        assert props.HasProperty("hydroelastic", "compliance_type")  # rigid hydroelastic
        found.add(ground)
    assert found == set(world.terrain_map.type_names)
    rocks, trees = world.obstacles.rocks, world.obstacles.trees
    assert len(rocks) >= 5 and len(trees) >= 1
    assert all(world.terrain_type_at(*r.center[:2]) == "medium_rocks" for r in rocks)
    assert all(world.terrain_type_at(*t.position[:2]) == "forest" for t in trees)
    tufts = world.grass_layouts[0].base
    assert len(tufts) > 20
    assert set(world.terrain_type_at(tufts[:, 0], tufts[:, 1])) == {"tall_grass"}
    for x, y in (SCENARIO.start[:2], SCENARIO.goal):
        assert all(np.hypot(r.center[0] - x, r.center[1] - y) >= MIXED.keep_clear for r in rocks)


def _geometry_poses(scenario: ScenarioConfig) -> dict[str, np.ndarray]:
    _, _, scene_graph, diagram = _build(scenario)
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()
    return {inspector.GetName(g): query.GetPoseInWorld(g).GetAsMatrix4()
            for g in inspector.GetAllGeometryIds()}


def test_same_seed_same_world_different_seed_different_layout():
    a = _build(SCENARIO)[0]
    b = _build(SCENARIO)[0]
    c = _build(dc.replace(SCENARIO, seed=6))[0]
    assert a.Fingerprint() == b.Fingerprint() != c.Fingerprint()
    assert sorted(p.name for p in a.mesh_paths) == sorted(p.name for p in b.mesh_paths)
    poses_a, poses_b = _geometry_poses(SCENARIO), _geometry_poses(SCENARIO)
    assert poses_a.keys() == poses_b.keys()
    assert all(np.array_equal(poses_a[k], poses_b[k]) for k in poses_a)
    rocks_a = np.array([r.center for r in a.obstacles.rocks])
    rocks_c = np.array([r.center for r in c.obstacles.rocks])
    assert rocks_a.shape != rocks_c.shape or np.max(np.abs(rocks_a - rocks_c)) > 0.1
    assert not np.array_equal(a.terrain_map.tri_type, c.terrain_map.tri_type)
    assert np.max(np.abs(a.heightfield.z - c.heightfield.z)) > 0.005


def test_adding_objects_does_not_move_the_ground():
    bare = MakeTerrainMap(dc.replace(MIXED, rocks=[], trees=[], grass=[]), 5)
    full = MakeTerrainMap(MIXED, 5)
    assert np.array_equal(bare.field.z, full.field.z)
    assert np.array_equal(bare.tri_type, full.tri_type)


def test_start_is_level_and_unknown_types_are_refused():
    tmap = MakeTerrainMap(MIXED, 5)
    assert abs(tmap.field.height(0.0, 0.0)) < 1e-9
    with pytest.raises(ValueError, match="unknown terrain type 'lava'"):
        MakeTerrainMap(dc.replace(MIXED, patches=[TerrainPatch(type="lava")]), 0)


def test_a_field_too_dense_for_its_spacing_says_how_many_it_placed(caplog):
    from nauts_drake.spec.world import ScenarioConfig, TreeField
    from nauts_drake.world.world import PatchworkObstacles

    # Trees 1.5 m apart fit about one per 2 m^2; 0.45/m^2 on 10 x 10 m asks for 45.
    terrain = PatchworkTerrain(size_x=10, size_y=10, center=[0, 0], resolution=0.5,
                               base="forest", trees=[TreeField(ground="forest", density=0.45,
                                                               min_spacing=1.5)])
    scenario = ScenarioConfig(terrain=terrain, start=[-4.0, 0.0, 0.0], goal=[4.0, 0.0])
    layout = PatchworkObstacles(scenario)
    (shortfall,) = layout.shortfalls
    assert shortfall.field == "trees[0]" and shortfall.asked == 45
    assert shortfall.placed == len(layout.trees) < 45
    assert f"placed {shortfall.placed} of the 45" in shortfall.Message()
    # Building the world says so on the log (the run goes on with what fitted).
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.005), builder)
    with caplog.at_level("WARNING", logger="nauts_drake"):
        AddWorld(builder, plant, scene_graph, scenario)
    assert "scenario.terrain.trees[0]: placed" in caplog.text
    # A sparse field places what it asks for and says nothing.
    sparse = dc.replace(terrain, trees=[TreeField(ground="forest", density=0.05,
                                                   min_spacing=1.5)])
    assert not PatchworkObstacles(dc.replace(scenario, terrain=sparse)).shortfalls


def _Objects(layout) -> set:
    return {o for kind in ("rocks", "trees", "logs", "branches") for o in getattr(layout, kind)}


def test_moving_the_goal_takes_away_only_what_lies_near_it():
    """The issue's case: moving a forest goal used to re-draw the whole forest."""
    from nauts_drake.spec.diagram import LoadDiagramSpec
    from nauts_drake.world.obstacles import FootprintDistance
    from nauts_drake.world.world import PatchworkObstacles

    scenario = LoadDiagramSpec(REPO / "diagrams" / "forest.yaml", []).scenario
    keep = scenario.terrain.keep_clear
    moved = dc.replace(scenario, goal=[scenario.goal[0] - 4.0, scenario.goal[1] + 3.0])
    here, there = _Objects(PatchworkObstacles(scenario)), _Objects(PatchworkObstacles(moved))
    for layout, goal in ((here, scenario.goal), (there, moved.goal)):
        assert min(FootprintDistance(o, *goal) for o in layout) >= keep
    near_here = {o for o in there if FootprintDistance(o, *scenario.goal) < keep}
    near_there = {o for o in here if FootprintDistance(o, *moved.goal) < keep}
    assert near_there  # the move cleared something, and nothing else changed:
    assert here - near_there == there - near_here
    redraw = dc.replace(scenario.terrain, keep_clear_mode="redraw")
    old_here = _Objects(PatchworkObstacles(dc.replace(scenario, terrain=redraw)))
    old_there = _Objects(PatchworkObstacles(dc.replace(moved, terrain=redraw)))
    assert len(old_here ^ old_there) > 2 * len(near_here | near_there)  # the old re-draw


def test_a_goal_on_a_trunk_is_refused_naming_the_trunk(tmp_path, capsys):
    from nauts_drake.cli import main
    from nauts_drake.spec.diagram import LoadDiagramSpec
    from nauts_drake.world.world import PatchworkObstacles

    spec = REPO / "diagrams" / "forest.yaml"
    unclear = LoadDiagramSpec(spec, ["scenario.terrain.keep_clear=0"]).scenario
    tree = PatchworkObstacles(unclear).trees[3]
    goal = f"scenario.goal=[{tree.position[0] + 0.05:.3f}, {tree.position[1]:.3f}]"
    logs = tmp_path / "logs.npz"
    started = time.perf_counter()
    code = main(["simulate", str(spec), "--quiet", "--set", "scenario.terrain.keep_clear=0",
                 "--set", goal, "--logs", str(logs)])
    assert time.perf_counter() - started < 10.0  # before any world geometry (1.4 s here)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert f"lies on tree 3 at ({tree.position[0]:.2f}, {tree.position[1]:.2f})" in err[0]
    assert "keep_clear" in err[0] and not logs.exists()
    # with the default keep_clear the trunk is taken away, and the rest of the forest stays
    cleared = LoadDiagramSpec(spec, [goal]).scenario
    assert tree not in PatchworkObstacles(cleared).trees


def test_mesh_text_is_the_same_as_formatting_row_by_row():
    """The meshes' OBJ text is formatted in one `%` over all rows (half the time of row by
    row); Drake parses the text, so it must be the very same text, byte for byte."""
    rng = np.random.default_rng(3)
    vertices = rng.normal(0.0, 30.0, (500, 3))
    vertices[:5] = [[-0.0, 0.0005, -0.0005], [1e5, -1e-9, 2.0], [0.1235, 0.1245, -2.5],
                    [0.0, 0.0, 0.0], [-1e-4, 1e-4, 5e-4]]
    faces = rng.integers(0, 500, (800, 3))
    uvs = rng.uniform(-0.2, 1.2, (500, 2))
    builder = ObjBuilder()
    builder.Add("gravel", vertices, faces, uvs=uvs)
    builder.Add("plain", vertices[:100] + 1.0, faces[faces.max(axis=1) < 100])
    expected = ["# nauts-drake world mesh\n", "mtllib m.mtl\n"]
    offset = 1
    for material, (v, f, t) in {"gravel": (vertices, faces, np.clip(uvs, 0, 1)),
                                "plain": (vertices[:100] + 1.0, faces[faces.max(axis=1) < 100],
                                          np.zeros((100, 2)))}.items():
        n = VertexNormals(v, f)
        expected += [f"v {a:.3f} {b:.3f} {c:.3f}\n" for a, b, c in v]
        expected += [f"vn {a:.3f} {b:.3f} {c:.3f}\n" for a, b, c in n]
        expected += [f"vt {a:.3f} {b:.3f}\n" for a, b in t]
        expected.append(f"usemtl {material}\n")
        expected += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}\n" for a, b, c in f + offset]
        offset += len(v)
    assert builder.ToText("m.mtl") == "".join(expected)

    tmap = MakeTerrainMap(MIXED, 5)
    field = tmap.field
    for k in range(len(tmap.type_names)):
        text = TypeCollisionObj(tmap, k)
        lines = text.splitlines()
        verts, _ = _parse_obj(text)
        assert lines[0] == f"# nauts-drake terrain: {tmap.type_names[k]}"
        for line, (x, y, _z) in zip(lines[1:], verts, strict=False):
            i, j = round((x - field.x0) / field.dx), round((y - field.y0) / field.dy)
            assert line == (f"v {field.x0 + i * field.dx:.4f} {field.y0 + j * field.dy:.4f} "
                            f"{field.z[i, j]:.4f}")


def test_a_ditch_lowers_its_patch_sharply_and_ripples_run_along_the_patch_axis():
    flat = PatchworkTerrain(size_x=20.0, size_y=8.0, center=[8.0, 0.0], resolution=0.1,
                            base="concrete", relief=0.0)
    ditch = TerrainPatch(type="concrete", center=[6.0, 0.0], size=[1.2, 8.0],
                         height_offset=-0.12)
    washboard = TerrainPatch(type="concrete", center=[13.0, 0.0], size=[4.0, 8.0],
                             ripples=[0.04, 0.4])
    bare = MakeTerrainMap(dc.replace(flat, patches=[dc.replace(ditch, height_offset=0.0),
                                                    dc.replace(washboard, ripples=[])]), 3)
    hazards = MakeTerrainMap(dc.replace(flat, patches=[ditch, washboard]), 3)
    assert np.array_equal(bare.tri_type, hazards.tri_type)  # the ground's types do not change
    lift = lambda x, y: float(hazards.field.height(x, y) - bare.field.height(x, y))  # noqa: E731
    # The ditch: its whole floor sits 12 cm down, one grid cell outside it nothing moved.
    assert all(abs(lift(x, y) + 0.12) < 1e-9 for x in (5.5, 6.0, 6.5) for y in (-3.0, 0.0, 2.0))
    assert abs(lift(5.3, 0.0)) < 1e-9 and abs(lift(6.7, 0.0)) < 1e-9
    # The washboard: amplitude * sin(2 pi u / wavelength) along the patch's x axis, in its middle.
    for u in (0.1, 0.2, 0.3, 0.5):
        assert lift(13.0 + u, 0.0) == pytest.approx(0.04 * np.sin(2 * np.pi * u / 0.4), abs=1e-3)
    assert abs(lift(13.1, -2.0) - lift(13.1, 2.0)) < 1e-3  # crests run straight across
    assert abs(lift(10.0, 0.0)) < 1e-4  # a metre outside the patch


def test_hazards_on_a_finer_grid_keep_the_coarse_ground_and_its_triangles():
    """`hazard_resolution`: the map's grid is the fine one, but away from the hazards the
    ground is the coarse map's exactly (heights and types), the hazards are those of a single
    fine grid, and each type's collision mesh keeps a coarse triangle wherever no hazard is,
    covers the type's ground once, and lies on the map's surface (no gap between coarse and
    fine faces)."""
    coarse = PatchworkTerrain(size_x=20.0, size_y=8.0, center=[8.0, 0.0], resolution=0.2,
                              base="gravel", relief=0.05, relief_wavelength=6.0,
                              patches=[TerrainPatch(type="forest", center=[4.0, 0.0],
                                                    size=[3.0, 8.0], edge_noise=0.3)])
    washboard = TerrainPatch(type="concrete", center=[13.0, 0.0], size=[3.0, 8.0],
                             ripples=[0.05, 0.4])
    plain = MakeTerrainMap(dc.replace(coarse, patches=[*coarse.patches,
                                                       dc.replace(washboard, ripples=[])]), 5)
    refined = MakeTerrainMap(dc.replace(coarse, hazard_resolution=0.1,
                                        patches=[*coarse.patches, washboard]), 5)
    single = MakeTerrainMap(dc.replace(coarse, resolution=0.1,
                                       patches=[*coarse.patches, washboard]), 5)
    assert refined.field.dx == pytest.approx(0.1) and refined.coarse.factor == 2
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-2.0, 18.0, 5000), rng.uniform(-4.0, 4.0, 5000)
    assert np.array_equal(refined.type_index_at(x, y), plain.type_index_at(x, y))
    away = np.abs(x - 13.0) > 2.5  # the washboard and its blending
    assert np.allclose(refined.field.height(x[away], y[away]),
                       plain.field.height(x[away], y[away]), atol=1e-12)
    # The hazard itself: the same lift as on a single fine grid.
    lift = refined.field.z - plain.field.height(*np.meshgrid(
        refined.field.x0 + np.arange(refined.field.z.shape[0]) * 0.1,
        refined.field.y0 + np.arange(refined.field.z.shape[1]) * 0.1, indexing="ij"))
    wanted = single.field.z - MakeTerrainMap(dc.replace(
        coarse, resolution=0.1, patches=[*coarse.patches, dc.replace(washboard, ripples=[])]),
        5).field.z
    assert np.allclose(lift, wanted, atol=1e-9) and np.abs(lift).max() > 0.04
    total = 0
    for k, name in enumerate(refined.type_names):
        vertices, faces = TypeCollisionMesh(refined, k)
        corners = vertices[faces - 1]
        edges = corners[:, 1:, :2] - corners[:, :1, :2]
        area = 0.5 * np.abs(edges[:, 0, 0] * edges[:, 1, 1] - edges[:, 0, 1] * edges[:, 1, 0])
        assert area.sum() == pytest.approx(refined.area(name))
        inside = (rng.dirichlet([1, 1, 1], len(faces))[:, :, None] * corners).sum(axis=1)
        assert np.allclose(refined.field.height(inside[:, 0], inside[:, 1]), inside[:, 2],
                           atol=1e-9)
        total += len(faces)
    assert total < 0.6 * refined.tri_type[..., 0].size * 2  # most of it kept coarse
    assert [f for f, _ in dc.replace(coarse, hazard_resolution=0.15).Problems()] == [
        "hazard_resolution"]


def test_hazards_out_of_range_are_refused_naming_the_field():
    assert [f for f, _ in TerrainPatch(height_offset=-1.5).Problems()] == ["height_offset"]
    assert [f for f, _ in TerrainPatch(ripples=[0.05]).Problems()] == ["ripples"]
    assert [f for f, _ in TerrainPatch(ripples=[0.05, 0.0]).Problems()] == ["ripples"]
    assert not TerrainPatch(height_offset=0.1, ripples=[0.04, 0.4]).Problems()

"""Diagram YAML: shipped specs load; wrong fields fail naming the file and the field."""

from __future__ import annotations

import pytest

from nauts_drake.spec.controllers import GoToGoal, Nauts, ScriptedTwist
from nauts_drake.spec.diagram import ControllerConfigFromTag, LoadDiagramSpec
from nauts_drake.spec.world import RoughTerrain
from nauts_drake.spec.yaml_document import SpecError
from tests.conftest import DIAGRAMS


@pytest.mark.parametrize("path", sorted(DIAGRAMS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_diagrams_load(path):
    spec = LoadDiagramSpec(path)
    assert spec.plant.discrete_contact_approximation == "sap"
    assert spec.scenario.time_limit > 0


def test_rough_goto_is_rough_and_15_m():
    spec = LoadDiagramSpec(DIAGRAMS / "rough_goto.yaml")
    assert isinstance(spec.scenario.terrain, RoughTerrain)
    assert spec.scenario.terrain.bump_amplitude >= 0.10
    sx, sy, _ = spec.scenario.start
    gx, gy = spec.scenario.goal
    assert abs(((gx - sx) ** 2 + (gy - sy) ** 2) ** 0.5 - 15.0) < 0.1


def _write(tmp_path, text):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, field, words", [
    ("controller: !GoToGoal\n  cruise_sped: 0.5\n", "controller.cruise_sped", "unknown field"),
    ("scenario:\n  goal_radius: wide\n", "scenario.goal_radius", "expected a float"),
    ("scenario:\n  seed: 1.5\n", "scenario.seed", "expected a int"),
    ("controller: !MPPI {}\n", "controller", "unknown block tag !MPPI"),
    ("scenario:\n  terrain: !RoughTerrain {wavelengths: 3}\n", "scenario.terrain.wavelengths",
     "expected a list"),
    ("plant:\n  time_stepp: 0.01\n", "plant.time_stepp", "unknown field"),
    ("simulator:\n  target_realtime_rate: fast\n", "simulator.target_realtime_rate",
     "expected a float"),
    ("scenario:\n  start: !FlatTerrain {}\n", "scenario.start", "takes no tag (!FlatTerrain)"),
    ("scenario:\n  start: 3\n", "scenario.start", "expected a list"),
])
def test_bad_field_names_file_line_and_field(tmp_path, text, field, words):
    path = _write(tmp_path, text)
    with pytest.raises(SpecError) as info:
        LoadDiagramSpec(path)
    message = str(info.value)
    assert str(path) in message
    assert f"field '{field}'" in message
    assert words in message


def test_error_names_the_line(tmp_path):
    path = _write(tmp_path, "scenario:\n  seed: 3\n  goal: [1.0, oops]\n")
    with pytest.raises(SpecError, match=r"spec.yaml:3: field 'scenario.goal\[1\]'"):
        LoadDiagramSpec(path)


def test_missing_file_is_clear(tmp_path):
    with pytest.raises(SpecError, match="cannot read diagram spec"):
        LoadDiagramSpec(tmp_path / "nope.yaml")


def test_valid_overrides_apply(tmp_path):
    path = _write(tmp_path, "controller: !ScriptedTwist\n  segments:\n"
                  "    - {duration: 2.0, v: 0.5}\n    - {duration: 1.0, omega: 1.0}\n")
    spec = LoadDiagramSpec(path)
    assert isinstance(spec.controller, ScriptedTwist)
    assert [s.duration for s in spec.controller.segments] == [2.0, 1.0]
    assert spec.controller.segments[1].omega == 1.0


def test_controller_tag_is_case_insensitive():
    assert isinstance(ControllerConfigFromTag("gotogoal"), GoToGoal)
    assert isinstance(ControllerConfigFromTag("ScriptedTwist"), ScriptedTwist)
    assert isinstance(ControllerConfigFromTag("nauts"), Nauts)
    with pytest.raises(SpecError, match="known blocks: GoToGoal, Nauts, "):
        ControllerConfigFromTag("nope")


# --- Overrides (--set) ------------------------------------------------------------------------


def test_overrides_layer_over_the_file():
    spec = LoadDiagramSpec(DIAGRAMS / "rough_goto.yaml",
                           ["scenario.goal=[10, 5]", "controller.cruise_speed=0.5",
                            "scenario.terrain.bump_amplitude=0.05"])
    assert spec.scenario.goal == [10.0, 5.0]
    assert isinstance(spec.controller, GoToGoal) and spec.controller.cruise_speed == 0.5
    assert spec.controller.heading_gain == GoToGoal().heading_gain
    terrain = spec.scenario.terrain
    assert isinstance(terrain, RoughTerrain) and terrain.bump_amplitude == 0.05
    assert terrain.resolution == 0.2  # the file's other fields stay
    assert spec.scenario.seed == 7


def test_overrides_as_a_mapping_and_a_block_swap():
    spec = LoadDiagramSpec(DIAGRAMS / "rough_goto.yaml",
                           {"scenario.seed": 3, "scenario.goal": [12.0, 0.0]})
    assert (spec.scenario.seed, spec.scenario.goal) == (3, [12.0, 0.0])
    swapped = LoadDiagramSpec(DIAGRAMS / "rough_goto.yaml",
                              ["controller=!ScriptedTwist {period: 0.1}"])
    assert isinstance(swapped.controller, ScriptedTwist) and swapped.controller.period == 0.1


def test_override_into_a_list_item():
    spec = LoadDiagramSpec(DIAGRAMS / "tall_grass.yaml",
                           ["scenario.terrain.patches[0].type=gravel"])
    assert spec.scenario.terrain.patches[0].type == "gravel"
    with pytest.raises(SpecError, match=r"has no item \[99\]"):
        LoadDiagramSpec(DIAGRAMS / "tall_grass.yaml", ["scenario.terrain.patches[99].type=x"])


@pytest.mark.parametrize("override, words", [
    ("controller.cruise_speed=fast", "field 'controller.cruise_speed': expected a float"),
    ("scenario.nope=1", "field 'scenario.nope': unknown field"),
    ("scenario.goal.x=1", "'scenario.goal' is not a mapping"),
    ("scenario..goal=1", "not a dotted field name"),
    ("controller=!Nope {}", "unknown block tag !Nope"),
    ("scenario.goal=[1, 2", "not valid YAML"),
])
def test_bad_override_names_the_override(override, words):
    with pytest.raises(SpecError) as info:
        LoadDiagramSpec(DIAGRAMS / "rough_goto.yaml", [override])
    assert str(info.value).startswith(f"--set {override}")
    assert words in str(info.value)


def test_a_range_error_in_the_file_names_its_line(tmp_path):
    path = _write(tmp_path, "scenario:\n  seed: 3\n  time_limit: -5\n")
    with pytest.raises(SpecError, match=r"spec.yaml:3: field 'scenario.time_limit': must be "
                       "positive, got -5"):
        LoadDiagramSpec(path)


def test_every_registered_block_loads_by_its_tag(tmp_path):
    from nauts_drake.spec.registry import KIND_FIELDS, KINDS, Entries

    for kind in KINDS:
        assert Entries(kind), kind
        for entry in Entries(kind):
            field = KIND_FIELDS[kind]
            spec = LoadDiagramSpec(DIAGRAMS / "flat_goto.yaml", [f"{field}=!{entry.tag} {{}}"])
            holder = spec.scenario if field.startswith("scenario.") else spec
            assert type(getattr(holder, field.split(".")[-1])) is entry.config
            assert callable(entry.Builder())

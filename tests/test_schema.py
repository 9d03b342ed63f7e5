"""Diagram YAML: shipped specs load; wrong fields fail naming the file and the field."""

from __future__ import annotations

import pytest

from nauts_drake.scenario import (
    ControllerConfigFromTag,
    GoToGoal,
    LoadDiagramSpec,
    RoughTerrain,
    ScriptedTwist,
)
from nauts_drake.schema_check import SpecError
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
    ("scenario:\n  start: !FlatTerrain {}\n", "scenario.start", "expected a list"),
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
    with pytest.raises(SpecError, match="known blocks: GoToGoal, ScriptedTwist"):
        ControllerConfigFromTag("nauts")

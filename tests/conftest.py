"""Shared fixtures: small, fast worlds for the simulation tests."""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import pytest

from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.spec.world import FlatTerrain, ScenarioConfig

REPO = Path(__file__).resolve().parents[1]
DIAGRAMS = REPO / "diagrams"


@pytest.fixture(autouse=True)
def _terrain_cache(tmp_path_factory, monkeypatch):
    """Each test session writes terrain meshes into its own cache folder."""
    monkeypatch.setenv("NAUTS_DRAKE_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


def load(name: str) -> DiagramSpec:
    return LoadDiagramSpec(DIAGRAMS / f"{name}.yaml")


def with_controller(spec: DiagramSpec, controller) -> DiagramSpec:
    return dc.replace(spec, controller=controller)


def flat_scenario(size: float) -> ScenarioConfig:
    """A size x size flat square centred on the start, with a goal too far to reach."""
    return ScenarioConfig(terrain=FlatTerrain(size_x=size, size_y=size), goal=[100.0, 0.0],
                          time_limit=30.0)

"""Shared fixtures: small, fast worlds for the simulation tests."""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import pytest

from nauts_drake.scenario import DiagramSpec, LoadDiagramSpec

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

"""Shared fixtures: small, fast worlds for the simulation tests."""

from __future__ import annotations

import dataclasses as dc
import os
import shutil
import subprocess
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


def HeadlessChromium(page: Path, work: Path, *extra: str) -> subprocess.CompletedProcess:
    """Runs headless Chromium on a local page with no network (`extra`: e.g. --screenshot=...,
    --dump-dom), in a fresh profile; retried when the browser hangs (it now and then does on
    a WebGL page with only a virtual-time budget). Skips, or fails under CI, without it."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed; .ci/run must install it")
        pytest.skip("chromium not installed (apt-get install chromium)")
    log = ""
    for attempt in range(3):
        try:
            proc = subprocess.run(
                [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", f"--user-data-dir={work / f'profile{attempt}'}",
                 "--window-size=640,480", "--virtual-time-budget=10000", "--timeout=20000",
                 "--enable-logging=stderr", "--v=0", *extra, page.as_uri()],
                capture_output=True, text=True, timeout=90)
        except subprocess.TimeoutExpired:
            log = f"attempt {attempt + 1}: chromium did not finish in 90 s"
            continue
        shots = [Path(a.split("=", 1)[1]) for a in extra if a.startswith("--screenshot=")]
        if all(shot.exists() for shot in shots) and (shots or proc.returncode == 0):
            return proc
        log = proc.stderr
    pytest.fail(f"chromium failed three times: {log[-2000:]}")

"""The package as a user installs it: the wheel carries every shipped file, shipped diagrams run
by name from any folder, model paths resolve where the docs say, and nothing computes a path
from a module's own file."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from nauts_drake.cli import main
from nauts_drake.shipped import (
    CheckoutRoot,
    ResolveDiagram,
    ResolveModelPath,
    ShippedDiagramNames,
    ShippedFileError,
    ShippedPath,
)
from nauts_drake.spec.diagram import LoadDiagramSpec
from nauts_drake.spec.yaml_document import SpecError
from tests.conftest import REPO

PACKAGE = REPO / "nauts_drake"
SHIPPED_TOPS = ("models", "diagrams")


def ShippedFiles() -> list[str]:
    """Every tracked file under the repository's models/ and diagrams/."""
    listed = subprocess.run(["git", "-C", str(REPO), "ls-files", *SHIPPED_TOPS],
                            capture_output=True, text=True, check=True).stdout.split()
    return sorted(listed)


def test_no_module_computes_a_path_from_its_own_file():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        offenders += [f"{path.relative_to(REPO)}:{node.lineno}" for node in ast.walk(tree)
                      if isinstance(node, ast.Name) and node.id == "__file__"]
    assert not offenders, f"paths from __file__ (use nauts_drake.shipped): {offenders}"


def test_the_wheel_carries_every_shipped_file(tmp_path):
    # A copy of the tree (the links kept as links), so that a stale build/ folder in the
    # checkout cannot put files into the wheel that the sources no longer have.
    source = tmp_path / "src"
    shutil.copytree(REPO, source, symlinks=True, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "out", "data", "results", "*.egg-info", "__pycache__",
        ".pytest_cache", ".ruff_cache", ".hypothesis"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps",
                    "--no-build-isolation", "-q", "-w", str(tmp_path / "dist")],
                   check=True, capture_output=True, timeout=300)
    (wheel,) = (tmp_path / "dist").glob("nauts_drake-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = [f for f in ShippedFiles() if f"nauts_drake/_shipped/{f}" not in names]
    assert not missing, f"shipped files missing from the wheel: {missing}"
    for must in ("models/husky/husky.sdf", "models/policies/MaxSpeed.npz",
                 "models/policies/negotiation.npz", "models/baselines/badgr.npz",
                 "diagrams/tall_grass.yaml", "diagrams/bench/suites.yaml"):
        assert f"nauts_drake/_shipped/{must}" in names
    assert "nauts_drake/shipped.py" in names and "nauts_drake/cli/diagrams.py" in names


def test_the_shipped_folders_are_the_repositorys_own():
    for top in SHIPPED_TOPS:
        assert ShippedPath(top).resolve() == (REPO / top).resolve()
    assert CheckoutRoot() == REPO.resolve()


def test_a_diagram_resolves_by_path_then_shipped_path_then_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shipped = ShippedPath("diagrams/tall_grass.yaml")
    assert ResolveDiagram("tall_grass") == shipped
    assert ResolveDiagram("tall_grass.yaml") == shipped
    assert ResolveDiagram("diagrams/tall_grass.yaml") == shipped  # the README's path, anywhere
    assert "tall_grass" in ShippedDiagramNames() and "flat_goto" in ShippedDiagramNames()
    own = tmp_path / "tall_grass.yaml"
    own.write_text(shipped.read_text().replace("seed: 11", "seed: 5"))
    assert ResolveDiagram("tall_grass.yaml") == Path("tall_grass.yaml")  # a path wins
    with pytest.raises(ShippedFileError, match="shipped: concrete, flat_goto, forest") as e:
        ResolveDiagram("tall_gras")
    assert "tall_gras: no such diagram file" in str(e.value)
    with pytest.raises(ShippedFileError):
        ResolveDiagram("elsewhere/tall_grass")  # a name has no folder


def test_model_paths_resolve_beside_a_users_diagram_and_name_where_they_looked(
        tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # A shipped diagram keeps its relative paths (they resolve against the shipped files).
    spec = LoadDiagramSpec(ResolveDiagram("tall_grass"), ["controller=!Nauts {}"])
    assert spec.controller.policies[0] == "models/policies/MaxSpeed.npz"
    assert ResolveModelPath(spec.controller.policies[0]) == ShippedPath(
        "models/policies/MaxSpeed.npz")
    # A user's diagram in its own folder, with its own model beside it, run from elsewhere.
    project = tmp_path / "project"
    project.mkdir()
    shutil.copyfile(ShippedPath("models/baselines/tral.npz"), project / "my_tral.npz")
    diagram = project / "rough.yaml"
    shutil.copyfile(ShippedPath("diagrams/rough_goto.yaml"), diagram)
    spec = LoadDiagramSpec(diagram, ["controller=!Tral {model: my_tral.npz}"])
    assert spec.controller.model == str(project / "my_tral.npz")
    # Found nowhere: the load says which field, and every place it looked.
    with pytest.raises(SpecError) as e:
        LoadDiagramSpec(diagram, ["controller=!Tral {model: none.npz}"])
    message = str(e.value)
    for fragment in ("controller.model", "none.npz: no such model file",
                     f"beside the diagram in {project}", f"working folder {tmp_path}",
                     "shipped files"):
        assert fragment in message, message
    with pytest.raises(SpecError, match="shipped files"):
        LoadDiagramSpec(ResolveDiagram("tall_grass"),
                        ["controller=!Nauts {policies: [models/policies/Nope.npz]}"])


def test_the_cli_lists_diagrams_prints_versions_and_runs_one_by_name(tmp_path, monkeypatch,
                                                                    capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["diagrams"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in ShippedDiagramNames())
    assert "Test scenario \"tall grass\"" in listing
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    line = capsys.readouterr().out
    assert line.startswith("nauts-drake ") and "drake 1.51" in line and "code " in line
    assert main(["simulate", "flat_goto", "--duration", "2", "--quiet"]) == 0
    summary = capsys.readouterr().out.strip().splitlines()[-1]
    assert '"stopped": "duration"' in summary
    assert main(["simulate", "no_such_world"]) == 2
    assert "shipped: concrete" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing written where the user stands

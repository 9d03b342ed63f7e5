"""Atomic output and the controller port contract."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.framework import LeafSystem

from nauts_drake.control.contract import (
    CheckControllerPorts,
    ClipTwist,
    ControllerBlock,
    ControllerSetup,
    PortContractError,
)
from nauts_drake.io import AtomicWriter, AtomicWriteText
from nauts_drake.spec.diagram import DiagramSpec


def test_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "out" / "file.txt"
    with pytest.raises(RuntimeError), AtomicWriter(target) as f:
        f.write("half of it")
        raise RuntimeError("disk on fire")
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_failed_write_keeps_the_previous_file(tmp_path):
    target = tmp_path / "file.txt"
    AtomicWriteText(target, "old")
    with pytest.raises(ValueError), AtomicWriter(target) as f:
        f.write("new")
        raise ValueError
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]


class _Good(ControllerBlock):
    def ComputeTwist(self, context, estimated_state, observation, goal):
        return np.array([np.nan, 5.0])


class _MissingGoal(LeafSystem):
    def __init__(self):
        super().__init__()
        self.DeclareVectorInputPort("estimated_state", 5)
        self.DeclareVectorInputPort("observation", 12)
        self.DeclareVectorOutputPort("twist_command", 3, lambda c, o: None)
        self.set_name("broken_block")


def test_contract_accepts_every_registered_controller_block():
    """Each registered controller, built by its registry entry, has exactly the contract."""
    from pydrake.systems.framework import DiagramBuilder

    from nauts_drake.diagram import BuildDiagram
    from nauts_drake.spec.registry import Entries
    from tests.conftest import flat_scenario

    assert CheckControllerPorts(_Good(0.1, 12), observation_size=12) is None
    size = DiagramSpec().observation.size
    for entry in Entries("controller"):
        if entry.privileged:  # a demonstrator needs the world: only the diagram builder has it
            with pytest.raises(ValueError, match="reads the world"):
                entry.Builder()(DiagramBuilder(), entry.config(), ControllerSetup(size))
            spec = DiagramSpec(scenario=flat_scenario(20.0), controller=entry.config())
            block = BuildDiagram(spec).controller
        else:
            block = entry.Builder()(DiagramBuilder(), entry.config(), ControllerSetup(size))
        CheckControllerPorts(block, observation_size=size)
        assert block.GetInputPort("observation").size() == size
        assert block.GetOutputPort("twist_command").size() == 2


def test_a_camera_controller_on_a_diagram_without_a_camera_is_told_it_drives_blind(caplog):
    """flat_goto turns its camera off (GoToGoal does not read it); swapping in a controller that
    steers by the camera says so at build time, and names the setting that fixes it."""
    from nauts_drake.diagram import BuildDiagram
    from nauts_drake.spec.diagram import LoadDiagramSpec
    from nauts_drake.spec.registry import Entries
    from tests.conftest import REPO

    assert {e.tag for e in Entries("controller") if e.reads_camera} == {
        "Nauts", "Mppi", "Tral", "Badgr", "Land", "Dagger", "OracleLearned"}
    flat = REPO / "diagrams/flat_goto.yaml"
    with caplog.at_level("WARNING", logger="nauts_drake"):
        BuildDiagram(LoadDiagramSpec(flat))
        assert "drives blind" not in caplog.text
        BuildDiagram(LoadDiagramSpec(flat, ["controller=!Mppi {}"]))
        assert "controller Mppi steers by the camera" in caplog.text
        assert "sensors.camera.enabled=true" in caplog.text
        caplog.clear()
        BuildDiagram(LoadDiagramSpec(flat, ["controller=!Mppi {}", "sensors.camera.enabled=true"]))
        assert "drives blind" not in caplog.text


def test_contract_names_every_missing_and_missized_port():
    with pytest.raises(PortContractError) as info:
        CheckControllerPorts(_MissingGoal(), observation_size=12)
    message = str(info.value)
    assert "broken_block" in message
    assert "missing input port 'goal'" in message
    assert "output port 'twist_command' has size 3, the contract needs 2" in message


def test_contract_catches_a_wrong_observation_size():
    with pytest.raises(PortContractError, match="input port 'observation' has size 12, the "
                       "contract needs 768"):
        CheckControllerPorts(_Good(0.1, 12), observation_size=768)


def test_clip_twist_never_passes_nan_and_respects_limits():
    assert np.array_equal(ClipTwist([np.nan, 5.0]), [0.0, 2.0])
    assert np.array_equal(ClipTwist([-3.0, -np.inf]), [-1.0, 0.0])
    assert np.array_equal(ClipTwist([0.4, -0.3]), [0.4, -0.3])


def test_controller_block_publishes_a_clipped_finite_command():
    block = _Good(0.1, 12)
    context = block.CreateDefaultContext()
    block.get_input_port(0).FixValue(context, np.zeros(5))
    block.get_input_port(1).FixValue(context, np.zeros(12))
    block.get_input_port(2).FixValue(context, np.ones(2))
    values = block.EvalUniquePeriodicDiscreteUpdate(context)
    assert np.array_equal(values.get_vector(0).value(), [0.0, 2.0])

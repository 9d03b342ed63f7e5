"""LaND (Kahn et al. 2021) as a controller block: the shared planner
(`nauts_drake.baselines.events`) costing predicted disengagement, at a fixed speed; the model
from `nauts-drake train-baseline land`."""

from __future__ import annotations

from pydrake.systems.framework import DiagramBuilder

from nauts_drake.baselines.events.planner import AddLearnedPlanner, LearnedPlannerController
from nauts_drake.control.contract import ControllerSetup
from nauts_drake.spec.baselines import Land


def AddLandController(builder: DiagramBuilder, config: Land, setup: ControllerSetup
                      ) -> LearnedPlannerController:
    return AddLearnedPlanner(builder, config, setup, "land")

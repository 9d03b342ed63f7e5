"""BADGR (Kahn et al. 2021) as a controller block: the shared planner costing predicted collision
and bumpiness (`nauts_drake.baselines.events`), at a fixed speed. The model comes from
`nauts-drake train-baseline badgr`.
"""

from __future__ import annotations

from pydrake.systems.framework import DiagramBuilder

from nauts_drake.baselines.events.model import ReadEventModel
from nauts_drake.baselines.events.planner import LearnedPlannerController
from nauts_drake.control.contract import ControllerSetup
from nauts_drake.io import (
    ResolveModelPath,
)
from nauts_drake.spec.baselines import Badgr


def AddBadgrController(builder: DiagramBuilder, config: Badgr, setup: ControllerSetup
                       ) -> LearnedPlannerController:
    header, net = ReadEventModel(ResolveModelPath(config.model), "badgr")
    return builder.AddNamedSystem("badgr", LearnedPlannerController(config, setup, net,
                                                                    header["stats"]))

"""DAgger's driver: a learned policy and its demonstrator in one controller, a switch between.

    estimated_state, observation, goal --+--> dagger.learner (`!Nauts` with the one model)
                                         +--> dagger.teacher (the demonstrator, privileged)
    both twist_commands --> dagger.switch --> twist_command

The teacher runs all the time in the shadow (its rate limits and plans follow the robot the
learner drives), so that at any moment it can say what it would do from here. `DaggerSwitch`
picks the command: every `segment` seconds a draw from a counter-based stream of (scenario
seed, segment index) hands the wheel to the teacher with probability `beta`; `TeachFrom` hands
it to the teacher for good, in a forked context (what the DAgger collection does at each state
it labels, nauts_drake.jobs.collect). With `beta = 1` the episode is the demonstrator's own.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
)

from nauts_drake.control.contract import ControllerSetup
from nauts_drake.control.nauts import AddNautsController
from nauts_drake.policies.demonstrators import AddDemonstrator
from nauts_drake.signals import ESTIMATED_STATE, GOAL, OBSERVATION, TWIST_COMMAND, TWIST_SIZE
from nauts_drake.spec import demonstrators as demonstrator_specs
from nauts_drake.spec.controllers import Nauts
from nauts_drake.spec.demonstrators import Dagger

LEARNER_COMMAND = "learner_command"
TEACHER_COMMAND = "teacher_command"
SWITCH = "dagger.switch"
"""The switch's name inside the driver's diagram (`TeachFrom` finds it by this name)."""


class DaggerSwitch(LeafSystem):
    """Inputs `learner_command`, `teacher_command` ([v, omega], m/s, rad/s); output
    `twist_command`, the one of the driver that holds the wheel (computed only when an input
    or the switch's state changes: the commands are held in their blocks' discrete state);
    output `teacher_drives` (1: 1.0 while the teacher drives)."""

    def __init__(self, beta: float, segment: float, seed: int):
        super().__init__()
        self.beta, self.segment, self.seed = float(beta), float(segment), int(seed)
        self._learner = self.DeclareVectorInputPort(LEARNER_COMMAND, TWIST_SIZE)
        self._teacher = self.DeclareVectorInputPort(TEACHER_COMMAND, TWIST_SIZE)
        self._drives = self.DeclareDiscreteState([self._Draw(0)])
        self._for_good = self.DeclareDiscreteState([0.0])
        self.DeclareVectorOutputPort(
            TWIST_COMMAND, TWIST_SIZE, self._Select,
            prerequisites_of_calc={self.input_port_ticket(self._learner.get_index()),
                                   self.input_port_ticket(self._teacher.get_index()),
                                   self.xd_ticket()})
        self.DeclareStateOutputPort("teacher_drives", self._drives)
        self.DeclarePeriodicDiscreteUpdateEvent(segment, 0.0, self._NextSegment)

    def _Draw(self, segment: int) -> float:
        """1.0 if the teacher drives segment `segment` (a pure function of seed and index)."""
        if self.beta >= 1.0:
            return 1.0
        draw = np.random.default_rng([self.seed, 35, segment]).random()
        return float(draw < self.beta)

    def _NextSegment(self, context: Context, state: DiscreteValues) -> None:
        if context.get_discrete_state(self._for_good).value()[0] > 0.5:
            return
        segment = int(round(context.get_time() / self.segment))
        state.set_value(self._drives, [self._Draw(segment)])

    def _Select(self, context: Context, output: BasicVector) -> None:
        teacher = context.get_discrete_state(self._drives).value()[0] > 0.5
        port = self._teacher if teacher else self._learner
        output.SetFromVector(port.Eval(context))

    def TeachFrom(self, context: Context) -> None:
        """In `context` (the switch's own), the teacher drives from now on."""
        context.get_mutable_discrete_state(self._drives).SetFromVector([1.0])
        context.get_mutable_discrete_state(self._for_good).SetFromVector([1.0])


def AddDagger(builder: DiagramBuilder, config: Dagger, setup: ControllerSetup) -> Diagram:
    """The driver's diagram (see the module docstring), added to `builder`."""
    inner = DiagramBuilder()
    learner = AddNautsController(inner, Nauts(policies=[config.learner]), setup)
    learner.set_name("dagger.learner")
    teacher = AddDemonstrator(inner, demonstrator_specs.WithSight(
        getattr(demonstrator_specs, config.teacher)(), config.teacher_sight), setup)
    teacher.set_name("dagger.teacher")
    switch = inner.AddNamedSystem(SWITCH, DaggerSwitch(config.beta, config.segment, setup.seed))
    for name in (ESTIMATED_STATE, OBSERVATION, GOAL):
        index = inner.ExportInput(learner.GetInputPort(name), name)
        inner.ConnectInput(index, teacher.GetInputPort(name))
    inner.Connect(learner.GetOutputPort(TWIST_COMMAND), switch.GetInputPort(LEARNER_COMMAND))
    inner.Connect(teacher.GetOutputPort(TWIST_COMMAND), switch.GetInputPort(TEACHER_COMMAND))
    inner.ExportOutput(switch.GetOutputPort(TWIST_COMMAND), TWIST_COMMAND)
    inner.ExportOutput(switch.GetOutputPort("teacher_drives"), "teacher_drives")
    diagram = inner.Build()
    diagram.set_name("dagger")
    return builder.AddSystem(diagram)


def TeachFrom(controller: Diagram, root_context: Context) -> None:
    """In the simulation `root_context` (a fork), the built driver's teacher drives from now."""
    switch = controller.GetSubsystemByName(SWITCH)
    switch.TeachFrom(switch.GetMyMutableContextFromRoot(root_context))

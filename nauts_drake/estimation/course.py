"""The estimation test course: a 60 s closed-loop lap over the rough_goto terrain at 1 m/s.

A `ScriptedTwist` drives a stadium-shaped lap (10 m straight, a half turn of radius 3 m, 10 m
back, a half turn) about 1.5 times. The commands are open loop but the turns are not: the skid-steer
driver closes its yaw-rate loop on the EKF's omega, so the path the robot really takes depends on
the estimate. The goal lies far away, so the run lasts the whole time limit. Used by the EKF
tests, `benchmarks/ekf_and_camera.py` and `examples/estimation_figures.py`.
"""

from __future__ import annotations

import dataclasses as dc
import math

from nauts_drake.shipped import ShippedPath
from nauts_drake.spec.controllers import ScriptedTwist, TwistSegment
from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.spec.sensors import GpsDropout, GpsOutlier

ROUGH_GOTO = ShippedPath("diagrams/rough_goto.yaml")
LAP_SPEED = 1.0
"""Forward speed on the lap, m/s."""
TURN_RADIUS = 3.0
STRAIGHT = 10.0
DURATION = 60.0
DROPOUT = GpsDropout(start=20.0, duration=10.0)
"""The standard outage: the second straight, at 1 m/s."""
JUMP = GpsOutlier(start=45.0, duration=1.0, offset=[20.0, 0.0])
"""The standard outlier: every fix for 1 s shifted 20 m east."""


def LapSegments(duration: float = DURATION) -> list[TwistSegment]:
    """Straight, half turn, straight, half turn, ... until `duration`."""
    omega = LAP_SPEED / TURN_RADIUS
    pieces = [(STRAIGHT / LAP_SPEED, 0.0), (math.pi / omega, omega)]
    segments, t = [], 0.0
    while t < duration:
        for length, w in pieces:
            d = min(length, duration - t)
            if d > 0:
                segments.append(TwistSegment(duration=d, v=LAP_SPEED, omega=w))
                t += d
    return segments


def LapSpec(dropout: bool = False, jump: bool = False, camera: bool = False,
            seed: int | None = None) -> DiagramSpec:
    """The course: rough_goto's world, the lap, the EKF; optionally the standard GPS outage and
    20 m jump. The camera is off unless asked for (no block here reads the observation)."""
    spec = LoadDiagramSpec(ROUGH_GOTO)
    scenario = dc.replace(spec.scenario, goal=[-100.0, -100.0], time_limit=DURATION,
                          seed=spec.scenario.seed if seed is None else seed)
    gps = dc.replace(spec.sensors.gps, dropouts=[DROPOUT] if dropout else [],
                     outliers=[JUMP] if jump else [])
    sensors = dc.replace(spec.sensors, gps=gps,
                         camera=dc.replace(spec.sensors.camera, enabled=camera))
    return dc.replace(spec, scenario=scenario, sensors=sensors,
                      controller=ScriptedTwist(segments=LapSegments()))

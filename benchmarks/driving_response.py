"""How well the Husky follows twist commands: the skid-steer driver's yaw-rate loop on vs off.

    python benchmarks/driving_response.py

For spins in place (v = 0) and arcs (v = 0.6 m/s) at several commanded yaw rates on flat
ground, prints the mean achieved yaw rate over the last 3 s of a 5 s command, with the driver's
yaw-rate PI loop on (the default gains) and off (kp = ki = 0: open-loop kinematic wheel rates),
and the ratio achieved / commanded. Also the lateral drift of an 8 s straight drive on flat and
on the rough_goto terrain.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np

from nauts_drake.run import Simulate
from nauts_drake.spec.controllers import ScriptedTwist, TwistSegment
from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.spec.run import DriverConfig
from nauts_drake.spec.world import FlatTerrain, ScenarioConfig

FLAT = ScenarioConfig(terrain=FlatTerrain(size_x=40, size_y=40), goal=[100.0, 0.0],
                      time_limit=100.0)


def achieved_yaw_rate(v: float, omega: float, driver: DriverConfig) -> float:
    spec = DiagramSpec(scenario=FLAT, driver=driver,
                       controller=ScriptedTwist(segments=[TwistSegment(5.0, v, omega)]))
    logs = Simulate(spec, duration=5.0).logs
    late = logs["t"] > 2.0
    yaw = np.unwrap(logs["true_pose"][:, 5])
    return float(np.polyfit(logs["t"][late], yaw[late], 1)[0])


def main() -> None:
    closed = DriverConfig()
    open_loop = dc.replace(closed, yaw_rate_kp=0.0, yaw_rate_ki=0.0)
    print(f"{'v (m/s)':>8} {'omega cmd':>10} {'open loop':>10} {'ratio':>6} {'closed loop':>12} "
          f"{'ratio':>6}")
    for v in (0.0, 0.6):
        for omega in (0.5, 1.0, 2.0):
            a = achieved_yaw_rate(v, omega, open_loop)
            b = achieved_yaw_rate(v, omega, closed)
            print(f"{v:8.1f} {omega:10.2f} {a:10.3f} {a / omega:6.2f} {b:12.3f} {b / omega:6.2f}")

    rough = LoadDiagramSpec(Path(__file__).parents[1] / "diagrams" / "rough_goto.yaml").scenario
    for label, scenario in (("flat", FLAT), ("rough_goto", dc.replace(rough, goal=[100.0, 0.0]))):
        spec = DiagramSpec(scenario=scenario,
                           controller=ScriptedTwist(segments=[TwistSegment(8.0, 0.8, 0.0)]))
        pose = Simulate(spec, duration=8.0).logs["true_pose"]
        print(f"straight 8 s at 0.8 m/s on {label}: travelled {pose[-1, 0]:.2f} m, "
              f"max |lateral drift| {np.max(np.abs(pose[:, 1])):.3f} m, "
              f"final |yaw| {abs(pose[-1, 5]):.3f} rad")


if __name__ == "__main__":
    main()

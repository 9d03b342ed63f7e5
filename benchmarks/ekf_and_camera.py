"""Benchmark of the sensors and the EKF: EKF step cost, camera frame cost, and what they cost
the simulation (rough_goto's real-time factor with the camera on and off), side by side.

Run:  /work/venv/bin/python benchmarks/ekf_and_camera.py              (about 1.5 minutes)
      /work/venv/bin/python benchmarks/ekf_and_camera.py --repeats 1  (quick look)

1. EKF step: `EkfCore.Step` on recorded-like inputs -- a typical tick (gyro + odometry update,
   predict) and a GPS tick (gyro + odometry + GPS) -- and the whole LeafSystem discrete update
   (`EvalUniquePeriodicDiscreteUpdate`, input evaluation and state writes included). Medians, us.
2. Camera: per frame at the configured size (64 x 48 colour + depth -> 4 x 24 x 32), with the
   robot moved between frames so nothing is cached: rendering (the RgbdSensor's colour and depth
   ports), encoding (`EncodeObservation`), and the encoder's whole update. Medians, ms.
3. rough_goto (GoToGoal, 15 s simulated, 5 ms steps), in one process, interleaved: EKF with the
   camera at 5 Hz (the shipped diagram), at 10 Hz, off, and the debug GroundTruthState with the
   camera off (no EKF; the IMU/GPS/odometry samplers still run). RTF of `AdvanceTo` (which
   includes the camera's one-time VTK set-up at the first frame); median of the repeats.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import statistics
import time
from pathlib import Path

import numpy as np

from nauts_drake.diagram import BuildDiagram, StartPose
from nauts_drake.estimation.ekf import EkfCore, EkfEstimator
from nauts_drake.run import Simulate
from nauts_drake.sensors.camera import EncodeObservation
from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.spec.estimation import Ekf, GroundTruthState

ROUGH_GOTO = Path(__file__).resolve().parents[1] / "diagrams" / "rough_goto.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=5000, help="timed EKF ticks")
    parser.add_argument("--frames", type=int, default=100, help="timed camera frames")
    parser.add_argument("--repeats", type=int, default=3, help="simulations per configuration")
    parser.add_argument("--duration", type=float, default=15.0, help="simulated seconds")
    args = parser.parse_args()
    spec = LoadDiagramSpec(ROUGH_GOTO)

    typical, gps_tick, system = _TimeEkf(spec, args.ticks)
    rate = 1.0 / spec.sensors.imu.period
    print(f"EKF step (medians of {args.ticks} ticks):")
    print(f"  EkfCore.Step, gyro + odometry + predict: {typical:7.1f} us")
    print(f"  EkfCore.Step, + GPS update:               {gps_tick:7.1f} us")
    print(f"  EkfEstimator discrete update (whole):     {system:7.1f} us  -> at {rate:.0f} Hz "
          f"{system * rate / 1e3:.1f} ms per simulated second")

    first, render, encode, whole = _TimeCamera(spec, args.frames)
    camera = spec.sensors.camera
    obs = spec.observation
    print(f"\ncamera frame ({camera.width} x {camera.height} colour + depth -> "
          f"{obs.channels} x {obs.height} x {obs.width}; medians of {args.frames} frames):")
    print(f"  first frame (VTK set-up, once per diagram): {first:6.0f} ms")
    print(f"  render (colour + depth): {render:6.2f} ms")
    print(f"  encode:                  {encode:6.2f} ms")
    print(f"  encoder update (whole):  {whole:6.2f} ms  -> at {1 / camera.period:.0f} Hz "
          f"{whole / camera.period:.0f} ms per simulated second")

    configs = {
        "EKF, camera 5 Hz (shipped)": spec,
        "EKF, camera 10 Hz": _Camera(spec, enabled=True, period=0.1),
        "EKF, camera off": _Camera(spec, enabled=False),
        "GroundTruthState (debug), camera off": dc.replace(
            _Camera(spec, enabled=False), estimator=GroundTruthState()),
    }
    rtfs: dict[str, list[float]] = {name: [] for name in configs}
    for _ in range(args.repeats):
        for name, config in configs.items():
            rtfs[name].append(Simulate(config, duration=args.duration).real_time_factor)
    base = statistics.median(rtfs["EKF, camera off"])
    print(f"\nrough_goto, {args.duration:g} s simulated, RTF of AdvanceTo (median of "
          f"{args.repeats}):")
    print(f"  {'configuration':38s} {'RTF':>6s} {'vs camera off':>14s}")
    for name, values in rtfs.items():
        median = statistics.median(values)
        print(f"  {name:38s} {median:6.2f} {median / base:14.2f}")


def _TimeEkf(spec: DiagramSpec, ticks: int) -> tuple[float, float, float]:
    config = spec.estimator if isinstance(spec.estimator, Ekf) else Ekf()
    core = EkfCore(config)
    period = spec.sensors.imu.period
    rng = np.random.default_rng(0)
    state = core.InitialState([0.0, 0.0, 0.0])
    typical, gps_tick = [], []
    for k in range(ticks):
        t = k * period
        imu = np.array([0.0, 0.0, 0.1 + 0.03 * rng.normal(), 0.0, 0.0, 9.81, t])
        odometry = np.array([1.0 + 0.02 * rng.normal(), 0.1, t])
        has_fix = k % 10 == 0
        gps = (np.array([t, 0.0, 1.0, t]) + [0.5 * rng.normal(), 0.5 * rng.normal(), 0, 0]
               if has_fix else np.array([np.nan, np.nan, 0.0, -np.inf]))
        start = time.perf_counter_ns()
        state = core.Step(state, t + period, imu, odometry, gps)
        (gps_tick if has_fix else typical).append(time.perf_counter_ns() - start)

    system = EkfEstimator(config, period, [0.0, 0.0, 0.0])
    context = system.CreateDefaultContext()
    fixed = [system.get_input_port(i).FixValue(context, np.zeros(n)).GetMutableData()
             for i, n in enumerate((7, 3, 4))]
    whole = []
    for k in range(ticks):
        t = k * period
        # Fresh samples (new stamps) every tick, a GPS fix every 10th, as in the diagram.
        fixed[0].get_mutable_value().SetFromVector([0.0, 0.0, 0.1, 0.0, 0.0, 9.81, t])
        fixed[1].get_mutable_value().SetFromVector([1.0, 0.1, t])
        fixed[2].get_mutable_value().SetFromVector(
            [t, 0.0, 1.0, t] if k % 10 == 0 else [np.nan, np.nan, 0.0, -np.inf])
        context.SetTime(t + period)
        start = time.perf_counter_ns()
        values = system.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(values)
        whole.append(time.perf_counter_ns() - start)
    assert system.GetFilterState(context).diagnostics[2] > 0  # GPS fixes were applied
    return (statistics.median(typical) / 1e3, statistics.median(gps_tick) / 1e3,
            statistics.median(whole) / 1e3)


def _TimeCamera(spec: DiagramSpec, frames: int) -> tuple[float, float, float, float]:
    built = BuildDiagram(_Camera(spec, enabled=True))
    context = built.diagram.CreateDefaultContext()
    plant_context = built.plant.GetMyMutableContextFromRoot(context)
    base = built.plant.GetBodyByName("base_link", built.husky)
    sensor = built.diagram.GetSubsystemByName("camera")
    sensor_context = sensor.GetMyContextFromRoot(context)
    encoder = built.sensors.camera
    encoder_context = encoder.GetMyContextFromRoot(context)
    camera = spec.sensors.camera

    def move(k: int) -> None:
        X = StartPose(built.heightfield, 0.05 * k, 0.02 * k, 0.01 * k)
        built.plant.SetFreeBodyPose(plant_context, base, X)

    move(0)
    start = time.perf_counter_ns()
    sensor.color_image_output_port().Eval(sensor_context)  # the first render sets VTK up
    first = time.perf_counter_ns() - start
    render, encode, whole = [], [], []
    for k in range(1, frames + 1):
        move(k)
        start = time.perf_counter_ns()
        color = np.asarray(sensor.color_image_output_port().Eval(sensor_context).data)
        depth = np.asarray(sensor.depth_image_32F_output_port().Eval(sensor_context).data)
        render.append(time.perf_counter_ns() - start)
        start = time.perf_counter_ns()
        EncodeObservation(color, depth, spec.observation, camera.depth_range)
        encode.append(time.perf_counter_ns() - start)
    for k in range(frames + 1, 2 * frames + 1):
        move(k)
        start = time.perf_counter_ns()
        encoder.EvalUniquePeriodicDiscreteUpdate(encoder_context)
        whole.append(time.perf_counter_ns() - start)
    return (first / 1e6, statistics.median(render) / 1e6, statistics.median(encode) / 1e6,
            statistics.median(whole) / 1e6)


def _Camera(spec: DiagramSpec, **changes) -> DiagramSpec:
    camera = dc.replace(spec.sensors.camera, **changes)
    return dc.replace(spec, sensors=dc.replace(spec.sensors, camera=camera))


if __name__ == "__main__":
    main()

"""How the policy models learn: a learning curve, ZO against Adam, and the accuracy anchors.

    python benchmarks/predictor_study.py --data DATA --out STUDY [--parts curve optimizers
        anchors] [--policy AdaptiveManeuvers] [--models models/policies]
        [--figures docs/figures]

Every cell is written to STUDY/<cell>.json when it finishes and skipped when it is already
there, so a stopped study resumes where it stopped. All cells use the dataset's split
(`nauts-drake data split`): trained on the training episodes, scored on the held-out ones by
`nauts_drake.prediction.evaluate`.

- `curve`: the ConvNet-GP of one policy trained (Adam, the shipped settings) on `--sizes`
  training samples (default 1k, 3k and all; whole episodes drawn at random, then cut to the
  size), held-out NLL and RMSE; `--inducing` more values of m add rows at the largest size.
  Each cell's model file (with its per-output noise, as `nauts-drake train` writes it) goes to
  STUDY/models/<cell>/<Policy>.npz, for closed-loop trials (`!Nauts policies: [that file]`).
  `--reference MODEL --fresh-from K`: that model file (e.g. the shipped one) and every cell's
  calibrated model scored on the held-out episodes numbered K and above only (episodes the
  reference was not trained on, when it came from the first K episodes of the same seed).
- `optimizers`: Adam against the zeroth-order method on the same policy, batches, steps and
  seed (fit 256, score 256: ZO needs m + 1 = 9 evaluations per step); the loss against
  function evaluations and against wall time, and held-out scores.
- `anchors`: for every policy, the RBF-SVGP (GPyTorch) and the small CNN
  (`nauts_drake.prediction.anchors`) on the same split, beside the shipped ConvNet-GP model
  (its held-out scores and training time are in its model file's header).

Run on one thread per process (OMP_NUM_THREADS=1) so that two studies share a 2-core machine.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import json
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from nauts_drake.data.dataset import LoadPolicySamples  # noqa: E402
from nauts_drake.io import AtomicWriteText  # noqa: E402
from nauts_drake.jobs.train import Calibrated  # noqa: E402
from nauts_drake.prediction.anchors import AnchorConfig, TrainCnnRegressor, TrainRbfSvgp  # noqa: E402
from nauts_drake.prediction.evaluate import HeldOutMetrics, Score  # noqa: E402
from nauts_drake.prediction.model_file import ReadModelFile, WriteModelFile  # noqa: E402
from nauts_drake.prediction.predictor import PredictorCore
from nauts_drake.prediction.train import MakeModel, ToModelFile, Train, TrainConfig  # noqa: E402

torch.set_num_threads(1)
POLICIES = ("MaxSpeed", "ObstacleAvoidance", "MinSteering", "AdaptiveManeuvers", "NoBias")
CURVE_SIZES = ("1000", "3000", "all")
DT = 0.2


def Subset(data: dict[str, np.ndarray], size: int | None, seed: int) -> dict[str, np.ndarray]:
    """Whole episodes in a seeded random order until `size` samples, cut to `size`."""
    if size is None or size >= len(data["goal"]):
        return data
    keys = np.char.add(data["terrain"].astype(str), data["episode"].astype(str))
    episodes = np.unique(keys)
    rows = []
    for e in np.random.default_rng(seed).permutation(episodes):
        rows.extend(np.flatnonzero(keys == e))
        if len(rows) >= size:
            break
    rows = np.sort(np.asarray(rows[:size]))
    return {k: v[rows] for k, v in data.items()}


def ConvNetGpCell(train, held, config: TrainConfig, model_path: Path | None = None) -> dict:
    """Held-out scores under Eq. 1's shared noise; with `model_path`, also the calibrated model
    file there and its held-out scores under the per-output noise (`calibrated`)."""
    start = time.perf_counter()
    model, posterior, log = Train(train, config)
    seconds = time.perf_counter() - start
    model_file = ToModelFile(model, posterior, model_path.stem if model_path else "study", DT, {
        "train_config": dc.asdict(config), "training_seconds": seconds,
        "data": {"train_samples": len(train["goal"]), "validation_samples": len(held["goal"])}})
    core = PredictorCore(model_file)
    metrics = HeldOutMetrics(core, float(model.log_noise_variance.exp()), held, DT,
                             model.output_scale.mean)
    cell = {"train_samples": len(train["goal"]), "inducing": config.inducing,
            "seconds": seconds, **metrics, "log": dc.asdict(log)}
    if model_path is not None:
        calibrated = Calibrated(model_file, train, held)
        model_path.parent.mkdir(parents=True, exist_ok=True)
        WriteModelFile(model_path, calibrated)
        cell["calibrated"] = calibrated.header["held_out"]
        cell["model_file"] = str(model_path)
    return cell


def AnchorCell(kind: str, train, held, config: AnchorConfig) -> dict:
    model = MakeModel(train, TrainConfig())
    result = (TrainRbfSvgp if kind == "rbf_svgp" else TrainCnnRegressor)(model, train, config)
    start = time.perf_counter()
    mean, variance = result.predict(held["observation"], held["goal"])
    latency = (time.perf_counter() - start) / len(mean)
    flat = model.output_scale.Undo(mean)
    t = model.horizon
    actions, states = flat[:, :2 * t].reshape(-1, t, 2), flat[:, 2 * t:].reshape(-1, t, 3)
    scores = Score(actions, states, variance, model.output_scale.std, held, DT,
                   model.output_scale.mean)
    return {"train_samples": len(train["goal"]), "seconds": result.seconds,
            "batched_latency_ms": 1000 * latency, **scores}


def Cached(out: Path, name: str, compute) -> dict:
    path = out / f"{name}.json"
    if path.exists():
        return json.loads(path.read_text())
    print(f"running {name} ...", flush=True)
    result = compute()
    AtomicWriteText(path, json.dumps(result) + "\n")
    print(f"  {name}: {Brief(result)}", flush=True)
    return result


def Brief(result: dict) -> str:
    r = result["rmse"]
    return (f"nll {result['nll']:.1f} rmse v {r['v']:.3f} omega {r['omega']:.3f} dx_T "
            f"{r['dx_T']:.3f} dyaw_T {r['dyaw_T']:.3f} coverage {result['coverage_2sigma']}"
            f" {result['seconds']:.0f} s")


def Row(name: str, r: dict, seconds: float | None) -> str:
    e, c = r["rmse"], r.get("coverage_2sigma")
    time_cell = f"{seconds:.0f}" if seconds is not None else "—"
    nll = f"{r['nll']:.1f}" if r.get("nll") is not None else "—"
    coverage = f"{c['actions']:.2f} / {c['states']:.2f}" if c else "—"
    return (f"| {name} | {nll} | {e['v']:.3f} | {e['omega']:.3f} | {e['dx_T']:.3f} | "
            f"{e['dy_T']:.3f} | {e['dyaw_T']:.3f} | {coverage} | {time_cell} |")


HEADER = ("| | held-out NLL | RMSE v (m/s) | RMSE ω (rad/s) | RMSE dx_T (m) | RMSE dy_T (m) | "
          "RMSE dyaw_T (rad) | 2σ coverage (actions / states) | training (s) |\n"
          "|---|---|---|---|---|---|---|---|---|")


def Curve(args, out: Path) -> None:
    train = LoadPolicySamples(args.data, args.policy, "train")
    held = LoadPolicySamples(args.data, args.policy, "validation")
    rows, wider = [], []
    cells = [(size, 128) for size in args.sizes] + [(args.sizes[-1], m) for m in args.inducing
                                                     if m != 128]
    for size, m in cells:
        name = f"curve_{args.policy}_{size}" + (f"_m{m}" if m != 128 else "")
        config = TrainConfig(steps=args.steps, inducing=m, seed=0)
        cell = Cached(out, name, lambda s=size, c=config, n=name: ConvNetGpCell(
            Subset(train, None if s == "all" else int(s), 0), held, c,
            out / "models" / n / f"{args.policy}.npz"))
        (rows if m == 128 else wider).append(cell)
    print(f"\nlearning curve, {args.policy} (Adam, {args.steps} steps; held-out: "
          f"{rows[0]['samples']} samples; NLL under Eq. 1's shared noise, in brackets under "
          "the per-output noise the shipped files carry)\n")
    print(HEADER.replace("| |", "| training samples, m |", 1))
    for cell in rows + wider:
        calibrated = cell.get("calibrated", {}).get("nll")
        label = f"{cell['train_samples']}, {cell.get('inducing', 128)}"
        line = Row(label, cell, cell["seconds"])
        if calibrated is not None:
            line = line.replace(f"| {cell['nll']:.1f} |",
                                f"| {cell['nll']:.1f} ({calibrated:.1f}) |", 1)
        print(line)
    if args.reference:
        fresh = {k: v[held["episode"] >= args.fresh_from] for k, v in held.items()}
        print(f"\non the {len(fresh['goal'])} held-out samples of episodes >= {args.fresh_from}"
              f" (per-output noise):\n")
        print(HEADER.replace("| |", "| model |", 1))
        files = [(Path(args.reference).name + " (reference)", Path(args.reference))] + [
            (f"{c['train_samples']}, m = {c.get('inducing', 128)}", Path(c["model_file"]))
            for c in rows + wider if "model_file" in c]
        for label, path in files:
            model_file = ReadModelFile(path)
            core = PredictorCore(model_file)
            mean = model_file.arrays["output_mean"].astype(np.float64)
            r = HeldOutMetrics(core, model_file.arrays["output_noise"], fresh, DT, mean)
            print(Row(label, r, None))
    if args.figures:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        n = [c["train_samples"] for c in rows]
        fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.4))
        left.plot(n, [c["nll"] for c in rows], "o-", label="Eq. 1's shared noise")
        if all("calibrated" in c for c in rows):
            left.plot(n, [c["calibrated"]["nll"] for c in rows], "s--",
                      label="per-output noise (as shipped)")
            left.legend(fontsize=7)
        left.set(xscale="log", xlabel="training samples", ylabel="held-out NLL (45 outputs)")
        for key, label in (("v", "v (m/s)"), ("omega", "ω (rad/s)"), ("dx_T", "dx_T (m)"),
                           ("dyaw_T", "dyaw_T (rad)")):
            right.plot(n, [c["rmse"][key] for c in rows], "o-", label=label)
        right.plot(n, [rows[0]["rmse_constant_velocity"]["v"]] * len(n), "k:",
                   label="v, constant velocity")
        right.set(xscale="log", xlabel="training samples", ylabel="held-out RMSE")
        right.legend(fontsize=7)
        for axis in (left, right):
            axis.set_xticks(n, [f"{k:,}" for k in n])
            axis.minorticks_off()
        fig.suptitle(f"{args.policy}: ConvNet-GP learning curve (m = 128)")
        fig.tight_layout()
        Save(fig, Path(args.figures) / "prediction_learning_curve.png")


def Optimizers(args, out: Path) -> None:
    train = LoadPolicySamples(args.data, args.policy, "train")
    held = LoadPolicySamples(args.data, args.policy, "validation")
    cells = {}
    for optimizer in ("adam", "zo"):
        config = TrainConfig(optimizer=optimizer, steps=args.steps, fit_batch=256,
                             eval_batch=256, seed=0)
        cells[optimizer] = Cached(out, f"optimizer_{args.policy}_{optimizer}",
                                  lambda c=config: ConvNetGpCell(train, held, c))
    print(f"\nZO against Adam, {args.policy} ({args.steps} steps each, batches 256 + 256)\n")
    print("| optimizer | evaluations | wall (s) | final loss (mean of last 10 steps) | "
          "held-out NLL | RMSE v | RMSE ω | RMSE dyaw_T |\n|---|---|---|---|---|---|---|---|")
    for name, c in cells.items():
        log = c["log"]
        print(f"| {name} | {log['evaluations'][-1]} | {log['wall_s'][-1]:.0f} | "
              f"{np.mean(log['loss'][-10:]):.3f} | {c['nll']:.1f} | {c['rmse']['v']:.3f} | "
              f"{c['rmse']['omega']:.3f} | {c['rmse']['dyaw_T']:.3f} |")
    if args.figures:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
        for name, c in cells.items():
            log = c["log"]
            smooth = np.convolve(log["loss"], np.ones(10) / 10, mode="valid")
            left.plot(log["evaluations"][9:], smooth, label=name)
            right.plot(log["wall_s"][9:], smooth, label=name)
        left.set(xlabel="evaluations of L", ylabel="Eq. 1 loss (10-step mean)")
        right.set(xlabel="wall time (s, one thread)")
        left.legend()
        fig.suptitle(f"{args.policy}: zeroth-order vs Adam")
        fig.tight_layout()
        Save(fig, Path(args.figures) / "prediction_optimizers.png")


def Anchors(args, out: Path) -> None:
    print("\nanchors on the same split (held-out episodes)\n")
    print(HEADER.replace("| |", "| policy, model |", 1))
    config = AnchorConfig(epochs=args.epochs)
    for policy in POLICIES:
        train = LoadPolicySamples(args.data, policy, "train")
        held = LoadPolicySamples(args.data, policy, "validation")
        shipped = Path(args.models) / f"{policy}.npz"
        if shipped.exists():
            h = ReadModelFile(shipped).header
            print(Row(f"{policy}, ConvNet-GP (shipped: per-output noise)", h["held_out"],
                      h["training_seconds"]))
            if "held_out_shared_noise" in h:
                print(Row(f"{policy}, ConvNet-GP (Eq. 1's shared noise)",
                          h["held_out_shared_noise"], h["training_seconds"]))
            cv = h["held_out"]
            print(Row(f"{policy}, constant velocity", {"rmse": cv["rmse_constant_velocity"]},
                      None))
        for kind in ("rbf_svgp", "cnn"):
            cell = Cached(out, f"anchor_{policy}_{kind}",
                          lambda k=kind, t=train, v=held: AnchorCell(k, t, v, config))
            print(Row(f"{policy}, {kind}", cell, cell["seconds"]))


def Save(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".tmp.png")
    fig.savefig(temporary, dpi=110)
    os.replace(temporary, path)
    print(f"wrote {path}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--parts", nargs="+", default=["curve", "optimizers", "anchors"],
                        choices=["curve", "optimizers", "anchors"])
    parser.add_argument("--policy", default="AdaptiveManeuvers")
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--sizes", nargs="+", default=list(CURVE_SIZES),
                        help="curve: training samples per cell, or 'all' (default 1000 3000 "
                        "all)")
    parser.add_argument("--inducing", nargs="+", type=int, default=[128],
                        help="curve: values of m; those other than 128 at the largest size")
    parser.add_argument("--reference", default=None, metavar="MODEL",
                        help="curve: a model file scored beside the cells (--fresh-from)")
    parser.add_argument("--fresh-from", type=int, default=0, metavar="K",
                        help="curve: with --reference, score on held-out episodes >= K only")
    parser.add_argument("--epochs", type=int, default=30, help="anchor training epochs")
    parser.add_argument("--models", default="models/policies")
    parser.add_argument("--figures", default=None)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for part in args.parts:
        {"curve": Curve, "optimizers": Optimizers, "anchors": Anchors}[part](args, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Writes the model card of a folder of policy models from their headers (models/policies/).

    python examples/policy_model_card.py [models/policies]

Every figure comes from the model files themselves: the data summary, the training command,
optimizer and time, and the held-out metrics the training job computed on the dataset's
held-out episodes (nauts_drake.jobs.train, nauts_drake.prediction.evaluate).
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.io import AtomicWriteText  # noqa: E402
from nauts_drake.prediction.model_file import ReadModelFile  # noqa: E402

ORDER = ("MaxSpeed", "ObstacleAvoidance", "MinSteering", "AdaptiveManeuvers", "NoBias")
NOT_POLICY_MODELS = ("negotiation.npz", "oracle_learned.npz")
"""The other files beside the policy models: V* of Eq. 3 and the learned oracle's table."""


def Card(folder: Path) -> str:
    models = {p.stem: ReadModelFile(p) for p in sorted(folder.glob("*.npz"))
              if p.name not in NOT_POLICY_MODELS}
    names = [n for n in ORDER if n in models] + sorted(set(models) - set(ORDER))
    first = models[names[0]].header
    lines = [
        "# Policy models: model card", "",
        "One ConvNet-GP shallow GP per demonstrator (docs/prediction.md): f(o, g) -> the next "
        f"T = {first['horizon']} commands [v, ω] and states [dx, dy, dyaw] at dt = "
        f"{first['dt']} s, with a predictive variance. Written by "
        f"`python examples/policy_model_card.py {_Shown(folder)}` from the files' headers.",
        "",
        "## Data and training", "",
        "| policy | train samples (episodes) | held-out samples (episodes) | optimizer | steps | "
        "m | training (s) | file (KB) |", "|---|---:|---:|---|---:|---:|---:|---:|"]
    for name in names:
        h, d = models[name].header, models[name].header["data"]
        c = h["train_config"]
        lines.append(f"| {name} | {d['train_samples']} ({d['train_episodes']}) | "
                     f"{d['validation_samples']} ({d['validation_episodes']}) | {h['optimizer']} | "
                     f"{c['steps']} | {c['inducing']} | {h['training_seconds']:.0f} | "
                     f"{(folder / f'{name}.npz').stat().st_size // 1024} |")
    shipped = folder.resolve() == (REPO / "models" / "policies").resolve()
    if shipped:
        lines += ["", f"Terrains: {', '.join(first['data']['terrains'])}. Command: "
                  f"`{first['command']}` (MaxSpeed's; the others differ in `--policy`; on the "
                  "dataset of `nauts-drake collect --policy all "
                  "--samples 10000 --workers 2 --seed 0`, split by `nauts-drake data split`); then "
                  "`nauts-drake train --data /work/data/demos --policy all --out models/policies "
                  "--recalibrate` added the per-output noise."]
    else:
        lines += ["", f"Terrains: {', '.join(first['data']['terrains'])}. Goal input: "
                  f"{first.get('goal_input', 'hindsight')} (docs/prediction.md, 'Closed-loop "
                  f"imitation'). Data: `{first['data']['dir']}`. Command: `{first['command']}` "
                  "(MaxSpeed's; the others differ in `--policy`)."]
        if first.get("observation_features"):
            lines[-1] += (f" Observation features: {', '.join(first['observation_features'])} "
                          "(computed from the camera tensor before the kernel, "
                          "nauts_drake/prediction/features.py).")
    for name in names:  # models trained on another dataset than the first's
        h = models[name].header
        if shipped and h["data"]["dir"] != first["data"]["dir"]:
            lines += ["", f"{name}: trained on another dataset, `{h['data']['dir']}` "
                      f"({', '.join(h['data']['terrains'])}), by `{h['command']}` (its "
                      "collection and the learning curve that chose its size: "
                      "docs/prediction.md#learning-curve); its held-out scores below are on "
                      "that dataset's held-out episodes, not the others'."]
    lines += ["", "## Held-out quality", "",
              "RMSE of v and ω over the horizon and of dx, dy, dyaw at its end; in brackets the "
              "constant-velocity predictor / the policy's mean behaviour on the same samples. "
              "2σ coverage: the share of held-out targets inside mean ± 2σ (calibrated: about "
              "0.95). NLL: Gaussian negative log predictive density, standardized outputs, "
              f"summed over the {5 * first['horizon']} outputs, with the per-output noise the "
              "files carry (`nauts-drake train --recalibrate`; in brackets with the one noise "
              "variance Eq. 1 learns for all outputs).", "",
              "| policy | NLL | RMSE v (m/s) | RMSE ω (rad/s) | RMSE dx_T (m) | RMSE dy_T (m) | "
              "RMSE dyaw_T (rad) | 2σ coverage actions / states |",
              "|---|---:|---|---|---|---|---|---|"]
    for name in names:
        held = models[name].header["held_out"]
        cells = [f"{held['rmse'][k]:.3f} ({held['rmse_constant_velocity'][k]:.3f} / "
                 f"{held['rmse_mean_behaviour'][k]:.3f})"
                 for k in ("v", "omega", "dx_T", "dy_T", "dyaw_T")]
        c = held["coverage_2sigma"]
        shared = models[name].header.get("held_out_shared_noise")
        nll = f"{held['nll']:.1f}" + (f" ({shared['nll']:.1f})" if shared else "")
        lines.append(f"| {name} | {nll} | {' | '.join(cells)} | "
                     f"{c['actions']:.3f} / {c['states']:.3f} |")
    lines += ["", "Hyperparameters (learned, Eq. 1): ", "",
              "| policy | σ_w² | σ_b² | σ_rw² | σ_rb² | goal length (m) | noise | goal reach (m) |",
              "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name in names:
        h = models[name].header
        p = h["params"]
        lines.append(f"| {name} | {p['weight_variance']:.3f} | {p['bias_variance']:.3f} | "
                     f"{p['readout_weight_variance']:.3f} | {p['readout_bias_variance']:.4f} | "
                     f"{h['goal_length']:.3f} | {h['noise_variance']:.3f} | "
                     f"{h['goal_reach']:.2f} |")
    hindsight = first.get("goal_input", "hindsight") == "hindsight"
    lines += ["", ("dx_T and dy_T are small by construction: the goal input is the hindsight "
              "displacement at T (DESIGN.md), so the final displacement is largely given; "
              if hindsight else "The goal input is the teacher's goal clipped to the reach, "
              "so dx_T and dy_T are forecast, not given (larger RMSE than the hindsight "
              "models'); ") + "at "
              "control time the goal is clipped to the policy's goal reach. Limits: trained on "
              "the six training terrains only (no tall grass, no forest test textures); "
              "MinSteering's speed is constant by design (RMSE v = 0).", ""]
    negotiation = folder / "negotiation.npz"
    if negotiation.exists():
        lines += NegotiationCard(negotiation)
    return "\n".join(lines)


def _Shown(folder: Path) -> str:
    """The folder as the command line would name it (relative to the repository if inside)."""
    try:
        return str(folder.resolve().relative_to(REPO))
    except ValueError:
        return str(folder)


def NegotiationCard(path: Path) -> list[str]:
    """The section on V* (`nauts-drake train-negotiation`, `!Nauts v_start: trained`)."""
    from nauts_drake.negotiation.training import ReadNegotiationFile

    h, v = ReadNegotiationFile(path)
    names = h["policies"]
    lines = ["## Negotiation weights V* (`negotiation.npz`)", "",
             f"V* of Eq. 3 (its V terms, the models above fixed), {v.shape[0]} x {v.shape[1]}, "
             f"fitted on {h['samples']} training samples of `{h['data']}` "
             f"({', '.join(h['data_policies'])}'s episodes), regret `{h['regret']}`, lambda3 = "
             f"{h['lambda3']}, lambda4 = {h['lambda4']}; {h['iterations']} reweighting "
             f"iterations. Command: `{h['command']}`. `!Nauts v_start: trained` starts the "
             "negotiator from it (docs/nauts.md).", "",
             f"Mean weights w = V* o on the {h['weights_by_terrain_on']} samples, by terrain:",
             "", "| terrain | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    for terrain, weights in h["weights_by_terrain"].items():
        lines.append(f"| {terrain} | " + " | ".join(f"{weights[n]:.3f}" for n in names) + " |")
    return lines + [""]


def main() -> int:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "models" / "policies"
    AtomicWriteText(folder / "README.md", Card(folder))
    print(folder / "README.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

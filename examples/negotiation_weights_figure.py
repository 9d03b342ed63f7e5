"""Draw docs/figures/negotiation_weights.png: negotiated weights vs regrets, synthetic example.

Run:  /work/venv/bin/python examples/negotiation_weights_figure.py [--out PATH]

Left: N = 5 policies, policy 0 with regret r*, the other four with ``c`` times as much at every
step; the weight of policy 0 and of one other policy for the three ways of solving Eq. 4
(exact / Alg. 1 with the restored constraint, Alg. 1 as printed then rescaled, OSQP with the
floor w_min = 0.02), against c. The exact weights favour the best policy only for c >= N - 1 and
give it zero weight at c = 2.
Right: a synthetic drive, five policies whose regrets change as the "terrain" changes (policy
0 best at first, policy 2 best in the middle); regrets on top, negotiated weights below.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nauts_drake.negotiation import NegotiationConfig, Solve, WarmStartedNegotiation  # noqa: E402

N = 5
T = 9
CONFIGS = {
    "Alg. 1 + Lagrange (exact Eq. 4 weights)": NegotiationConfig(),
    "Alg. 1 as printed, rescaled (normalize)": NegotiationConfig(constraint="normalize"),
    "OSQP, floor w_min = 0.02": NegotiationConfig(solver="osqp", w_min=0.02),
}
STYLES = ("-", "--", ":")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parents[1] / "docs" / "figures"
                        / "negotiation_weights.png")
    args = parser.parse_args()

    fig, axes = plt.subplots(2, 2, figsize=(10, 6.2), height_ratios=(1, 1.3))
    gs = axes[0, 0].get_gridspec()
    for ax in axes[:, 0]:
        ax.remove()
    left = fig.add_subplot(gs[:, 0])
    _proportional_panel(left)
    _drive_panels(axes[0, 1], axes[1, 1])
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


def _proportional_panel(ax: plt.Axes) -> None:
    o = np.ones(16)
    base = np.linspace(1.0, 2.0, T)
    factors = np.linspace(1.0, 8.0, 281)
    for (label, cfg), style in zip(CONFIGS.items(), STYLES, strict=True):
        best, other = [], []
        for c in factors:
            r = np.vstack([base] + [c * base] * (N - 1))
            w = Solve(o, r, None, cfg).weights
            best.append(w[0])
            other.append(w[1])
        ax.plot(factors, best, style, color="C0", label=f"best policy: {label}")
        ax.plot(factors, other, style, color="C3", label=f"each other policy: {label}")
    ax.axvline(N - 1, color="0.6", lw=0.8)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.annotate("c = N - 1", (N - 1, 0.9), xytext=(4, 0), textcoords="offset points",
                fontsize=8, color="0.4")
    ax.set_xlabel("regret of the other 4 policies / regret of the best (c)")
    ax.set_ylabel("weight")
    ax.set_title("N = 5, regrets proportional", fontsize=10)
    ax.legend(fontsize=6.5, loc="upper right")
    ax.set_ylim(-0.05, 1.0)


def _drive_panels(ax_r: plt.Axes, ax_w: plt.Axes) -> None:
    rng = np.random.default_rng(0)
    steps = np.arange(120)
    o_seq = rng.normal(size=(steps.size, 64)) * 0.05 + 1.0
    phase = np.clip((steps - 40) / 20.0, 0.0, 1.0) - np.clip((steps - 90) / 15.0, 0.0, 1.0)
    level = np.empty((steps.size, N))
    level[:, 0] = 1.0 + 3.0 * phase   # e.g. max speed: good on open ground, bad in grass
    level[:, 1] = 2.5 - 0.3 * phase
    level[:, 2] = 3.0 - 2.2 * phase   # e.g. obstacle avoidance: best in the middle stretch
    level[:, 3] = 2.0 + 0.5 * phase
    level[:, 4] = 2.2 + 0.2 * np.sin(steps / 9.0)
    profile = np.linspace(0.5, 1.5, T)
    for i in range(N):
        ax_r.plot(steps, level[:, i], color=f"C{i}", label=f"policy {i}")
    ax_r.set_ylabel("regret level")
    ax_r.set_title("synthetic drive: regrets (top) and weights (bottom)", fontsize=10)
    ax_r.legend(fontsize=7, ncol=5, loc="upper center")
    for (_label, cfg), style in zip(CONFIGS.items(), STYLES, strict=True):
        negotiator = WarmStartedNegotiation(cfg)
        weights = np.array([
            negotiator.Solve(o_seq[t], level[t][:, None] * profile[None, :]).weights
            for t in steps
        ])
        for i in range(N):
            ax_w.plot(steps, weights[:, i], style, color=f"C{i}", lw=1.2)
    ax_w.axhline(0.0, color="0.6", lw=0.8)
    ax_w.set_xlabel("negotiation step")
    ax_w.set_ylabel("weight")
    ax_w.text(0.01, 0.97, "solid: Lagrange, dashed: normalize, dotted: OSQP floor",
              transform=ax_w.transAxes, fontsize=7, va="top")


if __name__ == "__main__":
    main()

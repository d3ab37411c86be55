"""Figures of the robustness study (impc-bench robustness), from results/robustness.csv and the
disturbance runs' timeseries.csv only."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from impc_bench.results.plots import COLORS, save  # noqa: E402

METRIC = "rms_error_mean_deg"


def _color(controller: str) -> str:
    return COLORS.get(controller, "tab:purple")


def heatmaps(table: pd.DataFrame, path: Path) -> None:
    """Mean RMS error over payload x friction, one panel per controller (shared colour scale)."""
    rows = table[table["factor"] == "payload_friction"]
    controllers = list(dict.fromkeys(rows["controller"]))
    values = rows[f"{METRIC}_mean"].to_numpy(float)
    vmin, vmax = np.nanmin(values), np.nanmax(values)
    fig, axes = plt.subplots(1, len(controllers), figsize=(4.2 * len(controllers) + 1, 3.8), squeeze=False)
    for ax, controller in zip(axes[0], controllers):
        part = rows[rows["controller"] == controller]
        grid = part.pivot(index="robot.friction_scale", columns="robot.payload_mass", values=f"{METRIC}_mean")
        div = part.pivot(index="robot.friction_scale", columns="robot.payload_mass", values="divergence_rate")
        image = ax.imshow(grid.to_numpy(float), origin="lower", cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
        for (r, c), value in np.ndenumerate(grid.to_numpy(float)):
            text = "diverged" if div.to_numpy()[r, c] >= 1 else f"{100 * value:.1f}"
            ax.text(c, r, text, ha="center", va="center", color="w", fontsize=9)
        ax.set_xticks(range(grid.shape[1]), [f"{v:g}" for v in grid.columns])
        ax.set_yticks(range(grid.shape[0]), [f"{v:g}" for v in grid.index])
        ax.set_xlabel("payload [kg]")
        ax.set_title(controller.upper())
    axes[0, 0].set_ylabel("friction scale")
    fig.colorbar(image, ax=axes[0].tolist(), label="RMS error, mean over joints [deg] (cells: 1e-2 deg)")
    fig.suptitle("Robustness: payload x friction (Scenario 1)")
    save(fig, path)


def lines(table: pd.DataFrame, factor: str, key: str, xlabel: str, path: Path) -> None:
    """Mean RMS error and J against one factor's levels, 95 % t-interval bands where there are seeds."""
    rows = table[table["factor"] == factor]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for controller, part in rows.groupby("controller", sort=False):
        part = part.sort_values(key)
        for ax, metric in zip(axes, (METRIC, "cost_J")):
            x, y = part[key].to_numpy(float), part[f"{metric}_mean"].to_numpy(float)
            ax.plot(x, y, "-o", ms=4, color=_color(controller), label=controller.upper())
            low, high = part[f"{metric}_ci_low"].to_numpy(float), part[f"{metric}_ci_high"].to_numpy(float)
            if np.isfinite(low).any():
                ax.fill_between(x, low, high, color=_color(controller), alpha=0.2, lw=0)
            for xi, yi, rate in zip(x, y, part["divergence_rate"]):
                if rate > 0:
                    ax.annotate(f"{100 * rate:.0f} % div.", (xi, yi if np.isfinite(yi) else 0), fontsize=7)
    axes[0].set_ylabel("RMS error, mean over joints [deg]")
    axes[1].set_ylabel("J, eq. (39)")
    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    seeds = int(rows["runs"].max()) if len(rows) else 0
    spread = (f"bands: 95 % t-interval over {seeds} seeds" if seeds > 1
              else "one run per level: nothing random, no interval")
    fig.suptitle(f"Robustness: {xlabel} (Scenario 1; {spread})")
    fig.tight_layout()
    save(fig, path)


def randomized(table: pd.DataFrame, path: Path) -> None:
    rows = table[table["factor"] == "randomized"]
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    controllers = list(dict.fromkeys(rows["controller"]))
    for i, controller in enumerate(controllers):
        part = rows[rows["controller"] == controller].sort_values("robot.randomize")
        for j, (_, row) in enumerate(part.iterrows()):
            mean = row[f"{METRIC}_mean"]
            err = [[mean - row[f"{METRIC}_ci_low"]], [row[f"{METRIC}_ci_high"] - mean]] if np.isfinite(
                row[f"{METRIC}_ci_low"]) else None
            ax.errorbar(i + 0.2 * (j - 0.5), mean, yerr=err, fmt="o" if j else "s", color=_color(controller),
                        capsize=4, label=f"spread {row['robot.randomize']:g}" if i == 0 else None)
    ax.set_xticks(range(len(controllers)), [c.upper() for c in controllers])
    ax.set_ylabel("RMS error, mean over joints [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Robustness: randomised plants (mean and 95 % t-interval over seeds)", fontsize=10)
    fig.tight_layout()
    save(fig, path)


def disturbance_response(run_dir: Path, path: Path, duration: float) -> None:
    """Joint-1 tracking error around the torque pulse, one column per controller."""
    runs = []
    for summary_path in sorted(run_dir.glob("*/summary.json")):
        summary = json.loads(summary_path.read_text())
        if summary.get("config", {}).get("disturbance", {}).get("magnitude", 0) and "error" not in summary:
            runs.append((summary["controller"], summary, summary_path.parent / "timeseries.csv"))
    if not runs:
        return
    fig, axes = plt.subplots(1, len(runs), figsize=(3.8 * len(runs) + 1, 3.6), sharey=True, squeeze=False)
    for ax, (controller, summary, csv) in zip(axes[0], runs):
        frame = pd.read_csv(csv, usecols=["t", "q_ref_1", "q_meas_1"])
        start = summary["config"]["disturbance"]["start"]
        window = frame[(frame["t"] >= start - 0.2) & (frame["t"] <= start + 1.5)]
        ax.plot(window["t"] - start, np.degrees(window["q_ref_1"] - window["q_meas_1"]), color=_color(controller))
        ax.axvspan(0, summary["config"]["disturbance"]["duration"], color="k", alpha=0.1)
        ax.set_title(controller.upper())
        ax.set_xlabel("time after the pulse start [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("joint 1 error [deg]")
    magnitude = runs[0][1]["config"]["disturbance"]["magnitude"]
    fig.suptitle(f"Robustness: {magnitude:g} N m torque pulse on joint 1 (shaded: the pulse)")
    fig.tight_layout()
    save(fig, path)


def draw_all(table: pd.DataFrame, factor_dirs: dict[str, Path], results: Path, duration: float) -> None:
    heatmaps(table, results / "robustness_payload_friction.png")
    lines(table, "delay", "plant.actuation_delay", "actuation delay [control periods]",
          results / "robustness_delay.png")
    lines(table, "noise", "sensor.noise_counts", "encoder noise [counts, std]", results / "robustness_noise.png")
    randomized(table, results / "robustness_randomized.png")
    disturbance_response(factor_dirs["disturbance"], results / "robustness_disturbance.png", duration)

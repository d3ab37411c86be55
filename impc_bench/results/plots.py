"""Figures drawn only from recorded data (timeseries.csv frames and summaries), matplotlib Agg."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from impc_bench.util.files import atomic_write  # noqa: E402

COLORS = {"impc": "tab:blue", "tdc": "tab:red", "tsmc": "tab:green", "ctc": "tab:purple"}


def joint_count(frame: pd.DataFrame) -> int:
    """How many joints a timeseries frame records (its torque_<j> columns)."""
    return sum(1 for column in frame.columns if column.startswith("torque_"))


def save(fig: plt.Figure, path: Path) -> None:
    atomic_write(Path(path), lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


def tracking_error_deg(frame: pd.DataFrame, joint: int) -> np.ndarray:
    return np.degrees(frame[f"q_ref_{joint}"].to_numpy() - frame[f"q_meas_{joint}"].to_numpy())


def joint_value(value: Any, joint: int) -> Any:
    """Joint ``joint``'s (1-based) entry of a per-joint list; a number applies to every joint."""
    return value[joint - 1] if isinstance(value, (list, tuple)) else value


def draw_limit(ax: plt.Axes, limit: float | None) -> None:
    if limit is not None:
        for sign in (1, -1):
            ax.axhline(sign * limit, color="k", ls="--", lw=0.8)


def save_run_figure(frame: pd.DataFrame, summary: Mapping[str, Any], path: Path) -> None:
    """The run's figure (``run_figure``) as a PNG."""
    save(run_figure(frame, summary), path)


def run_figure(frame: pd.DataFrame, summary: Mapping[str, Any]) -> plt.Figure:
    """Tracking error (deg) and torque (N m) of each joint for one run."""
    n = joint_count(frame)
    fig, axes = plt.subplots(n, 2, figsize=(11, 1.7 * n + 1.9), sharex=True, squeeze=False)
    t = frame["t"].to_numpy()
    color = COLORS.get(summary["controller"], "tab:blue")
    for j in range(1, n + 1):
        axes[j - 1, 0].plot(t, tracking_error_deg(frame, j), color=color, lw=0.7)
        axes[j - 1, 0].set_ylabel(f"joint {j} error [deg]")
        axes[j - 1, 1].plot(t, frame[f"torque_{j}"], color=color, lw=0.7)
        axes[j - 1, 1].set_ylabel(f"joint {j} torque [N m]")
        draw_limit(axes[j - 1, 1], joint_value(summary["limits"]["torque"], j))
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    title = f"scenario {summary['scenario']} {summary['variant']} — {summary.get('name', summary['controller'])}"
    if summary.get("diverged"):
        title += f" (diverged at {summary['diverged_at_s']:.3f} s)"
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def save_comparison(frames: Mapping[str, pd.DataFrame], column: str, ylabel: str, path: Path,
                    title: str, transform=None, limit: float | list[float] | None = None) -> None:
    """One row per joint, one column per labelled run, y shared along each row: no run's trace
    (a chattering one, say) can hide another's."""
    labels = list(frames)
    n = joint_count(next(iter(frames.values())))
    fig, axes = plt.subplots(n, len(labels), figsize=(3.6 * len(labels) + 1.2, 1.7 * n + 1.9), sharex=True,
                             sharey="row", squeeze=False)
    for c, label in enumerate(labels):
        frame = frames[label]
        color = COLORS.get(label.rsplit("/", 1)[-1], "tab:blue")
        for j in range(1, n + 1):
            y = transform(frame, j) if transform else frame[f"{column}_{j}"].to_numpy()
            ax = axes[j - 1, c]
            ax.plot(frame["t"], y, lw=0.7, color=color)
            draw_limit(ax, joint_value(limit, j))
            ax.grid(alpha=0.3)
        axes[0, c].set_title(label, fontsize=10)
        axes[-1, c].set_xlabel("time [s]")
    for j in range(1, n + 1):
        axes[j - 1, 0].set_ylabel(f"joint {j} {ylabel}")
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, path)

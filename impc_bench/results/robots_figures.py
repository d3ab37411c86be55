"""The robots comparison (impc-bench reproduce step "robots"): results/robots.csv and
results/fig14_robots.png, from the collected runs' summaries only.

Every robot of conf/robot/ runs Scenario 1 with IMPC, TDC and TSMC at its configured (paper-
procedure) parameters and at its equal-budget tuned presets (tuning=tuned), and Scenarios 2-5 with
IMPC (Table I on the paper's arm, derived from the
robot's own limits on the others, impc_bench/sim/scenarios.py).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from impc_bench.results.plots import COLORS, save  # noqa: E402
from impc_bench.study.aggregate import joint_columns  # noqa: E402

ROBOTS_DIR = "robots"  # below the reproduce runs folder: robots/<conf name>/s<scenario>/<controller>
PER_JOINT = ("rms_error_deg", "rms_delta_u", "max_abs_torque", "limit_torque", "violation_position",
             "violation_velocity", "violation_torque")
CONTROLLER_ORDER = ("impc", "tdc", "tsmc", "ctc")


def robots_table(all_runs: pd.DataFrame) -> pd.DataFrame:
    """One row per robot, scenario and controller: J, per-joint RMS error, RMS du, max torque and its
    limit, constraint excess, divergence, and the means over the robot's joints."""
    runs = all_runs[all_runs["run_dir"].astype(str).str.startswith(ROBOTS_DIR + "/")].copy()
    if runs.empty:
        return runs
    runs["robot_config"] = runs["run_dir"].astype(str).str.split("/").str[1]
    if "preset" not in runs:
        runs["preset"] = "paper"
    runs["preset"] = runs["preset"].fillna("paper")
    keep = ["robot_config", "robot", "joints", "scenario", "preset", "controller", "cost_J", "diverged",
            "divergence_reason"]
    keep = [k for k in keep if k in runs]
    for key in PER_JOINT:
        keep += joint_columns(runs.columns, key)
    table = runs[keep].copy()
    for key in ("rms_error_deg", "rms_delta_u"):
        table[f"{key}_mean"] = runs[joint_columns(runs.columns, key)].mean(axis=1, skipna=True)
    table["max_abs_torque_max"] = runs[joint_columns(runs.columns, "max_abs_torque")].max(axis=1, skipna=True)
    order = {c: i for i, c in enumerate(CONTROLLER_ORDER)}
    table["_order"] = table["controller"].map(lambda c: order.get(c, len(order)))
    return table.sort_values(["joints", "robot", "scenario", "preset", "_order"]).drop(columns="_order").reset_index(
        drop=True)


def robots_figure(table: pd.DataFrame, path: Path) -> None:
    """Scenario 1 per robot at the configured (paper-procedure) parameters: J (log), mean RMS error and mean
    RMS du over the joints, one bar per controller (the tuned presets: REPORT's robots table)."""
    s1 = table[(table["scenario"].astype(str) == "1") & (table.get("preset", "paper") == "paper")]
    robots = list(dict.fromkeys(s1["robot"]))
    controllers = [c for c in CONTROLLER_ORDER if c in set(s1["controller"])]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    width = 0.8 / max(len(controllers), 1)
    # every panel on a log axis: the arms' numbers span orders of magnitude (planar2's bars vanish on a linear one)
    metrics = (("cost_J", "J, eq. (39) (log)", 1.0),
               ("rms_error_deg_mean", "RMS error, mean over joints [1e-2 deg] (log)", 100.0),
               ("rms_delta_u_mean", "RMS du, mean over joints [N m] (log)", 1.0))
    for ax, (key, label, scale) in zip(axes, metrics):
        for i, controller in enumerate(controllers):
            values = [scale * float(s1[(s1["robot"] == r) & (s1["controller"] == controller)][key].iloc[0])
                      if len(s1[(s1["robot"] == r) & (s1["controller"] == controller)]) else np.nan for r in robots]
            x = np.arange(len(robots)) + (i - (len(controllers) - 1) / 2) * width
            ax.bar(x, values, width, color=COLORS.get(controller, "tab:purple"), label=controller.upper())
        joints = [int(s1[s1["robot"] == r]["joints"].iloc[0]) for r in robots]
        # (arm3dof_calibrated beside arm3dof: names broken at "_" so that neighbouring labels do not overlap)
        ax.set_xticks(range(len(robots)), ["\n".join([*r.split("_"), f"({n} joints)"]) for r, n in zip(robots, joints)],
                      fontsize=8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
        ax.set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 14 — Scenario 1 on every robot (configured parameters; the paper's arm is arm3dof)")
    fig.tight_layout()
    save(fig, path)

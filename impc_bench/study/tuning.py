"""Equal-budget tuning: reading the Optuna sweeps' trials, their Pareto fronts, the tuned preset.

The searches themselves are ordinary Hydra multiruns (``python -m impc_bench search=tdc``,
conf/search/); ``scripts/tune.py`` runs them for every controller. This module turns their
run folders into ``results/pareto.csv`` (one row per trial), picks one preset per controller from
its front by J of eq. (39) (the fixed metric), and writes ``conf/tuning/tuned.yaml``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml
from omegaconf import OmegaConf

from impc_bench.config import Config

CONTROLLERS = ("tdc", "tsmc", "impc")
OBJECTIVE_COLUMNS = ("rms_error_mean_deg", "rms_delta_u_mean")
PARAM_PREFIX = "param."


def pareto_mask(values: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (K, m; all minimised) that no other row dominates (<= in all, < in one)."""
    values = np.asarray(values, float)
    keep = np.ones(len(values), bool)
    for i, row in enumerate(values):
        dominated = np.all(values <= row, axis=1) & np.any(values < row, axis=1)
        keep[i] = not dominated.any()
    return keep


def _overrides(job_dir: Path) -> list[str]:
    path = job_dir / ".hydra" / "overrides.yaml"
    return list(yaml.safe_load(path.read_text()) or []) if path.is_file() else []


def read_trials(sweep_dir: Path, controller: str) -> pd.DataFrame:
    """One row per trial folder of one controller's sweep: objectives, J, rejection, parameters."""
    rows = []
    for path in sorted(Path(sweep_dir).glob("trial_*/summary.json"), key=lambda p: int(p.parent.name[6:])):
        summary = json.loads(path.read_text())
        trial = summary.get("trial") or {}
        values = trial.get("values") or [np.nan, np.nan]
        row: dict[str, Any] = {
            "controller": controller, "source": "search", "trial": int(path.parent.name[6:]),
            OBJECTIVE_COLUMNS[0]: values[0], OBJECTIVE_COLUMNS[1]: values[1],
            "cost_J": summary.get("cost_J"), "hardware_limit_fraction": summary.get("hardware_limit_fraction"),
            "rejected": trial.get("rejected") or summary.get("error"), "duration": summary.get("duration"),
        }
        for override in _overrides(path.parent):
            key, _, value = override.partition("=")
            if key.startswith(f"{controller}."):
                row[PARAM_PREFIX + key] = yaml.safe_load(value)
        rows.append(row)
    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    frame["pareto"] = False
    valid = frame["rejected"].isna()
    if valid.any():
        front = pareto_mask(frame.loc[valid, list(OBJECTIVE_COLUMNS)].to_numpy())
        frame.loc[frame.index[valid][front], "pareto"] = True
    return frame


def pick(trials: pd.DataFrame) -> pd.Series:
    """The tuned preset of one controller: on its Pareto front, the lowest J (eq. 39)."""
    front = trials[trials["pareto"] & (trials["source"] == "search")]
    if front.empty:
        raise ValueError(f"no valid trial for {trials['controller'].iloc[0]}: every trial failed")
    return front.loc[front["cost_J"].idxmin()]


def preset_section(controller: str, row: pd.Series) -> dict[str, Any]:
    """The parameters a trial of ``controller`` set, as its config section's fields (whole lists)."""
    prefix = f"{PARAM_PREFIX}{controller}."
    section = OmegaConf.structured(Config)[controller]
    changed = set()
    for column, value in row.items():
        if column.startswith(prefix) and not pd.isna(value):
            key = column[len(prefix):]
            OmegaConf.update(section, key, value.item() if hasattr(value, "item") else value, merge=True)
            changed.add(key.split(".")[0])
    data = OmegaConf.to_container(section)
    return {k: v for k, v in data.items() if k in changed}


def write_preset(path: Path, picks: dict[str, pd.Series], header: str) -> None:
    """conf/tuning/tuned.yaml: the picked parameters of every controller (Hydra, global package)."""
    body = {c: preset_section(c, row) for c, row in picks.items()}
    lines = ["# @package _global_"] + [f"# {line}".rstrip() for line in header.splitlines()]
    body["preset"] = "tuned"
    text = "\n".join(lines) + "\n" + yaml.safe_dump(body, sort_keys=True, default_flow_style=None)
    from impc_bench.util.files import write_text

    write_text(path, text)

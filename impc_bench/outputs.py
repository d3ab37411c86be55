"""Writing a run's files: timeseries.csv, summary.json, PNGs. Every file is written atomically
(temp file in the same folder, then rename), and summary.json last, so a folder with a
summary.json holds complete outputs."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import tempfile
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from impc_bench.config import PACKAGE_ROOT
from impc_bench.runner import VECTOR_SIGNALS, EpisodeResult

TRACKED_PACKAGES = ("impc-bench", "mujoco", "numpy", "scipy", "daqp", "proxsuite", "qpsolvers", "quadprog",
                    "pandas", "matplotlib", "hydra-core", "omegaconf")


def atomic_write(path: Path, write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)`` and move the result over ``path`` in one rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text(path: Path, text: str) -> None:
    def _write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    atomic_write(path, _write)


def write_json(path: Path, data: Any) -> None:
    write_text(path, json.dumps(data, indent=2, sort_keys=True, allow_nan=False) + "\n")


def write_csv(path: Path, frame: pd.DataFrame, float_format: str | None = None) -> None:
    atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False, float_format=float_format))


def timeseries_frame(result: EpisodeResult) -> pd.DataFrame:
    """One row per control step; joint-indexed columns are named ``<signal>_<joint 1..n>``."""
    columns: dict[str, np.ndarray] = {"t": result.t}
    for name in VECTOR_SIGNALS:
        values = result.signals[name]
        for j in range(values.shape[1]):
            columns[f"{name}_{j + 1}"] = values[:, j]
    columns["controller_time_us"] = result.step_time_ns / 1e3
    columns["status"] = result.status
    columns["iterations"] = result.iterations
    columns["slack_used"] = result.slack_used.astype(np.int8)
    return pd.DataFrame(columns)


def provenance() -> dict[str, Any]:
    versions = {}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PACKAGE_ROOT, capture_output=True, text=True,
                                timeout=5).stdout.strip() or None
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PACKAGE_ROOT,
                                    capture_output=True, text=True, timeout=5).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        commit, dirty = None, None
    return {"versions": versions, "git_commit": commit, "git_dirty": dirty}


def config_hash(cfg: Any, label: str) -> str:
    """Hash of everything that determines a run's numbers (not output/progress settings)."""
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("output", None)
    data.pop("hydra", None)
    blob = json.dumps({"run": label, "config": data}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def write_run(result: EpisodeResult, run_dir: Path, cfg: Any,
              plots: bool = True) -> tuple[dict[str, Any], pd.DataFrame]:
    """Write timeseries.csv, the run's PNG and (last) summary.json into ``run_dir``; returns the
    summary as written and the timeseries frame."""
    run_dir = Path(run_dir)
    frame = timeseries_frame(result)
    write_csv(run_dir / "timeseries.csv", frame)
    if plots:
        from impc_bench import plots as plotting

        plotting.save_run_figure(frame, result.summary, run_dir / "tracking.png")
    summary = dict(result.summary)
    summary["config_hash"] = config_hash(cfg, result.spec.label)
    summary["provenance"] = provenance()
    summary["config"] = OmegaConf.to_container(cfg, resolve=True)
    write_json(run_dir / "summary.json", summary)
    return summary, frame


def read_summary(run_dir: Path) -> dict[str, Any] | None:
    path = Path(run_dir) / "summary.json"
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return None

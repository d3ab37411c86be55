"""Writing a run's files: timeseries.csv, summary.json, PNGs. Every file is written atomically
(temp file in the same folder, then rename: ``util.files``), and summary.json last, so a folder with a
summary.json holds complete outputs."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import subprocess
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from impc_bench.sim.episode import VECTOR_SIGNALS, Chunk, EpisodeResult
from impc_bench.sim.robot import model_file
from impc_bench.util.files import json_ready, read_json, temporary_beside, write_csv, write_json
from impc_bench.util.paths import CHECKOUT_ROOT, PACKAGE_ROOT

TRACKED_PACKAGES = ("impc-bench", "mujoco", "numpy", "scipy", "daqp", "proxsuite", "qpsolvers", "quadprog",
                    "pandas", "matplotlib", "hydra-core", "omegaconf")


class TimeseriesWriter:
    """timeseries.csv written chunk by chunk (the runner's ``sink``), every ``record_every``-th step;
    into a temporary file that ``close`` moves into place (atomic, like every other file)."""

    def __init__(self, path: Path, record_every: int = 1) -> None:
        self.path = Path(path)
        self._tmp = temporary_beside(self.path, suffix=".csv")
        self.record_every = record_every
        self.rows = 0
        self._header = True

    def __call__(self, chunk: Chunk) -> None:
        frame = timeseries_frame(chunk.rows(self.record_every))
        frame.to_csv(self._tmp, index=False, header=self._header, mode="w" if self._header else "a")
        self._header = False
        self.rows += len(frame)

    def close(self) -> None:
        os.replace(self._tmp, self.path)

    def discard(self) -> None:
        if os.path.exists(self._tmp):
            os.unlink(self._tmp)


def timeseries_frame(result: EpisodeResult | Chunk) -> pd.DataFrame:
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


_VERSIONS: dict[str, str | None] = {}


def provenance() -> dict[str, Any]:
    if not _VERSIONS:  # once per process: the modules imported are those of its start (~10 ms per lookup)
        for name in TRACKED_PACKAGES:
            try:
                _VERSIONS[name] = metadata.version(name)
            except metadata.PackageNotFoundError:
                _VERSIONS[name] = None
    versions = dict(_VERSIONS)
    commit, dirty = None, None
    if CHECKOUT_ROOT is not None:  # installed from a wheel: the version above says what ran, not a git repo around it
        try:
            commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=CHECKOUT_ROOT, capture_output=True, text=True,
                                    timeout=5).stdout.strip() or None
            dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=CHECKOUT_ROOT,
                                        capture_output=True, text=True, timeout=5).stdout.strip())
        except (OSError, subprocess.SubprocessError):
            commit, dirty = None, None
    return {"versions": versions, "git_commit": commit, "git_dirty": dirty}


def portable_model_path(model_path: str) -> str:
    """``robot.model_path`` as a summary records it: relative to the project when the file lies inside it
    (so a clone elsewhere records the same), as given otherwise."""
    path = Path(model_file(str(model_path)))
    try:
        relative = path.resolve().relative_to(PACKAGE_ROOT)
    except ValueError:
        return str(model_path)
    return relative.name if relative.parent == Path("models") else str(relative)


def config_hash(cfg: Any, label: str) -> str:
    """Hash of everything that determines a run's numbers (not output/progress settings). The model
    enters by its file's content, not its path: a fresh clone in another folder, or a copied run, gets
    the same hash for the same run."""
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("output", None)
    data.pop("hydra", None)
    if isinstance(data.get("plugin"), dict) and not data["plugin"].get("presets"):
        data["plugin"].pop("presets", None)  # (no tuned ad hoc classes: the hash as before the key existed)
    data.pop("tuning", None)  # (tuning.dir: where the tuned parameters came from; they are in their sections)
    if data.get("timing") == {"mode": "ideal", "compute_delay": 0.0}:
        # (timing=ideal is the loop from before the timing group existed: its runs keep their hashes)
        data.pop("timing")
    model = Path(model_file(str(cfg.robot.model_path)))
    data["robot"]["model_path"] = hashlib.sha256(model.read_bytes()).hexdigest() if model.is_file() else str(model)
    blob = json.dumps({"run": label, "config": data}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def recorded_config(cfg: Any) -> dict[str, Any]:
    """The resolved configuration as summary.json records it: the model by its portable path, and no
    ``tuning`` section where no presets folder was given (the record as before the key existed)."""
    config = OmegaConf.to_container(cfg, resolve=True)
    config["robot"]["model_path"] = portable_model_path(cfg.robot.model_path)
    if config.get("tuning") == {"dir": None}:
        config.pop("tuning")
    return config


def failure_record(cfg: Any, spec: Any, reason: str) -> dict[str, Any]:
    """summary.json of a run that failed before its first step (its controller's construction or reset): the
    reason, what it was, and the configuration, hash and provenance it was made with."""
    return json_ready({"error": reason, "controller": spec.controller, "scenario": spec.scenario,
                       "variant": spec.variant, "completed": False, "simulated_s": 0.0,
                       "config_hash": config_hash(cfg, spec.label), "provenance": provenance(),
                       "config": recorded_config(cfg)})


def finished_summary(result: EpisodeResult, cfg: Any) -> dict[str, Any]:
    """summary.json's content: the run's metrics plus config hash, provenance and resolved config,
    JSON-safe (non-finite numbers as None, listed under ``non_finite``)."""
    summary = dict(result.summary)
    summary["config_hash"] = config_hash(cfg, result.spec.label)
    summary["provenance"] = provenance()
    summary["config"] = recorded_config(cfg)
    return json_ready(summary)


def write_run(result: EpisodeResult, run_dir: Path, cfg: Any, plots: bool = True,
              csv_written: bool = False) -> tuple[dict[str, Any], pd.DataFrame]:
    """Write timeseries.csv (unless a ``TimeseriesWriter`` already did), the run's PNG and (last)
    summary.json into ``run_dir``; returns the summary as written and the result's frame (for a long
    episode, its evenly strided preview)."""
    run_dir = Path(run_dir)
    frame = timeseries_frame(result)
    if not csv_written:
        write_csv(run_dir / "timeseries.csv", frame)
    if plots:
        from impc_bench.results import plots as plotting

        plotting.save_run_figure(frame, result.summary, run_dir / "tracking.png")
    summary = finished_summary(result, cfg)
    write_json(run_dir / "summary.json", summary)
    return summary, frame


def read_summary(run_dir: Path) -> dict[str, Any] | None:
    """A run folder's summary.json, or None when it is missing, not valid JSON or not a JSON object."""
    summary = read_json(Path(run_dir) / "summary.json")
    return summary if isinstance(summary, dict) else None


def _setup_of(config: Any) -> dict[str, Any]:
    """The experiment a record is of besides its controller's parameters: robot, sensing, numerics, disturbance,
    trajectory, score (aggregate's SETUP_SECTIONS), with the model path portable. (Not its length: a rerun of
    the same experiment at another duration, reproduce --quick and then in full, replaces its own record.)"""
    from impc_bench.study.aggregate import SETUP_SECTIONS

    setup = {k: config.get(k) for k in SETUP_SECTIONS if k in config}
    robot = dict(setup.get("robot") or {})
    if "model_path" in robot:
        robot["model_path"] = portable_model_path(str(robot["model_path"]))
    setup["robot"] = robot
    return json.loads(json.dumps(setup, sort_keys=True, default=str))


#: in a run folder while a process writes into it (its pid): a second process started into the same folder at the
#: same moment finds it (created exclusively) before either has written a record
CLAIM = ".impc-claim"


def claim_folder(run_dir: Path, key: str = "hydra.run.dir",
                 hint: str = "choose a new folder (the default is unique per run)") -> Path:
    """Claim ``run_dir`` for this process (a CLAIM file holding the pid, put in place whole by a hard link, so a
    reader never sees it empty); a ConfigError when a live other process holds it. A claim whose process is gone
    (killed) is taken over. Returns the claim file (the caller removes it when its records are written)."""
    from impc_bench.config import ConfigError
    from impc_bench.util.interrupts import holder_alive, process_start

    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a name over 255 bytes, no permission, a file in the way: one line, before any work
        raise ConfigError(f"{key}={run_dir} is not allowed: it cannot be created ({exc.strerror or exc}); "
                          "expected a folder you can write to") from None
    claim, mine = run_dir / CLAIM, run_dir / f"{CLAIM}.{os.getpid()}"
    mine.write_text(f"{os.getpid()} {process_start(os.getpid())}")  # the pid and its start time: one process
    try:
        for _ in range(3):
            try:
                os.link(mine, claim)  # atomic: fails if the claim exists
                return claim
            except FileExistsError:
                try:
                    words = claim.read_text().split()
                    holder = int(words[0]) if words else 0
                    start = int(words[1]) if len(words) > 1 and words[1] != "None" else None
                except (OSError, ValueError):
                    holder, start = 0, None
                if holder == os.getpid():
                    return claim
                if holder > 0 and holder_alive(holder, start):
                    raise ConfigError(f"{key}={run_dir} is not allowed: another run (pid {holder}) is writing into "
                                      f"it; {hint}") from None
                claim.unlink(missing_ok=True)  # its process is gone: a stale claim
        raise ConfigError(f"{key}={run_dir} is not allowed: it could not be claimed (another run keeps claiming it)")
    finally:
        mine.unlink(missing_ok=True)


@contextlib.contextmanager
def claimed(run_dir: Path, key: str = "hydra.run.dir") -> Iterator[Path]:
    """``claim_folder`` for the block; the claim is removed when it ends."""
    claim = claim_folder(run_dir, key)
    try:
        yield claim
    finally:
        claim.unlink(missing_ok=True)


def refuse_foreign_record(run_dir: Path, spec: Any, single: bool = True, key: str = "hydra.run.dir",
                          seed: int | None = None, cfg: Any = None) -> None:
    """A ConfigError when ``run_dir`` holds the record of another run (another controller, scenario or
    variant; for a single run also the records of a multi-controller run in its subfolders; ``spec`` None:
    any record at all), so that two runs never mix their files. The same run again (its parameters
    changed, or ``output.skip_existing`` rerunning a stale record) replaces its own record whole."""
    from impc_bench.config import ConfigError

    run_dir = Path(run_dir)
    previous = read_summary(run_dir)
    if previous is not None:
        same = spec is not None and all(str(previous.get(k)) == str(getattr(spec, k))
                                        for k in ("controller", "scenario", "variant") if k in previous)
        # another seed is another run (its record is not this one's)
        if same and seed is not None and previous.get("seed") is not None and int(previous["seed"]) != int(seed):
            same = False
        if same and cfg is not None and isinstance(previous.get("config"), dict):  # another plant, task or score
            same = _setup_of(previous["config"]) == _setup_of(OmegaConf.to_container(cfg, resolve=True))
        robot = getattr(getattr(spec, "robot", None), "name", None)
        if same and robot is not None and previous.get("robot") not in (None, robot):  # another arm's run
            same = False
        if not same:
            raise ConfigError(f"{key}={run_dir} is not allowed: it holds another run's record (summary.json of "
                              f"{previous.get('controller', '?')}, config hash {previous.get('config_hash', '?')}); "
                              "choose a new folder (the default is unique per run) or remove that one")
    if single and run_dir.is_dir():
        nested = sorted(p.parent.name for p in run_dir.glob("*/summary.json"))
        if nested:
            raise ConfigError(f"{key}={run_dir} is not allowed: it holds the records of other runs ({', '.join(nested)}"
                              "); choose a new folder or remove them")

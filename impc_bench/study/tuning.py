"""Equal-budget tuning with Optuna: one study per (robot, controller), in-process trials, shared storage.

A trial sets the controller's searched parameters (``study.search_space``) on the configuration the
CLI would build (``study.compose``) and runs its episodes through the CLI's own path
(``study.plan.resolve_runs`` -> ``study.episode.run_episode``), with no process or Hydra job per trial.
Its objectives are the mean over its episodes (``settings.objectives``, from the fixed metric; never a
controller's own parameters); the failure rule (divergence, a run error, the torque at the hardware
limit on more than ``max_saturated_fraction`` of steps) is an Optuna **constraint**, so the sampler
learns from infeasible trials instead of ignoring them (multi-objective TPE, ``Trial.set_constraint``).

Studies live in an Optuna storage that many workers share: a journal file by default, an RDB URL
(``postgresql://...``) on a cluster. The storage holds the budget (study/storage.py: the study is
created with its N trials waiting; workers claim them by the storage's atomic state change), so any
number of workers, on any number of machines, finish with exactly the budgeted trials and no lock
file; rerunning a finished study adds none, rerunning an interrupted one continues it. One worker
with a fixed seed reproduces a study.
"""

from __future__ import annotations

import contextlib
import copy
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pandas as pd
import yaml
from omegaconf import DictConfig, OmegaConf

from impc_bench.config import ConfigError
from impc_bench.study import storage as storage_mod
from impc_bench.study.compose import compose_config
from impc_bench.study.episode import raise_if_cut_short, run_episode
from impc_bench.study.objectives import OBJECTIVES, rejection
from impc_bench.study.plan import resolve_runs
from impc_bench.study.search_space import SEARCH_DIR, Parameter, assemble, search_space
from impc_bench.util.files import write_text
from impc_bench.util.paths import CONF_DIR

BUILT_INS = ("tdc", "tsmc", "impc", "ctc")
OBJECTIVE_COLUMNS = ("rms_error_mean_deg", "rms_delta_u_mean")
PARAM_PREFIX = "param."
PRESET_DIR = CONF_DIR / "presets"
#: objective values recorded for a trial whose episode gave none (diverged to NaN): infeasible anyway
PENALTY = 1.0e3
optuna.logging.set_verbosity(optuna.logging.WARNING)


@dataclass(frozen=True)
class Settings:
    """What every controller's search shares (conf/search/common.yaml): the equal budget."""

    trials: int = 250
    duration: float = 10.0
    seed: int = 0
    startup_trials: int = 30
    objectives: tuple[str, ...] = OBJECTIVE_COLUMNS
    max_saturated_fraction: float = 0.01
    scenario: str = "1"
    #: each trial's episodes: one override list each (one list = one episode; the objectives are their mean)
    episodes: tuple[tuple[str, ...], ...] = ((),)
    #: trials a worker claims and evaluates together in the batch engine (sim/batch.py): their episodes run in
    #: lockstep. A batch's trials are sampled one after the other before any of them is told, so each is drawn
    #: from the fronts of the trials told before the batch (TPE does not see its batch-mates): part of the
    #: protocol, recorded with the study (user attr ``batch``). 1: a trial at a time, as before.
    batch: int = 1
    #: when each trial's (and the protocol's test episodes') commands act: the ``timing`` group (sim/timing.py);
    #: a protocol's ``timing`` key
    timing: str = "ideal"
    #: what the failure rule counts against ``max_saturated_fraction``: ``hardware`` (steps at the actuators'
    #: hardware limit, the paper's practice: the torque is clipped there, a scenario's input limit only reported)
    #: or ``scenario`` (steps at the hardware limit or beyond the scenario's input limit, Table I: a controller
    #: that ignores the 4 N m of Scenario 1 is infeasible); a protocol's ``limit_rule`` key
    limit_rule: str = "hardware"

    def timing_overrides(self) -> list[str]:
        """The episodes' ``timing=`` override (none for ideal: the configuration, and its hash, as before)."""
        return [] if self.timing == "ideal" else [f"timing={self.timing}"]

    @classmethod
    def from_file(cls, path: Path = SEARCH_DIR / "common.yaml", **changes: Any) -> Settings:
        data = yaml.safe_load(Path(path).read_text()) or {}
        known = {f: data[f] for f in ("trials", "duration", "seed", "startup_trials", "max_saturated_fraction",
                                      "scenario", "batch") if f in data}
        if "objectives" in data:
            known["objectives"] = tuple(data["objectives"])
        settings = cls(**known)
        return settings.replace(**{k: v for k, v in changes.items() if v is not None})

    def replace(self, **changes: Any) -> Settings:
        from dataclasses import replace

        return replace(self, **changes)

    def recorded(self) -> dict[str, Any]:
        """What every trial of a study is run with, recorded with the study (all but the budget, which may grow)."""
        from dataclasses import asdict

        # (timing=ideal is what every study before the timing group ran: not recorded, so that they continue)
        return {key: value for key, value in asdict(self).items()
                if key != "trials" and not (key == "timing" and value == "ideal")
                and not (key == "limit_rule" and value == "hardware")}

    def check(self) -> None:
        unknown = [o for o in self.objectives if o not in OBJECTIVES]
        if unknown or len(self.objectives) < 1:
            raise ConfigError(f"objectives={list(self.objectives)!r} is not allowed: expected names from "
                              f"{sorted(OBJECTIVES)}")
        if not 0.0 <= self.max_saturated_fraction <= 1.0:
            raise ConfigError(f"max_saturated_fraction={self.max_saturated_fraction} is not allowed: expected a "
                              "fraction of steps in [0, 1]")
        if not isinstance(self.batch, int) or isinstance(self.batch, bool) or self.batch < 1:
            raise ConfigError(f"batch={self.batch!r} is not allowed: expected an integer >= 1 (trials evaluated "
                              "together)")
        from impc_bench.config.schema import TIMING_MODES

        if self.limit_rule not in LIMIT_RULES:
            raise ConfigError(f"limit_rule={self.limit_rule!r} is not allowed: expected one of "
                              f"{', '.join(LIMIT_RULES)}")
        if self.timing not in TIMING_MODES:
            raise ConfigError(f"timing={self.timing!r} is not allowed: expected one of {', '.join(TIMING_MODES)}")
        if self.trials < 1 or self.duration <= 0 or self.startup_trials < 0:
            raise ConfigError("trials, duration, startup_trials are not allowed: expected trials >= 1, "
                              "duration > 0, startup_trials >= 0")


@dataclass(frozen=True)
class Target:
    """One controller on one robot: ``name`` is a built-in, an entry point, or ``plugin:module:Class``."""

    robot: str  # a conf/robot/ name
    name: str

    @property
    def overrides(self) -> list[str]:
        if self.name.startswith("plugin:"):
            return ["controller=plugin", f"plugin.cls={self.name.split(':', 1)[1]}"]
        return [f"controller={self.name}"]

    @property
    def section(self) -> str:
        """Where its parameters live in the configuration."""
        return "plugin.params" if self.name.startswith("plugin:") else self.name

    @property
    def label(self) -> str:
        """Its name in tables and presets: the built-in's or entry point's name; an ad hoc plugin's own ``name``
        (or its class name: ``registry.display_name``)."""
        if not self.name.startswith("plugin:"):
            return self.name
        from impc_bench.controllers.registry import display_name

        try:
            return display_name(controller_class(self), "plugin")
        except ConfigError:  # (a class that does not load: refused where it is built, named by its path here)
            return self.name.rsplit(":", 1)[-1]

    #: a prefix that keeps one protocol's studies apart from another's (and from plain tuning)
    prefix: str = ""

    @property
    def study_name(self) -> str:
        return f"{self.prefix}{self.robot}-{self.label}"


def controller_class(target: Target) -> type:
    from impc_bench.controllers.registry import controller_class as lookup

    cfg = OmegaConf.create({"plugin": {"cls": target.name.split(":", 1)[1] if target.name.startswith("plugin:")
                                       else ""}})
    return lookup("plugin" if target.name.startswith("plugin:") else target.name, cfg)


@dataclass
class Problem:
    """A target's trial: its base configurations (one per episode) and its search space."""

    target: Target
    settings: Settings
    configs: list[DictConfig] = field(default_factory=list)
    space: list[Parameter] = field(default_factory=list)

    @classmethod
    def build(cls, target: Target, settings: Settings, tuning: str = "paper") -> Problem:
        settings.check()
        base = [f"robot={target.robot}", *target.overrides,
                f"duration={settings.duration}", f"seed={settings.seed}", f"tuning={tuning}",
                "output.plots=false", "output.progress=false", *settings.timing_overrides()]
        # an episode may choose its own scenario (a protocol's constrained scenarios); else the settings' one
        configs = [compose_config(with_scenario(base + list(extra), settings.scenario)) for extra in settings.episodes]
        runs = [resolve_runs(cfg) for cfg in configs]
        if any(len(r) != 1 for r in runs):
            raise ConfigError(f"scenario={settings.scenario!r} is not allowed for tuning: expected a scenario of "
                              "one run (a trial episode)")
        n = runs[0][0].robot.n_joints
        controller = controller_class(target)
        space = search_space(target.label, n, controller)
        _check_space_keys(target, controller, configs[0], space)
        return cls(target, settings, configs, space)

    @property
    def distributions(self) -> dict[str, optuna.distributions.BaseDistribution]:
        return {p.key: p.distribution for p in self.space}

    def configured(self, params: dict[str, Any]) -> list[DictConfig]:
        """The episodes' configurations with ``params`` (sampled values by key) set."""
        out = []
        for cfg in self.configs:
            trial_cfg = copy.deepcopy(cfg)
            loose = {}
            for key, value in params.items():
                base, _, index = key.rpartition(".")
                existing = OmegaConf.select(trial_cfg, f"{self.target.section}.{base}") if base else None
                if index.isdigit() and OmegaConf.is_list(existing) and int(index) < len(existing):
                    existing[int(index)] = value  # one element of the robot's per-joint list
                else:
                    loose[key] = value
            for key, value in assemble(loose).items():  # a plugin's free parameters: whole lists
                OmegaConf.update(trial_cfg, f"{self.target.section}.{key}", value, merge=False, force_add=True)
            out.append(trial_cfg)
        return out

    def evaluate(self, params: dict[str, Any]) -> dict[str, Any]:
        """Run the trial's episodes; its objectives (means), constraint and what the results record."""
        summaries, error = [], None
        t0 = time.perf_counter()
        for cfg in self.configured(params):
            try:
                (spec,) = resolve_runs(cfg)
                summary = run_episode(cfg, spec).summary
            except (ConfigError, Exception) as exc:  # a failed trial is data: recorded, infeasible
                error = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
                break
            summaries.append(raise_if_cut_short(summary))  # (an episode a signal stopped is not a result)
        return self._score(summaries, error, time.perf_counter() - t0)

    def evaluate_many(self, trials_params: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """``evaluate`` for several trials at once: all their episodes in the batch engine (each episode's
        numbers those of its single run); a trial whose configuration fails is recorded as failed, the others
        go on. The wall time is shared out by episodes."""
        from impc_bench.study.episode import run_batch

        t0 = time.perf_counter()
        items, owners, errors = [], [], [None] * len(trials_params)
        for index, params in enumerate(trials_params):
            try:
                episodes = [(cfg, resolve_runs(cfg)[0]) for cfg in self.configured(params)]
            except (ConfigError, Exception) as exc:
                errors[index] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
                continue
            items += episodes
            owners += [index] * len(episodes)
        summaries: list[list[dict[str, Any]]] = [[] for _ in trials_params]
        try:
            results = run_batch(items) if items else []
        except (ConfigError, Exception):  # one construction failed: each trial alone, so only its own fails
            return [self.evaluate(params) for params in trials_params]
        for owner, result in zip(owners, results):
            summaries[owner].append(raise_if_cut_short(result.summary))
        wall = time.perf_counter() - t0
        share = wall / max(1, len(items))
        return [self._score(summaries[i], errors[i], share * owners.count(i)) for i in range(len(trials_params))]

    def _score(self, summaries: list[dict[str, Any]], error: str | None, wall: float) -> dict[str, Any]:
        """A trial's objectives (means over its episodes), constraint and what the results record."""
        reasons = [r for r in (rejection(s, self.settings.max_saturated_fraction) for s in summaries) if r]
        rejected = f"{RUN_ERROR}{error}" if error else (reasons[0] if reasons else None)
        values = []
        for name in self.settings.objectives:
            per_episode = [OBJECTIVES[name](s) for s in summaries] if summaries else []
            value = float(np.mean(per_episode)) if per_episode and all(
                v is not None and np.isfinite(v) for v in per_episode) else float("nan")
            values.append(value if np.isfinite(value) else PENALTY)
        saturated = max((s.get("hardware_limit_fraction") or 0.0 for s in summaries), default=1.0)
        beyond_input = max((input_excess_fraction(s) for s in summaries), default=1.0)
        counted = max(saturated, beyond_input) if self.settings.limit_rule == "scenario" else saturated
        # <= 0 feasible: a failure or divergence counts 1 + saturation; else the saturation beyond the allowed one
        constraint = (1.0 + counted) if (error or any(s.get("diverged") for s in summaries)) else (
            counted - self.settings.max_saturated_fraction)
        if rejected is None and constraint > 0:
            rejected = (f"torque at the hardware limit on {saturated:.1%} of steps" if counted == saturated else
                        f"torque beyond the scenario's input limit on {beyond_input:.1%} of steps")
        first = summaries[0] if summaries else {}
        costs = [s.get("cost_J") for s in summaries]
        return {"values": values, "constraint": float(constraint), "rejected": rejected,
                "cost_J": float(np.mean(costs)) if costs and all(c is not None for c in costs) else None,
                "hardware_limit_fraction": saturated if summaries else None,
                "input_excess_fraction": beyond_input if summaries else None,
                "rms_error_deg": first.get("rms_error_deg"), "rms_delta_u": first.get("rms_delta_u"),
                "episode_wall_s": wall, "episodes": len(summaries)}


def with_scenario(overrides: list[str] | tuple[str, ...], default: str = "1") -> list[str]:
    """``scenario=<default>`` first unless ``overrides`` choose a scenario themselves (a reference of a
    protocol's constrained scenarios)."""
    own = any(str(w).split("=", 1)[0].lstrip("+~") == "scenario" for w in overrides)
    return ([] if own else [f"scenario={default}"]) + list(overrides)


def _check_space_keys(target: Target, controller: type, cfg: DictConfig, space: list[Parameter]) -> None:
    """Every key of a search space names one of the controller's parameters (its section's keys, its ``Params``
    fields, or the ``plugin.params`` it is given): a misspelt key would be sampled, written to the preset and
    never read. ConfigError (one line) otherwise, or when a plugin declares its parameters nowhere."""
    from impc_bench.controllers.registry import default_params

    section = OmegaConf.select(cfg, target.section)
    known = {str(k) for k in section} if OmegaConf.is_dict(section) else set()
    defaults = default_params(controller, cfg)
    known |= {str(k) for k in defaults} if defaults is not None else set()
    bases = sorted({p.key.rsplit(".", 1)[0] if p.key.rsplit(".", 1)[-1].isdigit() else p.key for p in space})
    where = f"controller {target.label}'s search space"
    if not known:
        raise ConfigError(f"{where} is not allowed without its parameters: expected a Params dataclass on "
                          f"{controller.__name__} (docs/plugins.md) or plugin.params naming {', '.join(bases)}")
    unknown = [b for b in bases if b not in known]
    if unknown:
        raise ConfigError(f"{where} key {unknown[0]!r} is not allowed: expected one of its parameters "
                          f"({', '.join(sorted(known))})")


#: the failure rule's choices (Settings.limit_rule)
LIMIT_RULES = ("hardware", "scenario")


def input_excess_fraction(summary: dict[str, Any]) -> float:
    """The share of an episode's steps whose torque lay beyond the scenario's input limit on some joint
    (summary.json ``limit_excess_fraction.input``; 0 for a record from before it existed)."""
    return float((summary.get("limit_excess_fraction") or {}).get("input") or 0.0)


def sampler(settings: Settings, worker: int = 0) -> optuna.samplers.BaseSampler:
    """Multi-objective TPE that learns from infeasible trials (their constraint, ``Trial.set_constraint``);
    seeded (worker i: seed + i)."""
    return optuna.samplers.TPESampler(seed=settings.seed + worker, n_startup_trials=settings.startup_trials,
                                      multivariate=True)


def storage_for(url: str | None, journal: Path) -> optuna.storages.BaseStorage:
    """An RDB storage for ``url`` (``postgresql://`` means psycopg 3), or the journal file (the default;
    created with its folder): study/storage.py."""
    return storage_mod.open_storage(url, journal)


def open_study(target: Target, settings: Settings, storage: Any, worker: int = 0, local: bool = True) -> optuna.Study:
    """The target's study, created with the budget in the storage if it is new (study/storage.py);
    ``local``: no other worker is live, so an existing study is brought to the budget."""
    return storage_mod.create_or_load(target.study_name, storage, ["minimize"] * len(settings.objectives),
                                      sampler(settings, worker), settings.trials, local=local,
                                      settings=settings.recorded())


def read_study(target: Target, settings: Settings, storage: Any) -> optuna.Study:
    """An existing study, for reading; a ConfigError naming it when the storage has none."""
    try:
        return optuna.load_study(study_name=target.study_name, storage=storage, sampler=sampler(settings))
    except KeyError:
        raise ConfigError(f"study {target.study_name!r} is not in the storage: nothing to collect (check "
                          "--runs-dir or --storage, or run the study first)") from None


def counted(study: optuna.Study) -> int:
    """Trials toward the budget: finished or being run by a worker."""
    return storage_mod.counted(study)


def fail_stale(study: optuna.Study) -> int:
    """Trials left RUNNING by an interrupted run (only where no worker is live: a local run's start): FAIL,
    not counted, each replaced by a waiting trial."""
    return storage_mod.fail_running(study)


def _suggest_all(trial: optuna.Trial, distributions: dict[str, optuna.distributions.BaseDistribution]) -> None:
    """What ``study.ask(fixed_distributions=...)`` does, with the public suggest methods."""
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    for name, dist in distributions.items():
        if isinstance(dist, FloatDistribution):
            trial.suggest_float(name, dist.low, dist.high, step=dist.step, log=dist.log)
        elif isinstance(dist, IntDistribution):
            trial.suggest_int(name, dist.low, dist.high, step=dist.step, log=dist.log)
        elif isinstance(dist, CategoricalDistribution):
            trial.suggest_categorical(name, dist.choices)
        else:  # pragma: no cover - the search spaces build only these three
            raise TypeError(f"{name}: unsupported distribution {dist!r}")


def run_worker(problem: Problem, study: optuna.Study, stale_after_s: float = storage_mod.STALE_AFTER_S,
               progress: Any = None, claimed: Callable[[int], None] | None = None) -> int:
    """Claim, evaluate and tell the study's waiting trials until none waits and none runs (the budget is
    the storage's: study/storage.py); returns how many this worker ran. A running trial whose heartbeat
    is older than ``stale_after_s`` is a killed worker's: failed and replaced. ``claimed``: told the id of
    each trial this worker claims and -1 once it is told (the forking parent fails what a worker it had
    to kill left running)."""
    from impc_bench.util import interrupts

    if problem.settings.batch > 1:
        return _run_worker_batched(problem, study, stale_after_s, progress, claimed)
    done = 0
    distributions = problem.distributions
    while True:
        trial_id = None
        try:
            # storage operations whole: a signal is let through only between them (a journal's lock file, an
            # RDB transaction are never cut), and inside the episode
            with interrupts.deferred():
                storage_mod.fail_running(study, older_than_s=stale_after_s)
                trial_id = storage_mod.claim(study)
                if claimed is not None and trial_id is not None:
                    claimed(trial_id)
            if trial_id is None:
                if storage_mod.running(study) == 0:
                    return done
                time.sleep(min(2.0, stale_after_s / 8))  # others still run: one may die and need a replacement
                continue
            trial = optuna.Trial(study, trial_id)
            with storage_mod.Heartbeat(study, trial_id, stale_after_s / 4):
                _suggest_all(trial, distributions)
                result = problem.evaluate(trial.params)
                with interrupts.deferred():
                    for key in RECORDED:
                        trial.set_user_attr(key, result[key])
                    trial.set_constraint("failure_rule", result["constraint"])  # <= 0 feasible; TPE uses it
                    study.tell(trial, result["values"])
                    if claimed is not None:
                        claimed(-1)
        except KeyboardInterrupt:  # SIGTERM (scancel, preemption) or Ctrl-C: fail and replace our trial now
            if trial_id is not None:
                with interrupts.deferred():
                    storage_mod.fail_running_trial(study, trial_id)
            raise
        done += 1
        if progress is not None:
            progress(done)


RECORDED = ("constraint", "rejected", "cost_J", "hardware_limit_fraction", "input_excess_fraction",
            "rms_error_deg", "rms_delta_u", "episode_wall_s", "episodes")


def _run_worker_batched(problem: Problem, study: optuna.Study, stale_after_s: float, progress: Any,
                        claimed: Callable[[int], None] | None) -> int:
    """``run_worker`` with ``settings.batch`` trials claimed, sampled, evaluated together (``evaluate_many``) and
    told per round; an interrupt fails and replaces every trial of the round."""
    from impc_bench.util import interrupts

    done = 0
    distributions = problem.distributions
    while True:
        ids: list[int] = []
        try:
            with interrupts.deferred():
                storage_mod.fail_running(study, older_than_s=stale_after_s)
                for _ in range(problem.settings.batch):
                    trial_id = storage_mod.claim(study)
                    if trial_id is None:
                        break
                    ids.append(trial_id)
                    if claimed is not None:
                        claimed(trial_id)
            if not ids:
                if storage_mod.running(study) == 0:
                    return done
                time.sleep(min(2.0, stale_after_s / 8))
                continue
            with contextlib.ExitStack() as beats:
                trials = []
                for trial_id in ids:
                    beats.enter_context(storage_mod.Heartbeat(study, trial_id, stale_after_s / 4))
                    trial = optuna.Trial(study, trial_id)
                    _suggest_all(trial, distributions)
                    trials.append(trial)
                results = problem.evaluate_many([t.params for t in trials])
                with interrupts.deferred():
                    for trial, result in zip(trials, results):
                        for key in RECORDED:
                            trial.set_user_attr(key, result[key])
                        trial.set_user_attr("batch", problem.settings.batch)
                        trial.set_constraint("failure_rule", result["constraint"])
                        study.tell(trial, result["values"])
                    if claimed is not None:
                        claimed(-1)
        except KeyboardInterrupt:
            with interrupts.deferred():
                for trial_id in ids:
                    storage_mod.fail_running_trial(study, trial_id)
            raise
        done += len(ids)
        if progress is not None:
            progress(done)


def pareto_mask(values: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (K, m; all minimised) that no other row dominates (<= in all, < in one)."""
    values = np.asarray(values, float)
    keep = np.ones(len(values), bool)
    for i, row in enumerate(values):
        dominated = np.all(values <= row, axis=1) & np.any(values < row, axis=1)
        keep[i] = not dominated.any()
    return keep


def trials_table(study: optuna.Study, target: Target, settings: Settings) -> pd.DataFrame:
    """One row per finished trial: objectives, feasibility, J, parameters, and the Pareto front of the
    feasible ones."""
    rows = []
    for trial in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        attrs = trial.user_attrs
        row: dict[str, Any] = {"robot": target.robot, "controller": target.label, "source": "search",
                               "trial": trial.number, "rejected": attrs.get("rejected"),
                               "feasible": attrs.get("constraint", 1.0) <= 0, "cost_J": attrs.get("cost_J"),
                               "hardware_limit_fraction": attrs.get("hardware_limit_fraction"),
                               "input_excess_fraction": attrs.get("input_excess_fraction"),
                               "duration": settings.duration, "episode_wall_s": attrs.get("episode_wall_s")}
        row.update(dict(zip(settings.objectives, trial.values)))
        row.update({f"{PARAM_PREFIX}{target.section}.{k}": v for k, v in trial.params.items()})
        rows.append(row)
    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    frame["pareto"] = False
    feasible = frame["feasible"].astype(bool)
    if feasible.any():
        front = pareto_mask(frame.loc[feasible, list(settings.objectives)].to_numpy())
        frame.loc[frame.index[feasible][front], "pareto"] = True
    return frame


def pick(trials: pd.DataFrame) -> pd.Series:
    """The tuned preset of one controller: on its feasible Pareto front, the lowest J (eq. 39, fixed metric)."""
    # (eq: rows merged from an older pareto.csv may lack the flag, NaN, which is not a front point)
    front = trials[trials["pareto"].eq(True) & (trials["source"] == "search")]
    if front.empty:
        raise ValueError(f"no feasible trial for {trials['controller'].iloc[0]} on {trials['robot'].iloc[0]}")
    return front.loc[front["cost_J"].astype(float).idxmin()]


def preset_section(problem: Problem, row: pd.Series) -> dict[str, Any]:
    """The parameters a trial set, as whole fields of the controller's section: a per-joint list or a
    weight list whole (the robot's own values where the search did not set an element)."""
    prefix = f"{PARAM_PREFIX}{problem.target.section}."
    values = {c[len(prefix):]: (v.item() if hasattr(v, "item") else v) for c, v in row.items()
              if c.startswith(prefix) and not (isinstance(v, float) and np.isnan(v))}
    section = OmegaConf.select(problem.configured(values)[0], problem.target.section)
    fields = dict.fromkeys(key.split(".")[0] for key in values)
    return {name: OmegaConf.to_container(section[name]) if OmegaConf.is_config(section[name]) else section[name]
            for name in fields}


def preset_path(robot: str, directory: Path = PRESET_DIR) -> Path:
    """conf/presets/tuned_<robot>.yaml: selected by ``tuning=tuned`` on ``robot=<robot>`` (conf/config.yaml)."""
    return Path(directory) / f"tuned_{robot}.yaml"


def write_preset(path: Path, sections: dict[str, dict[str, Any]], header: list[str],
                 provenance: dict[str, str] | None = None) -> None:
    """A robot's tuned preset: each controller's picked parameters (Hydra, global package). Sections of
    controllers not tuned this time are kept from the file, and so are their provenance lines (``# [section]
    ...``); ``provenance``: this run's line per section it writes."""
    body: dict[str, Any] = {}
    kept: list[str] = []
    provenance = provenance or {}
    if Path(path).is_file():
        text = Path(path).read_text()
        old = yaml.safe_load(text) or {}
        body.update({k: v for k, v in old.items() if k not in sections})
        for line in text.splitlines():  # the other sections' own provenance lines, as they were
            if line.startswith("# [") and "]" in line and line[3:line.index("]")] not in provenance:
                kept.append(line[2:])
        # a file written before provenance per section (one header for every section): each section kept from it
        # gets its own line, made of that header's common lines and the section's own pick line
        kept += [line for section, line in legacy_provenance(text).items()
                 if section not in provenance and section not in sections]
    header = [*header, *sorted(kept + list(provenance.values()))]
    for section, values in sections.items():
        node = body
        *parents, leaf = section.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = values
    lines = ["# @package _global_"] + [f"# {line}".rstrip() for line in header]
    write_text(path, "\n".join(lines) + "\n" + yaml.safe_dump(body, sort_keys=True, default_flow_style=None))


#: a pick line of a header written before provenance per section: "tdc: trial 236, RMS error ..."
_LEGACY_PICK = re.compile(r"^([A-Za-z_][\w.]*): trial \d+")


def legacy_provenance(text: str) -> dict[str, str]:
    """The provenance lines, one per section (``[section] ...``), of a preset file whose header is the one block
    of earlier versions (no ``# [section]`` line): its pick line of that section, then the header's lines common
    to every section (when, commit, sampler, budget, objectives, constraint, pick rule). {} for a file that already
    has lines per section, or none."""
    header = [line[2:] for line in text.splitlines() if line.startswith("# ") and not line.startswith("# @package")]
    if any(line.startswith("[") for line in header):
        return {}
    header = [line for line in header if not line.startswith("Tuned presets of robot=")]
    picks = {m.group(1): line for line in header if (m := _LEGACY_PICK.match(line))}
    common = "; ".join(line.rstrip(".") for line in header if line not in picks.values())
    return {section: f"[{section}] {line}" + (f"; {common}" if common else "") for section, line in picks.items()}


def load_preset(path: Path, section: str) -> dict[str, Any]:
    """One controller's section of a preset file (``plugin.params`` for an ad hoc plugin)."""
    node = yaml.safe_load(Path(path).read_text()) or {}
    for part in section.split("."):
        node = node.get(part, {}) if isinstance(node, dict) else {}
    return dict(node)


def paper_row(problem: Problem) -> dict[str, Any]:
    """The controller's configured (paper) parameters on the same trial episodes, for reference."""
    result = problem.evaluate({})
    return {"robot": problem.target.robot, "controller": problem.target.label, "source": "paper", "trial": None,
            "rejected": result["rejected"], "feasible": result["constraint"] <= 0, "cost_J": result["cost_J"],
            "hardware_limit_fraction": result["hardware_limit_fraction"], "duration": problem.settings.duration,
            "episode_wall_s": result["episode_wall_s"], "pareto": False,
            **dict(zip(problem.settings.objectives, result["values"]))}


def robots() -> list[str]:
    """Every robot of conf/robot/."""
    return sorted(p.stem for p in (CONF_DIR / "robot").glob("*.yaml"))


#: other plants of an arm (issue 27): the paper's arm with elastic gears, a calibrated one, planar2's elastic
#: variant. They are tuned on request (--robots NAME), not by default: their presets would be the base arm's
#: search again on a plant of a study, not another arm
PLANT_VARIANTS = ("arm3dof_elastic", "arm3dof_calibrated", "planar2_elastic")


def base_robots() -> list[str]:
    """The arms that ``impc-bench tune`` and the default protocol tune and rank by default: every robot of
    conf/robot/ but the plant variants."""
    return [r for r in robots() if r not in PLANT_VARIANTS]


def parse_targets(robot_names: Sequence[str], controllers: Sequence[str], prefix: str = "") -> list[Target]:
    """One target per robot and controller; two controllers that tables would call by one name (an ad hoc
    class whose ``name`` is a built-in's or another's) are refused: their studies and rows would merge."""
    targets = [Target(r, c, prefix) for r in robot_names for c in controllers]
    seen: dict[str, str] = {}
    for target in targets[:len(controllers)]:
        if seen.setdefault(target.label, target.name) != target.name:
            raise ConfigError(f"--controllers {target.name} is not allowed: its tables' name {target.label!r} is "
                              f"{seen[target.label]}'s too (give the class another name)")
    return targets


WORKER_STOP_S = 60.0  # how long an interrupted run waits for its workers to fail their trials before killing them


def run_study(problem: Problem, journal: Path, workers: int = 2, storage_url: str | None = None,
              fresh: bool = False, progress: bool | float = False) -> optuna.Study:
    """Run (or continue) ``problem``'s study to its budget with ``workers`` forked processes sharing its storage
    (each samples with seed + its index; trials a killed run left RUNNING are failed and replaced first, as no
    worker is live when a local run starts); returns the study. ``progress``: a line with the study's trial
    count every 5 s (True) or every ``progress`` seconds (a number), with the time this run has taken and, once
    trials ran, an estimate of the time left at this run's pace."""
    import multiprocessing

    if workers < 1:
        raise ConfigError(f"--workers {workers} is not allowed: expected an integer >= 1")
    if fresh:
        if storage_url:
            with contextlib.suppress(KeyError):
                optuna.delete_study(study_name=problem.target.study_name, storage=storage_for(storage_url, journal))
        Path(journal).unlink(missing_ok=True)
    study = open_study(problem.target, problem.settings, storage_for(storage_url, journal))
    stale = fail_stale(study)
    if stale and progress:
        print(f"  {problem.target.study_name}: {stale} trials of an interrupted run marked failed (not counted)")
    if workers == 1:
        run_worker(problem, study)
        return study

    def work(index: int) -> None:
        import signal

        from impc_bench.util import interrupts

        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole process group: the parent stops us
        interrupts.raise_on_sigterm()  # the parent's terminate(): our trial is failed and replaced at once
        own = open_study(problem.target, problem.settings, storage_for(storage_url, journal), worker=index,
                         local=False)
        def note(trial_id: int) -> None:
            current[index] = trial_id

        try:
            run_worker(problem, own, claimed=note)
        except BaseException as exc:
            # the parent's terminate() (its trial is failed), also where it cut a storage write and the storage's
            # own clean-up then failed (optuna's journal lock release): a quiet exit, never a traceback
            if isinstance(exc, KeyboardInterrupt) or interrupts.received() is not None:
                raise SystemExit(143) from None
            raise

    every = 5.0 if progress is True else float(progress or 0.0)
    started, first_count, last_line = time.monotonic(), counted(study), time.monotonic()
    context = multiprocessing.get_context("fork")
    current = context.Array("q", [-1] * workers, lock=False)  # each worker's running trial id, or -1
    processes = [context.Process(target=work, args=(i,)) for i in range(workers)]
    for process in processes:
        process.start()
    try:
        while any(p.is_alive() for p in processes):
            for process in processes:
                process.join(timeout=min(5.0, every or 5.0) / len(processes))
            if every and time.monotonic() - last_line >= every and any(p.is_alive() for p in processes):
                last_line = time.monotonic()
                done, spent = counted(study), time.monotonic() - started
                pace = (done - first_count) / spent if done > first_count else 0.0
                left = f"; about {(problem.settings.trials - done) / pace / 60:.0f} min left" if pace else ""
                print(f"  {problem.target.study_name}: {done}/{problem.settings.trials} trials ({spent / 60:.0f} min"
                      f"{left})", flush=True)
    except BaseException:  # interrupted: stop the workers (each fails and replaces its trial; the study is kept)
        for process in processes:
            if process.is_alive():
                process.terminate()
        deadline = time.monotonic() + WORKER_STOP_S
        for process in processes:
            process.join(timeout=max(0.1, deadline - time.monotonic()))
        for index, process in enumerate(processes):
            if process.is_alive():  # stuck past the grace period (a loaded node): killed, its trial failed here
                process.kill()
                process.join(timeout=10)
            if current[index] >= 0:  # a worker that died before failing its own trial (no-op if it did)
                with contextlib.suppress(Exception):
                    storage_mod.fail_running_trial(study, int(current[index]))
        raise
    codes = [p.exitcode for p in processes]
    crashed = [c for c in codes if c not in (0, *SIGNAL_EXITS)]
    if crashed:
        raise WorkerFailed(f"a worker of {problem.target.study_name} failed (exit codes {codes}); the study is kept "
                           "in its storage: rerun to continue it")
    study = open_study(problem.target, problem.settings, storage_for(storage_url, journal))
    if any(c in SIGNAL_EXITS for c in codes) and counted(study) < problem.settings.trials:
        # a worker stopped by a signal of its own (not the parent's): it failed and replaced its trial; the
        # budget is finished here, as one more worker (the study goes on past one stopped worker)
        if progress:
            print(f"  {problem.target.study_name}: a worker was stopped by a signal (exit codes {codes}); the "
                  f"remaining {problem.settings.trials - counted(study)} trials run in this process", flush=True)
        run_worker(problem, open_study(problem.target, problem.settings, storage_for(storage_url, journal),
                                       worker=workers, local=False))
        study = open_study(problem.target, problem.settings, storage_for(storage_url, journal))
    return study


#: a worker's exit after SIGTERM or SIGINT (its own handler: 143/130; the default action: -15/-2)
SIGNAL_EXITS = (143, 130, -15, -2)


#: the start of a trial's rejection when its episode raised (not a divergence or the saturation constraint)
RUN_ERROR = "run error: "


def all_failed(table: pd.DataFrame) -> str | None:
    """The commonest reason when every trial of a study failed with a run error (a broken plugin: no trial
    to pick from, whatever the budget), else None."""
    if table.empty or "rejected" not in table:
        return None
    reasons = table["rejected"].astype(str)
    if not reasons.str.startswith(RUN_ERROR).all():
        return None
    commonest = reasons.value_counts().idxmax()
    return f"{commonest[len(RUN_ERROR):]} ({int((reasons == commonest).sum())} of {len(table)} trials)"


class WorkerFailed(RuntimeError):
    """A tuning worker that ended with an error (not a signal): the study is kept, the command says so in one
    line."""

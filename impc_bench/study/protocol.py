"""A benchmark protocol: presets tuned on training trajectories, ranked on held-out ones, with intervals.

A protocol file (``conf/protocol/<name>.yaml``) names the robots and controllers, a training set
(references with their seeds, an episode length, the sensing to tune under), a test set (other
references, at least one family the training set does not use, and one or more sensing levels), the
trial budget, objectives, failure rule and pick rule. Training and test references are disjoint (checked
when the file loads). Each controller is tuned on each robot by the tuning engine (``study.tuning``)
with the objectives' **mean over the training references**; then its pick and its whole feasible
training front are re-run on every test reference and sensing level. ``leaderboard`` reduces that to
mean and 95 % interval over the test references per metric (positive ones: the percentile bootstrap; others:
t), ranks and train -> test ratios.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from impc_bench.config import REFERENCE_FAMILIES, ConfigError
from impc_bench.study import tuning
from impc_bench.util.paths import CONF_DIR

PROTOCOL_DIR = CONF_DIR / "protocol"
#: what the test set measures per episode (lower is better for each)
TEST_METRICS = ("rms_error_mean_deg", "rms_delta_u_mean", "cost_J", "max_constraint_excess", "step_time_p50_us",
                "step_time_p99_us", "step_time_max_us")
PICK_RULES = ("min_cost_J",)
#: a scenario's limits, as summary.json's limit_excess_fraction names them
LIMIT_KINDS = ("position", "velocity", "input")


@dataclass(frozen=True)
class ReferenceSpec:
    """One reference of a set: a family and its seed (the cosine has none)."""

    family: str
    seed: int = 0
    #: the scenario the reference is tracked in (a protocol's ``scenarios``: its limits, derived per robot)
    scenario: str = "1"

    @property
    def overrides(self) -> list[str]:
        words = [f"reference={self.family}"] + ([f"scenario={self.scenario}"] if self.scenario != "1" else [])
        return words + ([f"reference.seed={self.seed}"] if self.family != "cosine" else [])

    @property
    def label(self) -> str:
        name = self.family if self.family == "cosine" else f"{self.family}:{self.seed}"
        return name if self.scenario == "1" else f"s{self.scenario}/{name}"

    def in_scenario(self, scenario: str) -> ReferenceSpec:
        from dataclasses import replace

        return replace(self, scenario=str(scenario))


@dataclass(frozen=True)
class Protocol:
    name: str
    robots: tuple[str, ...]
    controllers: tuple[str, ...]
    train: tuple[ReferenceSpec, ...]
    test: tuple[ReferenceSpec, ...]
    train_duration: float
    test_duration: float
    #: sensing while tuning: overrides (e.g. sensor.noise_counts=0)
    train_sensing: tuple[str, ...] = ()
    #: the test set's sensing levels: each a tuple of overrides
    test_sensing: tuple[tuple[str, ...], ...] = ((),)
    trials: int = 250
    startup_trials: int = 30
    seed: int = 0
    objectives: tuple[str, ...] = tuning.OBJECTIVE_COLUMNS
    max_saturated_fraction: float = 0.01
    pick: str = "min_cost_J"
    #: trials evaluated together, and test episodes run together, in the batch engine (tuning.Settings.batch)
    batch: int = 1
    #: when the commands of every training and test episode act (the ``timing`` group, sim/timing.py)
    timing: str = "ideal"
    #: what the failure rule counts (tuning.Settings.limit_rule): hardware (the paper's practice) or scenario
    limit_rule: str = "hardware"
    #: the scenarios every training and test reference is tracked in (their limits: Table I on the paper's arm,
    #: derived from the robot's own elsewhere); each reference runs once per scenario
    scenarios: tuple[str, ...] = ("1",)
    path: Path = field(default=Path(), compare=False)

    @classmethod
    def load(cls, path: Path | str) -> Protocol:
        """A protocol file, checked: known robots, families, pick rule; training and test sets disjoint and
        the test set using a family the training set does not."""
        path = Path(path)
        if not path.is_file() and (PROTOCOL_DIR / f"{path}.yaml").is_file():
            path = PROTOCOL_DIR / f"{path}.yaml"
        if not path.is_file():
            names = sorted(p.stem for p in PROTOCOL_DIR.glob("*.yaml"))
            raise ConfigError(f"--protocol {path} is not allowed: expected one of {', '.join(names)} (conf/protocol/) "
                              "or a protocol file")
        try:
            data = yaml.load(path.read_text(), Loader=_UniqueKeyLoader) or {}  # noqa: S506 (a SafeLoader)
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError(f"protocol {path} cannot be read: {' '.join(str(exc).split())}") from None
        where = f"protocol {path.name}"
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where} is not allowed: expected a mapping of {', '.join(PROTOCOL_KEYS)}")
        for section, known in ((None, PROTOCOL_KEYS), ("budget", BUDGET_KEYS), ("train", SET_KEYS), ("test", SET_KEYS)):
            part = data if section is None else data.get(section, {})
            if not isinstance(part, Mapping):
                raise ConfigError(f"{where} {section} is not allowed: expected a mapping of {', '.join(known)}")
            unknown = sorted(set(part) - set(known))
            if unknown:  # a misspelt key (budgte:) would otherwise be ignored and its default used
                prefix = f"{section}." if section else ""
                raise ConfigError(f"{where} key {prefix}{unknown[0]} is not allowed: expected one of "
                                  f"{', '.join(known)}")
        for section, known in ((None, PROTOCOL_KEYS), ("budget", BUDGET_KEYS), ("train", SET_KEYS), ("test", SET_KEYS)):
            part = data if section is None else data.get(section, {})
            empty = [key for key in known if key in part and part[key] is None]
            if empty:  # (a key written with no value, budget: {batch: }, is YAML's null)
                prefix = f"{section}." if section else ""
                raise ConfigError(f"{where} {prefix}{empty[0]}=null is not allowed: give it a value or leave the key "
                                  "out (its default)")
        for section in ("train", "test"):
            refs = data.get(section, {}).get("references")
            if not isinstance(refs, list) or not refs:
                raise ConfigError(f"{where} {section}.references is not allowed as {refs!r}: expected a non-empty list "
                                  "of references (family or family:seed)")
        budget = data.get("budget", {})
        for key in ("trials", "startup_trials", "seed", "batch"):
            value = budget.get(key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 0
                                      or (key == "batch" and value < 1)):
                raise ConfigError(f"{where} budget.{key}={value!r} is not allowed: expected an integer >= "
                                  f"{1 if key == 'batch' else 0}")
        examples = {"robots": "[default, planar2]", "controllers": "[impc, tdc]",
                    "objectives": f"[{', '.join(tuning.OBJECTIVE_COLUMNS)}]"}
        for key, example in examples.items():  # (a string would be read as its characters)
            if key in data and not isinstance(data[key], list):
                raise ConfigError(f"{where} {key}={data[key]!r} is not allowed: expected a list, e.g. {key}: "
                                  f"{example}")
        scenarios = data.get("scenarios", ["1"])
        if not isinstance(scenarios, list) or not scenarios or not all(isinstance(x, (str, int)) and not
                                                                        isinstance(x, bool) for x in scenarios):
            raise ConfigError(f"{where} scenarios={scenarios!r} is not allowed: expected a list of scenario names, "
                              f"e.g. ['1', '3', '4', '5'] (one of {', '.join(EPISODE_SCENARIOS)} each)")
        scenarios = [str(x) for x in scenarios]
        wrong = [x for x in scenarios if x not in EPISODE_SCENARIOS]
        if wrong or len(set(scenarios)) != len(scenarios):
            raise ConfigError(f"{where} scenarios={scenarios} is not allowed: expected each once, from "
                              f"{', '.join(EPISODE_SCENARIOS)} (scenarios of one episode; 6 and ts_sweep are studies)")
        try:
            train, test = data["train"], data["test"]
            protocol = cls(
                name=str(data.get("name", path.stem)), robots=tuple(data.get("robots", tuning.base_robots())),
                controllers=tuple(data.get("controllers", tuning.BUILT_INS)),
                train=tuple(_reference(r, f"{where} train").in_scenario(x) for x in scenarios
                            for r in train["references"]),
                test=tuple(_reference(r, f"{where} test").in_scenario(x) for x in scenarios
                           for r in test["references"]),
                scenarios=tuple(scenarios),
                train_duration=float(train["duration"]), test_duration=float(test["duration"]),
                train_sensing=_sensing(train.get("sensing", {})),
                test_sensing=tuple(_sensing(s) for s in test.get("sensing", [{}])),
                trials=int(data.get("budget", {}).get("trials", 250)),
                startup_trials=int(data.get("budget", {}).get("startup_trials", 30)),
                seed=int(data.get("budget", {}).get("seed", 0)),
                batch=int(data.get("budget", {}).get("batch", 1)),
                objectives=tuple(data.get("objectives", tuning.OBJECTIVE_COLUMNS)),
                max_saturated_fraction=float(data.get("max_saturated_fraction", 0.01)),
                pick=str(data.get("pick", "min_cost_J")), timing=str(data.get("timing", "ideal")),
                limit_rule=str(data.get("limit_rule", "hardware")), path=path)
        except ConfigError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{where} is not allowed: expected robots, controllers, budget, train and test with "
                              f"references, duration and sensing (missing or malformed: {exc})") from None
        protocol.check()
        return protocol

    def check(self) -> None:
        where = f"protocol {self.path.name or self.name}"
        import re

        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}", self.name):  # it names files: no path in it
            raise ConfigError(f"{where} name={self.name!r} is not allowed: expected letters, digits, '_', '-' or '.' "
                              "(up to 100, not starting with '.'; it names the study's journal files)")
        for key, names in (("robots", self.robots), ("controllers", self.controllers), ("objectives", self.objectives)):
            if not all(isinstance(x, str) for x in names):  # (a nested list or mapping: no name)
                raise ConfigError(f"{where} {key}={list(names)!r} is not allowed: expected a list of names (text), "
                                  "not of lists or mappings")
        for key, names in (("robots", self.robots), ("controllers", self.controllers)):
            if not names or len(set(names)) != len(names):
                raise ConfigError(f"{where} {key}={list(names)!r} is not allowed: expected a non-empty list of names, "
                                  "each once")
        if len(set(self.objectives)) != len(self.objectives):
            raise ConfigError(f"{where} objectives={list(self.objectives)!r} is not allowed: expected each objective "
                              "once")
        unknown = [r for r in self.robots if r not in tuning.robots()]
        if unknown:
            raise ConfigError(f"{where} robots={unknown} is not allowed: expected names from {tuning.robots()}")
        for name, refs in (("train", self.train), ("test", self.test)):
            labels = [r.label for r in refs]
            repeated = sorted({label for label in labels if labels.count(label) > 1})
            if repeated:  # a repeated reference is the same episode twice: a zero-width "interval"
                raise ConfigError(f"{where} {name} references are not allowed: {repeated} appear more than once; "
                                  "expected each reference once (another seed for another episode)")
        shared = sorted({r.label for r in self.train} & {r.label for r in self.test})
        if shared:
            raise ConfigError(f"{where} is not allowed: the training and test references must be disjoint, both "
                              f"hold {shared}")
        unseen = {r.family for r in self.test} - {r.family for r in self.train}
        if not unseen:
            raise ConfigError(f"{where} is not allowed: expected a test family the training set does not use "
                              f"(training uses {sorted({r.family for r in self.train})})")
        if self.pick not in PICK_RULES:
            raise ConfigError(f"{where} pick={self.pick!r} is not allowed: expected one of {PICK_RULES}")
        if len(self.test) < 2:
            raise ConfigError(f"{where} is not allowed: expected at least 2 test references (an interval needs two)")
        try:  # timing, limit_rule, the failure rule's share, batch: the tuning settings' checks, naming the file
            self.settings().check()
        except ConfigError as exc:
            raise ConfigError(f"{where} {exc}") from None

    def settings(self) -> tuning.Settings:
        """The tuning engine's settings: the training references (with the training sensing) as the trial's
        episodes, their objectives averaged."""
        episodes = tuple(tuple(r.overrides) + self.train_sensing for r in self.train)
        return tuning.Settings(trials=self.trials, duration=self.train_duration, seed=self.seed,
                               startup_trials=self.startup_trials, objectives=self.objectives,
                               max_saturated_fraction=self.max_saturated_fraction, episodes=episodes,
                               batch=self.batch, timing=self.timing, limit_rule=self.limit_rule)

    def quick(self) -> Protocol:
        """The same protocol, small: for CI (--quick)."""
        from dataclasses import replace

        def small(test: tuple[ReferenceSpec, ...]) -> tuple[ReferenceSpec, ...]:
            return test[:2] + tuple(r for r in test[2:] if r.family not in {t.family for t in test[:2]})[:1]

        # (each scenario keeps its own few test references)
        test = tuple(r for scenario in self.scenarios for r in small(tuple(t for t in self.test
                                                                           if t.scenario == scenario)))
        return replace(self, trials=min(self.trials, 8), startup_trials=min(self.startup_trials, 4),
                       train_duration=min(self.train_duration, 1.0), test_duration=min(self.test_duration, 1.0),
                       test=test)


#: the keys a protocol file may hold (docs/benchmark.md); anything else is refused, not ignored
PROTOCOL_KEYS = ("name", "description", "robots", "controllers", "budget", "train", "test", "objectives",
                 "max_saturated_fraction", "pick", "timing", "limit_rule", "scenarios")
#: the scenarios a protocol may name: each one episode per reference (Scenario 6 and the Ts sweep are studies)
EPISODE_SCENARIOS = ("1", "2", "3", "4", "5")
BUDGET_KEYS = ("trials", "startup_trials", "seed", "batch")
SET_KEYS = ("duration", "references", "sensing")


class _UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key given twice in one mapping (PyYAML keeps the last silently)."""

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        keys = [self.construct_object(key, deep=deep) for key, _ in node.value]
        twice = sorted({str(k) for k in keys if keys.count(k) > 1})
        if twice:
            raise yaml.constructor.ConstructorError(None, None, f"the key {twice[0]!r} is given twice (each once)",
                                                    node.start_mark)
        return super().construct_mapping(node, deep=deep)


#: the most references ``benchmark --widths`` runs (24 is the issue's largest count; each one is an episode per
#: pick and sensing level)
MAX_WIDTH_REFERENCES = 96


def more_references(protocol: Protocol, count: int) -> tuple[ReferenceSpec, ...]:
    """``count`` test references: the protocol's, then further seeds of its test families in turn (each family's
    next seed past those it uses, skipping any the training set has), in the protocol's scenarios. For the
    interval-width study (``benchmark --widths``): the same kind of held-out reference, more of them."""
    first = [r for r in protocol.test if r.scenario == protocol.test[0].scenario]
    if not len(first) <= count <= MAX_WIDTH_REFERENCES:
        raise ConfigError(f"--widths {count} is not allowed: expected {len(first)} (the protocol's test references) "
                          f"to {MAX_WIDTH_REFERENCES}")
    families = [r.family for r in dict.fromkeys(first, None) if r.family != "cosine"]
    families = list(dict.fromkeys(families))
    if not families and count > len(first):
        raise ConfigError(f"--widths {count} is not allowed: the protocol's test set has no family with seeds")
    taken = {(r.family, r.seed) for r in (*protocol.train, *protocol.test)}
    nxt = {f: max(r.seed for r in first if r.family == f) + 1 for f in families}
    extra: list[ReferenceSpec] = []
    while len(first) + len(extra) < count:
        for family in families:
            if len(first) + len(extra) == count:
                break
            while (family, nxt[family]) in taken:
                nxt[family] += 1
            extra.append(ReferenceSpec(family, nxt[family]))
            taken.add((family, nxt[family]))
    return tuple(r.in_scenario(s) for s in protocol.scenarios for r in (*first, *extra))


def _reference(item: Any, where: str) -> ReferenceSpec:
    given = item
    if isinstance(item, str):
        family, _, seed = item.partition(":")
        item = {"family": family, "seed": seed or 0}
        if isinstance(item["seed"], str) and item["seed"].isdigit():
            item["seed"] = int(item["seed"])
    if not isinstance(item, Mapping) or item.get("family") not in REFERENCE_FAMILIES:
        raise ConfigError(f"{where} reference {given!r} is not allowed: expected family one of {REFERENCE_FAMILIES} "
                          "(and a seed)")
    extra = sorted(str(k) for k in item if k not in ("family", "seed"))
    if extra:
        raise ConfigError(f"{where} reference {given!r} is not allowed: unknown key(s) {extra}, expected only "
                          "'family' and 'seed'")
    seed = item.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{where} reference {given!r} is not allowed: expected its seed an integer >= 0 (got "
                          f"{seed!r})")
    if item["family"] == "cosine" and seed != 0:  # the paper's cosine draws nothing: a seed would be ignored
        raise ConfigError(f"{where} reference {given!r} is not allowed: the cosine has no seed (expected 0 or none; "
                          "the CLI refuses reference.seed with reference.family=cosine alike)")
    return ReferenceSpec(str(item["family"]), seed)


def _sensing(item: Any) -> tuple[str, ...]:
    if not isinstance(item, Mapping):
        raise ValueError(f"sensing {item!r} is not a mapping of keys to values")
    other = [str(k) for k in item if not str(k).startswith("sensor.")]
    if other:  # (timing, the plant, a controller: the protocol's own keys say those, for every episode alike)
        raise ConfigError(f"sensing key {other[0]!r} is not allowed: expected sensor.* settings (e.g. "
                          "sensor.noise_counts); the protocol's timing, limit_rule and scenarios keys set the rest")
    return tuple(f"{k}={v}" for k, v in item.items())


def sensing_label(sensing: tuple[str, ...]) -> str:
    return ",".join(sensing) if sensing else "nominal"


#: what results/benchmark/protocol.yaml records of the protocol's settings (beside its name, robots and plant)
RECORDED_SETTINGS = ("trials", "batch", "train", "test", "train_duration", "test_duration", "test_sensing",
                     "timing", "scenarios", "limit_rule")


def results_folder(name: str) -> str:
    """The folder of ``results/`` a protocol's benchmark writes into by default: ``benchmark`` for the default
    protocol, ``benchmark_<name>`` for another, so that one protocol's results never overwrite another's."""
    return "benchmark" if name == "default" else f"benchmark_{name}"


def recorded_settings(protocol: Protocol) -> dict[str, Any]:
    """The settings a benchmark's protocol.yaml records (``RECORDED_SETTINGS``), as it writes them."""
    return {"trials": protocol.trials, "batch": protocol.batch, "train": [r.label for r in protocol.train],
            "test": [r.label for r in protocol.test], "train_duration": protocol.train_duration,
            "test_duration": protocol.test_duration,
            "test_sensing": [sensing_label(x) for x in protocol.test_sensing], "timing": protocol.timing,
            "scenarios": list(protocol.scenarios), "limit_rule": protocol.limit_rule}


def record_differences(protocol: Protocol, record: Mapping[str, Any]) -> list[str]:
    """Where a protocol.yaml's recorded settings differ from the protocol file's now, as ``key=recorded (now
    ...)``; empty when the results are this protocol's (the robots and controllers may be a subset)."""
    now = recorded_settings(protocol)

    def shown(value: Any) -> str:  # (a long list of references by its length)
        return f"{len(value)} references" if isinstance(value, list) and len(value) > 4 else repr(value)

    return [f"{key}={shown(record.get(key))} (now {shown(now[key])})" for key in RECORDED_SETTINGS
            if record.get(key) != now[key]]


def protocol_with(record: Mapping[str, Any]) -> str | None:
    """The conf/protocol/ name whose settings, robots and controllers are the recorded ones, if one is."""
    for path in sorted(PROTOCOL_DIR.glob("*.yaml")):
        try:
            protocol = Protocol.load(path)
            if (not record_differences(protocol, record) and list(protocol.robots) == record.get("robots")
                    and list(protocol.controllers) == record.get("controllers")):
                return path.stem
        except ConfigError:
            continue
    return None


# --- evaluation on the test set -----------------------------------------------------------------------


def test_metrics(summary: Mapping[str, Any]) -> dict[str, float]:
    """One test episode's numbers (TEST_METRICS); NaN where the run gave none (diverged)."""
    def mean(key: str) -> float:
        values = summary.get(key) or []
        return float(np.mean(values)) if values and all(v is not None for v in values) else math.nan

    excess = [v for kind in (summary.get("constraint_violation") or {}).values() for v in kind if v is not None]
    return {"rms_error_mean_deg": mean("rms_error_deg"), "rms_delta_u_mean": mean("rms_delta_u"),
            "cost_J": float(summary["cost_J"]) if summary.get("cost_J") is not None else math.nan,
            "max_constraint_excess": float(max(excess)) if excess else math.nan,
            "step_time_p50_us": float((summary.get("step_time_us") or {}).get("p50", math.nan)),
            "step_time_p99_us": float((summary.get("step_time_us") or {}).get("p99", math.nan)),
            "step_time_max_us": float((summary.get("step_time_us") or {}).get("max", math.nan)),
            # commands that acted only after the next control instant (timing=measured / fixed; 0 under ideal)
            "deadline_misses": float(summary.get("late_commands") or 0),
            # the share of steps beyond each of the scenario's limits (Table I), whatever the failure rule counted
            **{f"{limit}_excess_fraction": float((summary.get("limit_excess_fraction") or {}).get(limit) or 0.0)
               for limit in LIMIT_KINDS},
            "diverged": bool(summary.get("diverged"))}


_COMPOSED: dict[tuple[str, ...], Any] = {}


def test_config(problem: tuning.Problem, reference: ReferenceSpec, sensing: tuple[str, ...],
                duration: float) -> Any:
    """The composed configuration of one test episode kind (cached per process: one composition per
    reference and sensing level, not per point); ConfigError for a bad reference or sensing setting."""
    from impc_bench.study.compose import compose_config
    from impc_bench.study.plan import resolve_runs

    target = problem.target
    base = tuple(tuning.with_scenario([f"robot={target.robot}", *target.overrides, f"duration={duration}",
                                f"seed={problem.settings.seed}", "tuning=paper", "output.plots=false",
                                "output.progress=false", *problem.settings.timing_overrides(),
                                *reference.overrides, *sensing]))
    if base not in _COMPOSED:
        try:
            cfg = compose_config(list(base))
            resolve_runs(cfg)
        except ConfigError as exc:
            raise ConfigError(f"test reference {reference.label} with sensing {sensing_label(sensing)}: "
                              f"{exc}") from None
        _COMPOSED[base] = cfg
    return _COMPOSED[base]


def reference_demand(protocol: Protocol, robots: tuple[str, ...] | list[str] | None = None) -> pd.DataFrame:
    """Per robot, scenario and reference of the protocol (training and test): the share of the episode's time
    at which the reference itself is beyond each of the scenario's limits (sim/scenarios.demand_beyond of its
    reference_series: its position and velocity, and the torque the nominal arm needs to follow it), and the
    joint whose input limit it exceeds most often, with that limit. Where the torque share exceeds
    the failure rule's allowance under ``limit_rule: scenario``, a controller that tracks the reference
    without enforcing the input limit is infeasible by the scenario's design (Scenario 5 sets its torque limit
    below the reference's peak demand, Table I), whatever its gains; one that stays feasible cannot track it."""
    from impc_bench.sim import scenarios
    from impc_bench.sim.reference import make_reference
    from impc_bench.study.compose import compose_config
    from impc_bench.study.plan import resolve_runs

    rows = []
    for robot in robots or protocol.robots:
        for kind, refs, duration in (("train", protocol.train, protocol.train_duration),
                                     ("test", protocol.test, protocol.test_duration)):
            for reference in refs:
                cfg = compose_config(tuning.with_scenario([f"robot={robot}", f"duration={duration}",
                                                           "output.plots=false", *reference.overrides]))
                spec = resolve_runs(cfg)[0]  # (every controller of the scenario has its limits)
                series = scenarios.reference_series(spec.robot, make_reference(cfg.reference), duration)
                shares = scenarios.demand_beyond(series, spec.limits)
                # the joint whose limit the reference exceeds most often
                joint = int(np.argmax(scenarios.torque_beyond_by_joint(series, spec.limits)))
                rows.append({"robot": robot, "set": kind, "scenario": reference.scenario,
                             "reference": reference.label,
                             **{f"{name}_beyond_fraction": shares[name] for name in ("position", "velocity",
                                                                                      "torque")},
                             "torque_beyond_joint": joint + 1, "torque_limit_there": spec.limits.torque[joint]})
    return pd.DataFrame(rows)


def demand_notes(demand: pd.DataFrame, allowance: float) -> list[str]:
    """One line per robot and scenario with a training reference that needs more torque than the input limit
    for more than ``allowance`` of its time (the failure rule's share, which counts a trial's largest share over
    its episodes): under ``limit_rule: scenario`` a controller that tracks it without enforcing the limit is
    then infeasible on that robot, whatever its gains."""
    notes = []
    train = demand[demand["set"] == "train"]
    for (robot, scenario), part in train.groupby(["robot", "scenario"], sort=False):
        worst = part.loc[part["torque_beyond_fraction"].idxmax()]
        if worst["torque_beyond_fraction"] > allowance:
            notes.append(f"{robot}, Scenario {scenario}: {worst['reference']} needs more than the input limit "
                         f"(joint {int(worst['torque_beyond_joint'])}'s {worst['torque_limit_there']:.3g} N m) for "
                         f"{worst['torque_beyond_fraction']:.1%} of its time (inverse dynamics of the nominal arm), "
                         f"more than the {allowance:.0%} the failure rule allows: a controller that "
                         "tracks it without enforcing the limit is infeasible there")
    return notes


def evaluate_point(problem: tuning.Problem, params: dict[str, Any], reference: ReferenceSpec,
                   sensing: tuple[str, ...], duration: float) -> dict[str, float]:
    """One (parameters, test reference, sensing level) episode, through the CLI's path."""
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs

    test_problem = tuning.Problem(problem.target, problem.settings,
                                  [test_config(problem, reference, sensing, duration)], problem.space)
    (cfg,) = test_problem.configured(params)
    try:
        (spec,) = resolve_runs(cfg)
        # (an episode a signal cut short raises: never recorded as a test result, and the test phase stops)
        return test_metrics(run_or_stop(cfg, spec).summary)
    except ConfigError:  # a bad setting is the protocol's error, never a controller's divergence
        raise
    except Exception as exc:  # a failed test episode is a result: no numbers, counted as diverged
        return {**{m: math.nan for m in TEST_METRICS}, "diverged": True, "error": f"{type(exc).__name__}: {exc}"}


def evaluate_points(problem: tuning.Problem, points: list[dict[str, Any]], reference: ReferenceSpec,
                    sensing: tuple[str, ...], duration: float) -> list[dict[str, float]]:
    """``evaluate_point`` for several parameter sets on one test episode kind, their episodes in the batch
    engine (each episode's numbers those of its single run); a failed construction falls back to one by one."""
    from impc_bench.study.episode import raise_if_cut_short, run_batch
    from impc_bench.study.plan import resolve_runs

    if len(points) == 1:
        return [evaluate_point(problem, points[0], reference, sensing, duration)]
    test_problem = tuning.Problem(problem.target, problem.settings,
                                  [test_config(problem, reference, sensing, duration)], problem.space)
    try:
        items = [(cfg, resolve_runs(cfg)[0]) for params in points for cfg in test_problem.configured(params)]
        results = run_batch(items)
    except ConfigError:
        raise
    except Exception:  # one of them fails: each alone, so that only its own episode is the failure
        return [evaluate_point(problem, params, reference, sensing, duration) for params in points]
    return [test_metrics(raise_if_cut_short(result.summary)) for result in results]


def interval(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and 95 % interval of ``values`` (NaN-free), (nan, nan, nan) when empty. A positive quantity (every
    value > 0: an error, J, a step time) gets the percentile bootstrap interval of its mean (seeded, 9999
    resamples), which stays inside the values' range and so positive (a t-interval of six skewed values went
    below zero: CTC's J [-0.0346, 0.596]); anything else the t-interval."""
    from scipy import stats

    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return math.nan, math.nan, math.nan
    mean = float(values.mean())
    if len(values) < 2:
        return mean, math.nan, math.nan
    if (values > 0).all():
        if np.ptp(values) == 0.0:
            return mean, mean, mean
        result = stats.bootstrap((values,), np.mean, n_resamples=9999, method="percentile",
                                 rng=np.random.default_rng(0))
        return mean, float(result.confidence_interval.low), float(result.confidence_interval.high)
    half = float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values)))
    return mean, mean - half, mean + half


def leaderboard(evaluations: pd.DataFrame, trials: pd.DataFrame) -> pd.DataFrame:
    """Per robot, controller and sensing level, the pick's test metrics: mean and 95 % interval over the test
    references, the rank per metric (1 = lowest mean), the train -> test ratio, and its search's counts."""
    picks = evaluations[evaluations["pick"]]
    rows = []
    for (robot, controller, sensing), group in picks.groupby(["robot", "controller", "sensing"], sort=False):
        search = trials[(trials["robot"] == robot) & (trials["controller"] == controller)
                        & (trials["source"] == "search")]
        chosen = search[search["pick"]].iloc[0] if search["pick"].any() else None
        row: dict[str, Any] = {"robot": robot, "controller": controller, "sensing": sensing,
                               "test_references": int(group["reference"].nunique()),
                               "diverged_episodes": int(group["diverged"].sum()), "trials": len(search),
                               "feasible_trials": int(search["feasible"].sum()),
                               "front_points": int(search["pareto"].sum()),
                               # over the pick's test episodes: commands that acted after the next instant (timing)
                               "deadline_misses": int(group["deadline_misses"].sum())
                               if "deadline_misses" in group else 0,
                               # per limit, the pick's largest share of a test episode's steps beyond it
                               **{f"{limit}_excess_fraction_max": float(group[f"{limit}_excess_fraction"].max())
                                  if f"{limit}_excess_fraction" in group else math.nan for limit in LIMIT_KINDS}}
        for metric in TEST_METRICS:
            mean, lo, hi = interval(group[metric].to_numpy())
            row.update({f"{metric}_mean": mean, f"{metric}_lo": lo, f"{metric}_hi": hi})
            train = float(chosen[f"train_{metric}"]) if chosen is not None and f"train_{metric}" in chosen else math.nan
            row[f"{metric}_train"] = train
            row[f"{metric}_ratio"] = mean / train if train and np.isfinite(train) and train > 0 else math.nan
        rows.append(row)
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    for metric in TEST_METRICS:
        table[f"{metric}_rank"] = table.groupby(["robot", "sensing"])[f"{metric}_mean"].rank(method="min")
    return table


def dominated_share(front_a: np.ndarray, front_b: np.ndarray) -> tuple[int, int]:
    """(k, m): k of front_b's m points are dominated by some point of front_a (both objectives minimised)."""
    if len(front_b) == 0 or len(front_a) == 0:
        return 0, len(front_b)
    hits = [bool(np.any(np.all(front_a <= p, axis=1) & np.any(front_a < p, axis=1))) for p in front_b]
    return sum(hits), len(hits)


def verdicts(board: pd.DataFrame, fronts: pd.DataFrame, versus: str = "tdc") -> list[str]:
    """The protocol's computed verdicts, one line each, per robot and sensing level: IMPC's test front against
    each other controller's, and IMPC's pick against theirs on test RMS error, J and RMS du (significant:
    the 95 % intervals do not overlap)."""
    lines = []
    names = {"rms_error_mean_deg": "RMS error", "cost_J": "J", "rms_delta_u_mean": "RMS du"}
    for (robot, sensing), group in board.groupby(["robot", "sensing"], sort=False):
        imp = group[group["controller"] == "impc"]
        if imp.empty:
            continue
        imp = imp.iloc[0]
        for _, other in group[group["controller"] != "impc"].iterrows():
            name = _display(other["controller"])
            fa = _test_front(fronts, robot, "impc", sensing)
            fb = _test_front(fronts, robot, other["controller"], sensing)
            k, m = dominated_share(fa, fb)
            parts = [f"{robot}, {sensing}: IMPC's test front dominates {name}'s: {k} of {m} points"]
            for metric, label in names.items():
                a = (imp[f"{metric}_lo"], imp[f"{metric}_hi"])
                b = (other[f"{metric}_lo"], other[f"{metric}_hi"])
                better = imp[f"{metric}_mean"] < other[f"{metric}_mean"]
                separate = np.isfinite(a + b).all() and (a[1] < b[0] or b[1] < a[0])
                parts.append(f"pick {'beats' if better else 'loses to'} {name}'s on {label} "
                             f"({imp[f'{metric}_mean']:.4g} vs {other[f'{metric}_mean']:.4g}; "
                             f"{'significantly' if separate else 'not significantly: the intervals overlap'})")
            lines.append("; ".join(parts))
    return lines


def _display(controller: str) -> str:
    """A controller's name in verdicts: a built-in's in capitals (TDC), a plugin's as its class is named."""
    return controller.upper() if controller in (*tuning.BUILT_INS, "ctc") else controller


def _test_front(fronts: pd.DataFrame, robot: str, controller: str, sensing: str) -> np.ndarray:
    rows = fronts[(fronts["robot"] == robot) & (fronts["controller"] == controller) & (fronts["sensing"] == sensing)]
    means = rows.groupby("trial")[["rms_error_mean_deg", "rms_delta_u_mean"]].mean()
    return means.dropna().to_numpy()

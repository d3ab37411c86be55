"""A configuration resolved into the runs it asks for: checked, the robot built once, each scenario
variant and controller expanded into a ``RunSpec``, and each run's size estimated before anything runs.

Here the schema meets the robot (``sim.robot``), the scenario derivation (``sim.scenarios``) and the
controller registry: controller names are checked against what is installed.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from impc_bench.config import (
    MAX_HORIZON,
    ConfigError,
    JointLimits,
    LimitsConfig,
    RunSpec,
    VariantConfig,
    check_basics,
    check_settings,
    is_multiple,
    joint_limits,
    require,
)
from impc_bench.sim.robot import Robot, own_limits_set
from impc_bench.study import compose

# Conservative per-step wall times for the long-run estimate (impc-bench bench-latency measured
# 23-29 us for TDC/TSMC and 45-60 us for IMPC at N = 15 on a 2-core VM, physics and recording
# included): TDC/TSMC 40 us, IMPC 60 us times max(1, N / 15).
STEP_COST_S = {"tdc": 40e-6, "tsmc": 40e-6, "impc": 60e-6}
CSV_BYTES_PER_ROW = 420  # measured: a 3.6 M-row timeseries.csv of the 3-joint arm was 1.5 GB


def estimate_run(cfg: Any, spec: RunSpec) -> tuple[float, float]:
    """(wall time [h], timeseries.csv size [bytes]) a run is expected to take."""
    steps = cfg.duration / spec.ts
    cost = STEP_COST_S.get(spec.controller, 60e-6)
    if spec.controller == "impc":
        cost *= max(1.0, spec.horizon / 15)
    return steps * cost / 3600.0, steps / cfg.output.record_every * CSV_BYTES_PER_ROW


def _check_budget(cfg: Any, runs: list[RunSpec]) -> None:
    if cfg.output.allow_long:
        return
    free = shutil.disk_usage(Path.cwd()).free
    for spec in runs:
        hours, size = estimate_run(cfg, spec)
        require(hours <= cfg.output.max_wall_hours and size <= free, "duration",
                 f"a run within output.max_wall_hours={cfg.output.max_wall_hours:g} h and the free disk "
                 f"({free / 1e9:.0f} GB): {spec.label} is estimated at {hours:.2f} h and {size / 1e9:.2f} GB of "
                 "timeseries.csv (output.record_every thins it; output.allow_long=true forces the run)", cfg.duration)


def _short(values: tuple[float, ...]) -> str:
    return f"{values[0]:g}" if len(set(values)) == 1 else "[" + ", ".join(f"{v:g}" for v in values) + "]"


#: what ``scenario.tighten`` may name (sim/scenarios.py derives these limits)
TIGHTEN_KINDS = ("position", "velocity", "torque")


def _check_unused_derivation(cfg: Any, unused: bool) -> None:
    """``scenario.tighten`` and ``scenario.derive.*`` are checked also where this robot does not use them
    (the paper's arm reads its limits from the scenario file): a bad value is refused, not ignored."""
    tighten = [str(k) for k in (cfg.scenario.tighten or [])]
    bad = [k for k in tighten if k not in TIGHTEN_KINDS]
    require(not bad, "scenario.tighten", f"a list of {', '.join(TIGHTEN_KINDS)}", tighten)
    if unused:
        for name in ("position_fraction", "velocity_fraction", "torque_fraction"):
            value = getattr(cfg.scenario.derive, name)
            require(0 < value <= 1, f"scenario.derive.{name}", "a fraction in (0, 1]", value)


def _derived_limits(cfg: Any, robot: Robot, tighten: Any, key: str) -> JointLimits:
    """Scenarios 2-5 on a robot with its own limits (impc_bench/sim/scenarios.py)."""
    from impc_bench.sim import scenarios
    from impc_bench.sim.reference import CosineReference

    tighten = [str(k) for k in tighten]
    # the scenarios are the robot's, derived from its cosine whatever the run's reference family
    reference = CosineReference.from_config(cfg.reference)
    demand = scenarios.reference_demand(robot, reference) if "torque" in tighten else None
    derive = cfg.scenario.derive
    for name in ("position_fraction", "velocity_fraction", "torque_fraction"):
        value = getattr(derive, name)
        require(0 < value <= 1, f"scenario.derive.{name}", "a fraction in (0, 1]", value)
    return scenarios.derive_limits(robot.own_limits, tighten, reference, demand, derive.position_fraction,
                                   derive.velocity_fraction, derive.torque_fraction, key)


def _check_resolvable(cfg: Any) -> None:
    """Every interpolation (``${...}``) resolves; else one line naming the key."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    for key in cfg:
        if key == "hydra":
            continue
        try:
            if OmegaConf.is_config(cfg[key]):
                OmegaConf.to_container(cfg[key], resolve=True)
        except OmegaConfBaseException as exc:
            where = getattr(exc, "full_key", None) or key
            reason = " ".join(str(exc).splitlines()[0].split())
            raise ConfigError(f"{where} is not allowed: expected a value or an interpolation that resolves "
                              f"({reason})") from None


def resolve_runs(cfg: Any) -> list[RunSpec]:
    """Validate ``cfg`` and expand the scenario (and its variants) into episodes to run."""
    from impc_bench.controllers.registry import CONTROLLERS, available, controller_class

    _check_resolvable(cfg)
    check_basics(cfg)
    robot = Robot.load(str(cfg.robot.model_path))  # the MJCF, read and checked once
    n = robot.n_joints
    check_settings(cfg, n)
    scenario = cfg.scenario
    variants = list(scenario.variants) or [VariantConfig()]
    runs: list[RunSpec] = []
    # its own limits, transmission and name (robot.limits, robot.transmission, robot.name)
    robot = Robot.load(str(cfg.robot.model_path), cfg.robot.limits if own_limits_set(cfg.robot.limits) else None,
                       cfg.robot.transmission, cfg.robot.name)
    own = robot.own_limits
    from impc_bench.config.schema import SensorConfig

    side = SensorConfig().encoder_side  # on a rigid arm the motor and the link turn as one: nothing to choose
    require(robot.elastic or cfg.sensor.encoder_side == side, "sensor.encoder_side",
            f"its default {side!r} on a rigid arm (robot.transmission.kind=rigid: the encoder reads the same angle "
            "on either side; an elastic arm, e.g. robot=arm3dof_elastic, reads it)", cfg.sensor.encoder_side)
    for variant in variants:
        prefix = "scenario" if variant.name == "main" else f"scenario.variants[{variant.name}]"
        if own is None:  # the scenario file's limits (Table I for the paper's arm)
            limits = joint_limits(f"{prefix}.limits", variant.limits if variant.limits is not None
                                  else scenario.limits, n)
        else:
            limits = _derived_limits(cfg, robot, variant.tighten if variant.tighten is not None else scenario.tighten,
                                     f"{prefix}.tighten")
        _check_unused_derivation(cfg, own is None)
        hardware = robot.torque_limit()  # a constraint above what the actuator can give would never bind
        key = f"{prefix}.limits.torque" if own is None else "robot.limits.torque"
        require(all(t <= h + 1e-12 for t, h in zip(limits.torque, hardware)), key,
                f"at most the actuators' hardware limit {_short(hardware)} N m per joint", list(limits.torque))
        from impc_bench.config.schema import Config

        # a variant's own horizon wins (Scenario 6): a horizon given beside it would be ignored, so it is refused
        require(variant.horizon is None or cfg.horizon == Config.horizon, "horizon",
                f"its default {Config.horizon} with scenario={scenario.name} (its variants set the horizon themselves: "
                f"{prefix}.horizon={variant.horizon}; for one horizon run scenario=1 or 3 horizon=...)"
                if variant.horizon is not None else "", cfg.horizon)
        horizon = variant.horizon if variant.horizon is not None else cfg.horizon
        require(1 <= horizon <= MAX_HORIZON, "horizon", f"an integer in [1, {MAX_HORIZON}]", horizon)
        from impc_bench.config.schema import Config

        # a variant's own period wins (the ts study): a ts given beside it would be ignored, so it is refused
        require(variant.ts is None or cfg.ts == Config.ts, "ts",
                f"its default {Config.ts:g} with scenario={scenario.name} (its variants set ts themselves: "
                f"{prefix}.ts={variant.ts:g}; for one period run scenario=1 ts=...)" if variant.ts is not None else "",
                cfg.ts)
        ts = variant.ts if variant.ts is not None else cfg.ts
        require(ts > 0, "ts", "a number > 0 (seconds)", ts)
        step = cfg.plant.physics_dt
        require(is_multiple(ts, step), "ts", f"an integer multiple of plant.physics_dt={step}", ts)
        require(ts <= cfg.duration, "ts", f"at most duration={cfg.duration}", ts)
        steps = round(cfg.duration / ts)  # the episode is a whole number of control periods, never silently another
        require(abs(steps * ts - cfg.duration) <= 1e-9 * max(1.0, cfg.duration), "duration",
                f"a whole multiple of ts={ts:g} (e.g. {max(steps, 1) * ts:g} or {(max(steps, 1) + 1) * ts:g})",
                cfg.duration)
        substeps = round(ts / step)  # the plant's I/O latency lies inside one period; a delay inside the episode
        require(cfg.plant.io_latency_steps < substeps, "plant.io_latency_steps",
                f"an integer in [0, {substeps - 1}] (physics steps of {step:g} s within one control period of "
                f"{ts:g} s; whole periods are plant.actuation_delay)", cfg.plant.io_latency_steps)
        require(cfg.plant.actuation_delay < steps, "plant.actuation_delay",
                f"fewer control periods than the episode's {steps} (no command would ever reach the plant)",
                cfg.plant.actuation_delay)
        chunk_steps = cfg.output.chunk_seconds / ts  # a chunk is whole control periods, at least one
        require(chunk_steps >= 1 - 1e-9 and abs(chunk_steps - round(chunk_steps)) <= 1e-6 * chunk_steps,
                "output.chunk_seconds", f"a whole multiple of ts={ts:g} (at least one period)",
                cfg.output.chunk_seconds)
        dist = cfg.disturbance
        if float(dist.magnitude) != 0.0:  # on, it must act within the episode
            require(dist.start < cfg.duration, "disturbance.start", f"a time before the episode ends "
                    f"(duration={cfg.duration:g} s)", dist.start)
            # the disturbance acts from a control instant on, for whole periods: never silently rounded
            require(dist.start >= 0 and is_multiple(dist.start, ts, allow_zero=True), "disturbance.start",
                    f"a whole multiple of ts={ts:g} s (>= 0)", dist.start)
            if dist.kind == "pulse":
                require(dist.duration > 0 and is_multiple(dist.duration, ts), "disturbance.duration",
                        f"a whole multiple of ts={ts:g} s (at least one period)", dist.duration)
        start = list(cfg.reference.offset)  # q_ref(0): the arm starts there, at rest
        require(all(abs(s) < p for s, p in zip(start, limits.position)), "reference.offset",
                 f"a start pose strictly inside |q_i| < {_short(limits.position)} rad (the scenario's position "
                 "limits)", start)
        peak = max(abs(o) + abs(2.0 * a) for o, a in zip(start, cfg.reference.amplitude))
        require(peak <= cfg.plant.divergence_position, "reference.amplitude",
                 f"|offset_i| + 2|A_i| <= plant.divergence_position={cfg.plant.divergence_position}",
                 list(cfg.reference.amplitude))
        names = cfg.controllers if cfg.controllers is not None else (
            variant.controllers if variant.controllers is not None else scenario.controllers)
        twice = sorted({name for name in names if list(names).count(name) > 1})
        require(not twice, "controllers", "each controller once (runs of one controller share its folder)",
                list(names))
        for name in names:
            require(name in available(), "controller", f"one of {available()}", name)
            if name in compose.BROKEN_PLUGINS:
                raise ConfigError(compose.BROKEN_PLUGINS[name])
            if name not in CONTROLLERS:  # a plugin: its class must load before anything is simulated
                if name == "plugin":
                    require(bool(cfg.plugin.cls), "plugin.cls", "'module:ClassName' (with controller=plugin)",
                             cfg.plugin.cls)
                controller_class(name, cfg)
            runs.append(RunSpec(str(scenario.name), variant.name, name, limits, int(horizon), float(ts), robot))
    if cfg.reference.family != "cosine":  # a drawn trajectory must fit the robot (the cosine is the robot's own)
        from impc_bench.sim import scenarios
        from impc_bench.sim.reference import make_reference

        s1 = own if own is not None else joint_limits("scenario.limits", LimitsConfig(), n)
        # what the episodes read: their length and the controllers' look-ahead (the horizon's rows past a step)
        until = float(cfg.duration) + max((r.horizon + 2) * r.ts for r in runs) if runs else None
        scenarios.check_reference(robot, make_reference(cfg.reference), s1, f"reference={cfg.reference.family} "
                                  f"reference.seed={cfg.reference.seed}", until=until)
    require(bool(runs), "controllers", "at least one controller (controller=NAME, or the scenario's list)",
            list(cfg.controllers) if cfg.controllers is not None else None)
    from impc_bench.controllers.registry import reads_horizon

    horizons = sorted({r.horizon for r in runs})
    if len(horizons) > 1 and not any(reads_horizon(r.controller, cfg) for r in runs):
        names = sorted({r.controller for r in runs})
        raise ConfigError(f"scenario={scenario.name} is not allowed with controller {', '.join(names)}: its variants "
                          f"differ in the horizon N ({', '.join(map(str, horizons))}), which {', '.join(names)} does "
                          "not read, so its runs would repeat each other (impc reads it; or run scenario=1 / 3)")
    _check_budget(cfg, runs)
    if any(r.controller == "impc" for r in runs):
        from impc_bench.qp import available_solvers

        solvers = available_solvers()
        require(cfg.impc.solver in solvers, "impc.solver", f"one of the installed solvers {solvers}",
                 cfg.impc.solver)
        from impc_bench.config.schema import IMPCConfig
        from impc_bench.qp import reads_settings

        for key in ("tolerance", "max_iterations"):  # (a solver qpsolvers calls without settings ignores them)
            require(reads_settings(cfg.impc.solver) or getattr(cfg.impc, key) == getattr(IMPCConfig, key),
                    f"impc.{key}", f"its default {getattr(IMPCConfig, key)!r} with impc.solver={cfg.impc.solver} "
                    "(it is called without a tolerance or iteration limit)", getattr(cfg.impc, key))
    return runs


def _check_sweep_subdir(argv: list[str], subdir: str) -> None:
    """``hydra.sweep.subdir`` with an interpolation, resolved before Hydra starts (Hydra would fail at its launch
    with a hundred-line traceback, or a later job would find an earlier one's record): it resolves for the
    sweep's jobs, each to its own folder inside the sweep's. What Hydra sets at launch, ``hydra.job.num`` and
    ``hydra.job.id``, is set as for each job. Every job of a small sweep is resolved (compose.MAX_CHECKED_VALUES;
    a subdir with ${hydra.job.num} or ${hydra.job.id} is unique by construction: only the first)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from impc_bench.util.files import path_problem
    from impc_bench.util.paths import CONF_DIR

    hydra_words = [w for w in compose.override_words(argv) if w.split("=", 1)[0].lstrip("+~").startswith("hydra")]
    jobs = compose.sweep_representatives(argv)  # (the representatives leave hydra.* out)
    jobs_count = 1
    for word in compose.override_words(argv):
        if not word.split("=", 1)[0].lstrip("+~").startswith("hydra"):
            jobs_count *= len(compose._values(compose.parse_override(word)) or [None])
    unique_by_number = "hydra.job.num" in subdir or "hydra.job.id" in subdir
    if unique_by_number or len(jobs) != jobs_count:  # (a large sweep: its representatives are not its jobs)
        jobs = jobs[:1]
    expected = ("expected interpolations of the job's configuration that resolve to a folder per job inside the "
                "sweep's, e.g. ${hydra.job.num} (the default), ${hydra.job.override_dirname} or "
                "${hydra.runtime.choices.controller}_${hydra.job.num}")
    seen: dict[str, int] = {}
    compose.register_configs()
    for number, words in enumerate(jobs):
        if GlobalHydra.instance().is_initialized():
            GlobalHydra.instance().clear()
        try:
            with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
                cfg = hydra_compose("config", overrides=words + hydra_words, return_hydra_config=True)
            OmegaConf.update(cfg, "hydra.job.num", number, force_add=True)
            OmegaConf.update(cfg, "hydra.job.id", str(number), force_add=True)
            previous = HydraConfig.instance().cfg
            HydraConfig.instance().set_config(cfg)  # (the ${hydra:...} resolver reads it)
            try:
                value = OmegaConf.select(cfg, "hydra.sweep.subdir")
            finally:
                HydraConfig.instance().cfg = previous
        except (HydraException, OmegaConfBaseException) as exc:
            reason = " ".join(str(exc).splitlines()[0].split())
            raise ConfigError(f"hydra.sweep.subdir={subdir!r} is not allowed: {reason}; {expected}") from None
        finally:
            GlobalHydra.instance().clear()
        text = str(value or "").strip()
        parts = Path(text).parts
        problem = ("it is empty for job 0" if not text else
                   f"job {number}'s folder {text!r} lies outside the sweep's" if Path(text).is_absolute()
                   or ".." in parts else path_problem(text))
        if not problem and text in seen:
            problem = f"jobs {seen[text]} and {number} would share the folder {text!r}"
        if problem:
            raise ConfigError(f"hydra.sweep.subdir={subdir!r} is not allowed: {problem}; {expected}")
        seen[text] = number


def _check_output_dir(argv: list[str], multirun: bool) -> Path | None:
    """The run's (or sweep's) output folder can be made: no file in its way, its nearest existing
    ancestor a writable folder (Hydra would otherwise fail with a traceback before the first run)."""
    import tempfile
    from pathlib import Path

    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    given = [w.split("=", 1)[1] for w in compose.override_words(argv) if w.split("=", 1)[0].lstrip("+") == key]
    if given and not given[-1].strip().strip("'\""):  # (an empty folder would be the current one)
        raise ConfigError(f"{key}= (empty) is not allowed: expected a folder (leave it out for a new, unique one)")
    folder = Path(given[-1] if given and "${" not in given[-1] else ("multirun" if multirun else "outputs"))
    from impc_bench.util.files import path_problem

    too_long = path_problem(folder)
    if too_long:
        raise ConfigError(f"{key}={str(folder)[:60]}... is not allowed: {too_long}")
    subdir = [w.split("=", 1)[1] for w in compose.override_words(argv)
              if w.split("=", 1)[0].lstrip("+") == "hydra.sweep.subdir"]
    if multirun and subdir and "${" in subdir[-1]:
        _check_sweep_subdir(argv, subdir[-1])
    if multirun and subdir and "${" not in subdir[-1]:  # one folder for every job: each would refuse the next
        jobs = 1
        for word in compose.override_words(argv):
            if not word.split("=", 1)[0].lstrip("+~").startswith("hydra"):
                jobs *= len(compose._values(compose.parse_override(word)) or [None])
        if jobs > 1:
            raise ConfigError(f"hydra.sweep.subdir={subdir[-1]!r} is not allowed: the sweep's {jobs} jobs would share "
                              "one folder; expected a name with an interpolation, e.g. ${hydra.job.num} (the "
                              "default) or ${hydra.job.override_dirname}")
    # a sweep folder holding another sweep: refused (its report would count the other's runs, its
    # multirun.yaml be overwritten), unless output.skip_existing is given: a results folder several sweeps fill
    # on purpose, job folders apart (reproduce's), each job still refusing another run's record
    # output.skip_existing set explicitly (true or false, reproduce --redo's): folders shared on purpose
    shared = any(w.replace(" ", "").lower().lstrip("+").startswith("output.skip_existing=")
                 for w in compose.override_words(argv))
    if multirun and given and not shared and (folder / "multirun.yaml").is_file():
        import yaml

        try:
            before = (yaml.safe_load((folder / "multirun.yaml").read_text()) or {})["hydra"]["overrides"]["task"]
        except (OSError, yaml.YAMLError, KeyError, TypeError):
            before = None
        now = [w for w in compose.override_words(argv) if not w.split("=", 1)[0].lstrip("+~").startswith("hydra")]
        if before is None or sorted(map(str, before)) != sorted(now):
            raise ConfigError(f"{key}={str(folder)!r} is not allowed: it holds another sweep ("
                              f"{folder / 'multirun.yaml'}: {' '.join(map(str, before or ['?']))}); choose a new "
                              "folder (the default is unique per sweep) or run that same sweep again")
    if multirun and given and (folder / "summary.json").is_file():  # a single run's folder is not a sweep's
        raise ConfigError(f"{key}={str(folder)!r} is not allowed: it holds a single run's record "
                          f"({folder / 'summary.json'}); choose a new folder for the sweep")
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ConfigError(f"{key}={str(folder)!r} is not allowed: expected a folder, but {str(probe)!r} is a file")
    try:  # a real attempt: os.access says yes to root even where the file system says no (/proc)
        if given and "${" not in given[-1]:
            folder.mkdir(parents=True, exist_ok=True)
        else:
            tempfile.TemporaryFile(dir=probe).close()
    except OSError as exc:
        raise ConfigError(f"{key}={str(folder)!r} is not allowed: expected a folder that can be created and "
                          f"written ({exc.strerror or exc})") from None
    # the folder this process will claim (a given one; the default is unique per run): a sweep's unless several
    # sweeps fill it on purpose (output.skip_existing)
    return folder if given and "${" not in given[-1] and not (multirun and shared) else None


#: a job name names the job's log file: a path component has at most 255 bytes
MAX_JOB_NAME = 200


def _check_hydra(argv: list[str], multirun: bool) -> None:
    """The ``hydra.*`` overrides and ``hydra/...`` choices, composed with Hydra's own config and the
    folders and job name resolved: a ConfigError (one line naming the key and what is allowed) where
    Hydra would fail later with a multi-line report."""
    import re

    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from impc_bench.util.paths import CONF_DIR

    words = [w for w in compose.override_words(argv) if w.split("=", 1)[0].lstrip("+~").startswith("hydra")]
    if not words:
        return
    # a setting of the other mode is never read: a run has no sweep (folder, launcher, sweeper), a sweep no run
    # folder. Refused, not ignored.
    mode_only = (("hydra.sweep", "hydra/launcher", "hydra.launcher", "hydra/sweeper", "hydra.sweeper") if not multirun
                 else ("hydra.run",))
    hydra_sets = ("hydra.mode", "hydra.runtime", "hydra.overrides", "hydra.job.num", "hydra.job.id",
                  "hydra.job.override_dirname", "hydra.job.config_name")  # Hydra writes these itself at launch
    for word in words:
        key = word.split("=", 1)[0].lstrip("+~")
        if key == "hydra":  # Hydra: a traceback ("Config group override must be a string or a list")
            raise ConfigError("hydra= is not allowed: expected one of Hydra's settings, hydra.<key>=value (e.g. "
                              "hydra.run.dir=DIR), or a choice of its groups, hydra/<group>=<option>")
        if any(key == prefix or key.startswith(prefix + ".") for prefix in hydra_sets):
            raise ConfigError(f"{key}= is not allowed: Hydra sets it itself for each run (-m chooses a sweep; "
                              "hydra.job.config.override_dirname.* shapes the folder names)")
        if key == "hydra.callbacks" or key.startswith("hydra.callbacks."):
            raise ConfigError(f"{key}= is not allowed: impc-bench's callbacks are its own (sweep_report: a signal's "
                              "record, the sweep's report); a callback of yours: a Hydra app of your own")
        if key in ("hydra.job_logging", "hydra.hydra_logging") or (
                key.startswith(("hydra.job_logging.", "hydra.hydra_logging."))
                and not key.endswith((".level", ".filename"))):
            raise ConfigError(f"{key}= is not allowed: of Hydra's logging configuration only a level (...root.level="
                              "INFO) and the log file (hydra.job_logging.handlers.file.filename) are set here; "
                              "choose another with hydra/job_logging=<name> (default, disabled, none, stdout)")
        if key.startswith(("hydra.job_logging.", "hydra.hydra_logging.")):
            _check_logging_value(key, word.split("=", 1)[1].strip())
        if key in ("hydra.launcher._target_", "hydra.sweeper._target_"):  # Hydra: a traceback naming its plugins
            group = key.split(".")[1]
            raise ConfigError(f"{key}= is not allowed: choose the {group} by name, hydra/{group}="
                              f"{'|'.join(compose.hydra_group_options('hydra/' + group))}")
        if any(key == prefix or key.startswith(prefix + ".") for prefix in mode_only):
            raise ConfigError(f"{key}= is not allowed {'without -m' if not multirun else 'with -m'}: only "
                              f"{'a sweep (-m)' if not multirun else 'a single run'} reads it"
                              + (" (a sweep's folder is hydra.sweep.dir)" if multirun else ""))
    for word in words:
        key, _, value = word.lstrip("+~").partition("=")
        if key == "hydra.launcher.n_jobs" and not re.fullmatch(r"-?\d+", value.strip()):
            raise ConfigError(f"hydra.launcher.n_jobs={value} is not allowed: expected an integer >= 1, or -1 "
                              "(every core)")
        if key == "hydra.job.env_copy":  # Hydra copies them as it composes: a KeyError traceback for an unset one
            import os

            try:
                names = compose._values(compose.parse_override(word.lstrip("+~")))
            except ConfigError:
                names = None
            entries = names[0] if names and isinstance(names[0], list) else []
            unset = [str(v) for v in entries if str(v) not in os.environ]
            if unset:
                raise ConfigError(f"hydra.job.env_copy entry {unset[0]!r} is not allowed: it is not set in this "
                                  "environment (expected names of set environment variables)")
    compose.register_configs()
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    import warnings

    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # (Hydra warns of a searchpath it cannot find; refused below in one line)
            cfg = hydra_compose("config", overrides=words, return_hydra_config=True)
    except (HydraException, OmegaConfBaseException) as exc:
        text = compose.hydra_error_line(exc)  # an unknown group choice: "group=choice ... expected one of"
        if "is not allowed: expected one of" in text:
            raise ConfigError(text) from None
        key = re.search(r"override '([^']+)'", text)
        if key and key.group(1).startswith(FREE_HYDRA_MAPPINGS):  # a new key of a mapping Hydra has
            raise ConfigError(f"{key.group(1)} is not allowed without '+': it adds a key to the mapping "
                              f"{key.group(1).rsplit('.', 1)[0]} (+{key.group(1)}=VALUE)") from None
        if key:
            raise ConfigError(f"{key.group(1)} is not allowed: Hydra has no such setting (docs/cli.md lists the "
                              "hydra.* settings this tool uses)") from None
        merging = re.search(r"Error merging override (hydra[^=\s]*)=(\S*)", text)
        if merging:  # a value of the wrong type: named with the type the setting takes
            others = [w for w in words if not w.lstrip("+~").startswith(merging.group(1) + "=")]
            raise ConfigError(f"{merging.group(1)}={merging.group(2)} is not allowed: expected "
                              f"{_hydra_value_kind(merging.group(1), others)}") from None
        raise ConfigError(f"{' '.join(words)} is not allowed: {text[:200]}") from None
    for word in words:  # a switch of Hydra's takes true or false (OmegaConf's BooleanNode reads 2 as true)
        key, _, value = word.lstrip("+~").partition("=")
        parent_key, _, leaf = key.rpartition(".")
        parent = OmegaConf.select(cfg, parent_key) if parent_key else None
        node = parent._get_node(leaf) if OmegaConf.is_dict(parent) and leaf in parent else None
        if type(node).__name__ == "BooleanNode" and value.strip().lower() not in ("true", "false"):
            raise ConfigError(f"{key}={value} is not allowed: expected true or false")
    for key in ("hydra.sweep.dir", "hydra.run.dir"):  # both (a sweep's subdir needs its job, not checked)
        try:
            OmegaConf.select(cfg, key, throw_on_missing=True)
        except OmegaConfBaseException as exc:
            reason = " ".join(str(exc).split("\n")[0].split())
            raise ConfigError(f"{key} is not allowed as given: {reason}") from None
    subdir = cfg.hydra.output_subdir  # .hydra/: the run's own record of its configuration, inside its folder
    if subdir is not None and (Path(str(subdir)).is_absolute() or ".." in Path(str(subdir)).parts
                               or not str(subdir).strip()):
        raise ConfigError(f"hydra.output_subdir={subdir} is not allowed: expected a name inside the run's folder "
                          "(the default .hydra) or null (no record of the configuration), never a shared folder")
    for entry in cfg.hydra.searchpath or []:  # Hydra only warns about a path it cannot find
        text = str(entry)
        if text.startswith("pkg://"):
            import importlib.util

            package = text[len("pkg://"):].split("/", 1)[0]
            found = bool(package) and importlib.util.find_spec(package) is not None
        else:
            found = Path(text[len("file://"):] if text.startswith("file://") else text).is_dir()
        if not found:
            raise ConfigError(f"hydra.searchpath entry {text!r} is not allowed: expected an existing folder of "
                              "config files (file://path or a path) or pkg://package")
    import os

    name = str(cfg.hydra.job.name)
    if "/" in name or name in ("", ".", ".."):  # it names the job's log file, inside the run folder
        raise ConfigError(f"hydra.job.name={name!r} is not allowed: expected a file name (no '/')")
    batch = cfg.hydra.sweeper.get("max_batch_size") if "sweeper" in cfg.hydra else None
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
        raise ConfigError(f"hydra.sweeper.max_batch_size={batch} is not allowed: expected null or an integer >= 1")
    if len(name.encode()) > MAX_JOB_NAME:
        raise ConfigError(f"hydra.job.name is not allowed with {len(name.encode())} bytes: expected at most "
                          f"{MAX_JOB_NAME} (it names the job's log file)")
    launcher = cfg.hydra.launcher
    if "submitit" in str(launcher.get("_target_", "")):
        _check_submitit(launcher)
    if "joblib" in str(launcher.get("_target_", "")):
        cores = os.cpu_count() or 1
        n_jobs = launcher.get("n_jobs")
        if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0 or n_jobs < -cores:
            raise ConfigError(f"hydra.launcher.n_jobs={n_jobs} is not allowed: expected an integer >= 1, or "
                              f"-1..-{cores} (-1: every core of the {cores}, -2: all but one)")
        if launcher.get("backend") not in (None, "loky"):  # Hydra's joblib launcher always runs loky
            raise ConfigError(f"hydra.launcher.backend={launcher.get('backend')} is not allowed: expected loky or "
                              "null (Hydra's joblib launcher runs loky whatever is set)")
        # joblib's own values (joblib.Parallel), refused here rather than in a traceback after the jobs launch
        choices = {"prefer": (None, "processes", "threads"), "require": (None, "sharedmem"),
                   "mmap_mode": (None, "r+", "r", "w+", "c")}
        for key, allowed in choices.items():
            if launcher.get(key) not in allowed:
                raise ConfigError(f"hydra.launcher.{key}={launcher.get(key)} is not allowed: expected one of "
                                  f"{', '.join('null' if a is None else a for a in allowed)}")
        timeout = launcher.get("timeout")
        if timeout is not None and (isinstance(timeout, bool) or not isinstance(timeout, (int, float))
                                    or not timeout > 0):
            raise ConfigError(f"hydra.launcher.timeout={timeout} is not allowed: expected null or seconds > 0")
        verbose = launcher.get("verbose")
        if isinstance(verbose, bool) or not isinstance(verbose, int) or verbose < 0:
            raise ConfigError(f"hydra.launcher.verbose={verbose} is not allowed: expected an integer >= 0")
        batch_size = launcher.get("batch_size")
        if batch_size not in (None, "auto") and (isinstance(batch_size, bool) or not isinstance(batch_size, int)
                                                  or batch_size < 1):
            raise ConfigError(f"hydra.launcher.batch_size={batch_size} is not allowed: expected auto or an "
                              "integer >= 1")
        dispatch = launcher.get("pre_dispatch")  # joblib evaluates it: an integer, or an expression in n_jobs
        if dispatch is not None and not (isinstance(dispatch, int) and not isinstance(dispatch, bool)
                                         and dispatch >= 1) and not re.fullmatch(
                r"\s*(\d+\s*\*\s*)?n_jobs(\s*\*\s*\d+)?\s*|all", str(dispatch)):
            raise ConfigError(f"hydra.launcher.pre_dispatch={dispatch} is not allowed: expected an integer >= 1, "
                              "'2*n_jobs' (joblib's default), 'n_jobs' or 'all'")
        nbytes = launcher.get("max_nbytes")
        if nbytes is not None and not (isinstance(nbytes, int) and not isinstance(nbytes, bool) and nbytes >= 0) \
                and not re.fullmatch(r"\d+[KMG]", str(nbytes)):
            raise ConfigError(f"hydra.launcher.max_nbytes={nbytes} is not allowed: expected null, bytes >= 0 or a "
                              "size like 1M (K, M, G)")


def _hydra_value_kind(key: str, others: list[str]) -> str:
    """What a ``hydra.*`` setting takes (its node's type in Hydra's composed config), for a one-line refusal."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from impc_bench.util.paths import CONF_DIR

    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = hydra_compose("config", overrides=others, return_hydra_config=True)
        parent_key, _, leaf = key.rpartition(".")
        parent = OmegaConf.select(cfg, parent_key)
        node = parent._get_node(leaf) if parent is not None else None
    except Exception:  # noqa: BLE001 (only the message's wording depends on it)
        node = None
    kind = type(node).__name__ if node is not None else ""
    return {"BooleanNode": "true or false", "IntegerNode": "an integer", "FloatNode": "a number",
            "ListConfig": "a list, e.g. [A, B]", "DictConfig": "a mapping", "StringNode": "text"}.get(
        kind, "a value of the type Hydra's setting takes")


def _check_submitit(launcher: Any) -> None:
    """The submitit launchers' counts and limits (submitit takes a negative time or zero CPUs and fails in a
    traceback as it submits, or asks Slurm for nothing), and a Slurm launcher without ``sbatch`` on the PATH."""
    for key, low in (("timeout_min", 1), ("cpus_per_task", 1), ("nodes", 1), ("tasks_per_node", 1),
                     ("gpus_per_node", 0), ("mem_gb", 1), ("array_parallelism", 1)):
        value = launcher.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"hydra.launcher.{key}={value} is not allowed: expected an integer >= {low}")
    if "slurm" in str(launcher.get("_target_", "")).lower():
        if shutil.which("sbatch") is None:
            raise ConfigError("hydra/launcher=submitit_slurm is not allowed here: no sbatch on the PATH (expected a "
                              "Slurm client; docs/cluster.md)")
        from impc_bench.study.launch import check_slurm

        check_slurm(launcher.get("partition"), "hydra.launcher.partition", "hydra/launcher=submitit_slurm")


#: Hydra's mappings that take keys of the user's (with '+')
FREE_HYDRA_MAPPINGS = ("hydra.job.env_set.",)


def _check_logging_value(key: str, value: str) -> None:
    """A logging level or a log file Hydra's logging configuration would fail on (a traceback, a folder left with
    only its log): refused here."""
    import logging
    import tempfile

    text = value.strip("'\"")
    if key.endswith(".level") and text not in logging.getLevelNamesMapping():  # (exactly: logging takes no 'debug')
        names = ", ".join(n for n in logging.getLevelNamesMapping() if n not in ("WARN", "FATAL"))
        raise ConfigError(f"{key}={value} is not allowed: expected a logging level, one of {names}")
    if key.endswith(".filename") and "${" not in text:
        folder = Path(text).parent if Path(text).parent != Path("") else Path(".")
        try:
            tempfile.TemporaryFile(dir=folder).close()
        except OSError as exc:
            raise ConfigError(f"{key}={value} is not allowed: {folder} cannot be written "
                              f"({exc.strerror or exc})") from None


def _check_preset_exists(words: list[str]) -> None:
    """tuning=tuned on a robot without tuned presets would run its configured parameters labelled "tuned":
    refused, naming the file ``impc-bench tune`` writes."""
    from impc_bench.util.paths import CONF_DIR

    choice = {w.split("=", 1)[0].lstrip("+"): w.split("=", 1)[1].strip("'\"") for w in words if "=" in w}
    if choice.get("tuning") != "tuned" or choice.get("tuning.dir", "null").lower() not in ("null", "none", "~", ""):
        return  # (a presets folder of the user's: apply_preset_folder names what it lacks)
    robot = choice.get("robot", "default")
    if not (CONF_DIR / "presets" / f"tuned_{robot}.yaml").is_file():
        raise ConfigError(f"tuning=tuned is not allowed with robot={robot}: it has no tuned presets "
                          f"(conf/presets/tuned_{robot}.yaml; impc-bench tune --robots {robot} writes them)")


def preflight(argv: list[str], multirun: bool) -> Path | None:
    """Everything the CLI can refuse before Hydra starts: each override (``check_overrides``), a sweep
    without ``-m``, and every run of every sweep value resolved (``study.plan.resolve_runs``), so a bad
    value stops the sweep before its first job (exit 2) instead of failing jobs one by one. Returns the given
    run or sweep folder that the CLI claims before Hydra writes into it (None: the default, unique folder)."""
    compose.check_overrides(argv)
    _check_hydra(argv, multirun)
    folder = _check_output_dir(argv, multirun)
    sweeps = [w for w in compose.override_words(argv)
              if not w.startswith("hydra") and compose.parse_override(w).is_sweep_override()]
    if sweeps and not multirun:
        raise ConfigError(f"{sweeps[0]!r} is not allowed without -m: a sweep (a,b / range() / ...) runs as a "
                          "multirun: python -m impc_bench -m ...")
    reads = Reads()  # what the jobs of the sweep read, over all of them
    for words in compose.sweep_representatives(argv):
        try:
            if sweeps:  # this job's list lengths (a robot sweep changes them)
                compose.check_overrides(words)
            _check_preset_exists(words)
            cfg = compose.compose_overrides(words)
            runs = resolve_runs(cfg)
            check_unread_gains(words, cfg)
            reads.add(cfg, runs)
        except ConfigError as exc:
            if sweeps:
                raise ConfigError(f"{exc} (in the sweep, with {' '.join(words)})") from None
            raise
    check_unread(compose.override_words(argv), reads)
    return folder


@dataclass
class Reads:
    """What the runs of a command read, over every job of a sweep (``check_unread``)."""

    controllers: set[str] = field(default_factory=set)
    horizon: bool = False  # some run's controller reads the prediction horizon
    derives: bool = False  # some run's robot has its own limits and derives Scenarios 2-5 from them
    scenario_limits: bool = False  # some run reads the scenario file's limits (a robot without its own)
    tightened: set[str] = field(default_factory=set)  # the limits some deriving run tightens
    fixed_timing: bool = False  # some run is timing=fixed (reads timing.compute_delay)

    def add(self, cfg: Any, runs: list[RunSpec]) -> None:
        from impc_bench.controllers.registry import reads_horizon

        self.controllers |= {r.controller for r in runs}
        self.horizon |= any(reads_horizon(r.controller, cfg) for r in runs)
        self.fixed_timing |= str(cfg.timing.mode) == "fixed"
        own = [r for r in runs if r.robot.own_limits is not None]
        self.derives |= bool(own)
        self.scenario_limits |= len(own) < len(runs)
        if own:
            scenario = cfg.scenario
            kinds = [scenario.tighten or []] + [v.tighten for v in scenario.variants if v.tighten is not None]
            self.tightened |= {str(k) for group in kinds for k in group}


def check_unread_gains(words: list[str], cfg: Any) -> None:
    """A time-delay or computed-torque controller's ``omega_n`` and ``zeta`` derive kP = omega_n^2 and
    kD = 2 zeta omega_n only where ``kp`` / ``kd`` are not set: given beside both (omega_n) or beside kd (zeta)
    they would be ignored, so they are refused."""
    for word in words:
        key = word.split("=", 1)[0].lstrip("+~")
        section, _, name = key.partition(".")
        if section not in ("tdc", "tsmc", "ctc") or name not in ("omega_n", "zeta"):
            continue
        params = cfg[section]
        unread = params.kd is not None and (name == "zeta" or params.kp is not None)
        if unread:
            given = f"{section}.kp={params.kp} and {section}.kd={params.kd}" if name == "omega_n" else \
                f"{section}.kd={params.kd}"
            raise ConfigError(f"{key}= is not allowed beside {given}: the gains are set directly, so {name} "
                              f"would be ignored (kP = omega_n^2 and kD = 2 zeta omega_n only where kp / kd are null)")


def check_unread(words: list[str], reads: Reads) -> None:
    """Settings that no run of the command reads are refused, not ignored (the CLI over a whole sweep, and
    ``simulate``): a controller's section beside other controllers (``tdc.kp=100`` with ``controller=impc``,
    ``plugin.*`` without ``controller=plugin``; ``-m controller=impc,tdc tdc.kp=100`` sets what its TDC jobs
    read); ``horizon`` when no controller has one; ``scenario.tighten`` and ``scenario.derive.*`` when no robot
    has its own limits (the paper's arm reads its limits from the scenario file), a ``derive`` fraction of a
    limit no run tightens, ``scenario.limits`` when every robot derives its own; ``scenario.controllers`` beside
    ``controller=`` / ``controllers=``, and those two together."""
    from impc_bench.config.checks import JOINT_LIST_KEYS
    from impc_bench.controllers.registry import CONTROLLERS, PLUGIN, entry_points

    used = reads.controllers
    keys = [word.split("=", 1)[0].lstrip("+~") for word in words]
    if "controller" in keys and "controllers" in keys:
        raise ConfigError("controllers= is not allowed beside controller=: give one (controller=NAME runs NAME "
                          "alone, controllers=[a,b] several)")
    for key in keys:
        variant_key = key.startswith("scenario.variants")
        if (key == "scenario.controllers" or (variant_key and key.endswith(".controllers"))) and (
                "controller" in keys or "controllers" in keys):
            raise ConfigError(f"{key}= is not allowed beside controller= / controllers=: those choose the runs' "
                              "controllers, the scenario's list is then not read")
        if key.split(".")[:2] == ["scenario", "description"]:
            raise ConfigError("scenario.description= is not allowed: it is the label the scenario file writes "
                              "(choose a scenario with scenario=NAME)")
        if (key.startswith("scenario.limits") or (variant_key and ".limits" in key)) and reads.derives \
                and not reads.scenario_limits:
            raise ConfigError(f"{key}= is not allowed here: this robot has its own limits (robot.limits) and derives "
                              "the scenario's from them (scenario.tighten, scenario.derive; set robot.limits.*)")
    sections = {*CONTROLLERS, *entry_points(), PLUGIN}
    for key in keys:
        derivation = key.split(".")[:2] in (["scenario", "tighten"], ["scenario", "derive"]) or (
            key.startswith("scenario.variants") and key.endswith(".tighten"))
        if derivation and not reads.derives:
            raise ConfigError(f"{key}= is not allowed here: only a robot with its own limits (robot.limits, e.g. "
                              "robot=panda7) derives Scenarios 2-5 with scenario.tighten and scenario.derive; this "
                              "one reads the scenario's limits (scenario.limits)")
        fraction = key.rsplit(".", 1)[-1]
        if key.startswith("scenario.derive.") and fraction.endswith("_fraction") and reads.derives \
                and fraction.removesuffix("_fraction") not in reads.tightened:
            kind = fraction.removesuffix("_fraction")
            raise ConfigError(f"{key}= is not allowed here: no run tightens its {kind} limit (scenario.tighten is "
                              f"{sorted(reads.tightened) or '[]'}), so the fraction would not be read")
        if key == "timing.compute_delay" and not reads.fixed_timing:
            raise ConfigError("timing.compute_delay= is not allowed here: only timing=fixed reads it, and no run of "
                              "this command is timing=fixed")
        if key == "horizon" and used and not reads.horizon:
            raise ConfigError(f"horizon= is not allowed here: only a controller with a prediction horizon reads it "
                              f"(impc, or a plugin), and the runs are {', '.join(sorted(used))}")
        section = key.split(".")[0]
        sized = key in JOINT_LIST_KEYS or key.rsplit(".", 1)[0] in JOINT_LIST_KEYS  # every run sizes these
        if "." in key and section in sections and section not in used and not sized:
            runs = ", ".join(sorted(used)) or "none"
            raise ConfigError(f"{key}= is not allowed here: only controller={section} reads {section}.* and the "
                              f"runs are {runs}")

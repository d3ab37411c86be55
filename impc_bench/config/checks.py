"""The checks that run before any simulation: ranges a type cannot express, per-joint lists, finiteness.

Each failure is a ``ConfigError`` with one line naming the key and the allowed values. Pure functions of
the configuration and the robot's joint count n (the model itself is checked by ``sim.robot``).
"""

from __future__ import annotations

import math
from typing import Any

from impc_bench.config.schema import (
    CTC_MODELS,
    DISTURBANCE_KINDS,
    ENCODER_SIDES,
    LIMIT_KINDS,
    REFERENCE_FAMILIES,
    SENSOR_ESTIMATORS,
    TSMC_LAWS,
    ConfigError,
    JointLimits,
)

#: the finest plant.physics_dt (s): one microsecond, 125 times finer than the default
MIN_PHYSICS_DT = 1e-6

#: reference.waypoints.count per period: beyond this the draw's preflight takes minutes, and no arm can follow it
MAX_WAYPOINTS = 1000


WARMSTARTS = ("period", "carry")  # plant.warmstart (config/schema.py)


def require(ok: bool, key: str, allowed: str, value: Any) -> None:
    if not ok:
        raise ConfigError(f"{key}={value!r} is not allowed: expected {allowed}")


def is_multiple(value: float, step: float, allow_zero: bool = False) -> bool:
    """Whether ``value`` is a whole multiple of ``step`` (at least one, or also zero with ``allow_zero``)."""
    ratio = value / step
    return abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= (0 if allow_zero else 1)


def per_joint(key: str, value: Any, n: int, integer: bool = False) -> tuple[float, ...]:
    """A setting that is one positive number for every joint or a list of n, as n values; else a
    ConfigError naming ``key`` (``integer``: whole numbers >= 1, e.g. encoder counts)."""
    from omegaconf import ListConfig

    is_list = isinstance(value, (list, tuple, ListConfig))
    items = list(value) if is_list else [value]
    kind = "an integer >= 1" if integer else "a positive number"
    ok = (len(items) == n or not is_list) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
        and (not integer or (float(v).is_integer() and v >= 1)) for v in items)
    require(ok, key, f"{kind}, or a list of {n} (one per joint)", items if is_list else value)
    values = tuple(float(v) for v in items)
    return values if is_list else values * n


def joint_limits(prefix: str, limits: Any, n: int) -> JointLimits:
    """``limits`` (one number or a list of n per kind) as per-joint tuples, after checking them."""
    return JointLimits(**{name: per_joint(f"{prefix}.{name}", getattr(limits, name), n) for name in LIMIT_KINDS})


def _check_gbar(prefix: str, gbar: list[float]) -> None:
    require(all(g > 0 for g in gbar), f"{prefix}.gbar", "positive entries", list(gbar))


def check_finite(node: Any, key: str = "") -> None:
    """Every number of the configuration is finite (NaN and +-inf slip through many range checks)."""
    from omegaconf import DictConfig, ListConfig

    if isinstance(node, DictConfig):
        for name in node:
            if not (key == "" and name == "hydra"):
                check_finite(node[name], f"{key}.{name}" if key else str(name))
    elif isinstance(node, ListConfig):
        numbers = [v for v in node if isinstance(v, float)]
        require(all(math.isfinite(v) for v in numbers), key, "a list of finite numbers", list(node))
        for i, item in enumerate(node):
            if isinstance(item, (DictConfig, ListConfig)):
                check_finite(item, f"{key}[{i}]")
    elif isinstance(node, float):
        require(math.isfinite(node), key, "a finite number", node)


#: the per-joint lists every configuration sizes to its robot's joints, whichever controllers run (an own arm's
#: run sets them all: study.plan's check of unread controller settings lets these through)
JOINT_LIST_KEYS = ("reference.amplitude", "reference.offset", "tdc.gbar", "tsmc.gbar", "impc.gbar", "tsmc.epsilon",
                   "impc.r_weights", "metric.gbar", "metric.r_weights")


def _check_joint_lists(cfg: Any, n: int) -> None:
    """Every per-joint setting is a list of the model's n joints."""
    for key in JOINT_LIST_KEYS:
        section, name = key.split(".")
        value = getattr(getattr(cfg, section), name)
        require(len(value) == n, key, f"a list of {n} numbers (one per joint of robot.model_path)", list(value))


def _check_family_keys(ref: Any) -> None:
    """A reference key only another family reads is refused, not ignored: reference.seed on the cosine (which
    draws nothing), reference.multisine.* off the multisine, reference.waypoints.* off the waypoints."""
    import dataclasses

    from impc_bench.config.schema import ReferenceConfig

    default = ReferenceConfig()
    require(ref.family != "cosine" or ref.seed == default.seed, "reference.seed",
            f"{default.seed} with reference.family=cosine (the cosine draws nothing; reference=multisine or "
            "reference=waypoints draw from the seed)", ref.seed)
    for family in ("multisine", "waypoints"):
        if ref.family == family:
            continue
        section = getattr(default, family)
        for name in (f.name for f in dataclasses.fields(section)):
            value, kept = getattr(getattr(ref, family), name), getattr(section, name)
            require(value == kept, f"reference.{family}.{name}",
                    f"its default {kept!r} with reference.family={ref.family} (only reference={family} reads it)",
                    value)


def _check_unread_disturbance(dist: Any) -> None:
    """A disturbance key the episode does not read is refused, not ignored: any key but the magnitude while the
    magnitude is 0 (off), the duration of a step (it lasts from its start on)."""
    from impc_bench.config.schema import DisturbanceConfig

    default = DisturbanceConfig()
    if dist.magnitude == 0:
        for key in ("kind", "joint", "start", "duration"):
            require(getattr(dist, key) == getattr(default, key), f"disturbance.{key}",
                    f"its default {getattr(default, key)!r} while disturbance.magnitude=0 (off; set a magnitude "
                    "in N m to switch it on)", getattr(dist, key))
    elif dist.kind == "step":
        require(dist.duration == default.duration, "disturbance.duration",
                f"its default {default.duration!r} with disturbance.kind=step (a step lasts from its start on; "
                "disturbance.kind=pulse reads a duration)", dist.duration)


def check_basics(cfg: Any) -> None:
    """What must hold before the robot's model is read: every number finite, duration and physics step > 0."""
    check_finite(cfg)
    require(cfg.duration > 0, "duration", "a number > 0 (seconds)", cfg.duration)
    step = cfg.plant.physics_dt
    # below a microsecond an episode takes hours per simulated second, and the friction and integration
    # studies (docs/model.md) have converged by 1/8 ms
    require(step >= MIN_PHYSICS_DT, "plant.physics_dt",
            f"a step >= {MIN_PHYSICS_DT:g} seconds that divides ts (default 0.000125)", step)
    # the time constant is 4 x physics_dt x the factor: at least one physics step, where the friction law still
    # holds (docs/model.md)
    require(0.25 <= cfg.plant.friction_regularization <= 1000, "plant.friction_regularization",
            "a factor in [0.25, 1000] (1 = a friction time constant of four physics steps; 0.5, the default, two; "
            "0.25 = one step, the smallest for which the regularised Coulomb law holds)",
            cfg.plant.friction_regularization)
    require(0 <= cfg.seed < 2**63, "seed", "an integer in [0, 2**63) (the seed of the episode's random generator)",
            cfg.seed)


def check_settings(cfg: Any, n: int) -> None:
    """Every setting of ``cfg`` that does not need the model, for a robot of ``n`` joints."""
    _check_joint_lists(cfg, n)
    ref = cfg.reference
    # below two control periods the cosine is aliased (and at 1e-300 s its frequency overflows to inf)
    require(ref.period >= 2 * cfg.ts, "reference.period", f"a number >= 2 ts = {2 * cfg.ts:g} (seconds)", ref.period)
    require(ref.family in REFERENCE_FAMILIES, "reference.family", f"one of {REFERENCE_FAMILIES}", ref.family)
    require(0 <= ref.seed < 2**32, "reference.seed", "an integer in [0, 2^32)", ref.seed)
    _check_family_keys(ref)
    ms, wp = ref.multisine, ref.waypoints
    require(ms.base_period > 0, "reference.multisine.base_period", "a number > 0 (seconds)", ms.base_period)
    require(ms.max_frequency_hz * ms.base_period >= 1, "reference.multisine.max_frequency_hz",
            "at least 1 / reference.multisine.base_period (one harmonic)", ms.max_frequency_hz)
    top = max(1, int(math.floor(float(ms.max_frequency_hz) * float(ms.base_period) + 1e-9)))
    require(1 <= ms.harmonics <= top, "reference.multisine.harmonics",
            f"an integer in [1, {top}] (the whole harmonics up to max_frequency_hz x base_period)", ms.harmonics)
    require(ms.ramp > 0, "reference.multisine.ramp", "a number > 0 (seconds)", ms.ramp)
    require(1 <= wp.count <= MAX_WAYPOINTS, "reference.waypoints.count", f"an integer in [1, {MAX_WAYPOINTS}]",
            wp.count)
    require(wp.rest >= 0, "reference.waypoints.rest", "a number >= 0 (seconds)", wp.rest)
    require(wp.min_move > 0, "reference.waypoints.min_move", "a number > 0 (seconds)", wp.min_move)
    robot = cfg.robot
    require(0 <= robot.payload_mass <= 1000, "robot.payload_mass", "a number >= 0 and <= 1000 (kg)",
            robot.payload_mass)
    require(0 < robot.mass_scale <= 1000, "robot.mass_scale", "a number > 0 and <= 1000", robot.mass_scale)
    require(0 <= robot.friction_scale <= 1000, "robot.friction_scale", "a number >= 0 and <= 1000",
            robot.friction_scale)
    for key in ("coulomb_scale", "viscous_scale", "rotor_inertia_scale"):
        per_joint(f"robot.{key}", getattr(robot, key), n)
    require(cfg.preset in ("paper", "tuned"), "preset", "paper or tuned (set by tuning=paper|tuned)", cfg.preset)
    per_joint("sensor.encoder_counts_per_rev", cfg.sensor.encoder_counts_per_rev, n, integer=True)
    per_joint("sensor.gear_ratio", cfg.sensor.gear_ratio, n)
    require(cfg.sensor.encoder_side in ENCODER_SIDES, "sensor.encoder_side", f"one of {ENCODER_SIDES}",
            cfg.sensor.encoder_side)
    # below 0.01 Hz the loop's pole rounds to 1 per physics step (no torque would ever arrive): refused
    require(cfg.plant.current_loop_hz == 0.0 or 0.01 <= cfg.plant.current_loop_hz <= 1e5, "plant.current_loop_hz",
            "0 (off: the torque follows the command at once) or a bandwidth in [0.01, 1e5] Hz",
            cfg.plant.current_loop_hz)
    require(cfg.plant.io_latency_steps >= 0, "plant.io_latency_steps",
            "an integer >= 0 (physics steps, less than one control period)", cfg.plant.io_latency_steps)
    require(cfg.plant.warmstart in WARMSTARTS, "plant.warmstart", f"one of {WARMSTARTS}", cfg.plant.warmstart)
    integrators = ("Euler", "RK4", "implicit", "implicitfast")
    require(cfg.plant.integrator in integrators, "plant.integrator", f"one of {integrators}",
             cfg.plant.integrator)
    out = cfg.output
    require(out.record_every >= 1, "output.record_every", "an integer >= 1", out.record_every)
    require(out.chunk_seconds > 0, "output.chunk_seconds", "a number > 0 (seconds)", out.chunk_seconds)
    require(out.max_wall_hours > 0, "output.max_wall_hours", "a number > 0 (hours)", out.max_wall_hours)
    # a million counts is a whole turn of noise on a 200 000-count encoder: above it the reading overflows
    require(0 <= cfg.sensor.noise_counts <= 1e6, "sensor.noise_counts", "a number in [0, 1e6] (counts; 0 = off)",
             cfg.sensor.noise_counts)
    require(0 <= cfg.plant.actuation_delay <= 10_000, "plant.actuation_delay",
            "an integer in [0, 10000] (control periods)", cfg.plant.actuation_delay)
    require(0 <= cfg.robot.randomize < 1, "robot.randomize", "a relative spread in [0, 1) (0 = off)",
             cfg.robot.randomize)
    dist = cfg.disturbance
    require(dist.kind in DISTURBANCE_KINDS, "disturbance.kind", f"one of {DISTURBANCE_KINDS}", dist.kind)
    require(1 <= dist.joint <= n, "disturbance.joint", f"a joint number in 1..{n}", dist.joint)
    require(dist.start >= 0, "disturbance.start", "a time >= 0 (s)", dist.start)
    require(dist.duration > 0, "disturbance.duration", "a number > 0 (s)", dist.duration)
    _check_unread_disturbance(dist)
    from impc_bench.config.schema import TIMING_MODES

    timing = cfg.timing
    require(timing.mode in TIMING_MODES, "timing.mode", f"one of {', '.join(TIMING_MODES)} (timing=NAME)",
            timing.mode)
    require(timing.mode != "fixed" or 0 <= timing.compute_delay <= 10.0, "timing.compute_delay",
            "a compute time in [0, 10] seconds", timing.compute_delay)
    require(timing.mode != "fixed" or is_multiple(timing.compute_delay, cfg.plant.physics_dt, allow_zero=True),
            "timing.compute_delay", f"a whole multiple of plant.physics_dt={cfg.plant.physics_dt:g} s (a command acts "
            f"from a physics step on; e.g. 0, {cfg.plant.physics_dt:g}, {4 * cfg.plant.physics_dt:g})",
            timing.compute_delay)
    # (timing.compute_delay given where no run is timing=fixed: study.plan.check_unread, over a whole sweep)
    require(cfg.sensor.velocity_filter_hz >= 0, "sensor.velocity_filter_hz",
             "a number >= 0 (Hz; 0 = off, the plain backward difference)", cfg.sensor.velocity_filter_hz)
    for name in ("tdc", "tsmc", "impc"):
        _check_gbar(name, getattr(cfg, name).gbar)
    sensor = cfg.sensor
    require(sensor.estimator in SENSOR_ESTIMATORS, "sensor.estimator", f"one of {SENSOR_ESTIMATORS}", sensor.estimator)
    require(sensor.estimator != "lowpass" or sensor.velocity_filter_hz > 0, "sensor.velocity_filter_hz",
            "a cut-off > 0 Hz with sensor.estimator=lowpass", sensor.velocity_filter_hz)
    require(sensor.estimator != "kalman" or sensor.velocity_filter_hz == 0, "sensor.velocity_filter_hz",
            "0 with sensor.estimator=kalman (the filter replaces the low-pass)", sensor.velocity_filter_hz)
    require(0 < sensor.kalman_jerk <= 1e9, "sensor.kalman_jerk", "a number in (0, 1e9] (rad s^-3 Hz^-1/2)",
            sensor.kalman_jerk)
    from impc_bench.config.schema import SensorConfig

    jerk = SensorConfig().kalman_jerk
    require(sensor.estimator == "kalman" or sensor.kalman_jerk == jerk, "sensor.kalman_jerk",
            f"its default {jerk!r} with sensor.estimator={sensor.estimator} (only sensor.estimator=kalman reads it)",
            sensor.kalman_jerk)
    require(cfg.plant.divergence_velocity > 0, "plant.divergence_velocity", "a number > 0 (rad/s)",
            cfg.plant.divergence_velocity)
    require(cfg.plant.divergence_position > 0, "plant.divergence_position", "a number > 0 (rad)",
            cfg.plant.divergence_position)
    coulomb = ("velocity", "reference", "none")
    require(cfg.ctc.coulomb in coulomb, "ctc.coulomb", f"one of {coulomb}", cfg.ctc.coulomb)
    require(cfg.ctc.model in CTC_MODELS, "ctc.model", f"one of {CTC_MODELS}", cfg.ctc.model)
    for name in ("tdc", "tsmc", "ctc"):
        params = getattr(cfg, name)
        require(params.omega_n > 0, f"{name}.omega_n", "a number > 0 (rad/s)", params.omega_n)
        require(params.zeta > 0, f"{name}.zeta", "a number > 0", params.zeta)
        # kp = omega_n^2 and kd = 2 zeta omega_n when set directly: the same bounds (a stable error dynamics)
        for gain in ("kp", "kd"):
            value = getattr(params, gain)
            law = "kP = omega_n^2" if gain == "kp" else "kD = 2 zeta omega_n"
            require(value is None or value > 0, f"{name}.{gain}",
                    f"null (from omega_n and zeta) or a number > 0 ({law})", value)
    require(cfg.tsmc.law in TSMC_LAWS, "tsmc.law", f"one of {TSMC_LAWS}", cfg.tsmc.law)
    require(cfg.tsmc.gain_max is None or cfg.tsmc.gain_max > 0, "tsmc.gain_max", "null (no ceiling) or a number > 0",
             cfg.tsmc.gain_max)
    for key in ("alpha", "phi"):
        require(getattr(cfg.tsmc, key) >= 0, f"tsmc.{key}", "a number >= 0", getattr(cfg.tsmc, key))
    _check_gbar("metric", cfg.metric.gbar)
    require(len(cfg.metric.q_weights) == 4 and all(w >= 0 for w in cfg.metric.q_weights), "metric.q_weights",
             "a list of 4 numbers >= 0 (q, qdot, q_prev, qdot_prev)", list(cfg.metric.q_weights))
    require(all(w >= 0 for w in cfg.metric.r_weights), "metric.r_weights", "numbers >= 0",
             list(cfg.metric.r_weights))
    require(all(e > 0 for e in cfg.tsmc.epsilon), "tsmc.epsilon", "positive numbers", list(cfg.tsmc.epsilon))
    require(len(cfg.impc.q_weights) == 4 and all(w >= 0 for w in cfg.impc.q_weights), "impc.q_weights",
             "a list of 4 numbers >= 0 (q, qdot, q_prev, qdot_prev)", list(cfg.impc.q_weights))
    require(all(w > 0 for w in cfg.impc.r_weights), "impc.r_weights", "positive numbers",
             list(cfg.impc.r_weights))
    # below 1e-12 the solvers' own floors decide (DAQP's primal tolerance is at least 1e-12): refused, not clamped
    require(1e-12 <= cfg.impc.tolerance < 1e-2, "impc.tolerance", "a number in [1e-12, 0.01), e.g. 1e-7",
             cfg.impc.tolerance)
    require(cfg.impc.max_iterations >= 1, "impc.max_iterations", "an integer >= 1", cfg.impc.max_iterations)
    for key in ("slack_linear", "slack_quadratic"):
        require(getattr(cfg.impc, key) > 0, f"impc.{key}", "a number > 0", getattr(cfg.impc, key))



"""The simulated arm: MuJoCo physics, zero-order-hold torque, encoder quantisation.

The plant knows nothing about controllers. Each control period it (1) reports what the real
robot's encoders would report, (2) takes a torque and holds it for ``ts`` seconds while MuJoCo
integrates with ``plant.physics_dt``. It takes the robot (``sim.robot.Robot``: a copy of its nominal
model is simulated) and the ``robot``, ``sensor`` and ``plant`` settings, not the whole configuration
(``ArmPlant.from_config`` picks them out).
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from impc_bench.config import ENCODER_SIDES, SENSOR_ESTIMATORS, ConfigError, per_joint
from impc_bench.sim.estimator import KalmanEstimator
from impc_bench.sim.robot import ROTOR_SUFFIX, Robot

ESTIMATORS = SENSOR_ESTIMATORS  # sensor.estimator (sim/estimator.py, docs/controllers.md)


def _links(model: mujoco.MjModel, payload: int) -> list[int]:
    """The link bodies: every body but the world, the payload and an elastic model's rotors."""
    return [b for b in range(1, model.nbody) if b != payload
            and not (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "").endswith(ROTOR_SUFFIX)]


def friction_dofs(model: mujoco.MjModel) -> np.ndarray:
    """The DoF that carries each joint's viscous and Coulomb friction: the joint's own (rigid), or its rotor's
    (elastic: the gear's friction is on the motor side). One per actuator, in joint order."""
    dofs = []
    for a in range(model.nu):
        joint = int(model.actuator_trnid[a, 0])  # the driven joint: the rotor in an elastic model
        dofs.append(int(model.jnt_dofadr[joint]))
    return np.asarray(dofs, dtype=int)


def apply_joint_scales(model: mujoco.MjModel, variations: Any) -> None:
    """robot.coulomb_scale, robot.viscous_scale, robot.rotor_inertia_scale: per-joint factors on the Coulomb and
    viscous friction and the armature of the DoF that carries them (``friction_dofs``), in place. All 1 (the
    default) changes nothing."""
    n = model.nu
    dofs = friction_dofs(model)
    for key, array in (("coulomb_scale", model.dof_frictionloss), ("viscous_scale", model.dof_damping),
                       ("rotor_inertia_scale", model.dof_armature)):
        factors = np.asarray(per_joint(f"robot.{key}", getattr(variations, key, 1.0), n), float)
        array[dofs] *= factors  # (x 1.0 exactly: the default changes no bit)


def apply_variations(model: mujoco.MjModel, payload_mass: float, mass_scale: float,
                     friction_scale: float) -> None:
    """Scale links, frictions and set the tool-tip payload in place (robot.* config keys)."""
    payload = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "payload")
    links = _links(model, payload)
    model.body_mass[links] *= mass_scale
    model.body_inertia[links] *= mass_scale
    if payload >= 0:
        model.body_mass[payload] = max(payload_mass, 1e-9)
        model.body_inertia[payload] = 1e-12  # a point mass
    elif payload_mass > 0:
        raise ConfigError("robot.payload_mass > 0 needs a body named 'payload' in the MJCF model")
    model.dof_damping[:] *= friction_scale
    model.dof_frictionloss[:] *= friction_scale


def quantise(q: np.ndarray, resolution: float | np.ndarray, out: np.ndarray,
             noise_counts: np.ndarray | None = None) -> np.ndarray:
    """Encoder reading: the joint angle rounded to whole counts of ``resolution`` rad (a float,
    or one per joint: the 1 kHz loop passes an array, a cheaper ufunc operand than a float),
    with ``noise_counts`` added before the rounding if given (sensor.noise_counts)."""
    np.divide(q, resolution, out=out)  # in counts
    if noise_counts is not None:
        out += noise_counts
    np.rint(out, out=out)
    np.multiply(out, resolution, out=out)
    return out


def randomize(model: mujoco.MjModel, spread: float, rng: np.random.Generator) -> dict[str, list[float]]:
    """robot.randomize: scale each link's mass and inertia (one factor per link), each joint's viscous
    and Coulomb friction (one factor each) by factors drawn uniformly from [1 - spread, 1 + spread],
    in that order, in place; returns the factors and the resulting values (for summary.json)."""
    payload = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "payload")
    links = _links(model, payload)
    n = model.nu  # one factor per joint (its rotor's friction in an elastic model)
    mass = rng.uniform(1 - spread, 1 + spread, len(links))
    damping = rng.uniform(1 - spread, 1 + spread, n)
    coulomb = rng.uniform(1 - spread, 1 + spread, n)
    return apply_randomized(model, {"link_mass_factor": mass, "damping_factor": damping,
                                    "frictionloss_factor": coulomb})


def apply_randomized(model: mujoco.MjModel, factors: dict[str, Any]) -> dict[str, list[float]]:
    """Apply robot.randomize's drawn factors (``randomize``'s keys ``*_factor``) to ``model`` in place; returns
    the factors and the resulting values. ``randomize`` uses it, and so does a controller's model that copies
    the plant (ctc.model=plant: the plant's ``randomized``)."""
    payload = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "payload")
    links = _links(model, payload)
    mass, damping, coulomb = (np.asarray(factors[k], float) for k in
                              ("link_mass_factor", "damping_factor", "frictionloss_factor"))
    dofs = friction_dofs(model)
    model.body_mass[links] *= mass
    model.body_inertia[links] *= mass[:, None]
    model.dof_damping[dofs] *= damping
    model.dof_frictionloss[dofs] *= coulomb
    return {"link_mass_factor": mass.tolist(), "damping_factor": damping.tolist(),
            "frictionloss_factor": coulomb.tolist(), "link_mass": model.body_mass[links].tolist(),
            "damping": model.dof_damping[dofs].tolist(), "frictionloss": model.dof_frictionloss[dofs].tolist()}


def varied_model(robot: Robot, variations: Any, randomized: dict[str, Any] | None = None) -> mujoco.MjModel:
    """A copy of the robot's nominal model with the plant's robot.* variations (payload_mass, mass_scale,
    friction_scale; ``variations``: the ``robot`` settings) and, if given, robot.randomize's drawn factors
    (the plant's ``randomized``) applied: the model of the simulated arm, for a controller that is to know it."""
    model = robot.model_copy()
    apply_variations(model, variations.payload_mass, variations.mass_scale, variations.friction_scale)
    apply_joint_scales(model, variations)
    if randomized is not None:
        apply_randomized(model, randomized)
    return model


#: the friction-loss time constant in physics steps at plant.friction_regularization=1 (docs/model.md): four, so
#: that x0.25, the convergence study's finest, is one physics step: below one step the regularised law breaks
#: (the creep velocity rises again, measured), above it the creep is proportional to the time constant
FRICTION_STEPS = 4.0


def friction_time_constant(physics_dt: float, regularization: float = 1.0) -> float:
    """The time constant [s] of MuJoCo's friction-loss constraint (``dof_solref[0]``): FRICTION_STEPS physics
    steps, scaled by plant.friction_regularization. Under a load F below the Coulomb friction F_c the joint
    creeps at a velocity proportional to it (docs/model.md), so it is the friction law's velocity threshold."""
    return FRICTION_STEPS * float(physics_dt) * float(regularization)


def estimator_name(sensor: Any) -> str:
    """sensor.estimator, with today's switch kept: ``difference`` with sensor.velocity_filter_hz > 0 is the
    low-pass (the cut-off alone switched it on before sensor.estimator existed)."""
    name = str(getattr(sensor, "estimator", "difference"))
    if name not in ESTIMATORS:
        raise ConfigError(f"sensor.estimator={name!r} is not allowed: expected one of {ESTIMATORS}")
    if name == "difference" and float(sensor.velocity_filter_hz) > 0.0:
        return "lowpass"
    if name == "lowpass" and float(sensor.velocity_filter_hz) <= 0.0:
        raise ConfigError("sensor.estimator='lowpass' is not allowed with sensor.velocity_filter_hz=0: expected a "
                          "cut-off > 0 Hz (or sensor.estimator=difference)")
    return name


class ArmPlant:
    """MuJoCo arm stepped at the control period with a zero-order hold on torque.

    ``rng`` (one seeded generator per episode) drives robot.randomize and sensor.noise_counts; with
    both off it is never drawn from."""

    NOISE_BLOCK = 4096  # encoder-noise samples drawn at a time (no per-step draw)

    def __init__(self, robot: Robot, variations: Any, sensor: Any, plant: Any, ts: float,
                 rng: np.random.Generator) -> None:
        """``variations``: the ``robot`` settings (payload_mass, mass_scale, friction_scale, randomize);
        ``sensor``, ``plant``: those sections; ``rng``: the episode's one generator."""
        self.model = robot.plant_model_copy()
        apply_variations(self.model, variations.payload_mass, variations.mass_scale, variations.friction_scale)
        apply_joint_scales(self.model, variations)
        self.randomized = randomize(self.model, float(variations.randomize), rng) if variations.randomize > 0 else None
        self.model.opt.timestep = plant.physics_dt
        # Coulomb friction (MuJoCo's friction loss): its regularisation time constant tied to the physics step
        tau = friction_time_constant(plant.physics_dt, plant.friction_regularization)
        self.model.dof_solref[:, 0] = tau
        self.model.dof_solref[:, 1] = 1.0  # critically damped (MuJoCo's default damping ratio)
        if tau < 2.0 * plant.physics_dt * (1.0 - 1e-9):
            # below two physics steps MuJoCo would silently use two ("refsafe"); the time constant means what it
            # says instead (the arms' only constraints are the friction losses; the creep stays proportional to
            # the time constant down to one physics step, the smallest plant.friction_regularization allows)
            self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_REFSAFE)
        self.model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{plant.integrator.upper()}")
        self.data = mujoco.MjData(self.model)
        mujoco.mj_setConst(self.model, self.data)
        ratio = ts / plant.physics_dt
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ConfigError(f"ts={ts!r} is not allowed: expected an integer multiple of "
                              f"plant.physics_dt={plant.physics_dt}")
        self.substeps = int(round(ratio))
        self.ts = ts
        self.n_joints = self.model.nu
        # plant.io_latency_steps: the command reaches the motor this many physics steps into the period
        self.io_latency = int(getattr(plant, "io_latency_steps", 0))
        if not 0 <= self.io_latency < self.substeps:
            raise ConfigError(f"plant.io_latency_steps={self.io_latency!r} is not allowed: expected an integer in "
                              f"[0, {self.substeps - 1}] (physics steps within one control period of {ts:g} s; "
                              "whole periods are plant.actuation_delay)")
        # plant.current_loop_hz > 0: a first-order lag from the command to the motor torque, discretised exactly
        # per physics step (the command held over the step): m <- u + (m - u) a, a = exp(-dt / tau), and the
        # torque applied over the step is its mean there, u + (m - u) tau / dt (1 - a): the exact impulse
        hz = float(getattr(plant, "current_loop_hz", 0.0))
        self.current_loop = hz > 0.0
        tau_loop = 1.0 / (2.0 * math.pi * hz) if self.current_loop else 0.0
        self._loop_pole = math.exp(-plant.physics_dt / tau_loop) if self.current_loop else 0.0
        self._loop_mean = tau_loop / plant.physics_dt * (1.0 - self._loop_pole) if self.current_loop else 0.0
        self.motor_torque = np.zeros(self.model.nu)  # the current loop's state: the torque the motors give
        self._last_command = np.zeros(self.model.nu)  # what io_latency_steps holds over the period's start
        self._stepwise = self.current_loop or self.io_latency > 0
        # plant.warmstart=period: the constraint solver starts each period from zero, as mujoco.rollout does
        self.warmstart_period = str(getattr(plant, "warmstart", "carry")) == "period"
        self._qacc_warmstart = self.data.qacc_warmstart
        # an elastic transmission: the rotors' DoFs (after the n link DoFs) and their springs (robot.transmission)
        self.rotor_dofs = np.asarray(robot.rotor_dofs(self.model), dtype=int)
        self.rotor_qpos = np.asarray([self.model.jnt_qposadr[self.model.dof_jntid[d]] for d in self.rotor_dofs],
                                     dtype=int)
        self.gear_stiffness = np.asarray(robot.transmission.stiffness, float) if robot.elastic else None
        side = str(getattr(sensor, "encoder_side", "motor"))
        if side not in ENCODER_SIDES:
            raise ConfigError(f"sensor.encoder_side={side!r} is not allowed: expected one of {ENCODER_SIDES}")
        self.encoder_on_rotor = robot.elastic and side == "motor"
        # encoder_counts_per_rev counts per motor revolution behind a 1:gear_ratio gear, per joint
        # (each sensor.* key is one number for every joint or one per joint)
        counts = np.array(per_joint("sensor.encoder_counts_per_rev", sensor.encoder_counts_per_rev,
                                    self.model.nu, integer=True))
        gears = np.array(per_joint("sensor.gear_ratio", sensor.gear_ratio, self.model.nu))
        self.resolution = 2.0 * math.pi / (counts * gears)
        self.torque_limit = self.model.actuator_ctrlrange[:, 1].copy()
        self.divergence_position = plant.divergence_position
        self.divergence_velocity = plant.divergence_velocity
        n = self.n_joints
        self.q_meas = np.zeros(n)
        self.qd_meas = np.zeros(n)
        self._q_meas_prev = np.zeros(n)
        # Views into MjData, taken once: each attribute access builds a new array wrapper, and the
        # 1 kHz loop reads them every step. (mj_resetData keeps the buffers.) The links are the first n DoFs
        # (all of them for a rigid arm; an elastic one's rotors follow).
        self._qpos, self._qvel, self._ctrl = self.data.qpos, self.data.qvel, self.data.ctrl
        if self.model.nq != n:
            self._qpos, self._qvel = self.data.qpos[:n], self.data.qvel[:n]
        self._all_qpos, self._all_qvel = self.data.qpos, self.data.qvel
        self._encoder_angle = np.zeros(n)  # the rotor angles an encoder on the motor reads (elastic)
        self._warnings = self.data.warning.number
        self._resolution = self.resolution.copy()
        self._inv_ts_vector = np.full(n, 1.0 / ts)
        # Optional first-order low-pass of the backward difference (sensor.velocity_filter_hz):
        # y' = w_c (v - y) with v held over each period, discretised exactly (ZOH):
        # y(k) = a y(k-1) + (1 - a) v(k), a = exp(-w_c ts).
        cutoff = float(sensor.velocity_filter_hz)
        self.velocity_filter = cutoff > 0.0
        self._filter_pole = math.exp(-2.0 * math.pi * cutoff * ts)  # (read only with the filter on)
        self._filter_state = np.zeros(n)
        self._raw_velocity = np.zeros(n)
        # sensor.estimator: what the controllers receive. difference / lowpass: q_seen is q_meas (the encoder)
        # and qd_meas the (filtered) backward difference; kalman: the filter's q-hat and qdot-hat
        # (sim/estimator.py), its qddot-hat in qdd_estimate (None otherwise)
        self.estimator_name = estimator_name(sensor)
        self.kalman: KalmanEstimator | None = None
        self.q_seen = self.q_meas
        self.qdd_estimate: np.ndarray | None = None
        if self.estimator_name == "kalman":
            self.kalman = KalmanEstimator(ts, float(sensor.kalman_jerk), self.resolution, float(sensor.noise_counts))
            self.q_seen, self.qdd_estimate = self.kalman.q, self.kalman.qdd
        # sensor.noise_counts: Gaussian noise in counts, added before rounding to counts
        self.noise_counts = float(sensor.noise_counts)
        self._rng = rng
        self._noise = np.zeros((self.NOISE_BLOCK, n))
        self._noise_next = self.NOISE_BLOCK
        self._qfrc_applied = self.data.qfrc_applied

    @classmethod
    def from_config(cls, cfg: Any, ts: float, rng: np.random.Generator | None = None,
                    robot: Robot | None = None) -> ArmPlant:
        """The plant of a configuration: its robot (built if not given) and robot/sensor/plant settings;
        ``rng`` defaults to a generator seeded with ``seed``."""
        robot = Robot.from_config(cfg.robot) if robot is None else robot
        rng = np.random.default_rng(cfg.seed) if rng is None else rng
        return cls(robot, cfg.robot, cfg.sensor, cfg.plant, ts, rng)

    def _read_encoders(self) -> None:
        """q_meas from the joint angles (an elastic arm with sensor.encoder_side=motor: the rotor angles, in
        joint-side units): rounded to counts, with Gaussian noise in counts if switched on."""
        angle = self._qpos
        if self.encoder_on_rotor:
            np.take(self._all_qpos, self.rotor_qpos, out=self._encoder_angle)
            angle = self._encoder_angle
        if self.noise_counts == 0.0:
            quantise(angle, self._resolution, self.q_meas)
            return
        if self._noise_next == self.NOISE_BLOCK:
            self._rng.standard_normal(out=self._noise)
            self._noise *= self.noise_counts
            self._noise_next = 0
        quantise(angle, self._resolution, self.q_meas, self._noise[self._noise_next])
        self._noise_next += 1

    def disturb(self, torque: np.ndarray) -> None:
        """An external joint torque (disturbance.*) held until changed; the controller never sees it."""
        self._qfrc_applied[:] = torque

    def reset(self, q0: np.ndarray) -> None:
        """At rest at q0 in the steady state: an elastic arm's springs wound up by the gravity load (rotor angle
        q0 + g(q0) / k), a current loop's torque at the holding torque."""
        mujoco.mj_resetData(self.model, self.data)
        n = self.n_joints
        self.data.qpos[:n] = q0
        if len(self.rotor_qpos):
            self.data.qpos[self.rotor_qpos] = q0
            mujoco.mj_forward(self.model, self.data)
            gravity = self.data.qfrc_bias[:n].copy()  # the link-side load the springs must carry
            self.data.qpos[self.rotor_qpos] = q0 + gravity / self.gear_stiffness
        mujoco.mj_forward(self.model, self.data)
        self.motor_torque[:] = self.holding_torque()  # the steady state before t = 0
        self._last_command[:] = self.motor_torque
        self._read_encoders()  # (measure copies it into _q_meas_prev before the next reading)
        self.qd_meas[:] = 0.0  # at rest before t = 0
        self._filter_state[:] = 0.0
        if self.kalman is not None:
            self.kalman.reset(self.q_meas)

    def holding_torque(self) -> np.ndarray:
        """The actuator commands that hold the arm at rest where it is: its gravity load (MuJoCo's
        bias force at zero velocity) through the gears, within the hardware limit. The episode
        starts from rest in this steady state, so it is the torque applied before t = 0 (zero for
        the paper's arm and planar2, which start where gravity exerts no torque)."""
        gear = self.model.actuator_gear[:, 0]
        return np.clip(self.data.qfrc_bias[:self.n_joints] / gear, -self.torque_limit, self.torque_limit)

    @property
    def q_true(self) -> np.ndarray:
        return self._qpos

    @property
    def qd_true(self) -> np.ndarray:
        return self._qvel

    def measure(self) -> None:
        """Refresh ``q_meas`` (quantised) and ``qd_meas`` (backward difference over ts, low-passed
        when sensor.velocity_filter_hz > 0; sensor.estimator=kalman: the filter's velocity, and ``q_seen``
        its position)."""
        self._q_meas_prev[:] = self.q_meas
        self._read_encoders()
        if self.kalman is not None:
            self.kalman.update(self.q_meas)
            self.qd_meas[:] = self.kalman.qd
            return
        np.subtract(self.q_meas, self._q_meas_prev, out=self.qd_meas)
        np.multiply(self.qd_meas, self._inv_ts_vector, out=self.qd_meas)
        if self.velocity_filter:
            a, state, raw = self._filter_pole, self._filter_state, self._raw_velocity
            np.multiply(self.qd_meas, 1.0 - a, out=raw)
            state *= a
            state += raw
            self.qd_meas[:] = state

    def advance(self, torque: np.ndarray) -> None:
        """Hold ``torque`` (already within the hardware limit) for one control period; with
        plant.io_latency_steps L the previous command acts for the period's first L physics steps."""
        if self.warmstart_period:
            self._qacc_warmstart[:] = 0.0
        if self._stepwise:
            self._advance_stepwise(torque)
            return
        self._ctrl[:] = torque
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)

    def _advance_stepwise(self, torque: np.ndarray) -> None:
        """One period physics step by physics step: the I/O latency's previous command first, then ``torque``,
        each through the current loop if there is one."""
        model, data, motor = self.model, self.data, self.motor_torque
        for step in range(self.substeps):
            command = self._last_command if step < self.io_latency else torque
            if self.current_loop:
                self._ctrl[:] = command + (motor - command) * self._loop_mean  # the step's mean motor torque
                motor[:] = command + (motor - command) * self._loop_pole
            else:
                self._ctrl[:] = command
                motor[:] = command
            mujoco.mj_step(model, data)
        self._last_command[:] = torque

    def advance_runs(self, runs: list[tuple[int, np.ndarray]]) -> None:
        """One control period with the actuator's command given as runs, ``[(physics steps, command), ...]``
        (``CommandSchedule.period_runs``, timing=measured / fixed: plant.io_latency_steps already added to each
        command's arrival), each command within the hardware limit. Through the current loop if there is one, step
        by step; without one each run is one ``mj_step(..., nstep)`` call, which steps exactly as that many calls
        of one step."""
        if self.warmstart_period:
            self._qacc_warmstart[:] = 0.0
        model, data, ctrl, motor = self.model, self.data, self._ctrl, self.motor_torque
        if self.current_loop:
            for length, held in runs:
                for _ in range(length):
                    ctrl[:] = held + (motor - held) * self._loop_mean  # the step's mean motor torque
                    motor[:] = held + (motor - held) * self._loop_pole
                    mujoco.mj_step(model, data)
        else:
            for length, held in runs:
                ctrl[:] = held
                mujoco.mj_step(model, data, nstep=length)
            motor[:] = runs[-1][1]
        self._last_command[:] = runs[-1][1]

    def spring_torque(self) -> np.ndarray:
        """An elastic arm's gear torques on the links, k (q_rotor - q_link) + d (qd_rotor - qd_link), N m
        (zeros for a rigid arm)."""
        if not len(self.rotor_dofs):
            return np.zeros(self.n_joints)
        n = self.n_joints
        deflection = self._all_qpos[self.rotor_qpos] - self._qpos
        rate = self._all_qvel[self.rotor_dofs] - self._qvel
        return self.model.tendon_stiffness[:n] * deflection + self.model.tendon_damping[:n] * rate

    def failure(self) -> str | None:
        """Why the simulation can no longer be trusted, or None. Cheap enough for every step:
        plain-float tests on the 3 + 3 state entries (a NaN fails ``isfinite`` of their sum)."""
        q, qd = self._all_qpos.tolist(), self._all_qvel.tolist()  # (an elastic arm's rotors too)
        p_lim, v_lim = self.divergence_position, self.divergence_velocity
        if not math.isfinite(sum(q) + sum(qd)):
            return "non-finite state"
        if max(q) > p_lim or min(q) < -p_lim:
            return f"joint position beyond {p_lim} rad"
        if max(qd) > v_lim or min(qd) < -v_lim:
            return f"joint velocity beyond {v_lim} rad/s"
        warnings = self._warnings.tolist()
        if any(warnings):  # e.g. mjWARN_BADQACC: MuJoCo found an unstable state and reset it
            return f"MuJoCo warning {mujoco.mjtWarning(int(np.argmax(np.asarray(warnings) > 0))).name}"
        return None

    def mass_matrix(self, out: np.ndarray) -> np.ndarray:
        mujoco.mj_fullM(self.model, self.data, out)
        return out

"""Computed-torque control (CTC) from the controller's own MuJoCo model: what knowing the model buys.

    tau_joint(k) = M_hat(q) (qddot_ref(k) + kD edot(k) + kP e(k)) + h_hat(q, qdot),
    h_hat = c(q, qdot) + g(q) - f_passive(qdot),

the inverse-dynamics law of the paper's eq. (1) (M(q) qddot + C(q, qdot) qdot + G(q) + F = tau) with the
error e = q_ref - q, edot = qdot_ref - qdot from what the controller receives, the gains as TDC's
(``error_gains``: kP = omega_n^2, kD = 2 zeta omega_n) so that a correct model gives the error dynamics
edd + kD ed + kP e = 0 that TDC only approximates through its time-delay estimate. M_hat is MuJoCo's
joint-space inertia (``mj_fullM``: links plus armature), c + g its bias force (``mj_rne`` without the
acceleration term) and f_passive its passive force (``mj_passive``: the joints' viscous damping -D qdot).
Coulomb friction (MuJoCo's ``frictionloss`` f_c, a constraint force bounded by f_c) is added as
f_c sign(v) with v = ``ctc.coulomb``: ``reference`` (default, v = qdot_ref: the common friction
feed-forward, blind to velocity noise), ``velocity`` (v = the received qdot: h_hat(q, qdot) as written;
with sign(0) = 0 at the quantised velocity's zero the arm sticks and slips: 3.5 deg RMS on joint 2 of
5 s of Scenario 1 against 0.048 deg with ``reference``) or ``none`` (no Coulomb term: 19-27 deg).
robot.friction_scale=0 removes it from the plant in the oracle test. The plant's actuators
drive the joints through ``gear``: the returned motor torque is tau_joint / gear (sim/plant.py
``holding_torque`` does the same). Unconstrained, like TDC: only the hardware limit bounds it.

The model is the controller's own ``MjModel`` and ``MjData`` (never the plant's): ``ctc.model=nominal``
the robot file as it is, ``ctc.model=plant`` a copy with the plant's robot.* variations and
robot.randomize's drawn factors applied (``sim.plant.varied_model``). The controller says so with
``wants_robot = True``; ``build_controller`` then passes ``robot=`` (the run's Robot) and
``plant_variations=`` (docs/controllers.md).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from impc_bench.config import ConfigError, LimitsConfig
from impc_bench.controllers.base import Controller, PlantVariations, error_gains
from impc_bench.sim.plant import varied_model
from impc_bench.sim.reference import ReferenceTable
from impc_bench.sim.robot import Robot

COULOMB_MODES = ("velocity", "reference", "none")


class CTC(Controller):
    """Computed torque (see the module); ``params``: the ``ctc`` section."""

    name = "ctc"
    wants_robot = True
    reads_horizon = False  # (a one-step law)

    def __init__(self, params: Any, ts: float, horizon: int, limits: LimitsConfig, n_joints: int = 3,
                 robot: Robot | None = None, plant_variations: PlantVariations | None = None) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        if robot is None:
            raise ConfigError("controller='ctc' is not allowed without a robot model: expected "
                              "build_controller(...) to pass robot= (wants_robot)")
        self.kp, self.kd = error_gains(params)
        which = str(params.model)
        if which == "nominal":
            self.model = robot.model_copy()
        elif which == "plant":
            if plant_variations is None:
                raise ConfigError("ctc.model='plant' is not allowed here: expected the plant's robot.* variations "
                                  "(plant_variations=)")
            if float(plant_variations.settings.randomize) > 0 and plant_variations.randomized is None:
                raise ConfigError("ctc.model='plant' with robot.randomize > 0 needs the plant's drawn factors: "
                                  "expected the controller built after the plant (study.episode.run_episode)")
            self.model = varied_model(robot, plant_variations.settings, plant_variations.randomized)
        else:
            raise ConfigError(f"ctc.model={which!r} is not allowed: expected one of ('nominal', 'plant')")
        if self.model.nv != n_joints:
            raise ConfigError(f"controller='ctc' is not allowed: its model has {self.model.nv} joints, expected "
                              f"{n_joints}")
        self.data = mujoco.MjData(self.model)
        self.gear = self.model.actuator_gear[:, 0].copy()
        self._mass = np.zeros((n_joints, n_joints))
        self._bias = np.zeros(n_joints)
        self._acc = np.zeros(n_joints)  # qddot_ref + kD edot + kP e
        self._tmp = np.zeros(n_joints)
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._passive = self.data.qfrc_passive
        self.coulomb = str(getattr(params, "coulomb", "reference"))
        if self.coulomb not in COULOMB_MODES:
            raise ConfigError(f"ctc.coulomb={self.coulomb!r} is not allowed: expected one of {COULOMB_MODES}")
        self._friction = self.model.dof_frictionloss.copy()
        self._friction_term = np.zeros((0, n_joints))  # f_c sign(qdot_ref), coulomb=reference
        self._reference_term = np.zeros((0, n_joints))

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        # qddot_ref + kD qdot_ref + kP q_ref, tabulated once (the step subtracts kP q + kD qdot)
        self._reference_term = reference.qdd + self.kd * reference.qd + self.kp * reference.q
        self._friction_term = self._friction * np.sign(reference.qd)
        mujoco.mj_resetData(self.model, self.data)

    @classmethod
    def batch_stepper(cls, controllers: list[Any]) -> Any:
        """CTC over B episodes (sim/batch.py): the error terms, bias, friction and gear elementwise over B; each
        episode's own model is still evaluated by MuJoCo in turn (its inertia and bias at its own q). None when
        an instance is a subclass with its own step, the Coulomb modes differ or the tables differ in shape."""
        if any(type(c).step is not CTC.step or not isinstance(c, CTC) for c in controllers):
            return None
        if len({c._reference_term.shape for c in controllers}) != 1 or len({c.coulomb for c in controllers}) != 1:
            return None
        return _CTCBatch(controllers)

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        m, d = self.model, self.data
        self._qpos[:] = q
        self._qvel[:] = qd
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_makeM(m, d)  # qM: composite rigid body inertia plus armature
        mujoco.mj_comVel(m, d)
        mujoco.mj_passive(m, d)  # qfrc_passive = -D qdot (+ springs, none in conf/robot's models)
        mujoco.mj_rne(m, d, 0, self._bias)  # c(q, qdot) + g(q)
        mujoco.mj_fullM(m, d, self._mass)
        acc, tmp = self._acc, self._tmp
        acc[:] = self._reference_term[k + ReferenceTable.OFFSET]
        np.multiply(q, self.kp, out=tmp)
        acc -= tmp
        np.multiply(qd, self.kd, out=tmp)
        acc -= tmp
        np.dot(self._mass, acc, out=self.torque)
        self.torque += self._bias
        self.torque -= self._passive
        if self.coulomb == "velocity":
            np.sign(qd, out=tmp)
            tmp *= self._friction
            self.torque += tmp
        elif self.coulomb == "reference":
            self.torque += self._friction_term[k + ReferenceTable.OFFSET]
        self.torque /= self.gear
        return self.torque


class _CTCBatch:
    """CTC's terms over B episodes, stacked: ``CTC.step``'s operations in its order, so each episode's numbers
    are its own step's bit for bit (the mass-matrix product is the same ``np.dot`` per episode)."""

    def __init__(self, controllers: list[Any]) -> None:
        self.controllers = controllers
        self.kp = np.array([[c.kp] for c in controllers])
        self.kd = np.array([[c.kd] for c in controllers])
        self.gear = np.stack([c.gear for c in controllers])
        self.friction = np.stack([c._friction for c in controllers])
        self.reference_term = np.stack([c._reference_term for c in controllers], axis=1)  # (rows, B, n)
        self.friction_term = np.stack([c._friction_term for c in controllers], axis=1)
        self.coulomb = controllers[0].coulomb
        self.bias = np.zeros_like(self.kp * self.gear)
        self.passive = np.zeros_like(self.bias)

    def step(self, row: int, rows: np.ndarray | None, active: np.ndarray, q: np.ndarray, qd: np.ndarray,
             u_prev: np.ndarray) -> np.ndarray:
        """Torques (len(active), n) of the active episodes at table row ``row`` (``rows``: one per active episode)."""
        every = len(active) == len(self.controllers)
        sel = slice(None) if every else active
        at = row + ReferenceTable.OFFSET if rows is None else rows + ReferenceTable.OFFSET
        columns = sel if rows is None else active
        acc = self.reference_term[at, columns] - q * self.kp[sel]
        acc -= qd * self.kd[sel]
        torque = np.empty_like(acc)
        bias, passive = self.bias[sel], self.passive[sel]
        for j, b in enumerate(range(len(self.controllers)) if every else active):
            c = self.controllers[b]
            m, d = c.model, c.data
            c._qpos[:] = q[j]
            c._qvel[:] = qd[j]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_makeM(m, d)
            mujoco.mj_comVel(m, d)
            mujoco.mj_passive(m, d)
            mujoco.mj_rne(m, d, 0, c._bias)
            mujoco.mj_fullM(m, d, c._mass)
            np.dot(c._mass, acc[j], out=torque[j])
            bias[j] = c._bias
            passive[j] = c._passive
        torque += bias
        torque -= passive
        if self.coulomb == "velocity":
            torque += np.sign(qd) * self.friction[sel]
        elif self.coulomb == "reference":
            torque += self.friction_term[at, columns]
        torque /= self.gear[sel]
        return torque

"""A PID controller with gravity compensation, written only against impc_bench's public interface.

    tau = G(q) + Kp e + Kd edot + Ki integral(e),    e = q_ref - q

G(q) is the gravity torque of the controller's *own* model of the arm (point masses and lengths in
its parameters; the defaults are the numbers in the header of models/arm3dof.xml, as a user would
copy them from a datasheet): joint 1 yaws, joints 2 and 3 pitch, links upright at q = 0, so with
V(q) = g [m2 c2 cos q2 + m3 (l2 cos q2 + c3 cos(q2 + q3))] the compensation is G = dV/dq. No MuJoCo:
it sees only the measured q, qdot and the reference, like every controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impc_bench import Controller, ReferenceTable


@dataclass
class PIDGravityParams:
    """Its parameters and their defaults: applied wherever it runs (docs/plugins.md), and the names its
    ``search_space`` is checked against (a misspelt key there is refused, not tuned). OmegaConf types the
    fields: a mistyped value is refused too."""

    kp: list[float] = field(default_factory=lambda: [60.0, 40.0, 15.0])  # N m / rad
    kd: list[float] = field(default_factory=lambda: [2.0, 1.0, 0.4])  # N m s / rad
    ki: list[float] = field(default_factory=lambda: [200.0, 150.0, 50.0])  # N m / (rad s)
    gravity: float = 9.81  # m/s^2
    link2_mass: float = 0.5  # kg
    link2_com: float = 0.10  # m
    link2_length: float = 0.20  # m
    link3_mass: float = 0.3  # kg
    link3_com: float = 0.075  # m


DEFAULTS = {key: value for key, value in vars(PIDGravityParams()).items()}


class PIDGravity(Controller):
    name = "pid_gravity"
    Params = PIDGravityParams
    #: what equal-budget tuning searches, per-joint gains in the syntax of conf/search/*.yaml
    #: (impc_bench/study/search_space.py); impc-bench tune --controllers
    #: plugin:examples.pid_gravity.pid_gravity:PIDGravity
    search_space = {
        "kp.*": "tag(log, interval(1.0, 1000.0))",
        "kd.*": "tag(log, interval(0.01, 30.0))",
        "ki.*": "tag(log, interval(0.1, 3000.0))",
    }

    def __init__(self, params, ts, horizon, limits, n_joints=3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        get = {**DEFAULTS, **dict(params)}.get
        self.kp, self.kd, self.ki = (np.asarray(get(key), float) for key in ("kp", "kd", "ki"))
        g = float(get("gravity"))
        self.g2 = g * (float(get("link2_mass")) * float(get("link2_com"))
                       + float(get("link3_mass")) * float(get("link2_length")))
        self.g3 = g * float(get("link3_mass")) * float(get("link3_com"))
        self.integral = np.zeros(n_joints)
        self.error = np.zeros(n_joints)
        self.reference: ReferenceTable | None = None

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        self.reference = reference
        self.integral[:] = 0.0

    def gravity(self, q: np.ndarray) -> tuple[float, float]:
        """dV/dq of joints 2 and 3 (joint 1 yaws: no gravity torque)."""
        s2, s23 = math.sin(q[1]), math.sin(q[1] + q[2])
        return -self.g2 * s2 - self.g3 * s23, -self.g3 * s23

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        i = k + ReferenceTable.OFFSET
        np.subtract(self.reference.q[i], q, out=self.error)
        self.integral += self.error * self.ts
        torque = self.torque
        np.multiply(self.kp, self.error, out=torque)
        torque += self.kd * (self.reference.qd[i] - qd)
        torque += self.ki * self.integral
        g2, g3 = self.gravity(q)
        torque[1] += g2
        torque[2] += g3
        return torque

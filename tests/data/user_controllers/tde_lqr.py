"""A user's LQR with time-delay estimation, written only against impc_bench's public interface (a test
fixture of issue 28: a controller from a third-party routine, scipy's discrete algebraic Riccati solver).

Per joint the error e = q - q_ref obeys the double integrator  e'' = a - q''_ref  once the time-delay
estimate cancels the rest of the dynamics (the paper's eq. (5)-(7) idea, its ref. [36]):

    tau(k) = u(k-1) + Mbar (a(k) - qdd_hat(k-1)),   qdd_hat(k-1) = (qdot(k) - qdot(k-1)) / Ts
    a(k)   = q''_ref(k) - K [e(k); e'(k)]          (the inverse-dynamics feedforward: Mbar q''_ref)

K is the discrete LQR gain of (A, B) = ([[1, Ts], [0, 1]], [[Ts^2 / 2], [Ts]]) with weights
diag(q_position, q_velocity) and r, from ``scipy.linalg.solve_discrete_are``. No robot model: Mbar is
one number per joint (``mbar``; null: ``mbar_default`` on every joint, so that it runs on any arm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from impc_bench import Controller, ReferenceTable


@dataclass
class TDELQRParams:
    mbar: list[float] | None = None  # kg m^2 per joint; null: mbar_default on every joint
    mbar_default: float = 0.01  # kg m^2: below 2 M_ii on the three shipped arms (TDE stability, Remark 1)
    q_position: float = 1.0e4  # 1/rad^2
    q_velocity: float = 10.0  # s^2/rad^2
    r: float = 1.0e-4  # s^4/rad^2 (on the commanded error acceleration)


def lqr_gain(ts: float, q_position: float, q_velocity: float, r: float) -> np.ndarray:
    """K (1 x 2) of the discrete LQR of the double integrator sampled at ts."""
    a = np.array([[1.0, ts], [0.0, 1.0]])
    b = np.array([[0.5 * ts * ts], [ts]])
    q = np.diag([q_position, q_velocity])
    p = solve_discrete_are(a, b, q, np.array([[r]]))
    return np.linalg.solve(np.array([[r]]) + b.T @ p @ b, b.T @ p @ a)


class TDELQR(Controller):
    name = "tde_lqr"
    Params = TDELQRParams
    reads_horizon = False  # a one-step law
    search_space = {
        # Mbar below the smallest 2 M_ii of the shipped arms (TDE's stability condition, the paper's Remark 1);
        # weights for closed-loop bandwidths (q_position / r)^(1/4) of ~30-300 rad/s at r = 1e-4
        "mbar.*": "tag(log, interval(0.001, 0.05))",
        "q_position": "tag(log, interval(100.0, 1.0e6))",
        "q_velocity": "tag(log, interval(0.01, 1000.0))",
    }

    def __init__(self, params, ts, horizon, limits, n_joints=3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        mbar = params.mbar if params.mbar is not None else [params.mbar_default] * n_joints
        self.mbar = np.asarray(list(mbar), float)
        if self.mbar.shape != (n_joints,) or not (self.mbar > 0).all():
            raise ValueError(f"mbar={list(mbar)} is not allowed: expected {n_joints} positive numbers")
        k = lqr_gain(ts, float(params.q_position), float(params.q_velocity), float(params.r))
        self.k_position, self.k_velocity = float(k[0, 0]), float(k[0, 1])
        self.qd_prev = np.zeros(n_joints)
        self.reference: ReferenceTable | None = None

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        self.reference = reference
        self.qd_prev[:] = 0.0  # at rest before t = 0

    def step(self, k, q, qd, u_prev):
        i = k + ReferenceTable.OFFSET
        ref = self.reference
        accel = ref.qdd[i] - self.k_position * (q - ref.q[i]) - self.k_velocity * (qd - ref.qd[i])
        qdd_hat = (qd - self.qd_prev) / self.ts
        self.qd_prev[:] = qd
        self.torque[:] = u_prev + self.mbar * (accel - qdd_hat)
        return self.torque

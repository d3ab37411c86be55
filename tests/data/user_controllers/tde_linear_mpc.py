"""A user's linear MPC with time-delay estimation on a third-party QP solver (qpsolvers), written only
against impc_bench's public interface (a test fixture of issue 28; the user's TinyMPC controller, here on
the solvers the harness already depends on).

The time-delay estimate makes each joint's tracking error a double integrator driven by the commanded
acceleration a (as in ``tde_lqr``):  tau(k) = u(k-1) + Mbar (a(k) - qdd_hat(k-1)). Over N steps the
error x = [e; e'] (e = q - q_ref) follows x(i+1) = A x(i) + B w(i), w = a - q''_ref; the MPC minimises

    sum_i x(i+1)' diag(q_position, q_velocity) x(i+1) + r w(i)^2

subject to the input limit |tau| <= limits.torque, i.e. box bounds on w(i) with the delay estimate
held over the horizon. One condensed box-constrained QP over all joints per step (the Hessian is
built once); it applies w(0) (receding horizon). Not IMPC: no increments, no state constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import qpsolvers

from impc_bench import Controller, ReferenceTable


@dataclass
class TDEMPCParams:
    mbar: list[float] | None = None  # kg m^2 per joint; null: mbar_default on every joint
    mbar_default: float = 0.01  # kg m^2 (as tde_lqr)
    q_position: float = 1.0e4  # 1/rad^2
    q_velocity: float = 10.0  # s^2/rad^2
    r: float = 1.0e-4  # s^4/rad^2
    solver: str = "proxqp"  # any qpsolvers solver installed here that takes box bounds


def prediction(ts: float, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """(Sx, Su): the stacked states x(1..N) = Sx x(0) + Su w(0..N-1) of the double integrator."""
    a = np.array([[1.0, ts], [0.0, 1.0]])
    b = np.array([0.5 * ts * ts, ts])
    sx = np.zeros((2 * horizon, 2))
    su = np.zeros((2 * horizon, horizon))
    power = np.eye(2)
    for i in range(horizon):
        power = a @ power
        sx[2 * i:2 * i + 2] = power
        for j in range(i + 1):
            su[2 * i:2 * i + 2, j] = np.linalg.matrix_power(a, i - j) @ b
    return sx, su


class TDELinearMPC(Controller):
    name = "tde_linear_mpc"
    Params = TDEMPCParams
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
        self.solver = str(params.solver)
        if self.solver not in qpsolvers.available_solvers:
            raise ValueError(f"solver={self.solver!r} is not allowed: expected one of {qpsolvers.available_solvers}")
        self.lookahead = horizon + 1
        torque = np.broadcast_to(np.asarray(limits.torque, float), (n_joints,))
        self.torque_limit = torque.copy()
        sx, su = prediction(ts, horizon)
        weights = np.tile([float(params.q_position), float(params.q_velocity)], horizon)
        hessian = su.T @ (weights[:, None] * su) + float(params.r) * np.eye(horizon)
        self.linear_map = su.T @ (weights[:, None] * sx)  # g = linear_map @ x(0), per joint
        # all joints in one QP: variables ordered joint by joint (block diagonal Hessian)
        self.hessian = np.kron(np.eye(n_joints), hessian)
        self.qd_prev = np.zeros(n_joints)
        self.reference: ReferenceTable | None = None
        self.solves = 0

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        self.reference = reference
        self.qd_prev[:] = 0.0

    def step(self, k, q, qd, u_prev):
        i = k + ReferenceTable.OFFSET
        ref, n, horizon = self.reference, self.n_joints, self.horizon
        qdd_hat = (qd - self.qd_prev) / self.ts
        self.qd_prev[:] = qd
        delay_estimate = u_prev - self.mbar * qdd_hat  # H_hat: what tau = Mbar a + H_hat cancels
        x0 = np.stack([q - ref.q[i], qd - ref.qd[i]], axis=1)  # (n, 2)
        g = (x0 @ self.linear_map.T).reshape(-1)  # joint by joint
        qdd_ref = ref.qdd[i:i + horizon].T  # (n, N)
        lower = ((-self.torque_limit - delay_estimate) / self.mbar)[:, None] - qdd_ref
        upper = ((self.torque_limit - delay_estimate) / self.mbar)[:, None] - qdd_ref
        w = qpsolvers.solve_qp(self.hessian, g, lb=lower.reshape(-1), ub=upper.reshape(-1), solver=self.solver)
        self.solves += 1
        if w is None:  # infeasible cannot happen with box bounds; a solver failure: the unconstrained move, clipped
            w = np.clip(-np.linalg.solve(self.hessian, g), lower.reshape(-1), upper.reshape(-1))
        accel = w.reshape(n, horizon)[:, 0] + qdd_ref[:, 0]
        self.torque[:] = delay_estimate + self.mbar * accel
        return self.torque

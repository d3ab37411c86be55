"""Incremental MPC exploiting time-delay estimation (Section III-B, eqs. (10)-(18)).

Prediction model (13) from the measured X(k) = (x(k), x(k-1)), reference increment (14),
cost (15)/(17a) without terminal ingredients, hard input constraints (17c) and soft state
constraints (17d), solved as one condensed QP per control step. Applied law:
u(k+1) = u(k) + du*_0, with u(k) the torque applied over the previous period.

Deviation from the paper, named: the paper treats (17d) as hard. The measured state can already
lie outside the admissible set (TDE error, quantisation), which makes the hard QP infeasible,
so each state row gets a slack with an exact (L1 + small L2) penalty; the slacks stay zero
whenever the hard problem is feasible and the penalty is large enough. ``slack_used`` records it.
"""

from __future__ import annotations

import numpy as np

from impc_bench.controllers.base import STATUS_FALLBACK, STATUS_OK, Controller
from impc_bench.impc_math import build_condensed_qp, reference_increment, stacked_state
from impc_bench.qp import backend_factory
from impc_bench.reference import ReferenceTable

SLACK_USED_TOL = 1e-6


class IMPC(Controller):
    name = "impc"

    def __init__(self, params, ts, horizon, limits, n_joints=3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        self.lookahead = horizon + 1
        self.gbar = np.asarray(params.gbar, float)
        self.qp = build_condensed_qp(
            self.gbar, ts, horizon, params.q_weights, params.r_weights, limits.position, limits.velocity,
            limits.torque, state_constraints=bool(params.state_constraints),
            slack_linear=float(params.slack_linear), slack_quadratic=float(params.slack_quadratic))
        self.backend_cls = backend_factory(params.solver)
        qp = self.qp
        # Only the input rows (a prefix) have finite lower bounds; the one-sided state rows keep
        # lower = -inf for the whole episode, so per step we compute g, every upper bound and
        # the input rows' lower bounds: three small mat-vecs into the backend's own buffers.
        self._n_lower = qp.n_input_rows
        if not (np.isfinite(qp.lower0[:self._n_lower]).all() and np.isneginf(qp.lower0[self._n_lower:]).all()):
            raise AssertionError("condensed QP: finite lower bounds must be the input-row prefix")
        self._lower_map = np.ascontiguousarray(qp.lower_map[:self._n_lower])
        self._lower0 = qp.lower0[:self._n_lower].copy()
        self._p = np.zeros(5 * n_joints)  # (q, qdot, q_prev, qdot_prev, u_prev)
        self._n_du = horizon * n_joints
        self.torque_limit = float(limits.torque)
        self.z = np.zeros(qp.n_variables)  # last solution, for tests and diagnostics

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        n = self.n_joints
        x_ref = stacked_state(reference.q, reference.qd)  # row j: X_ref(j), j = 0 .. end
        du_ref = reference_increment(self.gbar, self.ts, reference.qd)  # row j: du_ref(j)
        steps = min(len(du_ref), len(x_ref)) - self.horizon + 1
        self.g_ref = self.qp.reference_linear_terms(x_ref[:steps + self.horizon - 1],
                                                    du_ref[:steps + self.horizon - 1])
        self.backend = self.backend_cls(self.qp.hessian, self.qp.constraint, self.qp.z_lower, self.qp.z_upper,
                                        tolerance=float(self.params.tolerance),
                                        max_iterations=int(self.params.max_iterations))
        self.backend.lower[:] = self.qp.lower0  # -inf rows stay so; the prefix is refilled each step
        # at rest before t = 0: x(-1) = (q0, 0)
        self._p[:n] = q0
        self._p[n:2 * n] = 0.0

    def _fill_problem(self, k: int) -> None:
        """Linear term and bounds of step k's QP from the parameter vector p, into the backend."""
        b, qp, p = self.backend, self.qp, self._p
        np.dot(qp.linear_map, p, out=b.g)
        b.g += self.g_ref[k]
        np.dot(qp.upper_map, p, out=b.upper)
        b.upper += qp.upper0
        lower = b.lower[:self._n_lower]
        np.dot(self._lower_map, p, out=lower)
        lower += self._lower0

    def problem_at(self, k: int, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(g, lower, upper) of step k for p = (q, qdot, q_prev, qdot_prev, u_prev); copies, for tests."""
        saved = self._p.copy()
        self._p[:] = p
        self._fill_problem(k)
        self._p[:] = saved
        return self.backend.g.copy(), self.backend.lower.copy(), self.backend.upper.copy()

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        n, p = self.n_joints, self._p
        p[2 * n:4 * n] = p[:2 * n]  # x(k-1)
        p[:n] = q
        p[n:2 * n] = qd
        p[4 * n:] = u_prev
        self._fill_problem(k)
        z, ok, iterations = self.backend.solve()
        self.iterations = iterations
        if ok:
            self.status = STATUS_OK
            self.z = z
            np.add(u_prev, z[:n], out=self.torque)
            self.slack_used = bool(self.qp.n_slack and z[self._n_du:].max() > SLACK_USED_TOL)
        else:
            # safe fallback: hold the previous torque (du = 0), which satisfies (17c)
            self.status = STATUS_FALLBACK
            self.slack_used = False
            self.torque[:] = u_prev
        # removes solver-tolerance overshoot only; the QP already enforces (17c)
        np.minimum(self.torque, self.torque_limit, out=self.torque)
        np.maximum(self.torque, -self.torque_limit, out=self.torque)
        return self.torque

"""Incremental MPC exploiting time-delay estimation (Section III-B, eqs. (10)-(18)).

Prediction model (13) from the measured X(k) = (x(k), x(k-1)), reference increment (14),
cost (15)/(17a) without terminal ingredients, hard input constraints (17c) and soft state
constraints (17d), solved as one condensed QP per control step. Applied law:
u(k+1) = u(k) + du*_0, with u(k) the torque applied over the previous period.

Deviation from the paper, named: the paper treats (17d) as hard. The measured state can already
lie outside the admissible set (TDE error, quantisation), which makes the hard QP infeasible,
so each state row gets a slack with an exact (L1 + small L2) penalty; the slacks stay zero
whenever the hard problem is feasible and the penalty is large enough. ``slack_used`` records it.

``impc.split_joints``: with the paper's diagonal gbar, Q and R and per-joint limits, OCP (18) is
separable: it is exactly the sum of one QP per joint. ``split_joints=true`` solves those three
small QPs instead of the one large QP: the same optimum (a test checks the torques agree), fewer
active-set operations per solve, so faster for long horizons and slower for short ones (three
solver calls). Default null = auto: the paper's single QP below SPLIT_FROM_HORIZON, split from
there on (the crossover measured by scripts/bench_latency.py lies between N = 15 and N = 30).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impc_bench.controllers.base import STATUS_FALLBACK, STATUS_OK, Controller
from impc_bench.impc_math import CondensedQP, build_condensed_qp, reference_increment, stacked_state
from impc_bench.qp import QPBackend, backend_factory
from impc_bench.reference import ReferenceTable

SLACK_USED_TOL = 1e-6
SPLIT_FROM_HORIZON = 20  # split_joints = null (auto): one QP per joint from this horizon on


def splits_joints(split_joints: bool | None, horizon: int) -> bool:
    """Whether the OCP is solved as one QP per joint: ``split_joints``, or auto (None) by horizon."""
    return horizon >= SPLIT_FROM_HORIZON if split_joints is None else bool(split_joints)


@dataclass
class _Block:
    """One QP of the step: the joints it covers, its condensed data and its solver."""

    joints: slice  # the joints it covers (contiguous)
    p_index: np.ndarray | None  # where its parameters sit in the full p; None = all of p
    qp: CondensedQP
    lower_map: np.ndarray  # rows of the input constraints (the only finite lower bounds)
    lower0: np.ndarray
    p: np.ndarray  # its parameter vector buffer
    n_moves: int  # how many of its variables are du (the rest are slacks)
    g_ref: np.ndarray | None = None
    backend: QPBackend | None = None
    lower_rows: np.ndarray | None = None  # view of the backend's lower bounds that change per step


class IMPC(Controller):
    name = "impc"

    def __init__(self, params, ts, horizon, limits, n_joints=3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        self.lookahead = horizon + 1
        self.gbar = np.asarray(params.gbar, float)
        self.backend_cls = backend_factory(params.solver)
        self.torque_limit = float(limits.torque)
        # array operands for the per-step clip: cheaper than Python floats in numpy ufuncs
        self._upper_torque = np.full(n_joints, self.torque_limit)
        self._lower_torque = -self._upper_torque
        split = splits_joints(params.split_joints, horizon)
        groups = [slice(j, j + 1) for j in range(n_joints)] if split else [slice(0, n_joints)]
        self.blocks = [self._block(joints, params) for joints in groups]
        self._p = np.zeros(5 * n_joints)  # (q, qdot, q_prev, qdot_prev, u_prev) of all joints
        self._du = np.zeros(n_joints)
        # the single-QP case exposes its parts directly (tests, benchmarks)
        self.qp = self.blocks[0].qp

    def _block(self, joints: slice, params) -> _Block:
        limits, n = self.limits, self.n_joints
        count = joints.stop - joints.start
        qp = build_condensed_qp(
            self.gbar[joints], self.ts, self.horizon, params.q_weights, np.asarray(params.r_weights)[joints],
            limits.position, limits.velocity, limits.torque, state_constraints=bool(params.state_constraints),
            slack_linear=float(params.slack_linear), slack_quadratic=float(params.slack_quadratic))
        # Only the input rows (a prefix) have finite lower bounds; the one-sided state rows keep
        # lower = -inf for the whole episode, so per step we compute g, every upper bound and
        # the input rows' lower bounds: three small mat-vecs into the backend's own buffers.
        m_lower = qp.n_input_rows
        if not (np.isfinite(qp.lower0[:m_lower]).all() and np.isneginf(qp.lower0[m_lower:]).all()):
            raise AssertionError("condensed QP: finite lower bounds must be the input-row prefix")
        indices = np.arange(n)[joints]
        p_index = None if count == n else np.concatenate([k * n + indices for k in range(5)])
        return _Block(joints, p_index, qp, np.ascontiguousarray(qp.lower_map[:m_lower]),
                      qp.lower0[:m_lower].copy(), np.zeros(5 * count), qp.horizon * count)

    @property
    def backend(self) -> QPBackend:
        return self.blocks[0].backend

    @property
    def g_ref(self) -> np.ndarray:
        return self.blocks[0].g_ref

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        n = self.n_joints
        for block in self.blocks:
            j = block.joints
            x_ref = stacked_state(reference.q[:, j], reference.qd[:, j])  # row i: X_ref(i)
            du_ref = reference_increment(self.gbar[j], self.ts, reference.qd[:, j])  # row i: du_ref(i)
            steps = min(len(du_ref), len(x_ref)) - self.horizon + 1
            block.g_ref = block.qp.reference_linear_terms(x_ref[:steps + self.horizon - 1],
                                                          du_ref[:steps + self.horizon - 1])
            qp = block.qp
            block.backend = self.backend_cls(qp.hessian, qp.constraint, qp.z_lower, qp.z_upper,
                                             tolerance=float(self.params.tolerance),
                                             max_iterations=int(self.params.max_iterations))
            block.backend.lower[:] = qp.lower0  # -inf rows stay so; the prefix is refilled each step
            block.lower_rows = block.backend.lower[:len(block.lower0)]
        # at rest before t = 0: x(-1) = (q0, 0)
        self._p[:n] = q0
        self._p[n:2 * n] = 0.0

    def _fill_problem(self, k: int, block: _Block) -> None:
        """Linear term and bounds of step k's QP from the parameter vector p, into the backend."""
        b, qp = block.backend, block.qp
        p = self._p if block.p_index is None else np.take(self._p, block.p_index, out=block.p)
        np.dot(qp.linear_map, p, out=b.g)
        b.g += block.g_ref[k]
        np.dot(qp.upper_map, p, out=b.upper)
        b.upper += qp.upper0
        np.dot(block.lower_map, p, out=block.lower_rows)
        block.lower_rows += block.lower0

    def problem_at(self, k: int, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(g, lower, upper) of step k's (first) QP for p = (q, qdot, q_prev, qdot_prev, u_prev); copies."""
        saved = self._p.copy()
        self._p[:] = p
        self._fill_problem(k, self.blocks[0])
        self._p[:] = saved
        b = self.blocks[0].backend
        return b.g.copy(), b.lower.copy(), b.upper.copy()

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        n, p = self.n_joints, self._p
        p[2 * n:4 * n] = p[:2 * n]  # x(k-1)
        p[:n] = q
        p[n:2 * n] = qd
        p[4 * n:] = u_prev
        self.status, self.iterations, self.slack_used = STATUS_OK, 0, False
        for block in self.blocks:  # one block (the paper's QP) or one per joint (split_joints)
            self._fill_problem(k, block)
            z, ok, iterations = block.backend.solve()
            self.iterations += iterations
            if ok:
                self._du[block.joints] = z[:block.joints.stop - block.joints.start]
                # (max of a list: the slacks are a handful of numbers, numpy's reduction costs more)
                self.slack_used |= bool(block.qp.n_slack and max(z[block.n_moves:].tolist()) > SLACK_USED_TOL)
            else:
                # safe fallback: hold the previous torque (du = 0), which satisfies (17c)
                self.status = STATUS_FALLBACK
                self._du[block.joints] = 0.0
        np.add(u_prev, self._du, out=self.torque)
        # removes solver-tolerance overshoot only; the QP already enforces (17c)
        np.minimum(self.torque, self._upper_torque, out=self.torque)
        np.maximum(self.torque, self._lower_torque, out=self.torque)
        return self.torque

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
separable: it is exactly the sum of one QP per joint. ``split_joints=true`` solves those n small
QPs instead of the one large QP: the same optimum (a test checks the torques agree). Their data
are filled by three batched products per step, and a joint whose unconstrained minimiser is
feasible is not handed to the solver at all (that minimiser is then its QP's optimum). Default
null = auto: the paper's single QP for arms of up to SPLIT_UP_TO_JOINTS joints below
SPLIT_FROM_HORIZON (so the paper arm's published-setting results keep their numerical path), split
otherwise (impc-bench bench-latency: at 7 joints and N = 15 the single QP takes ~4x as long).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impc_bench.controllers.base import STATUS_FALLBACK, STATUS_OK, Controller
from impc_bench.controllers.impc_math import CondensedQP, build_condensed_qp, reference_increment, stacked_state
from impc_bench.qp import QPBackend, backend_factory
from impc_bench.sim.reference import ReferenceTable
from impc_bench.util.arrays import as_floats

SLACK_USED_TOL = 1e-6
SPLIT_FROM_HORIZON = 20  # split_joints = null (auto): one QP per joint from this horizon on
SPLIT_UP_TO_JOINTS = 3  # ... and always for arms with more joints than this


def splits_joints(split_joints: bool | None, horizon: int, n_joints: int = 3) -> bool:
    """Whether the OCP is solved as one QP per joint: ``split_joints``, or auto (None) by horizon
    and joint count."""
    if split_joints is not None:
        return bool(split_joints)
    return horizon >= SPLIT_FROM_HORIZON or n_joints > SPLIT_UP_TO_JOINTS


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


def _per_joint(value, n: int) -> np.ndarray:
    """A limit as n values (a scalar, as plugins and tests may pass, applies to every joint)."""
    return np.broadcast_to(np.asarray(value, float), (n,)).copy()


class IMPC(Controller):
    name = "impc"

    def __init__(self, params, ts, horizon, limits, n_joints=3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        self.lookahead = horizon + 1
        self.gbar = as_floats(params.gbar)
        self.backend_cls = backend_factory(params.solver)
        # per-joint input limits (array operands for the per-step clip: cheaper than Python floats)
        self._upper_torque = _per_joint(limits.torque, n_joints)
        self._lower_torque = -self._upper_torque
        split = splits_joints(params.split_joints, horizon, n_joints)
        groups = [slice(j, j + 1) for j in range(n_joints)] if split else [slice(0, n_joints)]
        self.blocks = [self._block(joints, params) for joints in groups]
        self._p = np.zeros(5 * n_joints)  # (q, qdot, q_prev, qdot_prev, u_prev) of all joints
        # split_joints: all n per-joint QPs have the same shape, so each step's linear terms and
        # bounds are three batched products (all joints at once) written straight into the
        # backends' buffers, which are rows of the arrays below (QPBackend storage)
        self._batch = len(self.blocks) > 1
        if self._batch:
            first = self.blocks[0].qp
            nz, m = first.hessian.shape[0], first.constraint.shape[0]
            # (qpsolvers' backends come from backend_factory as a functools.partial of their class)
            sizes = getattr(self.backend_cls, "func", self.backend_cls).storage_sizes(nz, m)
            count = len(self.blocks)
            self._storage = (np.zeros((count, sizes[0])), np.full((count, sizes[1]), -np.inf),
                             np.full((count, sizes[2]), np.inf))
            prefix = sizes[1] - m
            m_lower = first.n_input_rows
            # (p_j, 1) per joint: the constant column of each map carries the fixed offsets
            self._p_aug = np.ones((count, 6, 1))
            self._maps = [np.stack([np.hstack([b.qp.linear_map, np.zeros((nz, 1))]) for b in self.blocks]),
                          np.stack([np.hstack([b.qp.upper_map, b.qp.upper0[:, None]]) for b in self.blocks]),
                          np.stack([np.hstack([b.lower_map, b.lower0[:, None]]) for b in self.blocks])]
            self._targets = [self._storage[0][:, :, None], self._storage[2][:, prefix:, None],
                             self._storage[1][:, prefix:prefix + m_lower, None]]
            # The unconstrained minimiser of a joint's QP, du = -H_du^-1 g_du with zero slacks (the
            # Hessian has no du-slack block), is that QP's optimum whenever it satisfies every row
            # within the solver's tolerance: then the solver is not called for that joint. Exact
            # (strictly convex QP), and most joints are unconstrained most of the time.
            n_du = self.blocks[0].n_moves
            self._free_gain = np.stack([-np.linalg.inv(b.qp.hessian[:n_du, :n_du]) for b in self.blocks])
            self._free_rows = np.stack([b.qp.constraint[:, :n_du] for b in self.blocks])
            self._free_du = np.zeros((count, n_du, 1))
            self._free_c = np.zeros((count, m, 1))
            self._excess = np.zeros((count, m, 1))  # per-step buffers of the feasibility test
            self._inside = np.zeros((count, m, 1), dtype=bool)
            self._inside_other = np.zeros((count, m, 1), dtype=bool)
            self._g_du = self._storage[0][:, :n_du, None]
            self._rows_lower = self._storage[1][:, prefix:, None]
            self._rows_upper = self._storage[2][:, prefix:, None]
            self._tolerance = float(params.tolerance)
        self._du = np.zeros(n_joints)
        # the single-QP case exposes its parts directly (tests, benchmarks)
        self.qp = self.blocks[0].qp
        # impc.fast_path (single QP): du* = -H_du^-1 g_du with zero slacks minimises the strictly convex QP
        # without its rows (the Hessian has no du-slack block, and the slacks' bound s >= 0 holds with
        # multiplier slack_linear); when that point satisfies every row strictly, no row is active and the
        # KKT conditions hold with zero row multipliers: it is the QP's solution, no solver call needed
        self.fast_path = bool(getattr(params, "fast_path", True)) and not self._batch
        if self.fast_path:
            # all of it affine in p = (X(k), u(k-1)) and the step's reference term, so precomputed: with
            # F = -H_du^-1, du* = F (G p + g_ref[k]); the rows' values C du*; their margins to the bounds
            # (upper0 + U p - C du* and, on the input rows, C du* - lower0 - L p) = a[k] + B p
            qp, n_du, nl = self.qp, self.blocks[0].n_moves, self.blocks[0].qp.n_input_rows
            gain = -np.linalg.inv(qp.hessian[:n_du, :n_du])
            self._fast_gain_c = qp.constraint[:, :n_du] @ gain  # C F
            rows_p = self._fast_gain_c @ qp.linear_map[:n_du]  # C F G
            margin_map = np.vstack([qp.upper_map - rows_p, rows_p[:nl] - qp.lower_map[:nl]])
            # one mat-vec per step gives both: the margins (rows :m) and the first move F G p (rows m:)
            self._fast_map = np.ascontiguousarray(np.vstack([margin_map, (gain @ qp.linear_map[:n_du])[:n_joints]]))
            self._fast_gain_first = np.ascontiguousarray(gain[:n_joints])
            rows = margin_map.shape[0]
            self._fast_values = np.zeros(rows + n_joints)
            self._fast_margin, self._fast_du = self._fast_values[:rows], self._fast_values[rows:]
            # the steps [k0, k1) whose a[k] (and F g_ref[k]'s first move) are in _fast_offsets
            self._fast_block = (0, 0)
            self._fast_offsets = np.zeros((0, rows + n_joints))
        self.qp_solves = 0  # QPs handed to the solver this episode
        self.qp_skipped = 0  # QPs whose unconstrained minimiser was their solution (fast path, split joints)

    def _block(self, joints: slice, params) -> _Block:
        limits, n = self.limits, self.n_joints
        count = joints.stop - joints.start
        qp = build_condensed_qp(
            self.gbar[joints], self.ts, self.horizon, params.q_weights, as_floats(params.r_weights)[joints],
            _per_joint(limits.position, n)[joints], _per_joint(limits.velocity, n)[joints],
            _per_joint(limits.torque, n)[joints], state_constraints=bool(params.state_constraints),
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
        self.qp_solves = self.qp_skipped = 0
        self._fast_block = (0, 0)  # (the reference terms are new)
        for i, block in enumerate(self.blocks):
            j = block.joints
            x_ref = stacked_state(reference.q[:, j], reference.qd[:, j])  # row i: X_ref(i)
            du_ref = reference_increment(self.gbar[j], self.ts, reference.qd[:, j])  # row i: du_ref(i)
            steps = min(len(du_ref), len(x_ref)) - self.horizon + 1
            block.g_ref = block.qp.reference_linear_terms(x_ref[:steps + self.horizon - 1],
                                                          du_ref[:steps + self.horizon - 1])
            qp = block.qp
            storage = None if not self._batch else tuple(a[i] for a in self._storage)
            block.backend = self.backend_cls(qp.hessian, qp.constraint, qp.z_lower, qp.z_upper,
                                             tolerance=float(self.params.tolerance),
                                             max_iterations=int(self.params.max_iterations), storage=storage)
            block.backend.lower[:] = qp.lower0  # -inf rows stay so; the prefix is refilled each step
            block.lower_rows = block.backend.lower[:len(block.lower0)]
        if self._batch:  # row k: every joint's reference linear term of step k
            self._g_ref_all = np.stack([block.g_ref for block in self.blocks], axis=1)
        # at rest before t = 0: x(-1) = (q0, 0)
        self._p[:n] = q0
        self._p[n:2 * n] = 0.0

    def _fill_batch(self, k: int) -> None:
        """split_joints: every joint's linear term and bounds of step k, in place in the backends."""
        self._p_aug[:, :5, 0] = self._p.reshape(5, self.n_joints).T
        for mapping, target in zip(self._maps, self._targets):
            np.matmul(mapping, self._p_aug, out=target)
        g = self._storage[0]
        g += self._g_ref_all[k]

    def _unconstrained_feasible(self) -> list[bool]:
        """split_joints: per joint, whether its unconstrained minimiser (into ``_free_du``) is feasible."""
        np.matmul(self._free_gain, self._g_du, out=self._free_du)
        np.matmul(self._free_rows, self._free_du, out=self._free_c)
        c, excess, inside, other = self._free_c, self._excess, self._inside, self._inside_other
        np.subtract(c, self._rows_upper, out=excess)  # row value past its upper bound (-inf: none)
        np.less_equal(excess, self._tolerance, out=inside)
        np.subtract(self._rows_lower, c, out=excess)  # ... below its lower bound
        np.less_equal(excess, self._tolerance, out=other)
        np.logical_and(inside, other, out=inside)
        return inside.all(axis=(1, 2)).tolist()

    FAST_BLOCK = 1024  # steps whose margin offsets a[k] are computed at a time (K x m for a whole episode is large)

    def _fast_offsets_from(self, k: int) -> None:
        """a[k] and F g_ref[k]'s first move for the steps from k on (impc.fast_path)."""
        block = self.blocks[0]
        g_du = block.g_ref[k:k + self.FAST_BLOCK, :block.n_moves]
        rows = g_du @ self._fast_gain_c.T  # C F g_ref[k]
        nl = block.qp.n_input_rows
        self._fast_offsets = np.ascontiguousarray(np.hstack([block.qp.upper0 - rows, rows[:, :nl] - block.lower0,
                                                             g_du @ self._fast_gain_first.T]))
        self._fast_block = (k, k + len(g_du))

    #: a smallest margin above this (N m, rad, rad/s) leaves the torque strictly inside its bounds after rounding
    #: (the rows' values and u(k-1) + du differ by ~1e-15): the clip is skipped, it could change nothing
    FAST_CLIP_FREE = 1e-9

    def _fast_solution(self, k: int) -> float:
        """impc.fast_path: the smallest margin of the unconstrained minimiser to its rows' bounds (eqs. (17c),
        (17d)); when it is > 0 no row is active, the minimiser is the QP's solution and its first move is in
        ``_fast_du``. NaN (never > 0) when a number is not finite: the solver path decides."""
        k0, k1 = self._fast_block
        if not k0 <= k < k1:
            self._fast_offsets_from(k)
            k0 = k
        values = self._fast_values
        np.dot(self._fast_map, self._p, out=values)
        values += self._fast_offsets[k - k0]
        return self._fast_margin.min()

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

    def problem_at(self, k: int, p: np.ndarray, block: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(g, lower, upper) of step k's QP number ``block`` (split_joints: joint ``block``'s; else the one QP)
        for p = (q, qdot, q_prev, qdot_prev, u_prev) of all joints; copies, the controller's state untouched."""
        saved = self._p.copy()
        self._p[:] = p
        self._fill_problem(k, self.blocks[block])
        self._p[:] = saved
        b = self.blocks[block].backend
        return b.g.copy(), b.lower.copy(), b.upper.copy()

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        n, p = self.n_joints, self._p
        p[2 * n:4 * n] = p[:2 * n]  # x(k-1)
        p[:n] = q
        p[n:2 * n] = qd
        p[4 * n:] = u_prev
        self.status, self.iterations, self.slack_used = STATUS_OK, 0, False
        if self.fast_path:
            margin = self._fast_solution(k)
            if margin > 0.0:  # no row active: no solver call (impc.fast_path)
                self.qp_skipped += 1
                torque = self.torque
                np.add(u_prev, self._fast_du, out=torque)
                if not margin > self.FAST_CLIP_FREE:  # (rounding only: (17c) holds strictly)
                    np.minimum(torque, self._upper_torque, out=torque)
                    np.maximum(torque, self._lower_torque, out=torque)
                return torque
        free = None
        if self._batch:
            self._fill_batch(k)
            free = self._unconstrained_feasible()
        for i, block in enumerate(self.blocks):  # one block (the paper's QP) or one per joint (split_joints)
            if free is not None and free[i]:
                self._du[i] = self._free_du[i, 0, 0]
                self.qp_skipped += 1
                continue
            if not self._batch:
                self._fill_problem(k, block)
            self.qp_solves += 1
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

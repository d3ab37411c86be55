"""Pure math of the IMPC (Section III-B): condensing the incremental model (``sim.incremental``, eqs.
(11)-(14), re-exported here) over the horizon into the QP of OCP (18).

No I/O, no state. Notation: n joints, x = (q, qdot) in R^2n, X = (x(k), x(k-1)) in R^4n,
N the horizon, decision variables z = (du_0, ..., du_{N-1}, slacks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impc_bench.sim.incremental import prediction_model, reference_increment, stacked_state, weight_matrices

__all__ = ["CondensedQP", "build_condensed_qp", "condense", "prediction_model", "reference_increment", "stacked_state",
           "weight_matrices"]


def condense(a: np.ndarray, b: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Phi, Gamma with stacked X_{k+i|k} = Phi X(k) + Gamma du, i = 0..N-1, eq. (16).

    Phi is (N*4n x 4n), Gamma is (N*4n x N*n); block row 0 is X(k) itself (Gamma row zero).
    """
    nx, nu = b.shape
    phi = np.zeros((horizon * nx, nx))
    gamma = np.zeros((horizon * nx, horizon * nu))
    power = np.eye(nx)
    for i in range(horizon):
        phi[i * nx:(i + 1) * nx] = power
        if i > 0:
            # X_i = A X_{i-1} + B du_{i-1}
            gamma[i * nx:(i + 1) * nx] = a @ gamma[(i - 1) * nx:i * nx]
            gamma[i * nx:(i + 1) * nx, (i - 1) * nu:i * nu] = b
        power = a @ power
    return phi, gamma


@dataclass(frozen=True)
class CondensedQP:
    """The QP of OCP (18), built once per episode; per step only p = (X(k), u(k-1)) changes.

        min_z 1/2 z' H z + (G p + g_ref[k])' z   s.t.  lower0 + L p <= C z <= upper0 + U p,
                                                      z_lower <= z <= z_upper

    Every row of C has unit norm (bounds scaled alike): the position rows' du coefficients are
    ~gbar ts^2 ~ 1e-5, which without scaling made ProxQP report false infeasibility.
    """

    horizon: int
    n: int
    n_slack: int
    hessian: np.ndarray
    linear_map: np.ndarray  # G: (nz x 5n), times p = (X, u_prev)
    constraint: np.ndarray  # C: (m x nz)
    lower0: np.ndarray
    lower_map: np.ndarray
    upper0: np.ndarray
    upper_map: np.ndarray
    z_lower: np.ndarray
    z_upper: np.ndarray
    # pieces for the per-episode reference term
    gamma_q: np.ndarray  # Gamma' Qbar, (N n x N 4n)
    r_weight: np.ndarray  # R (n x n)
    n_input_rows: int
    slack_linear: float

    @property
    def n_variables(self) -> int:
        return self.horizon * self.n + self.n_slack

    def reference_linear_terms(self, x_ref_stacked: np.ndarray, du_ref: np.ndarray) -> np.ndarray:
        """g_ref[k] = -2 (Gamma' Qbar Xref_k + R du_ref_k) for every step k, shape (K, nz).

        ``x_ref_stacked[j]`` is X_ref(j) and ``du_ref[j]`` is du_ref(j), for j = 0..K+N-1.
        Loops over the horizon once per episode (not per step) to keep memory at K x nz.
        """
        n, horizon = self.n, self.horizon
        nx = 4 * n
        k_steps = x_ref_stacked.shape[0] - horizon + 1
        out = np.zeros((k_steps, self.n_variables))
        out[:, horizon * n:] = self.slack_linear  # exact-penalty weight on the slacks
        du_part = out[:, :horizon * n]
        for i in range(horizon):
            block = self.gamma_q[:, i * nx:(i + 1) * nx]  # (N n x 4n)
            du_part -= 2.0 * x_ref_stacked[i:i + k_steps] @ block.T
            du_part[:, i * n:(i + 1) * n] -= 2.0 * du_ref[i:i + k_steps] @ self.r_weight.T
        return out



def build_condensed_qp(gbar, ts: float, horizon: int, q_weights, r_weights, position_limit,
                       velocity_limit, torque_limit, state_constraints: bool = True,
                       slack_linear: float = 1e5, slack_quadratic: float = 10.0) -> CondensedQP:
    """Condense OCP (17)-(18) into a dense QP with soft state and hard input constraints.

    The limits are one number for every joint or one per joint (symmetric, eqs. (17c), (17d))."""
    gbar = np.asarray(gbar, float)
    n = len(gbar)
    position_limit, velocity_limit, torque_limit = (
        np.broadcast_to(np.asarray(v, float), (n,)) for v in (position_limit, velocity_limit, torque_limit))
    nx, nu = 4 * n, n
    a, b = prediction_model(gbar, ts)
    phi, gamma = condense(a, b, horizon)
    q, r = weight_matrices(q_weights, r_weights, n)
    q_bar = np.kron(np.eye(horizon), q)
    r_bar = np.kron(np.eye(horizon), r)
    n_du = horizon * nu
    n_slack = 2 * n if (state_constraints and horizon > 1) else 0
    nz = n_du + n_slack
    np_ = nx + nu  # parameter p = (X(k), u(k-1))

    gamma_q = gamma.T @ q_bar
    hessian = np.zeros((nz, nz))
    hessian[:n_du, :n_du] = 2.0 * (gamma_q @ gamma + r_bar)  # eq. (17a) condensed
    hessian[n_du:, n_du:] = 2.0 * slack_quadratic * np.eye(n_slack)
    hessian = 0.5 * (hessian + hessian.T)
    linear_map = np.zeros((nz, np_))
    linear_map[:n_du, :nx] = 2.0 * gamma_q @ phi

    # eq. (17c): u(k) + sum_{m<=i} du_m within +-tau_max (hard)
    cumulative = np.kron(np.tril(np.ones((horizon, horizon))), np.eye(nu))
    input_rows = np.hstack([cumulative, np.zeros((n_du, n_slack))])
    input_scale = 1.0 / np.linalg.norm(input_rows, axis=1)
    tile = np.kron(np.ones((horizon, 1)), np.eye(nu))  # u_prev repeated over the horizon
    input_map = np.zeros((n_du, np_))
    input_map[:, nx:] = -tile
    rows = [input_rows * input_scale[:, None]]
    torque_rows = np.tile(torque_limit, horizon)  # row i * n + j bounds joint j
    lower0 = [-torque_rows * input_scale]
    upper0 = [torque_rows * input_scale]
    lower_map = [input_map * input_scale[:, None]]
    upper_map = [input_map * input_scale[:, None]]

    if n_slack:
        # eq. (17d), soft: x_{k+i|k} for i = 1..N-1 (i = 0 is measured; the x(k-1) half of X
        # repeats earlier rows). Two one-sided rows per bound, one slack per joint and signal.
        select = np.concatenate([np.arange(i * nx, i * nx + 2 * n) for i in range(1, horizon)])
        gamma_s, phi_s = gamma[select], phi[select]
        limit = np.tile(np.concatenate([position_limit, velocity_limit]), horizon - 1)
        slack_cols = np.tile(np.eye(2 * n), (horizon - 1, 1))
        for sign in (1.0, -1.0):
            # sign * (Phi_s X + Gamma_s du) - s <= limit
            block = np.hstack([sign * gamma_s, -slack_cols])
            scale = 1.0 / np.linalg.norm(block, axis=1)
            rows.append(block * scale[:, None])
            lower0.append(np.full(len(scale), -np.inf))
            upper0.append(limit * scale)
            state_map = np.zeros((len(scale), np_))
            state_map[:, :nx] = -sign * phi_s * scale[:, None]
            lower_map.append(np.zeros_like(state_map))
            upper_map.append(state_map)

    z_lower = np.full(nz, -np.inf)
    z_lower[n_du:] = 0.0
    return CondensedQP(
        horizon=horizon, n=n, n_slack=n_slack, hessian=hessian, linear_map=linear_map,
        constraint=np.vstack(rows), lower0=np.concatenate(lower0), lower_map=np.vstack(lower_map),
        upper0=np.concatenate(upper0), upper_map=np.vstack(upper_map), z_lower=z_lower,
        z_upper=np.full(nz, np.inf), gamma_q=gamma_q, r_weight=r, n_input_rows=n_du, slack_linear=float(slack_linear),
    )

"""The TDE-based incremental model of the arm (Section III-B, eqs. (10)-(14)): the prediction model
(A, B), the stacked state X(k), the reference increment du_ref of eq. (14) and the weights Q, R.

Shared by the score (J of eq. (39), ``sim.metrics``) and by IMPC (``controllers.impc_math`` condenses
it into OCP (18)). Pure functions, no state.
"""

from __future__ import annotations

import numpy as np


def prediction_model(gbar: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """A (4n x 4n) and B (4n x n) of the nominal incremental system, eqs. (11)-(13)."""
    n = len(gbar)
    eye, zero = np.eye(n), np.zeros((n, n))
    a1 = np.block([[eye, ts * eye], [zero, 2.0 * eye]])  # eq. (11)
    a2 = np.block([[zero, zero], [zero, -eye]])
    a = np.block([[a1, a2], [np.eye(2 * n), np.zeros((2 * n, 2 * n))]])  # eq. (12)
    b = np.zeros((4 * n, n))
    b[n:2 * n] = np.diag(gbar) * ts
    return a, b


def stacked_state(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """X(k) = (q(k), qdot(k), q(k-1), qdot(k-1)) for k = 1..K-1 from (K, n) sequences: (K-1, 4n)."""
    return np.hstack([q[1:], qd[1:], q[:-1], qd[:-1]])


def reference_increment(gbar: np.ndarray, ts: float, qd_ref: np.ndarray) -> np.ndarray:
    """du_ref(k) = B^+ (X_ref(k+1) - A X_ref(k)), eq. (14), for a (K, n) velocity reference.

    B^+ = (B^T B)^-1 B^T picks the velocity rows of X_ref(k+1) - A X_ref(k), so
    du_ref(k) = (qdot_ref(k+1) - 2 qdot_ref(k) + qdot_ref(k-1)) / (gbar ts). Row j of the
    result belongs to k = j + 1 (it needs k-1 and k+1): shape (K-2, n).
    """
    second_difference = qd_ref[2:] - 2.0 * qd_ref[1:-1] + qd_ref[:-2]
    return second_difference / (np.asarray(gbar) * ts)


def weight_matrices(q_weights, r_weights, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Q = diag(w_q I, w_qd I, w_qprev I, w_qdprev I) and R = diag(r), Section V-A."""
    q = np.diag(np.repeat(np.asarray(q_weights, float), n))
    r = np.diag(np.asarray(r_weights, float))
    return q, r

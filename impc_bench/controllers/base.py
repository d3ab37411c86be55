"""The controller interface every controller implements (TDC, TSMC, IMPC).

A controller never touches MuJoCo: it sees the measured (quantised) joint positions, their
backward-difference velocities, the torque applied over the previous period and the
reference table, and returns the torque to hold over the next period.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from impc_bench.config import LimitsConfig
from impc_bench.reference import ReferenceTable

# Per-step status codes recorded in timeseries.csv
STATUS_OK = 0
STATUS_FALLBACK = 1  # the solver failed or did not converge: previous torque held (delta u = 0)


class Controller(ABC):
    name: ClassVar[str]
    #: how many reference samples beyond the current step the controller reads
    lookahead: int = 1

    def __init__(self, params: Any, ts: float, horizon: int, limits: LimitsConfig, n_joints: int = 3) -> None:
        self.params = params
        self.ts = ts
        self.horizon = horizon
        self.limits = limits
        self.n_joints = n_joints
        self.torque = np.zeros(n_joints)  # output buffer, reused every step
        # per-step information, read by the runner after each call of ``step``
        self.status = STATUS_OK
        self.iterations = 0
        self.slack_used = False

    @abstractmethod
    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        """Prepare an episode: everything that can be built once is built here."""

    @abstractmethod
    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Torque for step k from measured q(k), qdot(k) and the torque u(k-1) applied last period."""


class TimeDelayBase(Controller):
    """Shared TDE part of TDC and TSMC: the acceleration estimate from the measured signals."""

    def __init__(self, params: Any, ts: float, horizon: int, limits: LimitsConfig, n_joints: int = 3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        self.inertia_estimate = 1.0 / np.asarray(params.gbar, float)  # gbar^-1, the "M bar" of TDC
        self.kp = float(params.kp)
        self.kd = float(params.kd)
        self._qd_prev = np.zeros(n_joints)
        self._e = np.zeros(n_joints)
        self._ed = np.zeros(n_joints)
        self._acc = np.zeros(n_joints)

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        self.reference = reference
        self._qd_prev[:] = 0.0  # at rest before t = 0

    def _errors_and_tde(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Sets e, edot and returns the TDE part u(k-1) - gbar^-1 qddot_hat(k-1) in ``torque``."""
        i = k + ReferenceTable.OFFSET
        ref = self.reference
        np.subtract(ref.q[i], q, out=self._e)
        np.subtract(ref.qd[i], qd, out=self._ed)
        # qddot_hat(k-1): double backward difference of the measured positions
        np.subtract(qd, self._qd_prev, out=self._acc)
        self._acc /= self.ts
        self._qd_prev[:] = qd
        np.multiply(self.inertia_estimate, self._acc, out=self.torque)
        np.subtract(u_prev, self.torque, out=self.torque)
        # desired acceleration qddot_ref + kD edot + kP e, accumulated in _acc
        np.multiply(self._ed, self.kd, out=self._acc)
        self._acc += self.kp * self._e
        self._acc += ref.qdd[i]
        return self._acc

"""Time-delay control (paper ref. [36]), discrete form."""

from __future__ import annotations

import numpy as np

from impc_bench.controllers.base import TimeDelayBase


class TDC(TimeDelayBase):
    """tau(k) = tau(k-1) - gbar^-1 qddot_hat(k-1) + gbar^-1 (qddot_ref(k) + kD edot(k) + kP e(k)).

    e = q_ref - q from the measured positions; qddot_hat(k-1) is the double backward difference
    of the measured positions, (qdot(k) - qdot(k-1)) / ts. Unconstrained, as in the paper; only
    the actuator's hardware limit (applied by the runner) bounds its torque. The arithmetic is in
    ``TimeDelayBase._tdc_torque``.
    """

    name = "tdc"

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        return self._tdc_torque(k, q, qd, u_prev)

"""Time-delay control (paper ref. [36]), discrete form."""

from __future__ import annotations

from typing import Any

import numpy as np

from impc_bench.controllers.base import Controller, TimeDelayBase, tdc_law
from impc_bench.sim.reference import ReferenceTable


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

    @classmethod
    def batch_stepper(cls, controllers: list[Controller]) -> Any:
        """TDC over B episodes at once (sim/batch.py) when every instance is a plain TDC (a subclass with its
        own step is looped over) with reference tables of one shape; None otherwise."""
        if any(type(c).step is not TDC.step or not isinstance(c, TDC) for c in controllers):
            return None
        if len({c._reference_term.shape for c in controllers}) != 1:
            return None
        return _TDCBatch(controllers)


class _TDCBatch:
    """TDC's state over B episodes, stacked (rows in the order of the instances)."""

    def __init__(self, controllers: list[Any]) -> None:
        self.w_q = np.stack([c._w_q for c in controllers])
        self.w_qd = np.stack([c._w_qd for c in controllers])
        self.w_prev = np.stack([c._w_prev for c in controllers])
        self.qd_prev = np.stack([c._qd_prev for c in controllers])
        self.reference_term = np.stack([c._reference_term for c in controllers], axis=1)  # (rows, B, n)
        self.out = np.zeros_like(self.w_q)
        self.scratch = np.zeros_like(self.w_q)

    def step(self, row: int, rows: np.ndarray | None, active: np.ndarray, q: np.ndarray, qd: np.ndarray,
             u_prev: np.ndarray) -> np.ndarray:
        """Torques (len(active), n) of the active episodes at table row ``row`` (``rows``: one row per active
        episode, when their tables wrap differently)."""
        every = len(active) == self.w_q.shape[0]
        # rows: one table row per active episode (len(active)), so it pairs with the active columns
        term = (self.reference_term[row + ReferenceTable.OFFSET, slice(None) if every else active] if rows is None
                else self.reference_term[rows + ReferenceTable.OFFSET, active])
        if every:
            return tdc_law(self.w_q, self.w_qd, self.w_prev, q, qd, self.qd_prev, term, u_prev, self.out,
                           self.scratch)
        out = np.zeros((len(active), self.w_q.shape[1]))
        prev = self.qd_prev[active]
        tdc_law(self.w_q[active], self.w_qd[active], self.w_prev[active], q, qd, prev, term, u_prev, out,
                np.zeros_like(out))
        self.qd_prev[active] = prev
        return out

"""TDC combined with adaptive sliding-mode control ("TSMC", paper ref. [40]).

The paper gives only the parameters eps = [0.002, 0.001, 0.001], alpha = 50 and phi = 2.5e4.
Ref. [40] is most likely Baek, Jin, Han, "A new adaptive sliding-mode control scheme for
application to robot manipulators", IEEE TIE 2016 (DOI 10.1109/TIE.2016.2522386): TDE +
pole placement + a switching term whose gain adapts fast outside a small vicinity eps of the
sliding manifold. We could read only its abstract, not its equations, so both laws below are
inferred and ``tsmc.law`` selects one:

    s = edot + kD e + kP integral(e)                    (integral sliding variable, s(0) = 0)
    tau(k) = tau(k-1) - gbar^-1 qddot_hat(k-1) + gbar^-1 (qddot_ref + kD edot + kP e + K o sat(s / eps))

    constant_decay (default; what this benchmark always ran, the structure common to TDE-ASMC
    papers; the paper's numbers fit it: phi * eps ~ alpha, the rise rate at the band edge equals
    the decay rate inside):
        K_i' = phi |s_i|      if |s_i| > eps_i
        K_i' = -alpha         otherwise
    inverse_decay (Baek et al. 2016 as their abstract describes it: "inside an arbitrarily small
    vicinity of the sliding manifold the derivatives of the adaptive gains are inversely
    proportional to the sliding variables"; we take the sign that makes the gain fall there,
    which is what gives the abstract's "chattering reduction near the manifold", and the same
    rise outside as above):
        K_i' = phi |s_i|                       if |s_i| > eps_i
        K_i' = -alpha / max(|s_i|, S_MIN)      otherwise

Both: forward Euler at ts, K >= 0, and K <= tsmc.gain_max when that is set (an optional
ceiling; null = none). With inverse_decay, alpha has units of K times |s| per second, not K per
second, so the paper's alpha = 50 is not the same setting under both laws.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from impc_bench.controllers.base import TimeDelayBase, tdc_law
from impc_bench.sim.reference import ReferenceTable
from impc_bench.util.arrays import as_floats

#: floor of |s| in inverse_decay's -alpha/|s| (avoids the division by zero exactly on the manifold)
S_MIN = 1e-9


class TSMC(TimeDelayBase):
    name = "tsmc"

    def __init__(self, params, ts, horizon, limits, n_joints=3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        self.epsilon = as_floats(params.epsilon)
        self.alpha = float(params.alpha)
        self.phi = float(params.phi)
        self.law = str(params.law)
        self.gain_max = math.inf if params.gain_max is None else float(params.gain_max)
        # The sliding part works on three scalars per step: plain Python floats cost far less
        # than numpy calls there, so its state lives in lists.
        self._gain = [0.0] * n_joints  # K, one per joint
        self._integral = [0.0] * n_joints  # integral(e)
        self._switching = np.zeros(n_joints)
        self._constants = list(zip(self.epsilon.tolist(), self.inertia_estimate.tolist()))
        self._reference_rows: list[list[float]] = []

    @property
    def gain(self) -> np.ndarray:
        """The adaptive gains K (a copy)."""
        return np.array(self._gain)

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        super().reset(reference, q0)
        self._gain = [0.0] * self.n_joints
        self._integral = [0.0] * self.n_joints
        self._reference_rows = np.hstack([reference.q, reference.qd]).tolist()

    @classmethod
    def batch_stepper(cls, controllers: list[Any]) -> Any:
        """TSMC over B episodes at once (sim/batch.py) when every instance is a plain TSMC of one law with
        reference tables of one shape; None otherwise (the engine then loops over the instances)."""
        if any(type(c).step is not TSMC.step or not isinstance(c, TSMC) for c in controllers):
            return None
        if len({c._reference_term.shape for c in controllers}) != 1 or len({c.law for c in controllers}) != 1:
            return None
        return _TSMCBatch(controllers)

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        torque = self._tdc_torque(k, q, qd, u_prev)
        n, ts, kp, kd = self.n_joints, self.ts, self.kp, self.kd
        ref = self._reference_rows[k + ReferenceTable.OFFSET]  # (q_ref, qd_ref)
        q_list, qd_list = q.tolist(), qd.tolist()
        gain, integral, switching = self._gain, self._integral, self._switching
        inverse = self.law == "inverse_decay"
        for j, (eps, inverse_gbar) in enumerate(self._constants):
            e = ref[j] - q_list[j]
            integral[j] += e * ts
            s = (ref[n + j] - qd_list[j]) + kd * e + kp * integral[j]
            size = abs(s)
            if size > eps:
                rate = self.phi * size  # outside the band: fast rise
            elif inverse:
                rate = -self.alpha / max(size, S_MIN)  # inside: decay inversely proportional to |s|
            else:
                rate = -self.alpha  # inside: constant decay
            gain[j] = min(max(gain[j] + ts * rate, 0.0), self.gain_max)
            switching[j] = inverse_gbar * gain[j] * min(max(s / eps, -1.0), 1.0)  # gbar^-1 K sat(s / eps)
        torque += switching
        return torque


class _TSMCBatch:
    """TSMC's state over B episodes, stacked (rows in the order of the instances). The same operations as
    ``TSMC.step`` on float64 in the same order, elementwise, so each episode's numbers are its own step's bit
    for bit (IEEE arithmetic is the same on a Python float and a numpy float64)."""

    def __init__(self, controllers: list[Any]) -> None:
        def stack(name: str) -> np.ndarray:
            return np.stack([np.asarray(getattr(c, name), float) for c in controllers])

        self.w_q, self.w_qd, self.w_prev, self.qd_prev = (stack(name) for name in ("_w_q", "_w_qd", "_w_prev",
                                                                                   "_qd_prev"))
        self.reference_term = np.stack([c._reference_term for c in controllers], axis=1)  # (rows, B, n)
        self.reference = np.stack([np.asarray(c._reference_rows) for c in controllers], axis=1)  # (rows, B, 2n)
        self.gain, self.integral = stack("_gain"), stack("_integral")
        self.epsilon = stack("epsilon")
        self.inverse_gbar = stack("inertia_estimate")
        self.ts = np.array([[c.ts] for c in controllers])
        self.kp = np.array([[c.kp] for c in controllers])
        self.kd = np.array([[c.kd] for c in controllers])
        self.phi = np.array([[c.phi] for c in controllers])
        self.alpha = np.array([[c.alpha] for c in controllers])
        self.gain_max = np.array([[c.gain_max] for c in controllers])
        self.inverse = controllers[0].law == "inverse_decay"
        self.n = controllers[0].n_joints
        self.out = np.zeros_like(self.w_q)
        self.scratch = np.zeros_like(self.w_q)

    def step(self, row: int, rows: np.ndarray | None, active: np.ndarray, q: np.ndarray, qd: np.ndarray,
             u_prev: np.ndarray) -> np.ndarray:
        """Torques (len(active), n) of the active episodes at table row ``row`` (``rows``: one per active episode)."""
        every = len(active) == self.w_q.shape[0]
        sel = slice(None) if every else active
        at = row + ReferenceTable.OFFSET if rows is None else rows + ReferenceTable.OFFSET
        columns = sel if rows is None else active
        term = self.reference_term[at, columns]
        reference = self.reference[at, columns]
        if every:
            torque = tdc_law(self.w_q, self.w_qd, self.w_prev, q, qd, self.qd_prev, term, u_prev, self.out,
                             self.scratch)
        else:
            torque, prev = np.zeros((len(active), self.n)), self.qd_prev[active]
            tdc_law(self.w_q[active], self.w_qd[active], self.w_prev[active], q, qd, prev, term, u_prev, torque,
                    np.zeros_like(torque))
            self.qd_prev[active] = prev
        n, ts, kd, kp = self.n, self.ts[sel], self.kd[sel], self.kp[sel]
        e = reference[:, :n] - q
        integral = self.integral[sel] + e * ts
        s = ((reference[:, n:] - qd) + kd * e) + kp * integral
        size = np.abs(s)
        eps = self.epsilon[sel]
        if self.inverse:
            inside = -self.alpha[sel] / np.maximum(size, S_MIN)
        else:
            inside = np.broadcast_to(-self.alpha[sel], size.shape)
        rate = np.where(size > eps, self.phi[sel] * size, inside)
        gain = np.minimum(np.maximum(self.gain[sel] + ts * rate, 0.0), self.gain_max[sel])
        torque += (self.inverse_gbar[sel] * gain) * np.minimum(np.maximum(s / eps, -1.0), 1.0)
        self.integral[sel] = integral
        self.gain[sel] = gain
        return torque

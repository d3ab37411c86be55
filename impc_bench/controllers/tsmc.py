"""TDC combined with adaptive sliding-mode control ("TSMC", paper ref. [40]).

Which law: the paper gives only the parameters eps = [0.002, 0.001, 0.001], alpha = 50 and
phi = 2.5e4. Ref. [40] is most likely Baek, Jin, Han, "A new adaptive sliding-mode control scheme
for application to robot manipulators", IEEE TIE 2016: TDE + pole placement + a switching term
whose gain adapts fast outside a small vicinity eps of the sliding manifold and decays inside
it. We could not consult its exact adaptive law, so we implement the structure common to that
literature (inferred; the parameters fit it: phi * eps ~ alpha, so the gain's rise rate at the
band edge matches its decay rate inside):

    s = edot + kD e + kP integral(e)                    (integral sliding variable, s(0) = 0)
    tau(k) = tau(k-1) - gbar^-1 qddot_hat(k-1) + gbar^-1 (qddot_ref + kD edot + kP e + K o sat(s / eps))
    K_i' = phi |s_i|   if |s_i| > eps_i,   K_i' = -alpha   otherwise,   K_i >= 0   (forward Euler)
"""

from __future__ import annotations

import numpy as np

from impc_bench.controllers.base import TimeDelayBase
from impc_bench.reference import ReferenceTable


class TSMC(TimeDelayBase):
    name = "tsmc"

    def __init__(self, params, ts, horizon, limits, n_joints=3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        self.epsilon = np.asarray(params.epsilon, float)
        self.alpha = float(params.alpha)
        self.phi = float(params.phi)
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

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        torque = self._tdc_torque(k, q, qd, u_prev)
        n, ts, kp, kd = self.n_joints, self.ts, self.kp, self.kd
        ref = self._reference_rows[k + ReferenceTable.OFFSET]  # (q_ref, qd_ref)
        q_list, qd_list = q.tolist(), qd.tolist()
        gain, integral, switching = self._gain, self._integral, self._switching
        for j, (eps, inverse_gbar) in enumerate(self._constants):
            e = ref[j] - q_list[j]
            integral[j] += e * ts
            s = (ref[n + j] - qd_list[j]) + kd * e + kp * integral[j]
            # K' = phi |s| outside the band |s| > eps, -alpha inside it; K >= 0 (forward Euler)
            gain[j] = max(gain[j] + ts * (self.phi * abs(s) if abs(s) > eps else -self.alpha), 0.0)
            switching[j] = inverse_gbar * gain[j] * min(max(s / eps, -1.0), 1.0)  # gbar^-1 K sat(s / eps)
        torque += switching
        return torque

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
        self.gain = np.zeros(n_joints)
        self._integral = np.zeros(n_joints)
        self._s = np.zeros(n_joints)
        self._abs_s = np.zeros(n_joints)
        self._rate = np.zeros(n_joints)
        self._inside = np.zeros(n_joints, dtype=bool)

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        super().reset(reference, q0)
        self.gain[:] = 0.0
        self._integral[:] = 0.0

    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        desired = self._errors_and_tde(k, q, qd, u_prev)
        self._integral += self._e * self.ts
        np.multiply(self._e, self.kd, out=self._s)
        self._s += self._ed
        self._s += self.kp * self._integral
        np.abs(self._s, out=self._abs_s)
        np.less_equal(self._abs_s, self.epsilon, out=self._inside)
        np.multiply(self._abs_s, self.phi, out=self._rate)  # rises as phi |s| outside the band...
        np.copyto(self._rate, -self.alpha, where=self._inside)  # ...and decays at alpha inside it
        self.gain += self.ts * self._rate
        np.maximum(self.gain, 0.0, out=self.gain)
        # K o sat(s / eps), reusing _s as the buffer
        self._s /= self.epsilon
        np.clip(self._s, -1.0, 1.0, out=self._s)
        self._s *= self.gain
        desired += self._s
        desired *= self.inertia_estimate
        self.torque += desired
        return self.torque

"""DAQP (dual active-set) used natively: one persistent ``daqp.Model``, hot-started each step
from the previous step's working set."""

from __future__ import annotations

import daqp
import numpy as np

from impc_bench.qp.base import QPBackend


class DAQPBackend(QPBackend):
    name = "daqp"

    def _bound_buffers(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        # DAQP takes simple bounds first, then the general rows, in one array per side: the
        # general-row buffers are views into those arrays, so nothing is copied per step.
        nz = self.hessian.shape[0]
        self._upper_all = np.concatenate([self.z_upper, np.full(m, np.inf)])
        self._lower_all = np.concatenate([self.z_lower, np.full(m, -np.inf)])
        self._model = daqp.Model()
        self._ready = False
        return self._lower_all[nz:], self._upper_all[nz:]

    def _solve(self):
        if not self._ready:
            sense = np.zeros(len(self._upper_all), dtype=np.int32)
            flag, _ = self._model.setup(self.hessian, self.g, self.constraint, self._upper_all, self._lower_all,
                                        sense)
            if flag < 0:
                raise RuntimeError(f"DAQP setup failed with exit flag {flag}")
            settings = self._model.settings
            settings.update({"primal_tol": max(self.tolerance, 1e-12), "iter_limit": self.max_iterations})
            self._model.settings = settings
            self._ready = True
        else:
            self._model.update(f=self.g, bupper=self._upper_all, blower=self._lower_all)
        z, _, flag, info = self._model.solve()
        return z, flag == 1, int(info["iterations"])

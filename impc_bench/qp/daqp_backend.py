"""DAQP (dual active-set) used natively: one persistent ``daqp.Model``, hot-started each step."""

from __future__ import annotations

import daqp
import numpy as np

from impc_bench.qp.base import QPBackend

DAQP_INF = 1e30  # DAQP's own infinity


class DAQPBackend(QPBackend):
    name = "daqp"

    def __init__(self, hessian, constraint, z_lower, z_upper, tolerance=1e-8, max_iterations=1000) -> None:
        super().__init__(hessian, constraint, z_lower, z_upper, tolerance, max_iterations)
        nz = hessian.shape[0]
        self._nz = nz
        # simple bounds first, then the general rows (DAQP's convention)
        self._upper = np.concatenate([np.clip(z_upper, -DAQP_INF, DAQP_INF), np.zeros(constraint.shape[0])])
        self._lower = np.concatenate([np.clip(z_lower, -DAQP_INF, DAQP_INF), np.zeros(constraint.shape[0])])
        self._model = daqp.Model()
        self._ready = False
        self._settings = {"primal_tol": max(tolerance, 1e-12), "iter_limit": max_iterations}

    def _fill(self, lower, upper) -> None:
        nz = self._nz
        np.clip(upper, -DAQP_INF, DAQP_INF, out=self._upper[nz:])
        np.clip(lower, -DAQP_INF, DAQP_INF, out=self._lower[nz:])

    def solve(self, g, lower, upper):
        self._fill(lower, upper)
        if not self._ready:
            sense = np.zeros(len(self._upper), dtype=np.int32)
            flag, _ = self._model.setup(self.hessian, g, self.constraint, self._upper, self._lower, sense)
            if flag < 0:
                raise RuntimeError(f"DAQP setup failed with exit flag {flag}")
            settings = self._model.settings
            settings.update(self._settings)
            self._model.settings = settings
            self._ready = True
        else:
            self._model.update(f=g, bupper=self._upper, blower=self._lower)
        z, _, flag, info = self._model.solve()
        return z, flag == 1, int(info["iterations"])

"""Any solver qpsolvers knows (osqp, quadprog, clarabel, ...), called through ``solve_qp``.

The generic path for comparison: it rebuilds the one-sided form and calls qpsolvers every step,
so it is several times slower than the native persistent backends.
"""

from __future__ import annotations

import numpy as np
import qpsolvers

from impc_bench.qp.base import SETTINGS_SOLVERS, QPBackend


class QPSolversBackend(QPBackend):
    def __init__(self, hessian, constraint, z_lower, z_upper, tolerance=1e-10, max_iterations=1000,
                 storage=None, solver: str = "quadprog") -> None:
        super().__init__(hessian, constraint, z_lower, z_upper, tolerance, max_iterations, storage)
        self.name = solver
        self.solver = solver
        self._g_matrix = np.vstack([constraint, -constraint])
        self._lb = np.where(np.isfinite(z_lower), z_lower, -np.inf)
        self._ub = np.where(np.isfinite(z_upper), z_upper, np.inf)
        # each solver's own name for its tolerance and iteration limit
        settings = {
            "daqp": {"primal_tol": tolerance, "iter_limit": max_iterations},
            "osqp": {"eps_abs": tolerance, "eps_rel": 0.0, "max_iter": max_iterations, "polish": True},
            "proxqp": {"eps_abs": tolerance, "eps_rel": 0.0, "max_iter": max_iterations},
            "scs": {"eps_abs": tolerance, "eps_rel": 0.0, "max_iters": max_iterations},
            "clarabel": {"tol_feas": tolerance, "tol_gap_abs": tolerance, "max_iter": max_iterations},
        }
        assert set(settings) == set(SETTINGS_SOLVERS)  # (what the configuration check says reads them)
        self._kwargs = settings.get(solver, {})

    def _solve(self):
        g, lower, upper = self.g, self.lower, self.upper
        h = np.concatenate([upper, -lower])
        finite = np.isfinite(h)
        lb = self._lb if np.isfinite(self._lb).any() else None
        ub = self._ub if np.isfinite(self._ub).any() else None
        try:
            z = qpsolvers.solve_qp(self.hessian, g, self._g_matrix[finite], h[finite], lb=lb, ub=ub,
                                   solver=self.solver, **self._kwargs)
        except Exception:  # a solver's own error is a failed step, handled by the controller's fallback
            z = None
        if z is None or not np.all(np.isfinite(z)):
            return np.zeros(self.hessian.shape[0]), False, 0
        return z, True, 0

"""The QP backend interface (one module per solver, one registry, like qpsolvers' solve_qp).

A backend is built once per episode with the fixed data (Hessian, constraint matrix, variable
bounds) and then solved once per control step with a new linear term and constraint bounds:

    min 1/2 z' H z + g' z   s.t.  lower <= C z <= upper,  z_lower <= z <= z_upper

The per-step data live in the backend's own buffers ``g``, ``lower`` and ``upper``: the
controller writes into them in place (no copies in the 1 kHz loop) and calls ``solve()``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class QPBackend(ABC):
    name: str = ""

    def __init__(self, hessian: np.ndarray, constraint: np.ndarray, z_lower: np.ndarray, z_upper: np.ndarray,
                 tolerance: float = 1e-10, max_iterations: int = 1000) -> None:
        self.hessian = hessian
        self.constraint = constraint
        self.z_lower = z_lower
        self.z_upper = z_upper
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.g = np.zeros(hessian.shape[0])
        self.lower, self.upper = self._bound_buffers(constraint.shape[0])

    def _bound_buffers(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        return np.full(m, -np.inf), np.full(m, np.inf)

    def solve(self, g: np.ndarray | None = None, lower: np.ndarray | None = None,
              upper: np.ndarray | None = None) -> tuple[np.ndarray, bool, int]:
        """(z, converged, iterations) for the data in the buffers (arguments, if given, are copied in
        first). ``z`` may be a buffer the backend reuses."""
        if g is not None:
            self.g[:] = g
        if lower is not None:
            self.lower[:] = lower
        if upper is not None:
            self.upper[:] = upper
        return self._solve()

    @abstractmethod
    def _solve(self) -> tuple[np.ndarray, bool, int]:
        ...

"""The QP backend interface (one module per solver, one registry, like qpsolvers' solve_qp).

A backend is built once per episode with the fixed data (Hessian, constraint matrix, variable
bounds) and then called once per control step with the new linear term and constraint bounds:

    min 1/2 z' H z + g' z   s.t.  lower <= C z <= upper,  z_lower <= z <= z_upper
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class QPBackend(ABC):
    name: str = ""

    def __init__(self, hessian: np.ndarray, constraint: np.ndarray, z_lower: np.ndarray, z_upper: np.ndarray,
                 tolerance: float = 1e-8, max_iterations: int = 1000) -> None:
        self.hessian = hessian
        self.constraint = constraint
        self.z_lower = z_lower
        self.z_upper = z_upper
        self.tolerance = tolerance
        self.max_iterations = max_iterations

    @abstractmethod
    def solve(self, g: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, bool, int]:
        """(z, converged, iterations). ``z`` may be a buffer the backend reuses."""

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

#: the qpsolvers solvers qpsolvers_backend.py passes a tolerance and an iteration limit (their own names for them)
SETTINGS_SOLVERS = ("daqp", "osqp", "proxqp", "scs", "clarabel")


class QPBackend(ABC):
    name: str = ""
    #: True where the solver takes the simple bounds first and the general rows after them in one
    #: array per side (DAQP): ``lower`` / ``upper`` are then views of those arrays past the prefix.
    simple_bounds_first: bool = False

    def __init__(self, hessian: np.ndarray, constraint: np.ndarray, z_lower: np.ndarray, z_upper: np.ndarray,
                 tolerance: float = 1e-10, max_iterations: int = 1000,
                 storage: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> None:
        """``storage``: optional caller-owned (g, lower, upper) buffers to use in place (IMPC's
        split_joints fills every joint's QP with one batched product); their lengths are
        ``storage_sizes``."""
        self.hessian = hessian
        self.constraint = constraint
        self.z_lower = z_lower
        self.z_upper = z_upper
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        sizes = self.storage_sizes(hessian.shape[0], constraint.shape[0])
        if storage is None:
            storage = (np.zeros(sizes[0]), np.full(sizes[1], -np.inf), np.full(sizes[2], np.inf))
        elif tuple(len(a) for a in storage) != sizes:
            raise ValueError(f"QP backend storage: expected lengths {sizes}, got {tuple(len(a) for a in storage)}")
        self.g, self._lower_all, self._upper_all = storage
        prefix = sizes[1] - constraint.shape[0]
        if prefix:
            self._lower_all[:prefix] = z_lower
            self._upper_all[:prefix] = z_upper
        self.lower, self.upper = self._lower_all[prefix:], self._upper_all[prefix:]

    @classmethod
    def storage_sizes(cls, nz: int, m: int) -> tuple[int, int, int]:
        """Lengths of the (g, lower, upper) buffers for nz variables and m general rows."""
        prefix = nz if cls.simple_bounds_first else 0
        return nz, prefix + m, prefix + m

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

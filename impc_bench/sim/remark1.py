"""Remark 1 on a model: where a diagonal gbar keeps the TDE's error map I - M^-1(q) gbar^-1 stable.

Remark 1 asks that every eigenvalue 1 - lambda_i(M^-1(q) gbar^-1) lie inside the unit circle, which a
large enough gbar always achieves. The benchmark uses this only as step 1 of the paper's gbar
procedure on arms other than the paper's ("start with a sufficiently large positive value ... to
guarantee stability", Section V-A): a start computed from the model instead of guessed. The
controllers never see the model.
"""

from __future__ import annotations

import numpy as np

from impc_bench.sim.reference import CosineReference
from impc_bench.sim.robot import Robot


def mass_matrices(robot: Robot | str, reference: CosineReference, samples: int = 40) -> np.ndarray:
    """M(q) of the nominal model of ``robot`` (a Robot, or its model file) at ``samples`` poses of one
    period of the reference, shape (samples, n, n)."""
    import mujoco

    model = (robot if isinstance(robot, Robot) else Robot.load(robot)).nominal  # read only
    data = mujoco.MjData(model)
    q, _, _ = reference.sample(np.linspace(0.0, reference.period, samples, endpoint=False))
    out = np.zeros((samples, model.nv, model.nv))
    for k, pose in enumerate(q):
        data.qpos[:] = pose
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, out[k])
    return out


def tde_spectral_radius(masses: np.ndarray, gbar: np.ndarray) -> float:
    """max over the poses of the spectral radius of I - M^-1(q) gbar^-1 (Remark 1: < 1)."""
    n = masses.shape[1]
    inverse_gbar = np.diag(1.0 / np.asarray(gbar, float))
    return max(float(np.abs(np.linalg.eigvals(np.eye(n) - np.linalg.solve(m, inverse_gbar))).max())
               for m in masses)


def remark1_gbar(masses: np.ndarray, factor: float = 0.9, max_steps: int = 200) -> tuple[np.ndarray, float, float]:
    """gbar_i = 1 / (beta M_ii(q_start)) for the largest beta = factor^k (k = 0, 1, ...) whose spectral
    radius over the poses is below 1; (gbar, beta, that radius). ``masses[0]`` is the start pose."""
    diagonal = np.diag(masses[0]).copy()
    beta = 1.0
    for _ in range(max_steps):
        gbar = 1.0 / (beta * diagonal)
        radius = tde_spectral_radius(masses, gbar)
        if radius < 1.0:
            return gbar, beta, radius
        beta *= factor
    raise ValueError("no gbar on the grid satisfies Remark 1")

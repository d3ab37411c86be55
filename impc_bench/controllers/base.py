"""The controller interface every controller implements (TDC, TSMC, IMPC).

A controller never touches MuJoCo: it sees the measured (quantised) joint positions, their
backward-difference velocities, the torque applied over the previous period and the
reference table, and returns the torque to hold over the next period.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from impc_bench.config import LimitsConfig
from impc_bench.sim.reference import ReferenceTable
from impc_bench.sim.status import STATUS_FALLBACK, STATUS_OK
from impc_bench.util.arrays import as_floats

__all__ = ["Controller", "PlantVariations", "TimeDelayBase", "error_gains", "STATUS_OK", "STATUS_FALLBACK"]


@dataclass(frozen=True)
class PlantVariations:
    """(For a controller with ``wants_robot``.) What the plant changed on the robot: the ``robot``
    settings and robot.randomize's drawn factors."""

    settings: Any  # payload_mass, mass_scale, friction_scale (the robot section)
    randomized: dict[str, Any] | None = None  # the plant's ``randomized`` (None: robot.randomize off)


class Controller(ABC):
    name: ClassVar[str]
    #: True: the constructor also takes ``robot=`` (the run's sim.robot.Robot, its nominal model) and
    #: ``plant_variations=`` (PlantVariations); docs/controllers.md
    wants_robot: ClassVar[bool] = False
    #: how many reference samples beyond the current step the controller reads
    lookahead: int = 1
    #: whether the prediction horizon N (``horizon``) changes what it does: False for the built-in TDC, TSMC and
    #: CTC, whose ``horizon=`` and Scenario 6's N variants are then refused, not ignored; a plugin is assumed
    #: to read it (its constructor is given it)
    reads_horizon: ClassVar[bool] = True

    def __init__(self, params: Any, ts: float, horizon: int, limits: LimitsConfig, n_joints: int = 3) -> None:
        self.params = params
        self.ts = ts
        self.horizon = horizon
        self.limits = limits
        self.n_joints = n_joints
        self.torque = np.zeros(n_joints)  # output buffer, reused every step
        # per-step information, read by the runner after each call of ``step``
        self.status = STATUS_OK
        self.iterations = 0
        self.slack_used = False

    @abstractmethod
    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        """Prepare an episode: everything that can be built once is built here."""

    @abstractmethod
    def step(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Torque for step k from measured q(k), qdot(k) and the torque u(k-1) applied last period."""

    @classmethod
    def batch_stepper(cls, controllers: list[Controller]) -> Any:
        """An object whose ``step(row, rows, active, q, qd, u_prev)`` steps these reset instances at once
        (the batch engine, sim/batch.py), or None: the engine then calls each instance's ``step`` in turn,
        so a plugin needs nothing to run batched. One that returns a stepper must give each episode the
        numbers its own ``step`` would, bit for bit."""
        return None


def error_gains(params: Any) -> tuple[float, float]:
    """(kP, kD) = (omega_n^2, 2 zeta omega_n) (Section V-A), unless ``kp`` / ``kd`` are set."""
    omega_n, zeta = float(params.omega_n), float(params.zeta)
    kp = omega_n * omega_n if params.kp is None else float(params.kp)
    kd = 2.0 * zeta * omega_n if params.kd is None else float(params.kd)
    return kp, kd


class TimeDelayBase(Controller):
    """Shared TDE part of TDC and TSMC, the TDC law in the paper's ref. [36] discrete form:

        tau(k) = u(k-1) - gbar^-1 qddot_hat(k-1) + gbar^-1 (qddot_ref(k) + kD edot(k) + kP e(k))

    with e = q_ref - q, edot = qdot_ref - qdot from the measured signals and qddot_hat(k-1) =
    (qdot(k) - qdot(k-1)) / ts. It is linear in (q, qdot, qdot(k-1)) plus a reference term, so
    ``reset`` tabulates gbar^-1 (qddot_ref + kD qdot_ref + kP q_ref) for the episode and a step is
    elementwise: tau = w_q q + w_qd qdot + w_prev qdot(k-1) + reference_term[k] + u(k-1) with
    w_q = -gbar^-1 kP, w_qd = -gbar^-1 (kD + 1/ts), w_prev = gbar^-1 / ts. (Same law; elementwise, in this
    fixed order, so that the batch engine's step over B episodes gives each episode's numbers bit for bit.)
    """

    reads_horizon = False  # (TDC, TSMC: a one-step law)

    def __init__(self, params: Any, ts: float, horizon: int, limits: LimitsConfig, n_joints: int = 3) -> None:
        super().__init__(params, ts, horizon, limits, n_joints)
        self.inertia_estimate = 1.0 / as_floats(params.gbar)  # gbar^-1, the "M bar" of TDC
        self.kp, self.kd = error_gains(params)
        inverse = self.inertia_estimate
        self._w_q = -(self.kp * inverse)
        self._w_qd = -((self.kd + 1.0 / ts) * inverse)
        self._w_prev = inverse / ts
        self._qd_prev = np.zeros(n_joints)  # qdot(k-1)
        self._term = np.zeros(n_joints)
        self._reference_term = np.zeros((0, n_joints))

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        self._reference_term = (reference.qdd + self.kd * reference.qd + self.kp * reference.q) * self.inertia_estimate
        self._qd_prev[:] = 0.0  # at rest before t = 0: qdot(-1) = 0

    def _tdc_torque(self, k: int, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """The TDC torque of step k into ``self.torque`` (and remembers qdot(k) for the next step)."""
        return tdc_law(self._w_q, self._w_qd, self._w_prev, q, qd, self._qd_prev,
                       self._reference_term[k + ReferenceTable.OFFSET], u_prev, self.torque, self._term)


def tdc_law(w_q: np.ndarray, w_qd: np.ndarray, w_prev: np.ndarray, q: np.ndarray, qd: np.ndarray,
            qd_prev: np.ndarray, reference_term: np.ndarray, u_prev: np.ndarray, out: np.ndarray,
            scratch: np.ndarray) -> np.ndarray:
    """Ref. [36]'s discrete TDC law, elementwise (any leading batch shape): out = w_q q + w_qd qdot +
    w_prev qdot(k-1) + reference_term + u(k-1); qd_prev becomes qdot(k)."""
    np.multiply(w_q, q, out=out)
    np.multiply(w_qd, qd, out=scratch)
    out += scratch
    np.multiply(w_prev, qd_prev, out=scratch)
    out += scratch
    qd_prev[...] = qd
    out += reference_term
    out += u_prev
    return out

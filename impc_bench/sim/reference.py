"""The joint reference of Section V-A and its per-episode sample table.

The paper shows the reference only as Fig. 2 ("sinusoidal", period 5 s, amplitudes 0.5, 0.2,
0.8 rad, velocity amplitudes 0.63, 0.25, 1.01 rad/s). We infer
    q_ref_i(t) = offset_i + A_i (1 - cos(2 pi t / T)),
which starts at rest, has exactly those velocity amplitudes (A_i * 2 pi / T) and takes joint 3
to 1.6 rad, past the 1.1 rad limit of Scenario 3. Before t = 0 the reference rests at q_ref(0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CosineReference:
    amplitude: np.ndarray  # (n,) rad
    period: float  # s
    offset: np.ndarray  # (n,) rad

    @classmethod
    def from_config(cls, cfg) -> CosineReference:
        return cls(np.asarray(cfg.amplitude, float), float(cfg.period), np.asarray(cfg.offset, float))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times ``t`` (shape (K,)), each (K, n)."""
        t = np.clip(np.asarray(t, float), 0.0, None)[:, None]
        w = 2.0 * np.pi / self.period
        started = (t > 0.0).astype(float)  # at rest before the start: no acceleration step at t < 0
        q = self.offset + self.amplitude * (1.0 - np.cos(w * t))
        qd = self.amplitude * w * np.sin(w * t)
        qdd = self.amplitude * w * w * np.cos(w * t) * started
        return q, qd, qdd


@dataclass(frozen=True)
class ReferenceTable:
    """Reference sampled on the control grid for k = -1 .. n_steps + lookahead.

    ``q[k + 1]`` is q_ref(k * ts): index with ``k + ReferenceTable.OFFSET``. Built once per
    episode so that no controller evaluates trigonometry inside the control loop.
    """

    ts: float
    n_steps: int
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    #: None: a row per step. P: the table holds one period of P steps, and step k > 0 reads the row
    #: of step (k - 1) mod P + 1 (``index``); the runner then passes that index to the controller
    period_steps: int | None = None

    OFFSET = 1

    @classmethod
    def build(cls, reference: CosineReference, ts: float, n_steps: int, lookahead: int,
              periodic_after: int | None = None) -> ReferenceTable:
        """Rows for k = -1 .. n_steps + lookahead. For an episode longer than ``periodic_after`` steps
        whose reference period is a whole number P of steps, only one period (k = -1 .. P + lookahead):
        the reference is periodic for t > 0, so memory stops growing with the episode (step 0 differs:
        the reference starts from rest, without the acceleration step)."""
        steps = reference.period / ts
        period = int(round(steps))
        if (periodic_after is not None and n_steps > periodic_after and abs(steps - period) < 1e-9
                and n_steps > period):
            k = np.arange(-cls.OFFSET, period + 1 + lookahead + 1)
            q, qd, qdd = reference.sample(k * ts)
            return cls(ts, n_steps, q, qd, qdd, period)
        k = np.arange(-cls.OFFSET, n_steps + lookahead + 1)
        q, qd, qdd = reference.sample(k * ts)
        return cls(ts, n_steps, q, qd, qdd)

    def index(self, k: np.ndarray | int) -> np.ndarray | int:
        """The table index (without OFFSET) that step k reads: k itself, or its phase in the period."""
        if self.period_steps is None:
            return k
        return np.where(k > 0, (np.asarray(k) - 1) % self.period_steps + 1, 0) if isinstance(k, np.ndarray) else (
            (k - 1) % self.period_steps + 1 if k > 0 else 0)

"""The joint references: the paper's cosine, two families of other trajectories, and the per-episode table.

The paper shows its reference only as Fig. 2 ("sinusoidal", period 5 s, amplitudes 0.5, 0.2,
0.8 rad, velocity amplitudes 0.63, 0.25, 1.01 rad/s). We infer
    q_ref_i(t) = offset_i + A_i (1 - cos(2 pi t / T)),
which starts at rest, has exactly those velocity amplitudes (A_i * 2 pi / T) and takes joint 3
to 1.6 rad, past the 1.1 rad limit of Scenario 3. Before t = 0 the reference rests at q_ref(0).

Two families test a controller on other trajectories (``reference=multisine``, ``reference=waypoints``;
docs/model.md, "Reference families"). Both are drawn from ``reference.seed``, move joint i over the
cosine's range [offset_i, offset_i + 2 A_i] (so they stay where the robot's cosine stays, inside its
limits), no faster than the cosine's peak speed A_i 2 pi / T, start at rest at the offset, and are
periodic after a start-up (``periodic_from``), so that a long episode's table holds one period:

- multisine: q_i = offset_i + k_i A_i (1 + s_i(t) / max|s_i|) e(t), s_i a sum of ``harmonics`` sines
  sum_h w_ih sin(2 pi n_ih t / P + phi_ih) with whole harmonics n_ih of the base period P up to the band
  limit, weights w ~ U(0.3, 1), phases ~ U(0, 2 pi); e(t) the quintic 10 tau^3 - 15 tau^4 + 6 tau^5 of
  tau = t / ramp (0 with its first two derivatives at t = 0, 1 after the ramp); k_i <= 1 the largest
  factor that keeps |qdot_i| within the cosine's peak speed.
- waypoints: minimum-jerk moves q = p_a + (p_b - p_a)(10 tau^3 - 15 tau^4 + 6 tau^5) from the start pose
  through ``count`` waypoints p = offset + 2 A u, u ~ U(0, 1), and back, each held for ``rest`` s; a move
  lasts max(min_move, 1.875 |p_b - p_a| / v_i) (1.875 |dp| / T is a minimum-jerk move's peak speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from impc_bench.config import REFERENCE_FAMILIES, ConfigError
from impc_bench.util.arrays import as_floats


@dataclass(frozen=True)
class CosineReference:
    amplitude: np.ndarray  # (n,) rad
    period: float  # s
    offset: np.ndarray  # (n,) rad
    #: periodic with ``period`` for t > 0 (only t = 0 differs: it starts from rest)
    periodic_from = 0.0

    @classmethod
    def from_config(cls, cfg) -> CosineReference:
        return cls(as_floats(cfg.amplitude), float(cfg.period), as_floats(cfg.offset))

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
    #: None: a row per step. P: the table holds the start-up and one period of P steps, and step k reads
    #: the row of step k, or from S + P on of S + (k - S) mod P (``index``; S = ``periodic_start``); the
    #: runner then passes that index to the controller
    period_steps: int | None = None
    #: the first step of the periodic part (the rows before it are the start-up: 1 for the cosine)
    periodic_start: int = 1

    OFFSET = 1

    @classmethod
    def build(cls, reference: Any, ts: float, n_steps: int, lookahead: int,
              periodic_after: int | None = None) -> ReferenceTable:
        """Rows for k = -1 .. n_steps + lookahead. For an episode longer than ``periodic_after`` steps
        whose reference period is a whole number P of steps, only its start-up and one period (k = -1 ..
        S + P + lookahead, S = the first periodic step: 1 for the cosine, whose step 0 differs only in
        starting from rest): memory stops growing with the episode."""
        steps = reference.period / ts
        period = int(round(steps))
        start = max(1, int(math.ceil(reference.periodic_from / ts - 1e-9)))
        if (periodic_after is not None and n_steps > periodic_after and abs(steps - period) < 1e-9
                and n_steps > period + start - 1):
            k = np.arange(-cls.OFFSET, start + period + lookahead + 1)
            q, qd, qdd = reference.sample(k * ts)
            return cls(ts, n_steps, q, qd, qdd, period, start)
        k = np.arange(-cls.OFFSET, n_steps + lookahead + 1)
        q, qd, qdd = reference.sample(k * ts)
        return cls(ts, n_steps, q, qd, qdd)

    def index(self, k: np.ndarray | int) -> np.ndarray | int:
        """The table index (without OFFSET) that step k reads: k itself, or its phase in the period."""
        if self.period_steps is None:
            return k
        start, period = self.periodic_start, self.period_steps
        if isinstance(k, np.ndarray):
            return np.where(k < start + period, k, start + (np.asarray(k) - start) % period)
        return k if k < start + period else start + (k - start) % period


def _quintic(tau: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s = 10 tau^3 - 15 tau^4 + 6 tau^5 of tau in [0, 1] and its time derivatives (d tau / dt = 1 / duration)."""
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau ** 2)
    ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2 / duration
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration ** 2
    return s, ds, dds


def _peak_speed(cfg: Any) -> np.ndarray:
    """The cosine's peak speed A_i 2 pi / T per joint: the families move no faster."""
    return np.abs(as_floats(cfg.amplitude)) * 2.0 * np.pi / float(cfg.period)


@dataclass(frozen=True)
class MultisineReference:
    """A band-limited sum of sines per joint, started from rest by a quintic ramp (module docstring)."""

    offset: np.ndarray  # (n,) rad
    amplitude: np.ndarray  # (n,) rad: A_i, the joint moves over [offset, offset + 2 k A]
    period: float  # s: the base period P
    ramp: float  # s
    harmonics: np.ndarray  # (n, h) whole multiples of 1 / P
    weights: np.ndarray  # (n, h)
    phases: np.ndarray  # (n, h)
    norm: np.ndarray  # (n,) max |s_i| over a period
    scale: np.ndarray  # (n,) k_i <= 1

    @property
    def periodic_from(self) -> float:
        return self.ramp

    @classmethod
    def from_config(cls, cfg: Any) -> MultisineReference:
        ms = cfg.multisine
        rng = np.random.default_rng([int(cfg.seed), 1])  # the family's draw: the same for every episode
        n = len(cfg.amplitude)
        top = max(1, int(math.floor(float(ms.max_frequency_hz) * float(ms.base_period) + 1e-9)))
        count = min(int(ms.harmonics), top)
        harmonics = np.array([np.sort(rng.choice(np.arange(1, top + 1), count, replace=False)) for _ in range(n)],
                             float)
        weights = rng.uniform(0.3, 1.0, (n, count))
        phases = rng.uniform(0.0, 2.0 * np.pi, (n, count))
        grid = np.linspace(0.0, float(ms.base_period), 4001)
        base = cls(as_floats(cfg.offset), as_floats(cfg.amplitude), float(ms.base_period),
                   float(ms.ramp), harmonics, weights, phases, np.ones(n), np.ones(n))
        norm = np.abs(base._sines(grid)[0]).max(axis=0) * (1.0 + 1e-3)  # + 0.1 %: the peak between grid points
        base = cls(base.offset, base.amplitude, base.period, base.ramp, harmonics, weights, phases, norm, np.ones(n))
        t = np.linspace(0.0, base.ramp + base.period, 8001)
        fastest = np.abs(base.sample(t)[1]).max(axis=0)
        # 0.999: the fastest point between grid points
        scale = np.minimum(1.0, 0.999 * _peak_speed(cfg) / np.maximum(fastest, 1e-12))
        return cls(base.offset, base.amplitude, base.period, base.ramp, harmonics, weights, phases, norm, scale)

    def _sines(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * np.pi * self.harmonics / self.period  # (n, h) rad/s
        arg = w[None] * t[:, None, None] + self.phases[None]
        s = (self.weights * np.sin(arg)).sum(axis=2)
        ds = (self.weights * w * np.cos(arg)).sum(axis=2)
        dds = -(self.weights * w * w * np.sin(arg)).sum(axis=2)
        return s, ds, dds

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times ``t`` (shape (K,)), each (K, n)."""
        t = np.clip(np.asarray(t, float), 0.0, None)
        s, ds, dds = self._sines(t)
        u, du, ddu = 1.0 + s / self.norm, ds / self.norm, dds / self.norm
        e, de, dde = _quintic(np.minimum(t / self.ramp, 1.0)[:, None], self.ramp)
        gain = self.scale * self.amplitude
        q = self.offset + gain * u * e
        qd = gain * (du * e + u * de)
        qdd = gain * (ddu * e + 2.0 * du * de + u * dde)
        return q, qd, qdd


@dataclass(frozen=True)
class WaypointsReference:
    """Minimum-jerk moves through random waypoints and back to the start pose, with rests (module docstring)."""

    points: np.ndarray  # (M + 1, n): the start pose, the waypoints, the start pose again
    moves: np.ndarray  # (M,) s
    rest: float  # s

    periodic_from = 0.0

    @property
    def period(self) -> float:
        return float(self.moves.sum() + self.rest * len(self.moves))

    @property
    def offset(self) -> np.ndarray:
        return self.points[0]

    @classmethod
    def from_config(cls, cfg: Any) -> WaypointsReference:
        wp = cfg.waypoints
        rng = np.random.default_rng([int(cfg.seed), 2])
        offset, amplitude = as_floats(cfg.offset), as_floats(cfg.amplitude)
        inner = offset + 2.0 * amplitude * rng.uniform(0.0, 1.0, (int(wp.count), len(offset)))
        points = np.vstack([offset, inner, offset])
        speed = np.maximum(_peak_speed(cfg), 1e-12)
        moves = np.maximum(float(wp.min_move), (1.875 * np.abs(np.diff(points, axis=0)) / speed).max(axis=1))
        return cls(points, moves, float(wp.rest))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times ``t`` (shape (K,)), each (K, n)."""
        t = np.mod(np.clip(np.asarray(t, float), 0.0, None), self.period)
        starts = np.concatenate([[0.0], np.cumsum(self.moves + self.rest)[:-1]])
        segment = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.moves) - 1)
        duration = self.moves[segment][:, None]
        tau = np.clip((t - starts[segment])[:, None] / duration, 0.0, 1.0)  # 1 during the rest
        s, ds, dds = _quintic(tau, duration)  # ds = dds = 0 exactly at tau = 1: at rest during the rest
        delta = self.points[segment + 1] - self.points[segment]
        return self.points[segment] + delta * s, delta * ds, delta * dds


def make_reference(cfg: Any) -> CosineReference | MultisineReference | WaypointsReference:
    """The reference ``reference.family`` names, from the ``reference`` section (no ``family``: the cosine)."""
    family = str(getattr(cfg, "family", "cosine"))
    if family not in REFERENCE_FAMILIES:  # (the config check refuses it first; this is the Python API's)
        raise ConfigError(f"reference.family={family!r} is not allowed: expected one of {REFERENCE_FAMILIES}")
    if family == "multisine":
        return MultisineReference.from_config(cfg)
    if family == "waypoints":
        return WaypointsReference.from_config(cfg)
    return CosineReference.from_config(cfg)

"""Per-episode metrics from recorded arrays (pure functions, no I/O)."""

from __future__ import annotations

from typing import Any

import numpy as np

from impc_bench.sim.incremental import reference_increment, stacked_state, weight_matrices


def rms_error_deg(q_ref: np.ndarray, q: np.ndarray) -> np.ndarray:
    """RMS of q_ref - q per joint, in degrees (Table II reports it in 1e-2 deg)."""
    return np.degrees(np.sqrt(np.mean((q_ref - q) ** 2, axis=0)))


def average_cost(q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray, torque: np.ndarray,
                 qd_ref_next: np.ndarray, gbar, ts: float, q_weights, r_weights) -> float:
    """Average cost J of eq. (39): mean over k of ||E(k)||_Q^2 + ||du(k) - du_ref(k)||_R^2.

    E(k) = X(k) - X_ref(k) with X(k) = (x(k), x(k-1)), x = (q, qdot) measured; before the start
    the arm rests, so x(-1) = (q(0), 0) and u(-1) = 0. du(k) = u(k) - u(k-1) is the applied
    torque increment and du_ref(k) comes from eq. (14). ``qd_ref_next`` is qdot_ref(K), the one
    reference sample past the episode that du_ref(K-1) needs. The paper divides a sum over
    k = 0..N_t by N_t; we take the mean over the N_t recorded steps.
    """
    return float(np.mean(cost_terms(q, qd, q_ref, qd_ref, torque, qd_ref_next, gbar, ts, q_weights, r_weights)))


def limit_excess(max_abs: np.ndarray, limit: float) -> np.ndarray:
    """How far a per-joint maximum of |value| lies past ``limit`` (0 where it stayed inside)."""
    return np.maximum(max_abs - limit, 0.0)


def constraint_violation(values: np.ndarray, limit: float) -> np.ndarray:
    """How far each joint went past |value| <= limit (0 where it stayed inside)."""
    return limit_excess(np.abs(values).max(axis=0), limit)


def at_limit(torque: np.ndarray, limit: np.ndarray | float) -> np.ndarray:
    """(K, n) booleans: the applied torque sits at the actuator's limit (the runner clips to it, so
    equality is exact; a relative 1e-9 margin absorbs the float of a limit read from MJCF)."""
    return np.abs(torque) >= np.asarray(limit) * (1.0 - 1e-9)


def percentiles(values: np.ndarray, qs: tuple[float, ...]) -> list[float]:
    """np.percentile's default (linear) quantiles of ``values`` for each q in ``qs`` (percent), from one sort:
    np.percentile costs ~100x a 1000-element sort per call (numpy 2's generic quantile path), and the batch
    engine takes three per episode."""
    ordered = np.sort(np.asarray(values, dtype=float).ravel())
    last = len(ordered) - 1
    out = []
    for q in qs:
        position = (q / 100.0) * last  # (numpy's order of operations)
        low = int(position)
        high = min(low + 1, last)
        fraction = position - low
        a, b = float(ordered[low]), float(ordered[high])
        # numpy's lerp: from the nearer end, so that q = 0 and 100 give the extremes exactly
        out.append(a + (b - a) * fraction if fraction < 0.5 else b - (b - a) * (1.0 - fraction))
    return out


def timing_stats_us(step_time_ns: np.ndarray) -> dict[str, float]:
    us = step_time_ns / 1e3
    p50, p99 = percentiles(us, (50.0, 99.0))
    return {"p50": p50, "p99": p99, "max": float(us.max())}


def _timing_counts(step_time_ns: np.ndarray) -> np.ndarray:
    """np.histogram(step_time_ns, bins=_TIMING_EDGES_NS)[0], half its cost: bins [e_i, e_i+1), the last one
    closed, values outside the edges not counted."""
    edges = _TIMING_EDGES_NS
    inside = step_time_ns[(step_time_ns >= edges[0]) & (step_time_ns <= edges[-1])]
    index = np.minimum(np.searchsorted(edges, inside, side="right") - 1, len(edges) - 2)
    return np.bincount(index, minlength=len(edges) - 1)


def rms(values: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(values ** 2, axis=0))


def cost_terms(q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray, torque: np.ndarray,
               qd_ref_next: np.ndarray, gbar, ts: float, q_weights, r_weights,
               previous: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """The per-step terms of J (eq. 39), ||E(k)||_Q^2 + ||du(k) - du_ref(k)||_R^2, for the K steps given.

    ``previous`` = (q, qdot, q_ref, qdot_ref, u) of the step before the first one given (a chunk's
    predecessor); None at the episode's start, where the arm rests: x(-1) = (q(0), 0), u(-1) = 0.
    """
    n = q.shape[1]
    if previous is None:
        previous = (q[0], np.zeros(n), q_ref[0], np.zeros(n), np.zeros(n))
    q_prev, qd_prev, q_ref_prev, qd_ref_prev, u_prev = (np.asarray(p)[None, :] for p in previous)
    x_q = np.vstack([q_prev, q])
    x_qd = np.vstack([qd_prev, qd])
    r_q = np.vstack([q_ref_prev, q_ref])
    r_qd = np.vstack([qd_ref_prev, qd_ref])
    error = stacked_state(x_q, x_qd) - stacked_state(r_q, r_qd)  # E(k), k = 0..K-1
    qw, rw = weight_matrices(q_weights, r_weights, n)
    state_cost = np.einsum("ki,ij,kj->k", error, qw, error)
    du = np.diff(np.vstack([u_prev, torque]), axis=0)
    du_ref = reference_increment(gbar, ts, np.vstack([qd_ref_prev, qd_ref, qd_ref_next[None, :]]))
    du_error = du - du_ref
    input_cost = np.einsum("ki,ij,kj->k", du_error, rw, du_error)
    return state_cost + input_cost


#: step-time histogram of long episodes: log-spaced bin edges from 0.1 us to 100 s
_TIMING_EDGES_NS = np.concatenate([[0], np.logspace(2, 11, 9001)])  # 1000 bins per decade


class EpisodeMetrics:
    """Every summary metric of an episode, folded in chunk by chunk (sums, running maxima, counts).

    For an episode of one chunk every value equals the same metric computed on the whole arrays
    (the functions above); over several chunks the sums agree to rounding (the step-time
    percentiles then come from a fixed log histogram, bins 0.23 % wide)."""

    def __init__(self, n: int, metric, ts: float, hardware_limit: np.ndarray, fallback_status: int,
                 limits: Any = None) -> None:
        """``limits``: the scenario's (position, velocity, torque per joint; None: not counted): the steps past
        each are counted (``limit_excess_fraction``), a limit a controller may not enforce itself."""
        self.n, self.ts = n, ts
        self.scenario_limits = None if limits is None else tuple(
            np.asarray(getattr(limits, kind), float) for kind in ("position", "velocity", "torque"))
        self.beyond = {"position": 0, "velocity": 0, "input": 0}
        self.metric = (list(metric.gbar), list(metric.q_weights), list(metric.r_weights))
        self.hardware_limit = hardware_limit
        self.fallback_status = fallback_status
        self.deadline_ns = ts * 1e9
        self.steps = 0
        self.chunks = 0
        self.sum_sq_error = np.zeros(n)
        self.sum_sq_error_true = np.zeros(n)
        self.sum_sq_du = np.zeros(n)
        self.sum_cost = 0.0
        self.max_abs_error = np.zeros(n)  # rad, measured
        self.max_abs = {name: np.zeros(n) for name in ("q_meas", "qd_meas", "torque")}
        self.at_limit_any = 0
        self.at_limit_joint = np.zeros(n)
        self.deadline_misses = 0
        self.fallbacks = 0
        self.first_fallback: int | None = None
        self.slack_steps = 0
        self.torque_changes = 0  # steps whose torque differs from the step before (0: a constant output)
        self.first_torque: np.ndarray | None = None
        self.chunk_p50_us: list[float] = []
        self._timing_hist = np.zeros(len(_TIMING_EDGES_NS) - 1, dtype=np.int64)
        self._timing_max_ns = 0
        self._last_chunk_times: np.ndarray | None = None
        self._previous: tuple[np.ndarray, ...] | None = None

    def add(self, s: dict[str, np.ndarray], step_time_ns: np.ndarray, status: np.ndarray, slack: np.ndarray,
            qd_ref_next: np.ndarray) -> None:
        """Fold in one chunk's recorded signals (each (K, n)) and per-step data."""
        with np.errstate(over="ignore", invalid="ignore"):  # a diverged run's huge values: NaN/inf, reported
            self._add(s, step_time_ns, status, slack, qd_ref_next)

    def _add(self, s: dict[str, np.ndarray], step_time_ns: np.ndarray, status: np.ndarray, slack: np.ndarray,
             qd_ref_next: np.ndarray) -> None:
        gbar, q_weights, r_weights = self.metric
        error = s["q_ref"] - s["q_meas"]
        self.sum_sq_error += np.sum(error ** 2, axis=0)
        np.maximum(self.max_abs_error, np.abs(error).max(axis=0), out=self.max_abs_error)
        self.sum_sq_error_true += np.sum((s["q_ref"] - s["q_true"]) ** 2, axis=0)
        self.sum_cost += float(np.sum(cost_terms(s["q_meas"], s["qd_meas"], s["q_ref"], s["qd_ref"], s["torque"],
                                                 qd_ref_next, gbar, self.ts, q_weights, r_weights,
                                                 self._previous)))
        u_prev = np.zeros((1, self.n)) if self._previous is None else self._previous[4][None, :]
        self.sum_sq_du += np.sum(np.diff(np.vstack([u_prev, s["torque"]]), axis=0) ** 2, axis=0)
        for name, values in self.max_abs.items():
            np.maximum(values, np.abs(s[name]).max(axis=0), out=values)
        torque = s["torque"]
        if self.scenario_limits is not None:  # steps past a limit of the scenario (any joint), with at_limit's margin
            for name, values, bound in zip(("position", "velocity", "input"), (s["q_meas"], s["qd_meas"], torque),
                                           self.scenario_limits):
                self.beyond[name] += int((np.abs(values) > bound * (1.0 + 1e-9)).any(axis=1).sum())
        if self.first_torque is None and len(torque):
            self.first_torque = torque[0].copy()
        self.torque_changes += int((torque[1:] != torque[:-1]).any(axis=1).sum())
        if self._previous is not None and len(torque):
            self.torque_changes += int((torque[0] != self._previous[4]).any())
        limited = at_limit(s["torque"], self.hardware_limit)
        self.at_limit_any += int(limited.any(axis=1).sum())
        self.at_limit_joint += limited.sum(axis=0)
        self.deadline_misses += int((step_time_ns > self.deadline_ns).sum())
        fallback = status == self.fallback_status
        if self.first_fallback is None and fallback.any():
            self.first_fallback = self.steps + int(np.argmax(fallback))
        self.fallbacks += int(fallback.sum())
        self.slack_steps += int(slack.sum())
        # the histogram serves episodes of several chunks only (one chunk: its own step times are exact), so it
        # is filled from the second chunk on, the first chunk's times added then
        if self.chunks == 1:
            self._timing_hist += _timing_counts(self._last_chunk_times)
        if self.chunks >= 1:
            self._timing_hist += _timing_counts(step_time_ns)
        self._timing_max_ns = max(self._timing_max_ns, int(step_time_ns.max()))
        self._last_chunk_times = step_time_ns.copy()  # (the engines' chunk buffers are reused)
        self.chunk_p50_us.append(percentiles(step_time_ns, (50.0,))[0] / 1e3)
        self._previous = tuple(s[name][-1].copy() for name in ("q_meas", "qd_meas", "q_ref", "qd_ref", "torque"))
        self.steps += len(step_time_ns)
        self.chunks += 1

    def rms_error_deg(self) -> np.ndarray:
        return np.degrees(np.sqrt(self.sum_sq_error / self.steps))

    def rms_error_true_deg(self) -> np.ndarray:
        return np.degrees(np.sqrt(self.sum_sq_error_true / self.steps))

    def rms_delta_u(self) -> np.ndarray:
        return np.sqrt(self.sum_sq_du / self.steps)

    def cost_J(self) -> float:
        return self.sum_cost / self.steps

    def timing_stats_us(self) -> dict[str, float]:
        if self.chunks == 1:  # exact, from the chunk's own step times
            return timing_stats_us(self._last_chunk_times)
        cumulative = np.cumsum(self._timing_hist) / self.steps

        def quantile(p: float) -> float:  # the upper edge of the bin that holds it
            return float(_TIMING_EDGES_NS[1 + int(np.searchsorted(cumulative, p))]) / 1e3

        return {"p50": quantile(0.5), "p99": quantile(0.99), "max": self._timing_max_ns / 1e3}

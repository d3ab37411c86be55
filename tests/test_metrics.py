"""Eq. (39) against a hand computation, and the other per-episode metrics."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from impc_bench.sim import metrics


def test_cost_J_matches_hand_computation():
    # one joint, two steps, Q = diag(a, b, c, d), R = r: every term written out by hand
    a, b, c, d, r = 500.0, 10.0, 50.0, 1.0, 5.0
    gbar, ts = [20.0], 0.01
    q = np.array([[0.01], [0.03]])
    qd = np.array([[0.5], [1.0]])
    q_ref = np.array([[0.0], [0.02]])
    qd_ref = np.array([[0.0], [2.0]])
    torque = np.array([[0.2], [0.5]])
    qd_ref_next = np.array([3.0])
    # k = 0: X = (q0, qd0, q0, 0), Xref = (qr0, qdr0, qr0, 0); du = 0.2; du_ref = (2 - 0 + 0) / (20 * 0.01)
    e0 = a * 0.01**2 + b * 0.5**2 + c * 0.01**2 + d * 0.0
    u0 = r * (0.2 - 2.0 / 0.2) ** 2
    # k = 1: X = (q1, qd1, q0, qd0), Xref = (qr1, qdr1, qr0, qdr0); du = 0.3; du_ref = (3 - 4 + 0) / 0.2
    e1 = a * 0.01**2 + b * 1.0**2 + c * 0.01**2 + d * 0.5**2
    u1 = r * (0.3 - (-1.0) / 0.2) ** 2
    expected = (e0 + u0 + e1 + u1) / 2
    got = metrics.average_cost(q, qd, q_ref, qd_ref, torque, qd_ref_next, gbar, ts, [a, b, c, d], [r])
    assert got == pytest.approx(expected, rel=1e-12)


def test_rms_and_violation():
    q_ref = np.zeros((4, 2))
    q = np.radians(np.array([[1.0, 0.0], [-1.0, 0.0], [1.0, 2.0], [-1.0, 0.0]]))
    np.testing.assert_allclose(metrics.rms_error_deg(q_ref, q), [1.0, 1.0])
    np.testing.assert_allclose(metrics.constraint_violation(np.array([[0.5, -2.5], [1.2, 0.0]]), 1.0), [0.2, 1.5])
    stats = metrics.timing_stats_us(np.array([1000, 2000, 3000, 100000]))
    assert stats["max"] == 100.0 and stats["p50"] == 2.5


def _fold(times_per_chunk, values=0.0, n=2):
    metric = SimpleNamespace(gbar=[10.0] * n, q_weights=[500.0, 10.0, 50.0, 1.0], r_weights=[5.0] * n)
    acc = metrics.EpisodeMetrics(n, metric, 0.001, np.full(n, 3.0), fallback_status=1)
    for times in times_per_chunk:
        k = len(times)
        z = np.full((k, n), values)
        acc.add({"q_ref": z, "q_meas": z, "q_true": z, "qd_meas": z, "qd_ref": z, "torque": z}, np.asarray(times),
                np.zeros(k, int), np.zeros(k, bool), np.zeros(n))
    return acc


def test_step_time_statistics_exact_for_one_chunk_and_binned_for_several():
    """One chunk: the step times' own p50, p99 and max in microseconds, and the chunk's p50. Several chunks:
    p50 and p99 are the upper edge of the log-histogram bin (1000 per decade) holding the quantile, so within
    0.23 % above the exact one; max stays exact; chunk_p50_us lists each chunk's median."""
    times = np.random.default_rng(4).integers(5_000, 80_000, 3000)
    one = _fold([times])
    exact = {"p50": np.percentile(times, 50) / 1e3, "p99": np.percentile(times, 99) / 1e3, "max": times.max() / 1e3}
    assert one.timing_stats_us() == pytest.approx(exact, rel=1e-15)
    assert one.chunk_p50_us == pytest.approx([np.percentile(times, 50) / 1e3], rel=1e-15)
    chunks = np.split(times, [1000, 1700])
    several = _fold(chunks)
    stats = several.timing_stats_us()
    assert set(stats) == {"p50", "p99", "max"} and stats["max"] == exact["max"]
    for key, p in (("p50", 0.5), ("p99", 0.99)):
        # the smallest step time t with at least a share p of the steps <= t: the binned quantile's bin
        below = np.sort(times)[int(np.ceil(p * len(times))) - 1] / 1e3
        assert below <= stats[key] <= below * 10 ** (1 / 1000) * (1 + 1e-12), (key, below, stats[key])
        edge = metrics._TIMING_EDGES_NS[np.argmin(np.abs(metrics._TIMING_EDGES_NS - stats[key] * 1e3))]
        assert stats[key] == edge / 1e3  # a bin edge, in microseconds
    assert several.chunk_p50_us == pytest.approx([np.percentile(c, 50) / 1e3 for c in chunks], rel=1e-15)


def test_a_diverged_runs_huge_values_raise_no_numpy_warning():
    """Overflowing squares (a diverged run: 1e200 rad) and inf - inf (inf rad) are folded in silently, as inf
    and NaN, and reported so."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        acc = _fold([[10_000] * 5], values=1e200)
        acc_inf = _fold([[10_000] * 5], values=np.inf)  # inf - inf: invalid
    assert np.isinf(acc.cost_J()) and np.isnan(acc_inf.cost_J())


def test_the_share_of_steps_past_each_scenario_limit_is_counted_from_the_recorded_signals():
    """Issue 28: the scenario's input limit counts, not only the hardware's: limit_excess_fraction is the share
    of steps with any joint past the scenario's position, velocity or input limit, by hand from the record."""
    import numpy as np

    from impc_bench import simulate

    run = simulate("tdc", duration=2.0, scenario="3")  # (joint 3 passes 1.1 rad in its second second)
    frame, limits = run.timeseries, run.summary["limits"]

    def share(prefix: str, bound: list[float]) -> float:
        columns = [c for c in frame.columns if c.startswith(prefix)]
        values = frame[columns].to_numpy()
        return float((np.abs(values) > np.asarray(bound) * (1 + 1e-9)).any(axis=1).mean())

    got = run.summary["limit_excess_fraction"]
    assert got["input"] == share("torque_", limits["torque"]) and got["input"] > 0  # TDC ignores the 4 N m
    assert got["position"] == share("q_meas_", limits["position"]) and got["position"] > 0
    assert got["velocity"] == share("qd_meas_", limits["velocity"])
    assert simulate("impc", duration=1.0).summary["limit_excess_fraction"]["input"] == 0.0

"""Property-based tests (hypothesis) of the pure math: condensing (eq. 16) against stepping the
prediction model (eq. 10/13), encoder quantisation, and chunked episode metrics (eq. 39) against
one chunk. Deterministic (derandomize=True) and small, a few seconds in all."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from impc_bench.controllers.impc_math import condense, prediction_model, reference_increment, stacked_state
from impc_bench.sim import metrics
from impc_bench.sim.plant import quantise

FAST = settings(max_examples=40, derandomize=True, deadline=None, database=None)

seeds = st.integers(min_value=0, max_value=2**32 - 1)


@FAST
@given(n=st.integers(1, 4), ts=st.floats(1e-4, 2e-2), horizon=st.integers(1, 12), seed=seeds)
def test_condensing_equals_stepping_the_model(n, ts, horizon, seed):
    """Phi X(k) + Gamma du, block row i, equals X_{k+i|k} from eq. (10) stepped i times, for random
    gbar, Ts and N (eq. (16)); block row 0 is X(k) itself."""
    rng = np.random.default_rng(seed)
    gbar = rng.uniform(1.0, 200.0, n)
    a, b = prediction_model(gbar, ts)
    phi, gamma = condense(a, b, horizon)
    assert phi.shape == (4 * n * horizon, 4 * n) and gamma.shape == (4 * n * horizon, n * horizon)
    x = rng.normal(size=4 * n)
    du = rng.normal(size=n * horizon)
    stacked = phi @ x + gamma @ du
    for i in range(horizon):
        np.testing.assert_allclose(stacked[4 * n * i:4 * n * (i + 1)], x, rtol=1e-9, atol=1e-9)
        q, qd, qd_prev = x[:n], x[n:2 * n], x[3 * n:]
        # eq. (10): q+ = q + ts qdot, qdot+ = 2 qdot - qdot_prev + gbar ts du; X+ = (x+, x)
        x = np.concatenate([q + ts * qd, 2 * qd - qd_prev + gbar * ts * du[n * i:n * (i + 1)], q, qd])
    # causality: du_i never moves X_{k+j|k} for j <= i
    for i in range(horizon):
        assert not gamma[:4 * n * (i + 1), n * i:].any()


@FAST
@given(n=st.integers(1, 3), ts=st.floats(1e-4, 2e-2), seed=seeds)
def test_reference_increment_reproduces_the_reference(n, ts, seed):
    """eq. (14): du_ref(k) applied to X_ref(k) through the model (13) gives X_ref(k+1) exactly."""
    rng = np.random.default_rng(seed)
    gbar = rng.uniform(1.0, 200.0, n)
    q = rng.normal(size=(6, n))
    qd = (q[1:] - q[:-1]) / ts  # a reference the model can follow: q+ = q + ts qdot
    q = q[:-1]
    a, b = prediction_model(gbar, ts)
    x_ref = stacked_state(q, qd)  # row j: X_ref(j + 1)
    du_ref = reference_increment(gbar, ts, qd)  # row j: du_ref(j + 1)
    for j in range(len(du_ref) - 1):
        np.testing.assert_allclose(a @ x_ref[j] + b @ du_ref[j], x_ref[j + 1], rtol=1e-9, atol=1e-6)


@FAST
@given(q=st.lists(st.floats(-20.0, 20.0), min_size=1, max_size=7), log_res=st.floats(-7.0, -1.0),
       per_joint=st.booleans(), seed=seeds)
def test_quantisation_within_half_a_count_and_idempotent(q, log_res, per_joint, seed):
    q = np.array(q)
    if per_joint:
        resolution = 10.0 ** (log_res + np.random.default_rng(seed).uniform(0, 1, len(q)))
    else:
        resolution = 10.0 ** log_res
    out = quantise(q, resolution, np.zeros(len(q)))
    res = np.broadcast_to(resolution, q.shape)
    counts = out / res
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)  # whole counts
    # at most half a count away (plus rounding of the float product)
    assert np.all(np.abs(out - q) <= res / 2 + 4 * np.spacing(np.abs(q) + res))
    again = quantise(out, resolution, np.zeros(len(q)))
    np.testing.assert_array_equal(again, out)  # a reading is a fixed point


@FAST
@given(q=st.lists(st.floats(-3.0, 3.0), min_size=1, max_size=4), noise=st.floats(-3.0, 3.0))
def test_quantisation_noise_is_in_counts(q, noise):
    """noise_counts shifts the reading by whole counts before rounding: rint(q / res + noise) res."""
    q, resolution = np.array(q), 2 * np.pi / 200000
    noise_counts = np.full(len(q), noise)
    out = quantise(q, resolution, np.zeros(len(q)), noise_counts)
    np.testing.assert_array_equal(out, np.rint(q / resolution + noise) * resolution)
    assert np.all(np.abs(out - q) <= (abs(noise) + 0.5) * resolution * (1 + 1e-9))


def _episode(rng, steps, n):
    s = {name: rng.normal(0, scale, (steps, n)) for name, scale in
         (("q_ref", 0.5), ("qd_ref", 1.0), ("q_true", 0.5), ("qd_meas", 1.0), ("torque", 2.0))}
    s["q_meas"] = s["q_true"] + rng.normal(0, 1e-3, (steps, n))
    s["torque"][rng.uniform(size=(steps, n)) < 0.2] = 3.0  # some steps at the limit
    step_ns = rng.integers(1_000, 2_000_000, steps)
    status = (rng.uniform(size=steps) < 0.1).astype(int)
    slack = rng.uniform(size=steps) < 0.3
    return s, step_ns, status, slack, rng.normal(size=n)


@FAST
@given(steps=st.integers(2, 60), n=st.integers(1, 3), seed=seeds, cuts=st.lists(st.floats(0.0, 1.0), max_size=5))
def test_chunked_metrics_equal_one_chunk_metrics(steps, n, seed, cuts):
    """EpisodeMetrics folded over random chunk boundaries gives the one-chunk values, and those equal
    the whole-array functions (eq. 39 for J)."""
    rng = np.random.default_rng(seed)
    s, step_ns, status, slack, qd_ref_next = _episode(rng, steps, n)
    metric = SimpleNamespace(gbar=rng.uniform(5, 100, n).tolist(), q_weights=[500.0, 10.0, 50.0, 1.0],
                             r_weights=rng.uniform(1, 10, n).tolist())
    limit = np.full(n, 3.0)
    bounds = sorted({int(c * steps) for c in cuts} - {0, steps})
    edges = [0, *bounds, steps]

    def fold(pieces):
        acc = metrics.EpisodeMetrics(n, metric, 0.001, limit, fallback_status=1)
        for lo, hi in zip(pieces[:-1], pieces[1:]):
            acc.add({k: v[lo:hi] for k, v in s.items()}, step_ns[lo:hi], status[lo:hi], slack[lo:hi],
                    qd_ref_next if hi == steps else s["qd_ref"][hi])
        return acc

    one, chunked = fold([0, steps]), fold(edges)
    assert chunked.chunks == len(edges) - 1 and chunked.steps == one.steps == steps
    expected_J = metrics.average_cost(s["q_meas"], s["qd_meas"], s["q_ref"], s["qd_ref"], s["torque"], qd_ref_next,
                                      metric.gbar, 0.001, metric.q_weights, metric.r_weights)
    assert abs(one.cost_J() - expected_J) <= 1e-12 * abs(expected_J)
    assert abs(chunked.cost_J() - expected_J) <= 1e-9 * abs(expected_J)
    np.testing.assert_allclose(one.rms_error_deg(), metrics.rms_error_deg(s["q_ref"], s["q_meas"]), rtol=1e-12)
    np.testing.assert_allclose(one.rms_error_true_deg(), metrics.rms_error_deg(s["q_ref"], s["q_true"]), rtol=1e-12)
    du = np.diff(np.vstack([np.zeros((1, n)), s["torque"]]), axis=0)
    np.testing.assert_allclose(one.rms_delta_u(), metrics.rms(du), rtol=1e-12)
    for getter in ("rms_error_deg", "rms_error_true_deg", "rms_delta_u"):
        np.testing.assert_allclose(getattr(chunked, getter)(), getattr(one, getter)(), rtol=1e-10)
    for name in ("q_meas", "qd_meas", "torque"):
        np.testing.assert_array_equal(chunked.max_abs[name], np.abs(s[name]).max(axis=0))
        np.testing.assert_array_equal(one.max_abs[name], chunked.max_abs[name])
    np.testing.assert_array_equal(chunked.max_abs_error, np.abs(s["q_ref"] - s["q_meas"]).max(axis=0))
    limited = metrics.at_limit(s["torque"], limit)
    assert chunked.at_limit_any == one.at_limit_any == int(limited.any(axis=1).sum())
    np.testing.assert_array_equal(chunked.at_limit_joint, limited.sum(axis=0))
    assert chunked.fallbacks == one.fallbacks == int(status.sum())
    first = int(np.argmax(status == 1)) if status.any() else None
    assert chunked.first_fallback == one.first_fallback == first
    assert chunked.slack_steps == one.slack_steps == int(slack.sum())
    assert chunked.deadline_misses == one.deadline_misses == int((step_ns > 1e6).sum())
    assert one.timing_stats_us() == metrics.timing_stats_us(step_ns)
    assert chunked.timing_stats_us()["max"] == step_ns.max() / 1e3

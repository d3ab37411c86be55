"""Property-based tests (hypothesis) of the pure math: condensing (eq. 16) against stepping the
prediction model (eq. 10/13), encoder quantisation, chunked episode metrics (eq. 39) against one chunk,
and the references (the cosine and both families: their formulas, range, speed, rest and period on random
arms, and every built-in robot's limits for random seeds). Deterministic (derandomize=True) and small, a
few seconds in all."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import make_cfg
from hypothesis import given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf

from impc_bench.config import ConfigError
from impc_bench.controllers.impc_math import condense, prediction_model, reference_increment, stacked_state
from impc_bench.sim import metrics
from impc_bench.sim.plant import quantise
from impc_bench.sim.reference import CosineReference, MultisineReference, WaypointsReference, make_reference
from impc_bench.sim.scenarios import check_reference
from impc_bench.study.plan import resolve_runs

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


# --- reference families (impc_bench/sim/reference.py): random robots (n, range, speed) and seeds -------------

def _family_cfg(family: str, n: int, seed: int, rng: np.random.Generator) -> SimpleNamespace:
    """A reference section as the config holds it, for a random robot: per joint an offset, a signed
    amplitude A_i (the range [offset, offset + 2 A_i]) and the cosine's period (peak speed |A_i| 2 pi / T)."""
    return SimpleNamespace(
        family=family, amplitude=(rng.uniform(0.05, 1.0, n) * rng.choice([-1.0, 1.0], n)).tolist(),
        period=float(rng.uniform(2.0, 8.0)), offset=rng.uniform(-1.0, 1.0, n).tolist(), seed=seed,
        multisine=SimpleNamespace(base_period=float(rng.choice([5.0, 10.0, 12.5])),
                                  max_frequency_hz=float(rng.uniform(0.2, 0.8)), harmonics=int(rng.integers(1, 5)),
                                  ramp=float(rng.uniform(0.5, 3.0))),
        waypoints=SimpleNamespace(count=int(rng.integers(1, 6)), rest=float(rng.uniform(0.1, 1.0)),
                                  min_move=float(rng.uniform(0.2, 1.5))))


def _range_and_speed(cfg: SimpleNamespace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    amplitude, offset = np.asarray(cfg.amplitude), np.asarray(cfg.offset)
    low, high = np.minimum(offset, offset + 2 * amplitude), np.maximum(offset, offset + 2 * amplitude)
    return low, high, np.abs(amplitude) * 2 * np.pi / cfg.period


def _starts_at_rest_and_is_periodic(reference, cfg: SimpleNamespace) -> None:
    q, qd, qdd = reference.sample(np.array([0.0, -1.0]))  # t < 0: at rest at t = 0
    for value in (q[0], q[1]):
        np.testing.assert_allclose(value, cfg.offset, atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    t = reference.periodic_from + np.linspace(0.0, reference.period, 97)[1:]  # (the cosine's t = 0: at rest)
    for a, b in zip(reference.sample(t), reference.sample(t + 3 * reference.period)):
        np.testing.assert_allclose(a, b, atol=1e-8)
    h, t = 1e-6, np.linspace(1e-3, reference.periodic_from + reference.period, 301)
    q0, qd0, _ = reference.sample(t - h)
    q2, qd2, _ = reference.sample(t + h)
    _, qd, qdd = reference.sample(t)
    scale = 1.0 + np.abs(qdd).max()
    np.testing.assert_allclose((q2 - q0) / (2 * h), qd, atol=1e-6 * scale)
    np.testing.assert_allclose((qd2 - qd0) / (2 * h), qdd, atol=1e-4 * scale * scale)


@FAST
@given(n=st.integers(1, 7), seed=st.integers(0, 10_000), draw=seeds)
def test_multisine_stays_in_range_and_speed_and_is_the_formula(n, seed, draw):
    """multisine: q_i = offset_i + k_i A_i (1 + s_i / norm_i) e(t) with s_i = sum_h w sin(2 pi n_h t / P + phi),
    whole distinct harmonics n_h <= f_max P, norm_i 1.001 max|s_i| (0.1 % for the peak between grid points),
    e the quintic ramp; inside [offset, offset + 2 A] and no faster than |A| 2 pi / T, with k_i < 1 only when
    the speed binds (then the peak speed is 0.999 of the bound)."""
    cfg = _family_cfg("multisine", n, seed, np.random.default_rng(draw))
    ms, reference = cfg.multisine, MultisineReference.from_config(cfg)
    top = max(1, int(np.floor(ms.max_frequency_hz * ms.base_period + 1e-9)))
    assert reference.harmonics.shape == (n, min(ms.harmonics, top))
    for row in reference.harmonics:
        assert len(set(row)) == len(row) and row.min() >= 1 and row.max() <= top and (row == np.round(row)).all()
    assert (reference.weights >= 0.3).all() and (reference.weights <= 1.0).all()
    assert (reference.phases >= 0.0).all() and (reference.phases <= 2 * np.pi).all()
    assert reference.period == ms.base_period and reference.periodic_from == ms.ramp
    # the formula, evaluated here from the drawn harmonics, weights and phases
    t = np.linspace(0.0, ms.ramp + ms.base_period, 40_001)
    w = 2 * np.pi * reference.harmonics / ms.base_period
    s = (reference.weights[None] * np.sin(w[None] * t[:, None, None] + reference.phases[None])).sum(axis=2)
    in_period = t >= ms.ramp
    np.testing.assert_allclose(reference.norm / np.abs(s[in_period]).max(axis=0), 1.001, rtol=2e-5)
    tau = np.minimum(t / ms.ramp, 1.0)[:, None]
    envelope = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    amplitude, offset = np.asarray(cfg.amplitude), np.asarray(cfg.offset)
    q, qd, _ = reference.sample(t)
    np.testing.assert_allclose(q, offset + reference.scale * amplitude * (1 + s / reference.norm) * envelope,
                               atol=1e-12)
    low, high, speed = _range_and_speed(cfg)
    assert (q >= low - 1e-12).all() and (q <= high + 1e-12).all()
    fastest = np.abs(qd).max(axis=0)
    assert (fastest <= speed).all() and (reference.scale <= 1.0).all() and (reference.scale > 0).all()
    binding = reference.scale < 1.0
    np.testing.assert_allclose(fastest[binding], 0.999 * speed[binding], rtol=1e-4)
    assert (fastest[~binding] <= 0.999 * speed[~binding] * (1 + 1e-4)).all()
    _starts_at_rest_and_is_periodic(reference, cfg)


@FAST
@given(n=st.integers(1, 7), seed=st.integers(0, 10_000), draw=seeds)
def test_waypoints_stay_in_range_and_speed_and_are_minimum_jerk_moves(n, seed, draw):
    """waypoints: from the start pose through ``count`` waypoints inside [offset, offset + 2 A] and back; each
    move lasts max(min_move, max_i 1.875 |dp_i| / v_i), so that its peak speed (at mid-move, 1.875 |dp| / T)
    reaches v on the binding joint unless min_move binds; each waypoint is held, at rest, for ``rest`` s."""
    cfg = _family_cfg("waypoints", n, seed, np.random.default_rng(draw))
    wp, reference = cfg.waypoints, WaypointsReference.from_config(cfg)
    low, high, speed = _range_and_speed(cfg)
    points = reference.points
    assert points.shape == (wp.count + 2, n)
    np.testing.assert_array_equal(points[0], cfg.offset)
    np.testing.assert_array_equal(points[-1], cfg.offset)
    assert (points >= low - 1e-12).all() and (points <= high + 1e-12).all()
    delta = np.diff(points, axis=0)
    np.testing.assert_allclose(reference.moves, np.maximum(wp.min_move, (1.875 * np.abs(delta) / speed).max(axis=1)),
                               rtol=1e-12)
    np.testing.assert_allclose(reference.period, reference.moves.sum() + wp.rest * (wp.count + 1), rtol=1e-12)
    starts = np.concatenate([[0.0], np.cumsum(reference.moves + wp.rest)[:-1]])
    for i, (start, move) in enumerate(zip(starts, reference.moves)):
        q, qd, qdd = reference.sample(np.array([start + 0.5 * move, start + move + 0.5 * wp.rest]))
        np.testing.assert_allclose(q[0], points[i] + 0.5 * delta[i], atol=1e-12)  # s(1/2) = 1/2
        np.testing.assert_allclose(qd[0], 1.875 * delta[i] / move, rtol=1e-9, atol=1e-15)  # the peak speed
        np.testing.assert_allclose(qdd[0], 0.0, atol=1e-9)  # the inflection at mid-move
        ratio = (np.abs(qd[0]) / speed).max()
        assert ratio <= 1 + 1e-9 and (np.isclose(ratio, 1.0, rtol=1e-9) or np.isclose(move, wp.min_move))
        np.testing.assert_allclose(q[1], points[i + 1], atol=1e-12)  # held at the waypoint
        assert not qd[1].any() and not qdd[1].any()
    t = np.linspace(0.0, reference.period, 20_001)
    q, qd, _ = reference.sample(t)
    assert (q >= low - 1e-12).all() and (q <= high + 1e-12).all() and (np.abs(qd) <= speed * (1 + 1e-9)).all()
    _starts_at_rest_and_is_periodic(reference, cfg)


@FAST
@given(n=st.integers(1, 7), draw=seeds)
def test_cosine_is_the_papers_formula_at_rest_before_the_start(n, draw):
    """cosine: q = offset + A (1 - cos(2 pi t / T)), qdot = A w sin(w t), qddot = A w^2 cos(w t) for t > 0; at
    rest at the offset for t <= 0 (no acceleration step at t = 0); inside [offset, offset + 2 A], periodic."""
    cfg = _family_cfg("cosine", n, 0, np.random.default_rng(draw))
    reference = make_reference(cfg)
    assert isinstance(reference, CosineReference)
    amplitude, offset, w = np.asarray(cfg.amplitude), np.asarray(cfg.offset), 2 * np.pi / cfg.period
    t = np.linspace(1e-4, 2 * cfg.period, 997)
    q, qd, qdd = reference.sample(t)
    np.testing.assert_allclose(q, offset + amplitude * (1 - np.cos(w * t[:, None])), atol=1e-12)
    np.testing.assert_allclose(qd, amplitude * w * np.sin(w * t[:, None]), atol=1e-12)
    np.testing.assert_allclose(qdd, amplitude * w * w * np.cos(w * t[:, None]), atol=1e-12)
    low, high, speed = _range_and_speed(cfg)
    assert (q >= low - 1e-12).all() and (q <= high + 1e-12).all() and (np.abs(qd) <= speed + 1e-12).all()
    _starts_at_rest_and_is_periodic(reference, cfg)


def test_make_reference_names_the_family_or_refuses_it():
    """make_reference: each family's class; no ``family`` (an older reference section): the cosine; an
    unknown one: a one-line ConfigError naming reference.family and the allowed values."""
    rng = np.random.default_rng(0)
    for family, cls in (("cosine", CosineReference), ("multisine", MultisineReference),
                        ("waypoints", WaypointsReference)):
        assert type(make_reference(_family_cfg(family, 3, 0, rng))) is cls
    bare = _family_cfg("cosine", 3, 0, rng)
    del bare.family
    assert type(make_reference(bare)) is CosineReference
    with pytest.raises(ConfigError, match=r"^reference\.family='spline' is not allowed: expected one of \('cosine', "):
        make_reference(_family_cfg("spline", 3, 0, rng))


_RUNS: dict[str, tuple] = {}


def _scenario_one(robot: str):
    """A built-in robot's composed config and Scenario-1 run (its limits), composed once."""
    if robot not in _RUNS:
        cfg = make_cfg(f"robot={robot}")
        _RUNS[robot] = (cfg, resolve_runs(cfg)[0])
    return _RUNS[robot]


@settings(max_examples=30, derandomize=True, deadline=None, database=None)
@given(robot=st.sampled_from(["default", "planar2", "panda7"]), family=st.sampled_from(["multisine", "waypoints"]),
       seed=st.integers(0, 10**6))
def test_families_fit_every_robots_limits_for_any_seed(robot, family, seed):
    """Each family drawn from any reference.seed on each built-in robot's own reference section stays inside
    that robot's Scenario-1 position and velocity limits with the margins and within its torque capability
    (inverse dynamics): resolve_runs's check_reference, which would refuse the seed otherwise."""
    cfg, spec = _scenario_one(robot)
    section = OmegaConf.merge(cfg.reference, {"family": family, "seed": seed})
    check_reference(spec.robot, make_reference(section), spec.limits, f"reference={family} reference.seed={seed}")

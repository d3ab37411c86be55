"""Eq. (39) against a hand computation, and the other per-episode metrics."""

from __future__ import annotations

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

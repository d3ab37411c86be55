"""The simulated arm: sensing, zero-order hold, the TDE condition and the torque budget."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from conftest import make_cfg

from impc_bench.config import ConfigError
from impc_bench.sim.plant import ArmPlant, quantise
from impc_bench.sim.reference import CosineReference

GBAR = np.array([14.0, 32.0, 80.0])
RESOLUTION = 2 * math.pi / 200000


def test_encoder_quantisation_step(cfg):
    plant = ArmPlant.from_config(cfg, 0.001)
    assert plant.resolution == pytest.approx(RESOLUTION)
    q = np.array([0.123456789, -0.5, 1.0 + 0.4 * RESOLUTION])
    out = quantise(q, plant.resolution, np.zeros(3))
    counts = out / RESOLUTION
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.all(np.abs(out - q) <= RESOLUTION / 2 + 1e-15)
    assert out[2] == pytest.approx(1.0 + 0.0 * RESOLUTION, abs=RESOLUTION / 2)


def test_velocity_is_backward_difference_of_quantised_positions(cfg):
    plant = ArmPlant.from_config(cfg, 0.002)
    plant.reset(np.zeros(3))
    torque = np.array([3.0, 2.5, 1.0])
    previous = plant.q_meas.copy()
    for _ in range(20):
        plant.advance(torque)
        plant.measure()
        np.testing.assert_allclose(plant.qd_meas, (plant.q_meas - previous) / 0.002, rtol=0, atol=1e-12)
        np.testing.assert_allclose(plant.q_meas / RESOLUTION, np.round(plant.q_meas / RESOLUTION), atol=1e-6)
        assert np.all(np.abs(plant.q_meas - plant.q_true) <= RESOLUTION / 2 + 1e-12)
        previous = plant.q_meas.copy()
    assert np.abs(plant.q_true).max() > 10 * RESOLUTION  # it really moved


def test_zero_order_hold_timing(cfg):
    assert ArmPlant.from_config(cfg, 0.001).substeps == 1  # default: one 1 ms RK4 step per control period
    # with several physics steps per period the torque is held over all of them
    plant = ArmPlant.from_config(make_cfg("plant.physics_timestep=0.0002", "plant.integrator=Euler"), 0.001)
    assert plant.substeps == 5
    plant.reset(np.zeros(3))
    torque = np.array([4.0, 0.0, 0.0])
    plant.advance(torque)
    assert plant.data.time == pytest.approx(0.001)
    np.testing.assert_array_equal(plant.data.ctrl, torque)  # held over the whole period
    # the same period integrated by hand with five 0.2 ms physics steps gives the same state
    model, data = plant.model, mujoco.MjData(plant.model)
    data.ctrl[:] = torque
    for _ in range(5):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qpos, plant.data.qpos, atol=1e-14)


def test_default_integrator_converges_to_a_fine_solution():
    """RK4 at 1 ms integrates the same torques within one encoder count of a 0.01 ms RK4 run over
    0.5 s open loop; Euler at 1 ms, for contrast, does not (the check behind the default)."""
    rng = np.random.default_rng(0)
    torques = np.repeat(rng.uniform(-1.5, 1.5, (50, 3)), 10, axis=0)  # 0.5 s, a new torque every 10 ms
    count = 2 * np.pi / 200000

    def final_state(*overrides: str) -> np.ndarray:
        plant = ArmPlant.from_config(make_cfg(*overrides), 0.001)
        plant.reset(np.array([0.0, 0.1, 0.3]))
        path = np.zeros((len(torques), 3))
        for k, tau in enumerate(torques):
            plant.advance(tau)
            path[k] = plant.q_true
        return path

    fine = final_state("plant.physics_timestep=0.00001")
    assert np.abs(final_state() - fine).max() < count
    assert np.abs(final_state("plant.integrator=Euler") - fine).max() > 5 * count


def test_ts_must_be_multiple_of_physics_step(cfg):
    with pytest.raises(ConfigError, match="integer multiple"):
        ArmPlant.from_config(cfg, 0.0011)


def _workspace_configurations():
    # the references visit q2 in [0, 0.4], q3 in [0, 1.6]; cover a margin around them
    for q2 in np.linspace(-0.2, 0.6, 9):
        for q3 in np.linspace(-0.2, 1.8, 11):
            yield np.array([0.0, q2, q3])


def test_tde_condition_holds_over_workspace(cfg):
    """Remark 1: ||I - M^-1(q) gbar^-1||_2 < 1 with gbar = diag(14, 32, 80)."""
    plant = ArmPlant.from_config(cfg, 0.001)
    mass = np.zeros((3, 3))
    worst = 0.0
    diag_min, diag_max = np.full(3, np.inf), np.zeros(3)
    for q in _workspace_configurations():
        plant.data.qpos[:] = q
        mujoco.mj_forward(plant.model, plant.data)
        plant.mass_matrix(mass)
        worst = max(worst, np.linalg.norm(np.eye(3) - np.linalg.inv(mass) @ np.diag(1 / GBAR), 2))
        diag_min, diag_max = np.minimum(diag_min, np.diag(mass)), np.maximum(diag_max, np.diag(mass))
    assert worst < 0.8
    # near the paper's tuning point: joint-side inertias between 1/(2 gbar) and ~1/gbar
    assert np.all(diag_min > 1 / (2 * GBAR))
    assert np.all(diag_max < 1.3 / GBAR)


def test_torque_budget_of_scenario_one(cfg):
    """Inverse dynamics along the reference: at most ~3.5 N m anywhere, and > 2 N m somewhere every period."""
    plant = ArmPlant.from_config(cfg, 0.001)
    reference = CosineReference.from_config(cfg.reference)
    t = np.arange(0.0, 10.0, 0.002)
    q, qd, qdd = reference.sample(t)
    torque = np.zeros_like(q)
    for k in range(len(t)):
        plant.data.qpos[:], plant.data.qvel[:], plant.data.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(plant.model, plant.data)
        torque[k] = plant.data.qfrc_inverse
    assert np.abs(torque).max() <= 3.5
    period = cfg.reference.period
    for start in np.arange(0.0, 10.0, period):
        in_period = (t >= start) & (t < start + period)
        assert np.abs(torque[in_period]).max(axis=0).max() > 2.0


def test_robot_variations_change_the_plant():
    base = ArmPlant.from_config(make_cfg(), 0.001)
    heavy = ArmPlant.from_config(make_cfg("robot.payload_mass=0.5", "robot.mass_scale=1.5", "robot.friction_scale=2"),
                                 0.001)
    np.testing.assert_allclose(heavy.model.dof_frictionloss, 2 * base.model.dof_frictionloss)
    np.testing.assert_allclose(heavy.model.dof_damping, 2 * base.model.dof_damping)
    m0, m1 = np.zeros((3, 3)), np.zeros((3, 3))
    for plant, m in ((base, m0), (heavy, m1)):
        plant.data.qpos[:] = [0.0, 0.3, 1.0]
        mujoco.mj_forward(plant.model, plant.data)
        plant.mass_matrix(m)
    assert np.all(np.diag(m1) > np.diag(m0))
    assert heavy.model.body_subtreemass[1] == pytest.approx(1.5 * base.model.body_subtreemass[1] + 0.5, rel=1e-6)

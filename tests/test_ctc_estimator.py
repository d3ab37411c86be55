"""Computed torque (controllers/ctc.py) and the shared state estimator (sensor.estimator, sim/estimator.py):
formulas pinned against independent evaluations (MuJoCo's inverse dynamics, scipy's Riccati solver)."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
import scipy.linalg
from conftest import make_cfg

from impc_bench.config import ConfigError
from impc_bench.controllers import build_controller
from impc_bench.controllers.base import PlantVariations
from impc_bench.controllers.ctc import CTC
from impc_bench.sim import estimator
from impc_bench.sim.plant import ArmPlant
from impc_bench.sim.reference import ReferenceTable, make_reference
from impc_bench.sim.robot import Robot
from impc_bench.study.compose import compose_config
from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs
from impc_bench.testing import check_controller

ROBOTS = ("default", "planar2", "panda7")


def _table(cfg, spec, steps=2000):
    return ReferenceTable.build(make_reference(cfg.reference), spec.ts, steps, 2)


def _inverse(model, q, qd, qdd):
    """Joint torques M(q) qdd + c + g - f_passive by MuJoCo's own inverse dynamics, without Coulomb
    friction (frictionloss zeroed on a copy: mj_inverse would add its soft-constraint force)."""
    m = type(model).__copy__(model)
    m.dof_frictionloss[:] = 0.0
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.qacc[:] = q, qd, qdd
    mujoco.mj_inverse(m, d)
    return d.qfrc_inverse.copy()


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("gear", [1.0, 2.5])
def test_ctc_torque_is_inverse_dynamics_over_gear(robot, gear):
    cfg = make_cfg(f"robot={robot}", "controller=ctc", "ctc.omega_n=5", "ctc.zeta=0.7", "duration=1")
    (spec,) = resolve_runs(cfg)
    nominal = type(spec.robot.nominal).__copy__(spec.robot.nominal)
    nominal.actuator_gear[:, 0] = gear
    spec = dataclasses.replace(spec, robot=dataclasses.replace(spec.robot, nominal=nominal))
    ctrl = build_controller(cfg, spec)
    table = _table(cfg, spec)
    ctrl.reset(table, table.q[ReferenceTable.OFFSET])
    rng = np.random.default_rng(3)
    kp, kd = 25.0, 2 * 0.7 * 5.0  # omega_n^2, 2 zeta omega_n (Section V-A)
    for k in (0, 400, 1300):
        i = k + ReferenceTable.OFFSET
        q = table.q[i] + rng.normal(0, 0.02, spec.robot.n_joints)
        qd = table.qd[i] + rng.normal(0, 0.1, spec.robot.n_joints)
        tau = ctrl.step(k, q, qd, np.zeros(spec.robot.n_joints)).copy()
        qdd = table.qdd[i] + kd * (table.qd[i] - qd) + kp * (table.q[i] - q)
        coulomb = nominal.dof_frictionloss * np.sign(table.qd[i])  # ctc.coulomb=reference (default)
        np.testing.assert_allclose(tau * gear, _inverse(nominal, q, qd, qdd) + coulomb, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("coulomb", ["velocity", "reference", "none"])
def test_ctc_coulomb_term_follows_its_mode(coulomb):
    """ctc.coulomb: f_c sign(qdot) (velocity), f_c sign(qdot_ref) (reference) or nothing, added to the
    inverse dynamics; a sample where qdot and qdot_ref have opposite signs tells the first two apart."""
    cfg = make_cfg("controller=ctc", f"ctc.coulomb={coulomb}", "duration=1")
    (spec,) = resolve_runs(cfg)
    nominal = spec.robot.nominal
    assert (nominal.dof_frictionloss > 0).all()
    ctrl = build_controller(cfg, spec)
    table = _table(cfg, spec)
    ctrl.reset(table, table.q[ReferenceTable.OFFSET])
    kp, kd = ctrl.kp, ctrl.kd
    k = 400
    i = k + ReferenceTable.OFFSET
    q, qd = table.q[i] + 0.01, -table.qd[i]  # moving against the reference
    assert (np.sign(qd) != np.sign(table.qd[i])).all()
    tau = ctrl.step(k, q, qd, np.zeros(3)).copy()
    qdd = table.qdd[i] + kd * (table.qd[i] - qd) + kp * (table.q[i] - q)
    friction = {"velocity": np.sign(qd), "reference": np.sign(table.qd[i]), "none": 0.0}[coulomb]
    expected = _inverse(nominal, q, qd, qdd) + nominal.dof_frictionloss * friction
    np.testing.assert_allclose(tau * nominal.actuator_gear[:, 0], expected, rtol=1e-9, atol=1e-9)


def test_ctc_refuses_what_it_cannot_build_in_one_line():
    """CTC's own checks (a plugin or a test may construct it directly): each a one-line ConfigError that
    starts with the key; a params object without ``coulomb`` (an older ctc section) means 'reference'."""
    cfg = make_cfg("controller=ctc")
    robot = Robot.load(cfg.robot.model_path)
    limits = cfg.scenario.limits
    cases = [
        ({}, "^controller='ctc' is not allowed without a robot model: expected build_controller\\(...\\) to pass "
             "robot= \\(wants_robot\\)$"),
        ({"robot": robot, "model": "plant"}, "^ctc.model='plant' is not allowed here: expected the plant's robot.\\* "
                                             "variations \\(plant_variations=\\)$"),
        ({"robot": robot, "model": "plant", "plant_variations": PlantVariations(SimpleNamespace(randomize=0.1))},
         "^ctc.model='plant' with robot.randomize > 0 needs the plant's drawn factors: expected the controller "
         "built after the plant \\(study.episode.run_episode\\)$"),
        ({"robot": robot, "model": "oracle"}, "^ctc.model='oracle' is not allowed: expected one of "),
        ({"robot": robot, "n_joints": 2}, "^controller='ctc' is not allowed: its model has 3 joints, expected 2$"),
        ({"robot": robot, "coulomb": "sign"}, "^ctc.coulomb='sign' is not allowed: expected one of "),
    ]
    for changes, message in cases:
        params = SimpleNamespace(omega_n=8.0, zeta=1.0, kp=None, kd=None, model=changes.pop("model", "nominal"),
                                 coulomb=changes.pop("coulomb", "reference"))
        n = changes.pop("n_joints", 3)
        with pytest.raises(ConfigError, match=message):
            CTC(params, 0.001, 15, limits, n, **changes)
    bare = SimpleNamespace(omega_n=8.0, zeta=1.0, kp=None, kd=None, model="nominal")  # no ``coulomb``
    assert CTC(bare, 0.001, 15, limits, 3, robot=robot).coulomb == "reference"


def test_ctc_plant_model_carries_the_plants_variations():
    overrides = ("controller=ctc", "robot.payload_mass=0.4", "robot.mass_scale=1.3", "robot.friction_scale=2",
                 "robot.randomize=0.2", "seed=5", "duration=1")
    cfg = make_cfg(*overrides, "ctc.model=plant")
    (spec,) = resolve_runs(cfg)
    plant = ArmPlant(spec.robot, cfg.robot, cfg.sensor, cfg.plant, spec.ts, np.random.default_rng(5))
    oracle = build_controller(cfg, spec, plant.n_joints, plant.randomized)
    for field in ("body_mass", "body_inertia", "dof_damping", "dof_frictionloss", "dof_armature"):
        np.testing.assert_array_equal(getattr(oracle.model, field), getattr(plant.model, field))
    nominal = build_controller(make_cfg(*overrides), spec, plant.n_joints, plant.randomized)
    np.testing.assert_array_equal(nominal.model.body_mass, spec.robot.nominal.body_mass)
    with pytest.raises(ConfigError, match="robot.randomize"):  # without the plant's draw: refused
        build_controller(cfg, spec)


def test_ctc_oracle_tracks_below_0p02_deg():
    """Acceptance: the model of the plant, no Coulomb friction, a 2e6-count encoder: < 0.02 deg RMS on every
    joint over Scenario 1's 30 s (0.0036, 0.0035, 0.0067 deg when written)."""
    cfg = make_cfg("controller=ctc", "ctc.model=plant", "robot.friction_scale=0",
                   "sensor.encoder_counts_per_rev=2000000", "duration=30")
    summary = run_episode(cfg, resolve_runs(cfg)[0]).summary
    assert not summary["diverged"]
    assert max(summary["rms_error_true_deg"]) < 0.02, summary["rms_error_true_deg"]


@pytest.mark.parametrize("robot", ROBOTS)
def test_ctc_runs_on_every_robot(robot):
    cfg = make_cfg(f"robot={robot}", "controller=ctc", "duration=2", "output.plots=false")
    summary = run_episode(cfg, resolve_runs(cfg)[0]).summary
    assert not summary["diverged"] and max(summary["rms_error_deg"]) < 1.0


def test_ctc_passes_check_controller():
    assert check_controller(CTC) == []


@pytest.mark.parametrize("override, key", [("ctc.model=oracle", "ctc.model"), ("ctc.coulomb=sign", "ctc.coulomb"),
                                           ("sensor.estimator=ukf", "sensor.estimator"),
                                           ("sensor.kalman_jerk=0", "sensor.kalman_jerk")])
def test_bad_settings_are_one_line_config_errors(override, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")) as info:
        resolve_runs(compose_config(["controller=ctc", override]))
    assert "\n" not in str(info.value)


# --- the Kalman filter -----------------------------------------------------------------------------------

def test_kalman_gain_is_the_riccati_solution():
    ts, jerk, res, noise = 0.001, 100.0, 2 * np.pi / 200_000, 1.0
    f = np.array([[1, ts, ts * ts / 2], [0, 1, ts], [0, 0, 1]])
    q = jerk**2 * np.array([[ts**5 / 20, ts**4 / 8, ts**3 / 6], [ts**4 / 8, ts**3 / 3, ts**2 / 2],
                            [ts**3 / 6, ts**2 / 2, ts]])
    r = res**2 / 12 + (noise * res) ** 2  # uniform rounding + Gaussian counts
    h = np.array([[1.0, 0.0, 0.0]])
    p = scipy.linalg.solve_discrete_are(f.T, h.T, q, np.array([[r]]))
    gain = (p @ h.T / (h @ p @ h.T + r)).ravel()
    filt = estimator.KalmanEstimator(ts, jerk, np.array([res, 2 * res]), noise)
    np.testing.assert_allclose(filt.gain[:, 0], gain, rtol=1e-12)
    # the a-priori P is the fixed point of the Riccati recursion (predict after update)
    posterior = p - np.outer(gain, h @ p)
    np.testing.assert_allclose(f @ posterior @ f.T + q, p, rtol=1e-8)
    # a coarser quantum gives a smaller position gain
    assert filt.gain[0, 1] < filt.gain[0, 0]


def test_kalman_starts_at_rest_at_the_measured_pose():
    """reset(q0): the estimate is (q0, 0, 0), so a joint held at q0 reads q0 and zero velocity and
    acceleration exactly, whatever the filter saw before the reset."""
    res = 2 * np.pi / 200_000
    filt = estimator.KalmanEstimator(0.001, 100.0, np.array([res, res, res]), 1.0)
    for _ in range(50):
        filt.update(np.array([0.3, -0.2, 0.1]))  # something to forget
    q0 = np.array([0.5, -1.0, 2.0])
    filt.reset(q0)
    np.testing.assert_array_equal(filt.state, np.vstack([q0, np.zeros(3), np.zeros(3)]))
    for _ in range(20):
        filt.update(q0)
        np.testing.assert_allclose(filt.q, q0, rtol=0, atol=1e-15)
        np.testing.assert_allclose(filt.qd, 0.0, atol=1e-12)
        np.testing.assert_allclose(filt.qdd, 0.0, atol=1e-9)


def test_kalman_follows_a_ramp_without_lag_and_a_sinusoid_closely():
    ts, res = 0.001, 2 * np.pi / 200_000
    t = np.arange(4000) * ts
    filt = estimator.KalmanEstimator(ts, 100.0, np.array([res, res]), 0.0)
    filt.reset(np.zeros(2))
    truth = np.column_stack([0.3 * t, 0.8 * (1 - np.cos(2 * np.pi * t / 5.0))])  # ramp; Scenario 1's joint 3
    vel = np.column_stack([0.3 + 0 * t, 0.8 * 2 * np.pi / 5.0 * np.sin(2 * np.pi * t / 5.0)])
    est_q, est_qd = np.zeros_like(truth), np.zeros_like(truth)
    for k in range(len(t)):
        filt.update(np.rint(truth[k] / res) * res)
        est_q[k], est_qd[k] = filt.q, filt.qd
    late = slice(2000, None)  # after the start-up (the ramp starts at 0.3 rad/s, the filter at rest)
    assert np.abs(est_q[late] - truth[late]).max() < 1.0 * res  # within one count: no lag on a ramp
    # rad/s: below the backward difference's error, up to one velocity quantum delta/ts = 0.031 rad/s
    assert np.abs(est_qd[late] - vel[late]).max() < 0.025
    assert abs((est_qd[late, 0] - 0.3).mean()) < 1e-3  # no bias on a ramp (constant-acceleration model)


def test_estimator_lowpass_is_the_velocity_filter_and_difference_is_default():
    base = make_cfg("controller=tdc", "duration=0.5", "sensor.velocity_filter_hz=50")
    named = make_cfg("controller=tdc", "duration=0.5", "sensor.velocity_filter_hz=50", "sensor.estimator=lowpass")
    a, b = (run_episode(c, resolve_runs(c)[0]) for c in (base, named))
    np.testing.assert_array_equal(a.signals["qd_meas"], b.signals["qd_meas"])
    assert make_cfg().sensor.estimator == "difference"


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("controller", ["impc", "tdc", "tsmc", "ctc"])
def test_kalman_runs_every_controller_on_every_robot(robot, controller):
    cfg = make_cfg(f"robot={robot}", f"controller={controller}", "sensor.estimator=kalman", "sensor.noise_counts=1",
                   "duration=2")
    result = run_episode(cfg, resolve_runs(cfg)[0])
    assert not result.summary["diverged"], result.summary["divergence_reason"]
    # the controllers received the filter's position, the recording keeps the encoder's
    assert not np.array_equal(result.signals["q_meas"], result.signals["q_true"])


# --- the noise mechanism (impc-bench noise-diagnosis) --------------------------------------------------------

def _diagnosis():
    from impc_bench.commands import noise_diagnosis

    return noise_diagnosis


def test_impc_noise_enters_through_the_tde_difference_and_acts_through_the_state_constraints():
    """Tuned IMPC, 1 count of noise (10 s when written: 1.33 deg max RMS with real noise, 1.25 with noise on
    the difference x(k) - x(k-1) only, 0.108 with noise on the level only = 0.108 noise-free; without the state
    constraints 0.108 at 1 and 2 counts). 3 s here, the same ordering."""
    diag = _diagnosis()
    base = ["duration=3", *diag.DIAGNOSED]
    clean = max(diag.injected_run("impc", "none", 1.0, base)["rms_error_true_deg"])
    tde = max(diag.injected_run("impc", "tde", 1.0, base)["rms_error_true_deg"])
    state = max(diag.injected_run("impc", "state", 1.0, base)["rms_error_true_deg"])
    assert tde > 4 * clean and state < 1.2 * clean, (clean, tde, state)
    unconstrained = diag.injected_run("impc", "tde", 1.0, [*base, "impc.state_constraints=false"])
    assert max(unconstrained["rms_error_true_deg"]) < 1.2 * clean

"""The simulated arm: sensing, zero-order hold, the TDE condition and the torque budget."""

from __future__ import annotations

import math
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from conftest import make_cfg

from impc_bench.config import ConfigError
from impc_bench.sim.estimator import KalmanEstimator
from impc_bench.sim.plant import ArmPlant, apply_variations, estimator_name, quantise, randomize
from impc_bench.sim.reference import CosineReference
from impc_bench.sim.robot import Robot

pytestmark = pytest.mark.default_plant  # the product's plant: these check its numerics (conftest.py)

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
    assert ArmPlant.from_config(cfg, 0.001).substeps == 8  # default: eight 0.125 ms RK4 steps per control period
    # with several physics steps per period the torque is held over all of them
    plant = ArmPlant.from_config(make_cfg("plant.physics_dt=0.0002", "plant.integrator=Euler"), 0.001)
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
    """RK4 at the default 0.125 ms integrates the same torques within two encoder counts of a 0.01 ms RK4 run over
    0.5 s open loop; Euler at 1 ms, for contrast, does not (the check behind the default). The friction time
    constant is the default's 0.25 ms in every run (plant.friction_regularization), so only the integration
    differs."""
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

    fine = final_state("plant.physics_dt=0.00001", "plant.friction_regularization=6.25")  # 0.25 ms, the default's
    assert np.abs(final_state() - fine).max() < 2 * count  # (1.2: the friction constraint's solve is per step)
    euler = final_state("plant.integrator=Euler", "plant.physics_dt=0.001", "plant.friction_regularization=0.0625")

    assert np.abs(euler - fine).max() > 5 * count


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


# --- the plant's pieces, each against a hand computation --------------------------------------------------

_ONE_LINK = """<mujoco><worldbody><body name="link"><joint name="j" type="hinge" axis="0 1 0" damping="0.2"
frictionloss="0.05"/><geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.02" mass="1"/></body></worldbody>
<actuator><motor joint="j" gear="1" ctrlrange="-2 2" ctrllimited="true"/></actuator></mujoco>"""


def _payload_and_links(model: mujoco.MjModel) -> tuple[int, list[int]]:
    """The payload body's id and the link bodies (every body but the world body 0 and the payload)."""
    payload = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "payload")
    return payload, [b for b in range(1, model.nbody) if b != payload]


def test_variations_scale_every_link_but_not_the_world_or_the_payload():
    """robot.mass_scale scales each link's mass and inertia (bodies 1.., not the world body 0 and not the
    payload), robot.payload_mass sets the payload point mass (1e-9 kg for 0: MuJoCo needs a mass), and
    robot.friction_scale both frictions; payload_mass > 0 without a payload body is a one-line error."""
    nominal = Robot.load(make_cfg().robot.model_path).model_copy()
    payload, links = _payload_and_links(nominal)
    assert payload > 0 and len(links) == 3
    for payload_mass, expected in ((0.0, 1e-9), (0.4, 0.4)):
        model = Robot.load(make_cfg().robot.model_path).model_copy()
        model.body_mass[0], model.body_inertia[0] = 5.0, 0.5  # a sentinel on the world body: left alone
        apply_variations(model, payload_mass, 1.3, 0.6)
        np.testing.assert_allclose(model.body_mass[links], 1.3 * nominal.body_mass[links], rtol=1e-15)
        np.testing.assert_allclose(model.body_inertia[links], 1.3 * nominal.body_inertia[links], rtol=1e-15)
        assert model.body_mass[0] == 5.0 and (model.body_inertia[0] == 0.5).all()
        assert model.body_mass[payload] == expected and (model.body_inertia[payload] == 1e-12).all()
        np.testing.assert_allclose(model.dof_damping, 0.6 * nominal.dof_damping, rtol=1e-15)
        np.testing.assert_allclose(model.dof_frictionloss, 0.6 * nominal.dof_frictionloss, rtol=1e-15)
    bare = mujoco.MjModel.from_xml_string(_ONE_LINK)
    apply_variations(bare, 0.0, 2.0, 1.0)  # no payload body and no payload: fine
    assert bare.body_mass[1] == pytest.approx(2.0, rel=1e-12)
    with pytest.raises(ConfigError, match=r"^robot\.payload_mass > 0 needs a body named 'payload' in the MJCF model$"):
        apply_variations(bare, 0.1, 1.0, 1.0)


def test_randomize_draws_both_sides_of_the_spread_in_order_and_applies_them():
    """robot.randomize = s: link-mass, damping and Coulomb factors drawn in that order from U(1 - s, 1 + s)
    (one generator), applied to mass and inertia, damping and frictionloss; the record holds the results."""
    robot = Robot.load(make_cfg().robot.model_path)
    nominal = robot.model_copy()
    payload, links = _payload_and_links(nominal)
    spread, drawn = 0.3, []
    for seed in range(30):
        model = robot.model_copy()
        record = randomize(model, spread, np.random.default_rng(seed))
        expected = np.random.default_rng(seed).uniform(1 - spread, 1 + spread, 3 + 3 + 3)
        factors = record["link_mass_factor"] + record["damping_factor"] + record["frictionloss_factor"]
        np.testing.assert_array_equal(factors, expected)
        mass = np.array(record["link_mass_factor"])
        np.testing.assert_allclose(model.body_mass[links], nominal.body_mass[links] * mass, rtol=1e-15)
        np.testing.assert_allclose(model.body_inertia[links], nominal.body_inertia[links] * mass[:, None], rtol=1e-15)
        np.testing.assert_allclose(model.dof_damping, nominal.dof_damping * record["damping_factor"], rtol=1e-15)
        np.testing.assert_allclose(model.dof_frictionloss, nominal.dof_frictionloss * record["frictionloss_factor"],
                                   rtol=1e-15)
        assert record["link_mass"] == model.body_mass[links].tolist()
        assert record["damping"] == model.dof_damping.tolist()
        assert record["frictionloss"] == model.dof_frictionloss.tolist()
        drawn.extend(factors)
    assert min(drawn) < 1 - 0.9 * spread and max(drawn) > 1 + 0.9 * spread
    off = ArmPlant.from_config(make_cfg("robot.randomize=0"), 0.001)
    assert off.randomized is None
    np.testing.assert_array_equal(off.model.body_mass, nominal.body_mass)


def test_from_config_seeds_the_plant_with_the_runs_seed():
    """Without a generator the plant draws from default_rng(seed): the same seed, the same arm."""
    a, b = (ArmPlant.from_config(make_cfg("robot.randomize=0.2", "seed=11"), 0.001) for _ in range(2))
    c = ArmPlant.from_config(make_cfg("robot.randomize=0.2", "seed=12"), 0.001)
    given = ArmPlant.from_config(make_cfg("robot.randomize=0.2", "seed=12"), 0.001, np.random.default_rng(11))
    assert a.randomized == b.randomized == given.randomized != c.randomized


@pytest.mark.parametrize("estimator, cutoff, expected", [
    (None, 0.0, "difference"), (None, 20.0, "lowpass"), ("difference", 0.0, "difference"),
    ("difference", 0.5, "lowpass"), ("lowpass", 20.0, "lowpass"), ("lowpass", 0.5, "lowpass"),
    ("kalman", 0.0, "kalman"), ("kalman", 5.0, "kalman"),
])
def test_estimator_name_keeps_the_cutoff_switch(estimator, cutoff, expected):
    """sensor.estimator (absent in older configs: difference), with the old switch: difference plus a cut-off
    > 0 Hz is the low-pass."""
    sensor = SimpleNamespace(velocity_filter_hz=cutoff)
    if estimator is not None:
        sensor.estimator = estimator
    assert estimator_name(sensor) == expected


def test_estimator_name_refusals_are_one_line():
    with pytest.raises(ConfigError, match=r"^sensor\.estimator='ukf' is not allowed: expected one of \('difference'"):
        estimator_name(SimpleNamespace(estimator="ukf", velocity_filter_hz=0.0))
    with pytest.raises(ConfigError, match=r"^sensor\.estimator='lowpass' is not allowed with "
                                          r"sensor\.velocity_filter_hz=0: expected a cut-off > 0 Hz \(or "
                                          r"sensor\.estimator=difference\)$"):
        estimator_name(SimpleNamespace(estimator="lowpass", velocity_filter_hz=0.0))


@pytest.mark.parametrize("override, key", [
    ("sensor.encoder_counts_per_rev=[1000,2000]", "sensor.encoder_counts_per_rev"),
    ("sensor.encoder_counts_per_rev=1000.5", "sensor.encoder_counts_per_rev"),
    ("sensor.gear_ratio=[100,100]", "sensor.gear_ratio")])
def test_per_joint_sensor_keys_are_named_when_refused(override, key):
    with pytest.raises(ConfigError, match="^" + key.replace(".", r"\.")):
        ArmPlant.from_config(make_cfg(override), 0.001)


@pytest.mark.parametrize("cutoff", [0.0, 0.7, 40.0])
def test_velocity_lowpass_by_hand(cutoff):
    """sensor.velocity_filter_hz = f: y(k) = a y(k-1) + (1 - a) v(k), a = exp(-2 pi f ts), v the backward
    difference, y(-1) = 0 at rest; f = 0: y = v. Poses set by hand, so only the sensor is tested."""
    ts = 0.002
    plant = ArmPlant.from_config(make_cfg(f"sensor.velocity_filter_hz={cutoff}"), ts)
    assert plant.ts == ts and plant.estimator_name == ("lowpass" if cutoff else "difference") and plant.kalman is None
    assert plant.qdd_estimate is None and plant.q_seen is plant.q_meas
    q0 = np.array([0.1, -0.2, 0.3])
    plant.reset(q0)
    np.testing.assert_array_equal(plant.qd_meas, 0.0)  # at rest before t = 0
    a = math.exp(-2 * math.pi * cutoff * ts)
    y, previous = np.zeros(3), quantise(q0, plant.resolution, np.zeros(3))
    rng = np.random.default_rng(5)
    pose = q0.copy()
    for k in range(12):
        if k:  # k = 0: still at rest, the first reading after the reset is zero velocity
            pose = pose + rng.normal(0, 2e-3, 3)
        plant.data.qpos[:] = pose
        plant.measure()
        reading = quantise(pose, plant.resolution, np.zeros(3))
        v = (reading - previous) / ts
        y = a * y + (1 - a) * v if cutoff > 0 else v
        np.testing.assert_allclose(plant.qd_meas, y, rtol=1e-12, atol=1e-12)
        previous = reading
    assert np.abs(v).max() > 0.1  # the raw difference the filter smooths


@pytest.mark.parametrize("counts", [0.5, 2.0])
def test_encoder_noise_is_the_episode_generators_draws_in_order(counts):
    """sensor.noise_counts = c: reading k is round(q / delta + c n_k) delta, n_k the k-th row of the
    episode generator's standard normals (drawn ArmPlant.NOISE_BLOCK rows at a time, the first block at the
    reset's reading), so a run is repeatable draw for draw."""
    plant = ArmPlant.from_config(make_cfg(f"sensor.noise_counts={counts}"), 0.001, np.random.default_rng(8))
    draws = np.random.default_rng(8).standard_normal((2 * ArmPlant.NOISE_BLOCK, 3))
    pose = np.array([0.1, 0.2, 0.3])
    plant.reset(pose)
    res = plant.resolution
    steps = list(range(1, 6)) + list(range(ArmPlant.NOISE_BLOCK - 2, ArmPlant.NOISE_BLOCK + 3))
    for k in range(1, steps[-1] + 1):
        plant.measure()
        if k in steps:
            np.testing.assert_array_equal(plant.q_meas, np.rint(pose / res + counts * draws[k]) * res)


def test_holding_torque_is_the_gravity_load_over_the_gears_within_the_limit():
    plant = ArmPlant.from_config(make_cfg("robot=panda7"), 0.001)
    pose = np.array([0.0, 0.8, 0.0, -1.2, 0.0, 1.5, 0.0])
    plant.reset(pose)
    bias = plant.data.qfrc_bias.copy()
    gear = plant.model.actuator_gear[:, 0]
    np.testing.assert_allclose(plant.holding_torque(), np.clip(bias / gear, -plant.torque_limit, plant.torque_limit))
    plant.model.actuator_gear[:, 0] = 2.0  # the division by the gear, on a geared copy
    plant.torque_limit[:] = 0.25 * np.abs(bias / 2.0).max()  # some joints' loads beyond it, on both signs
    expected = np.clip(bias / 2.0, -plant.torque_limit, plant.torque_limit)
    assert (expected == plant.torque_limit).any() and (expected == -plant.torque_limit).any()
    assert (np.abs(expected) < plant.torque_limit).any()
    np.testing.assert_array_equal(plant.holding_torque(), expected)


def test_disturbance_is_the_applied_joint_force():
    plant = ArmPlant.from_config(make_cfg(), 0.001)
    plant.reset(np.zeros(3))
    plant.disturb(np.array([0.0, 1.5, -0.5]))
    np.testing.assert_array_equal(plant.data.qfrc_applied, [0.0, 1.5, -0.5])


def test_failure_names_what_went_wrong():
    """A NaN or inf state; a position or velocity beyond the divergence bounds on either side, on one
    joint; a MuJoCo warning by name; None for a state inside them."""
    plant = ArmPlant.from_config(make_cfg(), 0.001)
    plant.reset(np.zeros(3))
    p_lim, v_lim = plant.divergence_position, plant.divergence_velocity
    assert plant.failure() is None
    cases = [((np.nan, 0, 0), (0, 0, 0), "non-finite state"), ((0, 0, 0), (0, np.inf, 0), "non-finite state"),
             ((0, 1.01 * p_lim, 0), (0, 0, 0), f"joint position beyond {p_lim} rad"),
             ((0, 0, -1.01 * p_lim), (0, 0, 0), f"joint position beyond {p_lim} rad"),
             ((0, 0, 0), (1.01 * v_lim, 0, 0), f"joint velocity beyond {v_lim} rad/s"),
             ((0, 0, 0), (0, -1.01 * v_lim, 0), f"joint velocity beyond {v_lim} rad/s"),
             ((0.99 * p_lim, -0.99 * p_lim, 0), (0.99 * v_lim, -0.99 * v_lim, 0), None)]
    for q, qd, reason in cases:
        plant.data.qpos[:], plant.data.qvel[:] = q, qd
        assert plant.failure() == reason, (q, qd)
    plant.data.qpos[:], plant.data.qvel[:] = 0.0, 0.0
    plant.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 1
    assert plant.failure() == "MuJoCo warning mjWARN_BADQACC"


def test_kalman_estimate_is_what_the_controllers_see():
    """sensor.estimator=kalman: q_seen, qd_meas and qdd_estimate are the filter's q-hat, qdot-hat and
    qddot-hat after each reading of the encoder (q_meas stays the raw reading)."""
    plant = ArmPlant.from_config(make_cfg("sensor.estimator=kalman"), 0.001)
    assert plant.estimator_name == "kalman" and isinstance(plant.kalman, KalmanEstimator)
    twin = KalmanEstimator(0.001, float(make_cfg().sensor.kalman_jerk), plant.resolution, 0.0)
    plant.reset(np.zeros(3))
    twin.reset(plant.q_meas)
    for _ in range(30):
        plant.advance(np.array([2.0, -1.0, 0.5]))
        plant.measure()
        twin.update(plant.q_meas)
        assert plant.q_seen is plant.kalman.q and plant.qdd_estimate is plant.kalman.qdd
        np.testing.assert_array_equal(plant.q_seen, twin.q)
        np.testing.assert_array_equal(plant.qd_meas, twin.qd)
        np.testing.assert_array_equal(plant.qdd_estimate, twin.qdd)
    assert not np.array_equal(plant.q_seen, plant.q_meas)

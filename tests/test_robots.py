"""Any arm: the joint count from the model, the planar2 rig, and clear errors for arms we cannot drive."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pandas as pd
import pytest
from conftest import make_cfg
from test_cli import run_cli

from impc_bench.config import JointLimits, joint_limits
from impc_bench.controllers import build_controller
from impc_bench.sim.reference import CosineReference, ReferenceTable
from impc_bench.sim.robot import joint_count, model_file
from impc_bench.sim.scenarios import reference_demand, reference_peaks
from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs
from impc_bench.util.paths import CONF_DIR


def test_planar2_runs_every_controller_with_two_joints():
    cfg = make_cfg("robot=planar2", "duration=3")
    assert joint_count(cfg.robot.model_path) == 2
    for spec in resolve_runs(cfg):
        result = run_episode(cfg, spec)
        s = result.summary
        assert not s["diverged"] and s["completed"], spec.controller
        assert len(s["rms_error_deg"]) == 2 and max(s["max_abs_error_deg"]) < 0.5, (spec.controller, s)
        assert result.signals["torque"].shape == (3000, 2)


def test_planar2_gbar_satisfies_remark_1():
    # ||I - M^-1(q) gbar^-1||_2 < 1 over the reference's range (the TDE's convergence condition)
    cfg = make_cfg("robot=planar2")
    model = mujoco.MjModel.from_xml_path(model_file(cfg.robot.model_path))
    data = mujoco.MjData(model)
    inverse_gbar = np.diag(1.0 / np.asarray(cfg.tdc.gbar))
    worst = 0.0
    for q1 in np.linspace(0, 2 * cfg.reference.amplitude[0], 6):
        for q2 in np.linspace(-0.2, 2 * cfg.reference.amplitude[1] + 0.1, 6):
            data.qpos[:] = [q1, q2]
            mujoco.mj_forward(model, data)
            mass = np.zeros((2, 2))
            mujoco.mj_fullM(model, data, mass)
            worst = max(worst, np.linalg.norm(np.eye(2) - np.linalg.solve(mass, inverse_gbar), 2))
    assert worst < 0.7


def test_planar2_cli_files_follow_n(tmp_path):
    proc = run_cli(tmp_path, "robot=planar2", "controller=impc", "duration=0.3")
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_csv(tmp_path / "run" / "timeseries.csv")
    assert "torque_2" in frame and "torque_3" not in frame
    assert len(json.loads((tmp_path / "run" / "summary.json").read_text())["max_abs_torque"]) == 2
    assert (tmp_path / "run" / "tracking.png").stat().st_size > 10_000


ARM = """<mujoco><worldbody><body pos="0 0 1"><joint name="a" type="{kind}" axis="0 1 0"/>
<inertial pos="0 0 -0.1" mass="0.5" diaginertia="0.01 0.01 0.001"/>
<body pos="0 0 -0.2"><joint name="b" type="hinge" axis="0 1 0"/>
<inertial pos="0 0 -0.1" mass="0.3" diaginertia="0.005 0.005 0.001"/></body></body></worldbody>
<actuator>{actuators}</actuator></mujoco>"""
MOTORS = '<motor joint="a" ctrlrange="-3 3"/><motor joint="b" ctrlrange="-3 3"/>'


@pytest.mark.parametrize("kind,actuators,needle", [
    ("hinge", '<position joint="a" kp="10" ctrlrange="-3 3"/><motor joint="b" ctrlrange="-3 3"/>', "not a motor"),
    ("ball", MOTORS, "mjJNT_BALL"),
    ("hinge", '<motor joint="a" ctrlrange="-3 3"/>', "driven by 0 actuators"),
    ("hinge", '<motor joint="b" ctrlrange="-3 3"/><motor joint="a" ctrlrange="-3 3"/>', "joint order"),
    ("hinge", '<motor joint="a"/><motor joint="b" ctrlrange="-3 3"/>', "ctrlrange"),
    ("hinge", "", "driven by 0 actuators"),  # a model without actuators
])
def test_arms_we_cannot_drive_are_refused_in_one_line(tmp_path, kind, actuators, needle):
    arm = tmp_path / "arm.xml"
    arm.write_text(ARM.format(kind=kind, actuators=actuators))
    proc = run_cli(tmp_path, f"robot.model_path={arm}", "controller=tdc", "duration=0.1",
                   "reference.amplitude=[0.1,0.1]", "reference.offset=[0,0]", "tdc.gbar=[10,10]", "tsmc.gbar=[10,10]",
                   "impc.gbar=[10,10]", "tsmc.epsilon=[0.1,0.1]", "impc.r_weights=[5,5]", "metric.gbar=[10,10]",
                   "metric.r_weights=[5,5]")
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "robot.model_path" in lines[0] and needle in lines[0], (
        proc.stderr)


def test_a_drivable_own_arm_runs_and_wrong_length_lists_are_named(tmp_path):
    arm = tmp_path / "arm.xml"
    arm.write_text(ARM.format(kind="hinge", actuators=MOTORS))
    two = ["reference.amplitude=[0.1,0.1]", "reference.offset=[0,0]", "tdc.gbar=[10,30]", "tsmc.gbar=[10,30]",
           "impc.gbar=[10,30]", "tsmc.epsilon=[0.1,0.1]", "impc.r_weights=[5,5]", "metric.gbar=[10,30]",
           "metric.r_weights=[5,5]",
           "robot.limits.torque=2.5"]  # below its 3 N m motors: Table I's 4 N m would never bind (refused)
    proc = run_cli(tmp_path, f"robot.model_path={arm}", "controller=tdc", "duration=0.2", *two)
    assert proc.returncode == 0, proc.stderr
    bad = run_cli(tmp_path, f"robot.model_path={arm}", "controller=tdc", "duration=0.2", "reference.amplitude=[0.1]")
    lines = [line for line in bad.stderr.splitlines() if line.strip()]
    assert bad.returncode == 2 and len(lines) == 1 and "one per joint" in lines[0], bad.stderr


# ---------------------------------------------------------------------------------------------
# every robot of conf/robot/, the Panda, and Scenarios 1-5 derived from a robot's own numbers

ROBOTS = sorted(p.stem for p in (CONF_DIR / "robot").glob("*.yaml"))


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_robot_runs_scenario_1_within_limits_and_tracks(robot):
    # the acceptance: 5 s, IMPC, TDC and TSMC, no divergence, arrays of the robot's joint
    # count, IMPC's torque within its limit and its RMS error below 1 deg on every joint
    cfg = make_cfg(f"robot={robot}", "duration=5")
    if cfg.robot.transmission.kind == "elastic":  # a gear spring needs the product's step (the calibrated arm's
        cfg = make_cfg(f"robot={robot}", "duration=5", "plant.physics_dt=0.000125")  # x20 stiffness: 1 ms diverges
    n = joint_count(cfg.robot.model_path)
    for spec in resolve_runs(cfg):
        s = run_episode(cfg, spec).summary
        assert not s["diverged"] and s["completed"], (robot, spec.controller, s["divergence_reason"])
        for key in ("rms_error_deg", "max_abs_torque", "rms_delta_u", "hardware_limit_fraction_per_joint"):
            assert len(s[key]) == n, (robot, key)
        assert len(s["limits"]["torque"]) == n
        if spec.controller == "impc":
            assert all(t <= lim + 1e-9 for t, lim in zip(s["max_abs_torque"], s["limits"]["torque"])), (robot, s)
            assert max(s["rms_error_deg"]) < 1.0, (robot, s["rms_error_deg"])


def test_panda_model_numbers_and_gbar_satisfy_remark_1():
    cfg = make_cfg("robot=panda7")
    model = mujoco.MjModel.from_xml_path(model_file(cfg.robot.model_path))
    assert joint_count(cfg.robot.model_path) == 7
    # the published masses (Gaz et al. 2019 / franka_description) and torque limits
    masses = [model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"link{i}")] for i in range(1, 8)]
    assert masses == pytest.approx([4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522])
    assert model.actuator_ctrlrange[:, 1].tolist() == [87, 87, 87, 87, 12, 12, 12]
    # IMPC's and the metric's gbar are the Remark-1 start (impc_bench/sim/remark1.py): every eigenvalue of
    # I - M^-1(q) gbar^-1 inside the unit circle along the reference
    from impc_bench.sim.remark1 import mass_matrices, remark1_gbar, tde_spectral_radius

    reference = CosineReference.from_config(cfg.reference)
    masses = mass_matrices(model_file(cfg.robot.model_path), reference)
    start, _, _ = remark1_gbar(masses)
    for key in ("impc", "metric"):
        assert np.allclose(getattr(cfg, key).gbar, start, rtol=1e-3, atol=0.006), key
    assert tde_spectral_radius(masses, np.asarray(cfg.impc.gbar)) < 1.0
    q, _, _ = reference.sample(np.linspace(0, reference.period, 40))
    # the reference stays inside Franka's real (one-sided) joint ranges
    low = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    high = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    assert (q > low).all() and (q < high).all()


def test_paper_arm_scenarios_stay_table_1():
    table_1 = {"1": (2.0, 2.0, 4.0), "2": (2.0, 2.0, 2.0), "3": (1.1, 2.0, 4.0), "4": (2.0, 0.8, 4.0),
               "5": (1.1, 2.0, 2.0)}
    for name, (p, v, t) in table_1.items():
        (spec, *_) = resolve_runs(make_cfg(f"scenario='{name}'"))
        assert spec.limits == JointLimits((p,) * 3, (v,) * 3, (t,) * 3), name


def test_derived_scenarios_tighten_one_joint_below_what_the_reference_needs():
    cfg = make_cfg("robot=panda7")
    own = joint_limits("robot.limits", cfg.robot.limits, 7)
    reference = CosineReference.from_config(cfg.reference)
    start, far, speed = reference_peaks(reference)
    demand, hold = reference_demand(model_file(cfg.robot.model_path), reference)
    limits = {name: resolve_runs(make_cfg("robot=panda7", f"scenario='{name}'"))[0].limits for name in "12345"}
    assert limits["1"] == own
    for name, kinds in {"2": ["torque"], "3": ["position"], "4": ["velocity"], "5": ["torque", "position"]}.items():
        for kind in ("position", "velocity", "torque"):
            changed = [j for j in range(7) if getattr(limits[name], kind)[j] != getattr(own, kind)[j]]
            assert len(changed) == (1 if kind in kinds else 0), (name, kind, changed)
            if changed:
                j = changed[0]
                need = {"position": far[j], "velocity": speed[j], "torque": demand[j]}[kind]
                assert getattr(limits[name], kind)[j] < need  # the tightened limit binds
    # position: the joint travelling farthest away from q = 0, at |q0| + 0.7 of that travel
    j = int(np.argmax(far - start))
    assert limits["3"].position[j] == pytest.approx(start[j] + 0.7 * (far[j] - start[j]))
    # torque: the joint with the largest dynamic margin over its gravity load (share of its limit),
    # at the load plus 0.7 of the margin: it binds, and the arm can still hold itself
    j = int(np.argmax((demand - hold) / np.array(own.torque)))
    assert limits["2"].torque[j] == pytest.approx(hold[j] + 0.7 * (demand[j] - hold[j]))
    assert hold[j] < limits["2"].torque[j] < demand[j]


PENDULUM = """<mujoco><option gravity="0 0 -9.81"/><worldbody><body pos="0 0 1">
<joint name="a" type="hinge" axis="0 1 0" damping="0.2" frictionloss="0.3"/>
<inertial pos="0 0 -0.25" mass="2.0" diaginertia="0.01 0.01 0.001"/></body></worldbody>
<actuator><motor joint="a" ctrlrange="-20 20"/></actuator></mujoco>"""


def test_reference_demand_is_the_inverse_dynamics_of_a_pendulum(tmp_path):
    arm = tmp_path / "pendulum.xml"
    arm.write_text(PENDULUM)
    reference = CosineReference(np.array([0.6]), 2.0, np.array([0.1]))
    demand, hold = reference_demand(str(arm), reference, samples=4000)
    t = np.linspace(0, 2.0, 4000, endpoint=False)
    w = 2 * np.pi / 2.0
    q, qd, qdd = 0.1 + 0.6 * (1 - np.cos(w * t)), 0.6 * w * np.sin(w * t), 0.6 * w * w * np.cos(w * t)
    inertia = 0.01 + 2.0 * 0.25 ** 2  # about the joint (parallel axes)
    tau = inertia * qdd + 2.0 * 9.81 * 0.25 * np.sin(q) + 0.2 * qd + 0.3 * np.sign(qd)
    assert demand[0] == pytest.approx(np.abs(tau).max(), rel=1e-6)
    assert hold[0] == pytest.approx(2.0 * 9.81 * 0.25 * np.abs(np.sin(q)).max(), rel=1e-6)


def test_bad_tighten_and_fractions_are_refused_in_one_line(tmp_path):
    for override, key in (("scenario.tighten=[speed]", "scenario.tighten"),
                          ("scenario.derive.torque_fraction=1.5", "scenario.derive.torque_fraction"),
                          ("robot.limits.torque=[87,87,87]", "robot.limits.torque")):
        proc = run_cli(tmp_path, "robot=panda7", "scenario='2'", "duration=0.1", override)
        lines = [line for line in proc.stderr.splitlines() if line.strip()]
        assert proc.returncode == 2 and len(lines) == 1 and key in lines[0], (override, proc.stderr)


def test_panda_three_gbar_values_are_refused_in_one_line(tmp_path):
    proc = run_cli(tmp_path, "robot=panda7", "controller=tdc", "duration=0.1", "tdc.gbar=[14,32,80]")
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "tdc.gbar" in lines[0] and "7 numbers" in lines[0], proc.stderr


def test_panda_split_joints_matches_the_single_qp_with_constraints_active():
    # Scenario 3 on the Panda: one joint's position limit binds; the per-joint QPs (with the
    # unconstrained shortcut) must give the single QP's torques
    cfg = make_cfg("robot=panda7", "scenario='3'", "duration=1.5")
    (spec,) = resolve_runs(cfg)
    recorded = run_episode(cfg, spec)
    q, qd, u = (recorded.signals[k] for k in ("q_meas", "qd_meas", "torque"))
    reference = CosineReference.from_config(cfg.reference)
    table = ReferenceTable.build(reference, spec.ts, len(q), spec.horizon + 2)
    torques = {}
    for split in (True, False):
        cfg.impc.split_joints = split
        ctrl = build_controller(cfg, spec)
        ctrl.reset(table, q[0].copy())
        out = []
        for k in range(len(q)):
            out.append(ctrl.step(k, q[k], qd[k], u[k - 1] if k else np.zeros(7)).copy())
        torques[split] = np.array(out)
    assert np.abs(torques[True] - torques[False]).max() < 1e-5
    # the binding joint's limit is active somewhere in the episode (not a vacuous comparison)
    assert (np.abs(q).max(axis=0) > 0.95 * np.array(spec.limits.position)).any()


def test_episode_starts_held_at_rest_under_its_gravity_load():
    # the Panda's start pose carries a gravity load (18.6 N m on joint 4): the torque applied before
    # t = 0 holds it there, so a motionless reference is held from the first step (no start-up sag)
    cfg = make_cfg("robot=panda7", "controller=tdc", "duration=0.3", "reference.amplitude=[0,0,0,0,0,0,0]")
    (spec,) = resolve_runs(cfg)
    result = run_episode(cfg, spec)
    assert np.abs(result.signals["torque"][0, 3]) > 15.0
    assert result.summary["max_abs_error_deg"][3] < 0.01
    from impc_bench.sim.plant import ArmPlant

    plant = ArmPlant.from_config(cfg, spec.ts, np.random.default_rng(0))
    plant.reset(np.asarray(cfg.reference.offset, float))
    assert np.allclose(plant.holding_torque(), plant.data.qfrc_bias)


def test_remark1_start_is_the_largest_stable_beta_on_the_grid():
    from impc_bench.sim.remark1 import mass_matrices, remark1_gbar, tde_spectral_radius

    cfg = make_cfg("robot=panda7")
    masses = mass_matrices(model_file(cfg.robot.model_path), CosineReference.from_config(cfg.reference))
    gbar, beta, radius = remark1_gbar(masses)
    assert radius < 1.0 and beta < 1.0
    assert np.allclose(gbar, 1.0 / (beta * np.diag(masses[0])))
    assert tde_spectral_radius(masses, gbar * 0.9) >= 1.0  # the previous grid step (beta / 0.9) is not stable
    # planar2: gbar = 1 / M_ii(0) already satisfies it (its configured values)
    cfg2 = make_cfg("robot=planar2")
    gbar2, beta2, _ = remark1_gbar(mass_matrices(model_file(cfg2.robot.model_path),
                                                 CosineReference.from_config(cfg2.reference)))
    assert beta2 == 1.0 and np.allclose(gbar2, cfg2.tdc.gbar, rtol=0.01)


def test_scenario_6_and_ts_sweep_follow_the_robots_own_limits():
    s3 = resolve_runs(make_cfg("robot=panda7", "scenario='3'"))[0].limits
    own = joint_limits("robot.limits", make_cfg("robot=panda7").robot.limits, 7)
    runs = {spec.variant: spec for spec in resolve_runs(make_cfg("robot=panda7", "scenario='6'"))}
    assert sorted(runs) == ["s1_N12", "s1_N15", "s1_N8", "s3_N12", "s3_N15", "s3_N8"]
    for name, spec in runs.items():
        assert spec.limits == (s3 if name.startswith("s3") else own), name
        assert spec.horizon == int(name.rsplit("N", 1)[1])
    sweep = resolve_runs(make_cfg("robot=panda7", "scenario=ts_sweep", "duration=0.2"))
    assert [spec.ts for spec in sweep] == [0.001, 0.005, 0.01, 0.02] and all(s.limits == own for s in sweep)
    summary = run_episode(make_cfg("robot=panda7", "scenario=ts_sweep", "duration=0.2"), sweep[-1]).summary
    assert summary["completed"] and len(summary["rms_error_deg"]) == 7


def test_encoder_per_joint_and_its_length_checked(tmp_path):
    from impc_bench.sim.plant import ArmPlant

    counts = [524288, 524288, 524288, 524288, 4096, 4096, 4096]
    cfg = make_cfg("robot=panda7", f"sensor.encoder_counts_per_rev=[{','.join(map(str, counts))}]",
                   "sensor.gear_ratio=[1,1,1,1,100,100,100]")
    resolve_runs(cfg)
    plant = ArmPlant.from_config(cfg, 0.001, np.random.default_rng(0))
    expected = 2 * np.pi / (np.array(counts, float) * np.array([1, 1, 1, 1, 100, 100, 100], float))
    np.testing.assert_allclose(plant.resolution, expected, rtol=1e-15)
    plant.reset(np.full(7, 0.3))
    plant.measure()
    counts_read = plant.q_meas / plant.resolution
    np.testing.assert_allclose(counts_read, np.round(counts_read), atol=1e-6)  # whole counts of each joint's own
    for override in ("sensor.encoder_counts_per_rev=[2000,2000,2000]", "sensor.gear_ratio=[1,1,1,1,1,1,-1]"):
        proc = run_cli(tmp_path, "robot=panda7", "controller=tdc", "duration=0.1", override)
        lines = [line for line in proc.stderr.splitlines() if line.strip()]
        assert proc.returncode == 2 and len(lines) == 1 and "sensor." in lines[0] and "one per joint" in lines[0], (
            override, proc.stderr)

"""The plant of issue 27: friction tied to the physics step, an elastic transmission, actuator dynamics."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from conftest import make_cfg

from impc_bench.config import ConfigError
from impc_bench.sim.plant import FRICTION_STEPS, ArmPlant, friction_time_constant
from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs

pytestmark = pytest.mark.default_plant  # the product's plant: these check its numerics (conftest.py)

ELASTIC = ("robot=arm3dof_elastic",)


def _creep_velocity(cfg, load: float = 1.0, seconds: float = 0.3) -> float:
    """Joint 1's velocity under a constant torque below its Coulomb friction (1.3 N m), after it settled."""
    plant = ArmPlant.from_config(cfg, 0.001)
    plant.reset(np.zeros(3))
    for _ in range(int(seconds / 0.001)):
        plant.advance(np.array([load, 0.0, 0.0]))
    return float(plant.qd_true[0])


def test_coulomb_creep_is_proportional_to_the_friction_time_constant():
    """Below its Coulomb friction a joint creeps at a velocity proportional to the friction-loss time constant
    (the regularised Coulomb law of docs/model.md): halving plant.friction_regularization halves it, and the
    time constant is FRICTION_STEPS physics steps times the factor, whatever the step."""
    base = _creep_velocity(make_cfg())
    half = _creep_velocity(make_cfg("plant.friction_regularization=0.25"))
    finer = _creep_velocity(make_cfg("plant.physics_dt=0.00025", "plant.friction_regularization=0.25"))  # 0.25 ms
    assert 0 < base < 0.003  # creeping, far below the 0.03 rad/s velocity quantum of one count per period
    assert half == pytest.approx(base / 2, rel=0.03)
    assert finer == pytest.approx(base, rel=0.03)  # the same time constant: the same creep
    assert friction_time_constant(0.00025) == pytest.approx(FRICTION_STEPS * 0.00025)
    assert friction_time_constant(0.000125, 0.5) == pytest.approx(0.00025)  # the default: two physics steps
    # above the friction the joint accelerates: no creep law there
    assert _creep_velocity(make_cfg(), load=2.0) > 20 * base


def test_a_friction_factor_mujoco_would_clamp_is_refused():
    with pytest.raises(ConfigError, match="plant.friction_regularization"):
        resolve_runs(make_cfg("plant.friction_regularization=0.2"))


def test_the_default_plant_converges_on_a_short_episode():
    """A shortened convergence study (2 s, one start, IMPC and CTC, the default and the finest physics step and
    friction factor): the default within 5 % (or 0.002 deg) of the finest for every Table II quantity. (TDC's
    and TSMC's joint-1 errors scatter by 5-20 % between sub-count starts of a 3 s episode: stick-slip; only
    the full study's 30 s mean over five starts, results/convergence.csv, can judge them.)"""
    from impc_bench.study import convergence

    table = convergence.study(("impc", "ctc"), (0.000125, 0.0000625), (0.5, 0.25), duration=2.0, starts=1)
    verdict = convergence.default_verdict(table)
    assert len(verdict) == 8
    assert verdict["within"].all(), verdict.to_string()
    coarse = convergence.with_differences(table.assign(finest=table["physics_dt_ms"].eq(0.125)
                                                       & table["friction_regularization"].eq(0.5)))
    assert coarse["finest_mean"].notna().all()  # the comparison finds its reference per controller and quantity


def test_the_spring_torque_by_hand():
    """The gear's torque on each link is k (q_rotor - q_link) + d (qd_rotor - qd_link) with the cited stiffness
    and d = 2 zeta sqrt(k J_rotor); MuJoCo's passive force on the link DoFs is exactly that, and the rotor
    feels its opposite."""
    cfg = make_cfg(*ELASTIC)
    plant = ArmPlant.from_config(cfg, 0.001)
    plant.reset(np.zeros(3))
    for _ in range(30):
        plant.advance(np.array([2.0, -1.5, 0.8]))
    k = np.array([4700.0, 3400.0, 1000.0])
    armature = np.array([0.045, 0.008, 0.009])
    d = 2 * 0.05 * np.sqrt(k * armature)
    q, qd = plant.data.qpos, plant.data.qvel
    rotor = plant.rotor_dofs
    by_hand = k * (q[rotor] - q[:3]) + d * (qd[rotor] - qd[:3])
    assert np.abs(by_hand).max() > 0.01  # the springs carry the links' load
    np.testing.assert_allclose(plant.spring_torque(), by_hand, rtol=1e-12)
    mujoco.mj_forward(plant.model, plant.data)
    np.testing.assert_allclose(plant.data.qfrc_passive[:3], by_hand, rtol=1e-9, atol=1e-12)
    # the rotors carry the joints' damping besides the spring's reaction
    rotor_damping = np.array([0.33, 0.16, 0.09]) * qd[rotor]
    np.testing.assert_allclose(plant.data.qfrc_passive[rotor], -by_hand - rotor_damping, rtol=1e-9, atol=1e-12)


def test_the_elastic_arm_reads_its_encoders_on_the_rotors():
    soft = "robot.transmission.stiffness=10"  # soft gears: a windup of many counts
    cfg = make_cfg(*ELASTIC, soft)
    plant = ArmPlant.from_config(cfg, 0.001)
    plant.reset(np.zeros(3))
    for _ in range(50):
        plant.advance(np.array([3.0, 3.0, 1.0]))
    plant.measure()
    rotor = plant.data.qpos[plant.rotor_qpos]
    assert np.abs(rotor - plant.q_true).max() > 10 * plant.resolution.max()  # the gears wind up
    assert np.all(np.abs(plant.q_meas - rotor) <= plant.resolution / 2 + 1e-12)
    link = ArmPlant.from_config(make_cfg(*ELASTIC, soft, "sensor.encoder_side=link"), 0.001)
    link.reset(np.zeros(3))
    for _ in range(50):
        link.advance(np.array([3.0, 3.0, 1.0]))
    link.measure()
    assert np.all(np.abs(link.q_meas - link.q_true) <= link.resolution / 2 + 1e-12)
    assert link.encoder_on_rotor is False and ArmPlant.from_config(make_cfg(), 0.001).encoder_on_rotor is False


def _table2(*overrides: str, duration: float = 0.6, starts: int = 3) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Table II's quantities per controller (RMS error per joint, J): the mean over sub-count starts (as the
    convergence study's: stick-slip makes one episode's TDC joint-1 error scatter by several per cent) and its
    standard error."""
    from impc_bench.study.convergence import start_offsets

    out = {}
    for controller in ("impc", "tdc", "tsmc", "ctc"):
        base = make_cfg(f"controller={controller}", f"duration={duration}", *overrides)
        rows = []
        for offset in start_offsets(base, starts):
            cfg = make_cfg(f"controller={controller}", f"duration={duration}", *overrides,
                           f"reference.offset=[{','.join(repr(v) for v in offset)}]")
            summary = run_episode(cfg, resolve_runs(cfg)[0]).summary
            assert not summary["diverged"], (controller, summary["divergence_reason"])
            rows.append([*summary["rms_error_deg"], summary["cost_J"]])
        out[controller] = (np.mean(rows, axis=0), np.std(rows, axis=0, ddof=1) / np.sqrt(len(rows)))
    return out


def test_a_stiff_elastic_arm_is_the_rigid_arm():
    """With the gear stiffness x1000 the elastic arm's Table II is within 5 % of the rigid arm's, at the settings of
    impc-bench elastic-check (a physics step the 70 krad/s link resonance allows, friction converged on both arms:
    study/stiff_check.py), shortened to 2 s and two starts; a difference below three standard errors of the
    start-to-start spread cannot be told from it at this length (TDC's joint 1 sticks differently from one
    sub-count start to the next) and counts as equal. The full-length check: results/elastic_stiff_check.csv."""
    from impc_bench.study.stiff_check import FINE, STIFF

    stiff = _table2(*STIFF, *FINE, duration=2.0, starts=2)  # (0.6 s is all start transient, where friction rules)
    rigid = _table2(*FINE, duration=2.0, starts=2)
    for controller in rigid:
        (a, se_a), (b, se_b) = stiff[controller], rigid[controller]
        difference = np.abs(a - b)
        within = (difference <= 0.05 * np.abs(b)) | (difference <= 3.0 * np.hypot(se_a, se_b))
        assert within.all(), (controller, a, b, se_a, se_b)


@pytest.mark.parametrize("scenario", ["1", "2", "3", "4", "5"])
def test_the_elastic_arm_runs_every_controller_on_scenarios_1_to_5(scenario):
    for controller in ("impc", "tdc", "tsmc", "ctc"):
        cfg = make_cfg(*ELASTIC, f"scenario='{scenario}'", f"controller={controller}", "duration=0.5")
        summary = run_episode(cfg, resolve_runs(cfg)[0]).summary
        assert summary["robot"] == "arm3dof_elastic" and summary["completed"]
        assert math.isfinite(summary["cost_J"])


def test_a_current_loop_lags_the_command_by_its_time_constant():
    """plant.current_loop_hz: the motor torque follows a step of the command as 1 - exp(-t / tau), tau =
    1 / (2 pi f), and over each physics step the plant gets its mean there (the exact impulse); off, the torque
    is the command at once."""
    f = 200.0
    plant = ArmPlant.from_config(make_cfg(f"plant.current_loop_hz={f}"), 0.001)
    plant.reset(np.zeros(3))
    steps = 3
    for _ in range(steps):
        plant.advance(np.array([1.0, 0.0, 0.0]))
    tau, dt = 1.0 / (2 * math.pi * f), plant.model.opt.timestep
    assert plant.motor_torque[0] == pytest.approx(1.0 - math.exp(-steps * 0.001 / tau), rel=1e-12)
    # the last physics step's applied torque: the mean of 1 - exp(-t/tau) over [T - dt, T]
    t0, t1 = steps * 0.001 - dt, steps * 0.001
    mean = 1.0 - tau * (math.exp(-t0 / tau) - math.exp(-t1 / tau)) / dt
    assert plant.data.ctrl[0] == pytest.approx(mean, rel=1e-12)
    off = ArmPlant.from_config(make_cfg(), 0.001)
    assert not off.current_loop and off.model.na == 0


def test_io_latency_holds_the_previous_command_for_its_physics_steps():
    """plant.io_latency_steps=L: the previous command acts for the first L physics steps of the period."""
    late = ArmPlant.from_config(make_cfg("plant.io_latency_steps=2"), 0.001)
    late.reset(np.zeros(3))
    late.advance(np.array([2.0, 0.0, 0.0]))
    by_hand = ArmPlant.from_config(make_cfg(), 0.001)
    by_hand.reset(np.zeros(3))
    mujoco.mj_step(by_hand.model, by_hand.data, nstep=2)  # zero torque for two 0.125 ms steps
    by_hand.data.ctrl[:] = [2.0, 0.0, 0.0]
    mujoco.mj_step(by_hand.model, by_hand.data, nstep=6)
    np.testing.assert_array_equal(late.data.qvel, by_hand.data.qvel)
    with pytest.raises(ConfigError, match="plant.io_latency_steps"):
        ArmPlant.from_config(make_cfg("plant.io_latency_steps=8"), 0.001)


def test_the_stiff_check_places_starts_evenly_and_stops_on_standard_errors():
    """impc-bench elastic-check (study/stiff_check.py): the van der Corput starts fill one count evenly in every
    prefix; a controller is resolved only when every quantity's mean on both arms has a standard error of at most
    a third of the tolerance; the verdict is 5 % of the rigid mean for every quantity."""
    import pandas as pd

    from impc_bench.study import stiff_check

    assert [stiff_check.start_fraction(i) for i in range(6)] == [0.0, 0.5, 0.25, 0.75, 0.125, 0.625]
    assert sorted(stiff_check.start_fraction(i) for i in range(8)) == [i / 8 for i in range(8)]
    cfg = make_cfg()
    count = 2 * math.pi / (np.asarray(cfg.sensor.encoder_counts_per_rev) * np.asarray(cfg.sensor.gear_ratio))
    np.testing.assert_allclose(np.subtract(stiff_check.start_offset(cfg, 1), cfg.reference.offset), count / 2)

    def frame(rms1_rigid, rms1_stiff, j=10.0):
        rows = [{"controller": "tdc", "arm": arm, "start": i, "rms_error_deg_1": v, "rms_error_deg_2": 0.05,
                 "rms_error_deg_3": 0.05, "cost_J": j, "diverged": False}
                for arm, values in (("rigid", rms1_rigid), ("stiff_elastic", rms1_stiff)) for i, v in enumerate(values)]
        return pd.DataFrame(rows)

    # joint 1 at 0.15 deg: the target SE is 5 % x 0.15 / 3 = 0.0025 deg
    tight = frame([0.150, 0.151, 0.149, 0.150], [0.155, 0.156, 0.154, 0.155])
    loose = frame([0.12, 0.18, 0.13, 0.17], [0.155, 0.156, 0.154, 0.155])  # SE 0.0147 on the rigid arm
    assert stiff_check.resolved(tight) and not stiff_check.resolved(loose)
    assert not stiff_check.resolved(frame([0.15], [0.15]))  # one start has no standard error
    table = stiff_check.verdict(tight).set_index("quantity")
    assert table.loc["rms_error_deg_1", "relative_difference"] == pytest.approx(0.005 / 0.15)
    assert table["within"].all() and table["resolved"].all() and (table["starts"] == 4).all()
    far = stiff_check.verdict(frame([0.150] * 4, [0.160] * 4)).set_index("quantity")  # 6.7 %, 0.01 deg
    assert not far.loc["rms_error_deg_1", "within"]
    small = stiff_check.verdict(frame([0.010] * 4, [0.0115] * 4)).set_index("quantity")  # 15 %, though 0.0015 deg
    assert not small.loc["rms_error_deg_1", "within"]  # (no absolute floor: the line is 5 %)
    costly = stiff_check.verdict(frame([0.15] * 4, [0.15] * 4, j=0.001)).set_index("quantity")
    assert costly.loc["cost_J", "within"]  # J: the relative rule only (here equal)
    lost = tight.copy()
    lost.loc[2, "diverged"] = True  # one rigid episode diverged: no quantity of the controller is a number
    assert not stiff_check.verdict(lost)["within"].any()

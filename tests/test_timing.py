"""Computation time that costs (issue 28, part 1): timing=ideal / measured / fixed (impc_bench/sim/timing.py)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from impc_bench import ConfigError, simulate
from impc_bench.config.schema import TDCConfig
from impc_bench.controllers.tdc import TDC
from impc_bench.sim.timing import CommandSchedule, lateness_steps


def test_lateness_rounds_up_to_whole_physics_steps():
    dt = 0.000125
    assert lateness_steps(0, dt) == 0
    assert lateness_steps(1, dt) == 1  # a command does not exist before its computation ends
    assert lateness_steps(125_000, dt) == 1  # exactly one step: acts from the next step on
    assert lateness_steps(125_001, dt) == 2
    assert lateness_steps(2_000_000, dt) == 16


def test_a_late_command_acts_from_its_arrival_and_the_newest_command_wins():
    schedule = CommandSchedule(4, np.array([0.0]))
    # period 0: its command arrives 2 steps in; the holding torque acts before it
    assert schedule.period(0, np.array([1.0]), 2)[:, 0].tolist() == [0.0, 0.0, 1.0, 1.0]
    # period 1: 6 steps late (past the next instant: a deadline miss), period 1 runs on command 0 throughout
    assert schedule.period(1, np.array([2.0]), 6)[:, 0].tolist() == [1.0, 1.0, 1.0, 1.0]
    assert schedule.late == 1
    # period 2: command 2 is in time (1 step) and arrives before command 1 (due at step 10): command 1,
    # older, never undoes it
    assert schedule.period(2, np.array([3.0]), 1)[:, 0].tolist() == [1.0, 3.0, 3.0, 3.0]
    assert schedule.period(3, np.array([4.0]), 0)[:, 0].tolist() == [4.0, 4.0, 4.0, 4.0]


def test_the_schedule_as_runs_holds_what_it_holds_step_by_step_and_the_plant_steps_them_alike():
    """period_runs is period in runs (same commands at every physics step, over random lateness with misses and
    superseded commands); advance_runs steps the plant through merged runs exactly as through the same commands
    one physics step at a time, bit for bit, with and without a current loop."""
    from impc_bench.sim.plant import ArmPlant
    from impc_bench.sim.robot import Robot
    from impc_bench.study.compose import make_cfg

    rng = np.random.default_rng(3)
    steps_a, runs_b = CommandSchedule(8, np.zeros(3)), CommandSchedule(8, np.zeros(3))
    for k in range(300):
        command, late = rng.normal(size=3), int(rng.integers(0, 20))
        expected = steps_a.period(k, command, late).copy()
        runs = runs_b.period_runs(k, command, late)
        assert sum(length for length, _ in runs) == 8 and all(length > 0 for length, _ in runs)
        np.testing.assert_array_equal(np.concatenate([np.tile(c, (n, 1)) for n, c in runs]), expected)
    assert steps_a.late == runs_b.late > 0
    for loop in ("0", "2000"):
        cfg = make_cfg("plant.physics_dt=0.000125", f"plant.current_loop_hz={loop}")
        plants = [ArmPlant(Robot.from_config(cfg.robot), cfg.robot, cfg.sensor, cfg.plant, 0.001,
                           np.random.default_rng(0)) for _ in range(2)]
        for plant in plants:
            plant.reset(np.array([0.1, -0.2, 0.3]))
        schedule = CommandSchedule(8, plants[0].holding_torque())
        for k in range(200):
            runs = schedule.period_runs(k, rng.normal(size=3), int(rng.integers(0, 12)))
            plants[0].advance_runs([(1, c) for n, c in runs for _ in range(n)])
            plants[1].advance_runs(runs)
        np.testing.assert_array_equal(plants[0].data.qpos, plants[1].data.qpos)
        np.testing.assert_array_equal(plants[0].data.qvel, plants[1].data.qvel)
        np.testing.assert_array_equal(plants[0].motor_torque, plants[1].motor_torque)


class SlowTDC(TDC):
    """The paper's TDC, burning ``SPIN_MS`` of its thread's CPU time per step (a slow controller)."""

    name = "slow_tdc"
    Params = TDCConfig
    SPIN_MS = 2.0

    def step(self, k, q, qd, u_prev):
        end = time.thread_time_ns() + self.SPIN_MS * 1e6
        while time.thread_time_ns() < end:
            pass
        return super().step(k, q, qd, u_prev)


def test_a_controller_slower_than_its_period_misses_every_deadline_under_measured_timing_only():
    """2 ms of CPU time per step at ts = 1 ms: every command is late, the actuator holds older commands, the
    error grows; under timing=ideal the same controller runs as if it were instant."""
    ideal = simulate(SlowTDC, duration=0.2)
    measured = simulate(SlowTDC, duration=0.2, overrides={"timing": "measured"})
    steps = round(0.2 / 0.001)
    assert ideal.summary["timing"] == "ideal" and "late_commands" not in ideal.summary
    assert measured.summary["step_time_clock"] == "thread_cpu"
    assert measured.summary["late_commands"] == steps  # every step
    assert measured.summary["deadline_misses"] == steps
    assert measured.summary["step_time_us"]["p50"] >= 2000.0
    # TDC's estimate assumes its command acted over the last period; two periods late, it is wrong
    assert sum(measured.summary["rms_error_deg"]) > 3 * sum(ideal.summary["rms_error_deg"])
    # under timing=ideal the slow TDC is TDC: the same numbers
    assert ideal.summary["rms_error_deg"] == simulate("tdc", duration=0.2).summary["rms_error_deg"]


def test_a_fixed_compute_delay_is_reproducible_and_one_period_late_equals_a_one_period_actuation_delay():
    """timing=fixed: bit for bit the same on two runs; with the
    command exactly one period late the plant sees what plant.actuation_delay=1 gives it."""
    base = {"timing": "fixed", "timing.compute_delay": 0.001}
    first = simulate("tdc", duration=0.3, overrides=base)
    second = simulate("tdc", duration=0.3, overrides=base)
    assert first.summary["rms_error_deg"] == second.summary["rms_error_deg"]
    assert first.summary["late_commands"] == 0  # exactly one period: it acts from the next instant, in time
    delayed = simulate("tdc", duration=0.3, overrides={"plant.actuation_delay": 1})
    np.testing.assert_allclose(first.timeseries[["q_true_1", "q_true_2", "q_true_3"]].to_numpy(),
                               delayed.timeseries[["q_true_1", "q_true_2", "q_true_3"]].to_numpy(), rtol=0, atol=1e-12)


@pytest.mark.parametrize(("overrides", "key"), [
    ({"timing.mode": "late"}, "timing.mode"), ({"timing.compute_delay": 0.001}, "timing.compute_delay"),
    ({"timing": "fixed", "timing.compute_delay": -1}, "timing.compute_delay")])
def test_bad_timing_settings_are_refused_naming_the_key(overrides, key):
    with pytest.raises(ConfigError) as caught:
        simulate("tdc", duration=0.01, overrides=overrides)
    assert key in str(caught.value) and "\n" not in str(caught.value)

"""Seeded sources of trouble: encoder noise, actuation delay, plant spread, disturbances."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_cfg
from test_cli import run_cli

from impc_bench.sim.plant import ArmPlant
from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs


def _run(*overrides: str):
    cfg = make_cfg("controller=tdc", "duration=1", *overrides)
    return run_episode(cfg, resolve_runs(cfg)[0])


def _same(a, b) -> bool:
    return all(np.array_equal(a.signals[k], b.signals[k]) for k in a.signals)


def test_the_same_seed_gives_identical_records_and_other_seeds_differ():
    noisy = ("sensor.noise_counts=1", "robot.randomize=0.2")
    assert _same(_run("seed=1", *noisy), _run("seed=1", *noisy))
    assert not _same(_run("seed=1", *noisy), _run("seed=2", *noisy))
    assert not _same(_run("seed=1", "sensor.noise_counts=1"), _run("seed=2", "sensor.noise_counts=1"))


def test_with_nothing_random_the_seed_changes_nothing():
    a, b = _run("seed=1"), _run("seed=2")
    assert _same(a, b) and a.summary["cost_J"] == b.summary["cost_J"]
    assert "randomized" not in a.summary


@pytest.mark.default_plant
def test_no_delay_is_todays_loop_exactly():
    # J of this episode on the converged plant of issue 27 (0.125 ms physics step, 0.25 ms friction time constant;
    # 42.42049856827409 at 0.5 ms, 31.851841026133126 on the plant before the study), pinned: the sources of
    # trouble off change no bit
    assert _run("plant.actuation_delay=0").summary["cost_J"] == pytest.approx(41.97970307117327, rel=1e-12)
    assert _same(_run(), _run("plant.actuation_delay=0", "disturbance.magnitude=0", "sensor.noise_counts=0"))


def test_actuation_delay_shifts_what_the_plant_gets():
    delayed = _run("plant.actuation_delay=2")
    assert delayed.summary["completed"] and delayed.summary["cost_J"] != _run().summary["cost_J"]
    np.testing.assert_array_equal(delayed.signals["torque"][:2], 0.0)  # nothing arrives for two periods


def test_encoder_noise_has_the_set_standard_deviation():
    cfg = make_cfg("sensor.noise_counts=1.0")
    plant = ArmPlant.from_config(cfg, 0.001, np.random.default_rng(0))
    plant.reset(np.array([0.1, 0.2, 0.3]))
    errors = []
    for _ in range(20000):
        plant.measure()
        errors.append((plant.q_meas - plant.q_true) / plant.resolution)
    std = np.std(errors)
    assert std == pytest.approx(np.sqrt(1.0 + 1.0 / 12.0), rel=0.03)  # noise plus rounding to counts


def test_randomized_plant_is_drawn_within_the_spread_and_recorded():
    summary = _run("robot.randomize=0.3", "seed=4").summary
    drawn = summary["randomized"]
    factors = drawn["link_mass_factor"] + drawn["damping_factor"] + drawn["frictionloss_factor"]
    assert len(factors) == 3 + 3 + 3 and all(0.7 <= f <= 1.3 for f in factors)
    plant = ArmPlant.from_config(make_cfg("robot.randomize=0.3", "seed=4"), 0.001, np.random.default_rng(4))
    np.testing.assert_allclose(plant.model.dof_damping, drawn["damping"])
    np.testing.assert_allclose(plant.model.dof_damping, np.array([0.33, 0.16, 0.09]) * drawn["damping_factor"])


@pytest.mark.parametrize("kind", ["pulse", "step"])
def test_disturbance_acts_from_its_start_on_the_chosen_joint(kind):
    base = _run()
    hit = _run("disturbance.magnitude=2", "disturbance.joint=2", "disturbance.start=0.5",
               "disturbance.duration=0.1", f"disturbance.kind={kind}")
    np.testing.assert_array_equal(hit.signals["q_true"][:501], base.signals["q_true"][:501])
    moved = np.abs(hit.signals["q_true"][500:620] - base.signals["q_true"][500:620]).max(axis=0)
    assert moved[1] > 10 * max(moved[0], 1e-9) or moved[1] > 1e-3


@pytest.mark.parametrize("arg,key", [("sensor.noise_counts=-1", "sensor.noise_counts"),
                                     ("plant.actuation_delay=-1", "plant.actuation_delay"),
                                     ("robot.randomize=1", "robot.randomize"),
                                     ("disturbance.joint=4", "disturbance.joint"),
                                     ("disturbance.kind=kick", "disturbance.kind")])
def test_bad_trouble_settings_one_line(tmp_path, arg, key):
    proc = run_cli(tmp_path, arg)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and key in lines[0], proc.stderr


def test_group_stats_t_interval_by_hand():
    import pandas as pd

    from impc_bench.study.aggregate import group_stats

    values = [1.0, 2.0, 4.0]
    runs = pd.DataFrame({"controller": ["a"] * 3 + ["b"], "cost_J": values + [9.0], "diverged": [False] * 3 + [True],
                         "rms_error_deg_1": values + [1.0]})
    stats = group_stats(runs, ["controller"], metrics=("cost_J",)).set_index("controller")
    mean, std = np.mean(values), np.std(values, ddof=1)
    half = 4.302652729911275 * std / np.sqrt(3)  # t_{0.975, 2}
    assert stats.loc["a", "cost_J_mean"] == pytest.approx(mean)
    assert stats.loc["a", "cost_J_ci_low"] == pytest.approx(mean - half)
    assert stats.loc["a", "cost_J_ci_high"] == pytest.approx(mean + half)
    # a diverged run counts in the rate, never in the mean
    assert stats.loc["b", "divergence_rate"] == 1.0 and np.isnan(stats.loc["b", "cost_J_mean"])


def test_aggregate_by_writes_stats(tmp_path):
    import subprocess
    import sys

    import pandas as pd

    assert run_cli(tmp_path, "-m", "controller=tdc", "seed=0,1,2", "sensor.noise_counts=1", "duration=0.3",
                   "output.plots=false").returncode == 0
    proc = subprocess.run([sys.executable, "-m", "impc_bench.aggregate", str(tmp_path / "sweep"), "--by",
                           "controller,sensor.noise_counts"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    stats = pd.read_csv(tmp_path / "sweep" / "stats.csv")
    assert len(stats) == 1 and stats.loc[0, "runs"] == 3 and stats.loc[0, "cost_J_n"] == 3
    assert stats.loc[0, "cost_J_ci_low"] < stats.loc[0, "cost_J_mean"] < stats.loc[0, "cost_J_ci_high"]


def test_robustness_quick_writes_csv_with_ci_and_figures(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    import pandas as pd

    root = Path(__file__).resolve().parent.parent
    # (a 1 ms physics step: this checks the study's files and statistics, not the plant; conftest.py)
    proc = subprocess.run([sys.executable, "scripts/robustness.py", "--quick", "--duration", "1", "--controllers",
                           "tdc",
                           "--runs-dir", str(tmp_path / "runs"), "--results", str(tmp_path), "--",
                           "plant.physics_dt=0.001"], cwd=root,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    table = pd.read_csv(tmp_path / "robustness.csv")
    assert set(table["factor"]) == {"payload_friction", "delay", "noise", "disturbance", "randomized"}
    assert {"controller", "level", "seeds", "runs", "divergence_rate", "cost_J_mean", "cost_J_std", "cost_J_ci_low",
            "cost_J_ci_high", "rms_error_deg_1_mean", "rms_error_deg_3_ci_high", "max_abs_torque_max_mean"} <= set(
        table.columns)
    noisy = table[(table["factor"] == "noise") & (table["sensor.noise_counts"] > 0)]
    assert (noisy["runs"] == 3).all() and (noisy["cost_J_ci_high"] > noisy["cost_J_ci_low"]).all()
    for name in ("payload_friction", "delay", "noise", "randomized", "disturbance"):
        assert (tmp_path / f"robustness_{name}.png").stat().st_size > 10_000

"""The fair comparison: a score no controller can move, TSMC's laws, the sensor's velocity filter,
finite settings, and the tuning pipeline's files."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import make_cfg
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.nodes import AnyNode, FloatNode
from test_cli import run_cli

from impc_bench.config import Config, ConfigError
from impc_bench.controllers.tsmc import TSMC
from impc_bench.sim.plant import ArmPlant
from impc_bench.sim.reference import CosineReference, ReferenceTable
from impc_bench.study import tuning
from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs

ROOT = Path(__file__).resolve().parent.parent


def _episode(*overrides: str) -> dict:
    cfg = make_cfg(*overrides)
    (spec,) = resolve_runs(cfg)
    return run_episode(cfg, spec).summary


def test_a_controllers_parameters_never_change_another_controllers_score():
    base = _episode("controller=tdc", "duration=1")
    moved = _episode("controller=tdc", "duration=1", "impc.q_weights=[5000,10,50,1]", "impc.r_weights=[1,1,1]",
                     "impc.gbar=[20,40,60]", "tsmc.gbar=[5,5,5]")
    assert moved["cost_J"] == base["cost_J"]  # to the last digit
    assert moved["rms_error_deg"] == base["rms_error_deg"]
    # the metric's own constants do move it (so the test above can fail): J is linear in Q and R
    doubled = _episode("controller=tdc", "duration=1", "metric.q_weights=[1000,20,100,2]",
                       "metric.r_weights=[10,10,10]")
    assert doubled["cost_J"] == pytest.approx(2 * base["cost_J"], rel=1e-12)


def test_omega_zeta_give_the_papers_gains_and_explicit_gains_win():
    from impc_bench.controllers.base import error_gains

    cfg = make_cfg()
    assert error_gains(cfg.tdc) == (64.0, 16.0)  # omega_n = 8, zeta = 1 (Section V-A)
    assert error_gains(make_cfg("tdc.omega_n=10", "tdc.zeta=0.7").tdc) == pytest.approx((100.0, 14.0))
    assert error_gains(make_cfg("tdc.kp=100").tdc) == (100.0, 16.0)


def _tsmc(law: str, **params) -> TSMC:
    cfg = make_cfg("controller=tsmc", f"tsmc.law={law}", *[f"tsmc.{k}={v}" for k, v in params.items()])
    (spec,) = resolve_runs(cfg)
    controller = TSMC(cfg.tsmc, spec.ts, spec.horizon, spec.limits, 3)
    reference = CosineReference(np.zeros(3), 5.0, np.zeros(3))  # q_ref = 0: e = -q, s = -qd - kD q - kP int(q)
    controller.reset(ReferenceTable.build(reference, spec.ts, 10, 1), np.zeros(3))
    return controller


@pytest.mark.parametrize("law", ["constant_decay", "inverse_decay"])
def test_tsmc_gain_rises_outside_the_band_and_decays_inside_by_its_law(law):
    ts, phi, alpha = 0.001, 2.5e4, 50.0
    controller = _tsmc(law)
    eps = controller.epsilon
    zero = np.zeros(3)
    # one step far outside the band: K = ts phi |s|, with s = -qd (q = 0)
    qd = np.array([0.5, -0.2, 0.1])
    controller.step(0, zero, qd, zero)
    gain = controller.gain
    np.testing.assert_allclose(gain, ts * phi * np.abs(qd), rtol=1e-12)
    # then inside the band (|s| = eps / 4 on every joint; q = 0 keeps the integral at 0)
    s = eps / 4
    controller.step(1, zero, -s, zero)
    rate = -alpha * np.ones(3) if law == "constant_decay" else -alpha / s
    np.testing.assert_allclose(controller.gain, np.maximum(gain + ts * rate, 0.0), rtol=1e-12)


def test_tsmc_gain_ceiling():
    controller = _tsmc("constant_decay", gain_max=3.0)
    for k in range(5):
        controller.step(k, np.zeros(3), np.array([5.0, 5.0, 5.0]), np.zeros(3))
    np.testing.assert_array_equal(controller.gain, [3.0, 3.0, 3.0])


@pytest.mark.parametrize("law", ["constant_decay", "inverse_decay"])
def test_every_tsmc_law_runs_a_scenario(law):
    summary = _episode("controller=tsmc", f"tsmc.law={law}", "tsmc.epsilon=[0.1,0.1,0.1]", "duration=1")
    assert summary["completed"] and not summary["diverged"]


def test_velocity_filter_is_the_exact_first_order_discretisation():
    ts, cutoff = 0.001, 20.0
    cfg = make_cfg(f"sensor.velocity_filter_hz={cutoff}")
    plant = ArmPlant.from_config(cfg, ts)
    plant.reset(np.zeros(3))
    plant.measure()
    # a position step of 10 counts on joint 1 at k = 0, then at rest: raw velocity 10 counts / ts at
    # k = 1, then 0; the filter's output decays as (1 - a) a^(k - 1) times that impulse
    a = math.exp(-2 * math.pi * cutoff * ts)
    plant.data.qpos[0] = 10 * plant.resolution[0]
    outputs = []
    for _ in range(5):
        plant.measure()
        outputs.append(plant.qd_meas[0])
    impulse = 10 * plant.resolution[0] / ts
    np.testing.assert_allclose(outputs, [(1 - a) * impulse * a**k for k in range(5)], rtol=1e-9)
    # a constant true velocity is passed with unit gain once settled
    plant.reset(np.zeros(3))
    for k in range(1, 2000):
        plant.data.qpos[0] = 0.5 * k * ts
        plant.measure()
    assert plant.qd_meas[0] == pytest.approx(0.5, rel=1e-3)


def test_velocity_filter_off_is_the_backward_difference():
    a = _episode("controller=tdc", "duration=0.5")
    b = _episode("controller=tdc", "duration=0.5", "sensor.velocity_filter_hz=0")
    assert a["cost_J"] == b["cost_J"]
    c = _episode("controller=tdc", "duration=0.5", "sensor.velocity_filter_hz=50")
    assert c["cost_J"] != a["cost_J"]


def _float_keys(node, prefix=""):
    """Every float field of the schema (list elements included), as override keys."""
    for key in node:
        path = f"{prefix}{key}"
        child = node._get_node(key)
        if isinstance(child, DictConfig):
            yield from _float_keys(child, path + ".")
        elif isinstance(child, ListConfig) and not child._is_none():
            for i, item in enumerate(child):
                if isinstance(item, float):
                    yield f"{path}.{i}"
        elif isinstance(child, FloatNode) or (isinstance(child, AnyNode) and isinstance(child._value(), float)):
            yield path  # (an Any field: a number or a per-joint list, e.g. sensor.gear_ratio)


FLOAT_KEYS = sorted(_float_keys(OmegaConf.structured(Config)))


def test_the_schema_walk_finds_the_float_settings():
    assert {"tdc.omega_n", "tdc.kp", "tsmc.phi", "tsmc.gain_max", "impc.r_weights.0", "robot.payload_mass",
            "sensor.gear_ratio", "sensor.velocity_filter_hz", "metric.gbar.2", "duration", "ts"} <= set(FLOAT_KEYS)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
@pytest.mark.parametrize("key", FLOAT_KEYS)
def test_every_float_setting_must_be_finite(key, value):
    cfg = make_cfg(f"{key}={value}")
    with pytest.raises(ConfigError) as info:
        resolve_runs(cfg)
    stem = key.rsplit(".", 1)[0] if key.rsplit(".", 1)[-1].isdigit() else key
    assert stem in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("args,key,allowed", [
    (["tsmc.law=nonsense"], "tsmc.law", "inverse_decay"),
    (["sensor.velocity_filter_hz=-1"], "sensor.velocity_filter_hz", ">= 0"),
    (["tdc.kp=nan", "controller=tdc"], "tdc.kp", "finite"),
    (["tsmc.gain_max=0"], "tsmc.gain_max", "> 0"),
    (["tdc.gbar.5=3"], "tdc.gbar.5", "0..2"),
    (["search=tdc"], "search", "impc-bench tune"),
])
def test_new_settings_bad_input_one_line(tmp_path, args, key, allowed):
    proc = run_cli(tmp_path, *args)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and key in lines[0] and allowed in lines[0], proc.stderr


def test_pareto_mask():
    values = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [5.0, 1.0], [2.0, 2.0]])
    assert tuning.pareto_mask(values).tolist() == [True, True, False, True, True]


def test_tiny_tuning_run_writes_well_formed_files(tmp_path):
    proc = subprocess.run([sys.executable, "scripts/tune.py", "--robots", "default", "--trials", "4", "--duration",
                           "0.3", "--workers", "1", "--runs-dir", str(tmp_path / "runs"), "--results", str(tmp_path),
                           "--preset-dir", str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    table = pd.read_csv(tmp_path / "pareto.csv")
    trials = table[table["source"] == "search"]
    assert trials.groupby("controller").size().to_dict() == {"impc": 4, "tdc": 4, "tsmc": 4, "ctc": 4}
    assert set(table.loc[table["source"] == "paper", "controller"]) == {"impc", "tdc", "tsmc", "ctc"}
    assert {"robot", "trial", "rms_error_mean_deg", "rms_delta_u_mean", "cost_J", "rejected", "feasible", "pareto",
            "sampler", "sampler_seed", "param.tdc.omega_n", "param.tsmc.law", "param.impc.q_weights.0"} <= set(
        table.columns)
    # every feasible trial's values are finite; the front is non-empty wherever a trial was feasible
    valid = trials[trials["feasible"]]
    assert np.isfinite(valid[["rms_error_mean_deg", "rms_delta_u_mean", "cost_J"]].to_numpy()).all()
    for controller, group in valid.groupby("controller"):
        assert group["pareto"].any(), controller
    assert (trials.loc[~trials["feasible"], "rejected"].notna()).all()  # every infeasible trial says why
    preset_file = tmp_path / "tuned_default.yaml"
    if preset_file.is_file():
        preset = yaml.safe_load(preset_file.read_text())
        assert set(preset) <= {"tdc", "tsmc", "impc", "ctc", "preset"} and preset["preset"] == "tuned"
        text = preset_file.read_text()
        assert text.startswith("# @package _global_")
        for section in set(preset) - {"preset"}:  # each section's own provenance line: budget, episode, pick
            (line,) = [x for x in text.splitlines() if x.startswith(f"# [{section}] ")]
            assert "budget" in line and "trials" in line and "found on" in line
    assert (tmp_path / "fig13_pareto_default.png").stat().st_size > 10_000
    cost = pd.read_csv(tmp_path / "tuning_cost.csv")
    assert set(cost["controller"]) == {"impc", "tdc", "tsmc", "ctc"} and (cost["trials_per_s"] > 0).all()


def test_committed_presets_compose():
    """Every arm of conf/robot/ (but the plant variants, tuned on request) has a tuned preset for every built-in,
    and tuning=tuned selects it."""
    from impc_bench.study.tuning import BUILT_INS, base_robots, preset_path

    for robot in base_robots():
        assert preset_path(robot).is_file(), robot
        preset = yaml.safe_load(preset_path(robot).read_text())
        assert set(BUILT_INS) <= set(preset), (robot, sorted(preset))
        paper, tuned = make_cfg(f"robot={robot}", "tuning=paper"), make_cfg(f"robot={robot}", "tuning=tuned")
        assert tuned.preset == "tuned" and paper.preset == "paper"
        for name in BUILT_INS:
            assert OmegaConf.to_container(tuned[name]) != OmegaConf.to_container(paper[name]), (robot, name)
            # the tuned preset names only real keys, with the robot's joint count
            assert set(OmegaConf.to_container(tuned[name])) == set(OmegaConf.to_container(paper[name]))
            if "gbar" in paper[name]:  # per-joint lists keep the robot's joint count
                assert len(tuned[name].gbar) == len(paper[name].gbar)
        resolve_runs(tuned)  # and valid values

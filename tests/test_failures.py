"""Failures never look like success: exit codes, non-finite numbers, chunked recording, long runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import make_cfg
from test_cli import run_cli

from impc_bench.config import ConfigError
from impc_bench.results import run_files as outputs
from impc_bench.sim import metrics
from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs

ROOT = Path(__file__).resolve().parent.parent

# A CLI whose tdc is replaced by a broken controller: raising, or returning NaN from step 50 on.
BROKEN_CLI = """
import sys
import numpy as np
import impc_bench.controllers as registry
from impc_bench.controllers.tdc import TDC

class Broken(TDC):
    def step(self, k, q, qd, u_prev):
        if k == 50:
            if {mode!r} == "raise":
                raise RuntimeError("boom at step 50")
            self.torque[:] = np.nan
            return self.torque
        return super().step(k, q, qd, u_prev)

registry.CONTROLLERS["tdc"] = Broken
from impc_bench.app import cli
cli()
"""


def _broken_cli(tmp_path: Path, mode: str, *args: str) -> subprocess.CompletedProcess:
    script = tmp_path / "broken_cli.py"
    script.write_text(BROKEN_CLI.format(mode=mode))
    return subprocess.run([sys.executable, str(script), f"hydra.run.dir={tmp_path / 'run'}", "controller=tdc",
                           "duration=0.2", *args], cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_a_run_that_raises_exits_1_with_one_line_and_a_valid_summary(tmp_path):
    proc = _broken_cli(tmp_path, "raise")
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    errors = [line for line in proc.stderr.splitlines() if line.startswith("impc_bench:")]
    assert len(errors) == 1 and "boom at step 50" in errors[0]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["completed"] is False and "boom" in summary["error"]
    assert "Traceback" in (tmp_path / "run" / "app.log").read_text()  # the traceback went to the log file
    # the 50 steps before the exception are its record, whole: their rows and metrics, never a half-written file
    assert len(pd.read_csv(tmp_path / "run" / "timeseries.csv")) == 50 and summary["simulated_s"] == 0.05
    assert summary["cost_J"] is not None and {"config", "config_hash", "provenance"} <= set(summary)


def test_a_nan_torque_is_a_diverged_record_with_exit_0(tmp_path):
    proc = _broken_cli(tmp_path, "nan")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())  # valid JSON
    assert summary["diverged"] and summary["divergence_reason"] == "non-finite torque from the controller"
    assert summary["diverged_at_s"] == pytest.approx(0.05)
    # the NaN command never reached the plant: its step is recorded with the held torque, J stays a number
    assert summary["cost_J"] is not None and summary["cost_J"] > 0 and "non_finite" not in summary
    frame = pd.read_csv(tmp_path / "run" / "timeseries.csv")
    assert len(frame) == 51 and not frame["torque_1"].isna().any()
    assert (frame.iloc[-1][["torque_1", "torque_2", "torque_3"]].to_numpy() == frame.iloc[-2][
        ["torque_1", "torque_2", "torque_3"]].to_numpy()).all()


def test_json_safe_writes_null_and_lists_the_keys(tmp_path):
    outputs.write_json(tmp_path / "s.json", {"a": float("nan"), "b": [1.0, float("inf")], "c": {"d": 2.0}})
    data = json.loads((tmp_path / "s.json").read_text())
    assert data == {"a": None, "b": [1.0, None], "c": {"d": 2.0}, "non_finite": ["a", "b[1]"]}


@pytest.mark.parametrize("args", [["duration=1e7"], ["duration=1e5", "controller=impc"],
                                  ["duration=2e5", "controller=tdc", "output.max_wall_hours=1"]])
def test_too_long_a_run_is_refused_up_front(tmp_path, args):
    proc = run_cli(tmp_path, *args)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "duration" in lines[0] and "estimated at" in lines[0] and "allow_long" in lines[0]
    assert not (tmp_path / "run").exists() or not any((tmp_path / "run").rglob("summary.json"))


def test_allow_long_lifts_the_refusal():
    cfg = make_cfg("duration=1e5", "controller=tdc")
    with pytest.raises(ConfigError):
        resolve_runs(cfg)
    resolve_runs(make_cfg("duration=1e5", "controller=tdc", "output.allow_long=true"))


@pytest.mark.parametrize("controller", ["impc", "tdc", "tsmc"])
def test_chunked_metrics_equal_the_full_rate_ones(controller):
    whole_cfg = make_cfg(f"controller={controller}", "duration=2")
    chunked_cfg = make_cfg(f"controller={controller}", "duration=2", "output.chunk_seconds=0.3")
    whole = run_episode(whole_cfg, resolve_runs(whole_cfg)[0])
    chunked = run_episode(chunked_cfg, resolve_runs(chunked_cfg)[0])
    for name in whole.signals:  # the loop is the same: identical arrays
        np.testing.assert_array_equal(whole.signals[name], chunked.signals[name])
    s, c = whole.summary, chunked.summary
    # metrics from the full-rate arrays, computed here independently of the accumulator
    sig = whole.signals
    assert c["cost_J"] == pytest.approx(metrics.average_cost(
        sig["q_meas"], sig["qd_meas"], sig["q_ref"], sig["qd_ref"], sig["torque"],
        _qd_ref_after(whole_cfg, len(whole.t)), whole_cfg.metric.gbar,
        0.001, whole_cfg.metric.q_weights, whole_cfg.metric.r_weights), rel=1e-12)
    np.testing.assert_allclose(c["rms_error_deg"], metrics.rms_error_deg(sig["q_ref"], sig["q_meas"]), rtol=1e-12)
    for key in ("cost_J", "rms_error_true_deg", "rms_delta_u", "max_abs_torque", "max_abs_velocity",
                "hardware_limit_fraction", "qp_failures", "slack_steps"):  # (timings aside)
        np.testing.assert_allclose(c[key], s[key], rtol=1e-12, atol=0)
    assert len(c["step_time_p50_per_chunk_us"]) == 7 and "step_time_p50_per_chunk_us" not in s


def _qd_ref_after(cfg, steps: int) -> np.ndarray:
    from impc_bench.sim.reference import CosineReference

    return CosineReference.from_config(cfg.reference).sample(np.array([steps * 0.001]))[1][0]


def test_chunked_csv_equals_one_shot_and_record_every_thins_it(tmp_path):
    for name in "abc":
        (tmp_path / name).mkdir()
    assert run_cli(tmp_path / "a", "controller=tdc", "duration=1", "output.plots=false").returncode == 0
    assert run_cli(tmp_path / "b", "controller=tdc", "duration=1", "output.plots=false",
                   "output.chunk_seconds=0.25").returncode == 0
    assert run_cli(tmp_path / "c", "controller=tdc", "duration=1", "output.plots=false",
                   "output.chunk_seconds=0.3", "output.record_every=7").returncode == 0
    one, chunked, thin = (pd.read_csv(tmp_path / x / "run" / "timeseries.csv") for x in "abc")
    drop = ["controller_time_us"]  # timings differ run to run
    pd.testing.assert_frame_equal(one.drop(columns=drop), chunked.drop(columns=drop))
    expected = one.iloc[::7].reset_index(drop=True).drop(columns=drop)
    pd.testing.assert_frame_equal(thin.drop(columns=drop), expected)
    a, c = (json.loads((tmp_path / x / "run" / "summary.json").read_text()) for x in "ac")
    assert c["cost_J"] == pytest.approx(a["cost_J"], rel=1e-12)  # the metrics use every step


def test_timing_histogram_quantiles_are_close():
    acc_times = np.random.default_rng(0).lognormal(np.log(20e3), 0.5, 100_000).astype(np.int64)
    cumulative_edges = metrics._TIMING_EDGES_NS
    hist = np.histogram(acc_times, bins=cumulative_edges)[0]
    cumulative = np.cumsum(hist) / len(acc_times)
    p99 = cumulative_edges[1 + np.searchsorted(cumulative, 0.99)]
    assert p99 == pytest.approx(np.percentile(acc_times, 99), rel=0.005)


@pytest.mark.parametrize("arg,key", [("tdc.kp=nan", "tdc.kp"), ("impc.r_weights=[inf,5,5]", "impc.r_weights"),
                                     ("robot.payload_mass=nan", "robot.payload_mass"),
                                     ("sensor.gear_ratio=inf", "sensor.gear_ratio"), ("tsmc.phi=-inf", "tsmc.phi"),
                                     ("duration=1e7", "duration")])
def test_non_finite_and_huge_settings_exit_2_in_one_line(tmp_path, arg, key):
    proc = run_cli(tmp_path, arg)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in proc.stderr
    assert not any(tmp_path.rglob("timeseries.csv"))


def test_soak_quick_writes_its_table(tmp_path):
    proc = subprocess.run([sys.executable, "scripts/soak.py", "--quick", "--runs-dir", str(tmp_path / "runs"),
                           "--results", str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    row = pd.read_csv(tmp_path / "soak.csv").iloc[0]
    assert row["chunks"] == 3 and row["completed"] and 0 < row["peak_rss_mb"] < 1000
    assert not (tmp_path / "runs" / "tdc_13s").exists()  # cleaned up


def test_periodic_reference_table_matches_the_full_one():
    from impc_bench.sim.reference import CosineReference, ReferenceTable

    reference = CosineReference.from_config(make_cfg().reference)
    full = ReferenceTable.build(reference, 0.001, 12_000, 17)
    short = ReferenceTable.build(reference, 0.001, 12_000, 17, periodic_after=3000)
    assert full.period_steps is None and short.period_steps == 5000 and len(short.q) < len(full.q) / 2
    k = np.arange(0, 12_000)
    for lookahead in (0, 1, 17):
        rows_full = full.q[ReferenceTable.OFFSET + k + lookahead]
        rows_short = short.q[ReferenceTable.OFFSET + short.index(k) + lookahead]
        np.testing.assert_allclose(rows_short, rows_full, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(short.qdd[ReferenceTable.OFFSET], full.qdd[ReferenceTable.OFFSET])  # at rest


@pytest.mark.parametrize("controller", ["impc", "tdc", "tsmc"])
def test_long_episode_metrics_equal_those_of_its_full_rate_arrays(controller):
    # 11 s in 2 s chunks: a one-period reference table and 6 chunks; no sink, so every step is kept
    cfg = make_cfg(f"controller={controller}", "duration=11", "output.chunk_seconds=2")
    result = run_episode(cfg, resolve_runs(cfg)[0])
    sig, s = result.signals, result.summary
    assert len(result.t) == 11_000 and len(s["step_time_p50_per_chunk_us"]) == 6
    expected_J = metrics.average_cost(sig["q_meas"], sig["qd_meas"], sig["q_ref"], sig["qd_ref"], sig["torque"],
                                      _qd_ref_after(cfg, 11_000), cfg.metric.gbar, 0.001, cfg.metric.q_weights,
                                      cfg.metric.r_weights)
    assert s["cost_J"] == pytest.approx(expected_J, rel=1e-12)
    np.testing.assert_allclose(s["rms_error_deg"], metrics.rms_error_deg(sig["q_ref"], sig["q_meas"]), rtol=1e-12)
    du = np.diff(np.vstack([np.zeros((1, 3)), sig["torque"]]), axis=0)
    np.testing.assert_allclose(s["rms_delta_u"], metrics.rms(du), rtol=1e-12)
    np.testing.assert_allclose(s["max_abs_velocity"], np.abs(sig["qd_meas"]).max(axis=0), rtol=0)
    assert s["hardware_limit_fraction"] == pytest.approx(metrics.at_limit(sig["torque"], 5.0).any(axis=1).mean(),
                                                          rel=1e-12)


def test_periodic_table_reads_the_same_reference():
    # TDC is not chaotic over 7 s (past the 5 s period's wrap; its stick-slip at harder friction makes a 1e-16
    # reference difference visible after about 9 s): the one-period table gives the same torques to rounding
    one = make_cfg("controller=tdc", "duration=7")
    chunked = make_cfg("controller=tdc", "duration=7", "output.chunk_seconds=2")
    a = run_episode(one, resolve_runs(one)[0])
    b = run_episode(chunked, resolve_runs(chunked)[0])
    np.testing.assert_allclose(b.signals["q_ref"], a.signals["q_ref"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.signals["torque"], a.signals["torque"], rtol=0, atol=1e-9)

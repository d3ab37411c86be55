"""The scripts and launchers a user runs besides the CLI: benchmark, reproduce, aggregation, submitit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_cli import run_cli

ROOT = Path(__file__).resolve().parent.parent


def test_latency_benchmark_quick_writes_well_formed_csv(tmp_path):
    proc = subprocess.run([sys.executable, "scripts/bench_latency.py", "--quick", "--out", str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    latency = pd.read_csv(tmp_path / "bench_latency.csv")
    assert {"scenario", "horizon", "backend", "p50_us", "p90_us", "p99_us", "max_us", "deadline_misses"} <= set(
        latency.columns)
    assert {"daqp (native)", "daqp (native, split_joints)", "proxsuite (native)", "unconstrained"} <= set(
        latency["backend"])
    assert (latency["p50_us"] <= latency["p99_us"]).all() and (latency["p99_us"] <= latency["max_us"]).all()
    # exactly one row per robot, scenario and horizon is what the default configuration runs
    assert (latency.groupby(["robot", "scenario", "horizon"])["is_default"].sum() == 1).all()
    # the robot axis: the paper's arm and the 7-joint Panda; the Panda's default is split_joints
    assert set(latency["robot"]) == {"default", "panda7"} and set(latency["joints"]) == {3, 7}
    panda = latency[(latency["robot"] == "panda7") & latency["is_default"]]
    assert (panda["backend"] == "daqp (native, split_joints)").all()
    throughput = pd.read_csv(tmp_path / "bench_throughput.csv")
    assert {"impc", "tdc", "tsmc"} <= set(throughput["controller"]) and (throughput["real_time_factor"] > 0).all()
    assert set(throughput["robot"]) == {"default", "panda7"}
    assert (tmp_path / "bench_latency.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "bench_machine.json").read_text())["cores"] >= 1


def test_aggregate_cli(tmp_path):
    assert run_cli(tmp_path, "-m", "controller=tdc,tsmc", "duration=0.2").returncode == 0
    proc = subprocess.run([sys.executable, "-m", "impc_bench.aggregate", str(tmp_path / "sweep"), "-o",
                           str(tmp_path / "all.csv")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_csv(tmp_path / "all.csv")
    assert sorted(frame["controller"]) == ["tdc", "tsmc"] and "rms_error_deg_3" in frame


def test_submitit_local_launcher_two_job_sweep(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    proc = run_cli(tmp_path, "-m", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5",
                   "controller=tdc", "ts=0.001,0.002", "duration=0.2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summaries = [json.loads(p.read_text()) for p in (tmp_path / "sweep").glob("*/summary.json")]
    assert sorted(s["ts"] for s in summaries) == [0.001, 0.002]
    assert all(s["completed"] for s in summaries)


def test_gbar_procedure_quick_on_the_paper_arm_and_sequentially_on_another(tmp_path):
    for robot, stem, joints in (("default", "gbar_tuning", 3), ("planar2", "gbar_tuning_planar2", 2)):
        proc = subprocess.run([sys.executable, "scripts/tune_gbar.py", "--quick", "--controllers", "tdc", "--robot",
                               robot, "--results", str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        summary = pd.read_csv(tmp_path / f"{stem}_summary.csv")
        points = pd.read_csv(tmp_path / f"{stem}.csv")
        assert list(summary["joint"]) == list(range(1, joints + 1))
        assert set(summary["stop_reason"]) <= {"diverged", "saturated", "noisy", "never noisy (grid end)"}
        for _, row in summary.iterrows():
            scanned = points[points["joint"] == row["joint"]]["gbar"].to_numpy()
            assert (np.diff(scanned) < 0).all() and scanned[-1] == row["stopped_at"]  # walked down, stopped
            if pd.notna(row["gbar_found"]):
                assert row["gbar_found"] > row["stopped_at"]  # the last value before it turned noisy
        if robot == "default":  # the paper arm starts every joint at GBAR_START
            assert (points.groupby("joint")["gbar"].max() == 400.0).all()
        else:  # the Remark-1 start, planar2: its configured 1 / M_ii(0)
            assert np.allclose(summary["gbar_start"], [21.2, 73.2], rtol=0.01)

"""The CLI as a user runs it: files written, bad input refused with one clear line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

SUMMARY_KEYS = {"controller", "scenario", "horizon", "ts", "duration", "rms_error_deg", "cost_J", "max_abs_position",
                "max_abs_velocity", "max_abs_torque", "constraint_violation", "diverged", "diverged_at_s",
                "step_time_us", "deadline_misses", "wall_time_s", "real_time_factor", "completed", "qp_failures",
                "config_hash", "provenance"}


def run_cli(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    flags = [a for a in args if a.startswith("-")]  # Hydra's flags go before the overrides
    overrides = [a for a in args if not a.startswith("-")]
    # the folder of the mode (the other mode's Hydra settings are refused: nothing would read them)
    folder = (f"hydra.sweep.dir={tmp_path / 'sweep'}" if {"-m", "--multirun"} & set(flags)
              else f"hydra.run.dir={tmp_path / 'run'}")
    return subprocess.run([sys.executable, "-m", "impc_bench", *flags, folder, *overrides],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)


def test_scenario1_writes_files_per_controller(tmp_path):
    proc = run_cli(tmp_path, "duration=0.5")
    assert proc.returncode == 0, proc.stderr
    run = tmp_path / "run"
    for name in ("impc", "tdc", "tsmc"):
        summary = json.loads((run / name / "summary.json").read_text())
        assert SUMMARY_KEYS <= set(summary)
        assert summary["controller"] == name and summary["completed"] and not summary["diverged"]
        frame = pd.read_csv(run / name / "timeseries.csv")
        assert len(frame) == 500
        assert {"t", "q_ref_1", "q_true_3", "q_meas_2", "qd_meas_1", "torque_3", "controller_time_us",
                "status"} <= set(frame.columns)
        assert (run / name / "tracking.png").stat().st_size > 10_000
    assert (run / "compare_tracking_error.png").is_file() and (run / "compare_torque.png").is_file()
    assert "impc" in proc.stdout and "J (39)" in proc.stdout  # the summary table


def test_single_controller_and_top_level_keys(tmp_path):
    proc = run_cli(tmp_path, "scenario=3", "controller=tdc", "tdc.kp=100", "duration=0.2", "ts=0.002")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["controller"] == "tdc" and summary["scenario"] == "3" and summary["ts"] == 0.002
    assert summary["config"]["tdc"]["kp"] == 100


def test_multirun_sweep(tmp_path):
    proc = run_cli(tmp_path, "-m", "controller=tdc,impc", "ts=0.001,0.005", "duration=0.2")
    assert proc.returncode == 0, proc.stderr
    summaries = sorted((tmp_path / "sweep").glob("*/summary.json"))
    assert len(summaries) == 4
    seen = {(json.loads(p.read_text())["controller"], json.loads(p.read_text())["ts"]) for p in summaries}
    assert seen == {("tdc", 0.001), ("tdc", 0.005), ("impc", 0.001), ("impc", 0.005)}


@pytest.mark.parametrize("args,key,allowed", [
    (["ts=0"], "ts", "> 0"),
    (["impc.tolerance=-1"], "impc.tolerance", "[1e-12, 0.01)"),
    (["impc.max_iterations=0"], "impc.max_iterations", ">= 1"),
    (["ts=0.0013"], "ts", "integer multiple"),
    (["horizon=0"], "horizon", "[1, 200]"),
    (["horizon=5000"], "horizon", "[1, 200]"),
    (["duration=-1"], "duration", "> 0"),
    (["scenario.limits.torque=-2"], "scenario.limits.torque", "positive"),
    (["reference.amplitude=[0.5,0.2]"], "reference.amplitude", "list of 3"),
    (["reference.period=0"], "reference.period", ">= 2 ts"),
    (["reference.offset=[0,0,2.5]"], "reference.offset", "inside"),
    (["robot.payload_mass=-1"], "robot.payload_mass", ">= 0"),
    (["robot.mass_scale=-1"], "robot.mass_scale", "> 0"),
    (["robot.friction_scale=-0.5"], "robot.friction_scale", ">= 0"),
    (["impc.solver=nosuch"], "impc.solver", "daqp"),
    (["robot.model_path=/no/such/arm.xml"], "robot.model_path", "MJCF"),
    # type and key errors, caught before Hydra (which would print several lines, once per job)
    (["duration=abc"], "duration", "expected a number"),
    (["impc.split_joints=maybe"], "impc.split_joints", "expected true or false"),
    (["-m", "ts=0.001,abc"], "ts='abc'", "expected a number"),
    (["impc.tolerence=1e-3"], "impc.tolerence", "tolerance"),
])
def test_bad_input_one_line_error(tmp_path, args, key, allowed):
    proc = run_cli(tmp_path, *args)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert key in lines[0] and allowed in lines[0]
    assert not (tmp_path / "run" / "summary.json").exists()


@pytest.mark.parametrize("args,needle,choice", [(["scenario=9"], "scenario", "ts_sweep"),
                                               (["controller=pid"], "controller", "tsmc")])
def test_unknown_group_choice_lists_valid_ones(tmp_path, args, needle, choice):
    proc = run_cli(tmp_path, *args)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and needle in lines[0] and choice in lines[0], proc.stderr


def test_malformed_mjcf_passes_mujoco_message(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><joint type='hinge'/></body></worldbody>")
    proc = run_cli(tmp_path, f"robot.model_path={bad}", "controller=tdc", "duration=0.1")
    assert proc.returncode == 2
    assert "robot.model_path" in proc.stderr and "XML" in proc.stderr and "Traceback" not in proc.stderr

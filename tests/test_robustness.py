"""Failed runs are recorded, interrupted runs are marked, reruns are identical, long runs don't leak."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import tracemalloc

import pandas as pd
from conftest import make_cfg
from test_cli import run_cli

from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs

TIMING_KEYS = {"step_time_us", "deadline_misses", "wall_time_s", "real_time_factor", "provenance"}


def test_divergence_is_recorded_with_files(tmp_path):
    # a velocity bound the motion passes within a second: the divergence path, recorded (a gain that destabilises
    # the loop is refused: tdc.kp > 0)
    proc = run_cli(tmp_path, "controller=tdc", "plant.divergence_velocity=0.05", "duration=5")
    assert proc.returncode == 0, proc.stderr
    run = tmp_path / "run"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["diverged"] and 0 < summary["diverged_at_s"] < 5 and summary["divergence_reason"]
    frame = pd.read_csv(run / "timeseries.csv")
    assert len(frame) == round(summary["diverged_at_s"] / 0.001) + 1
    assert (run / "tracking.png").is_file()
    assert "diverged" in proc.stdout


def test_same_command_gives_identical_numbers(tmp_path):
    outputs = []
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        proc = run_cli(tmp_path / name, "duration=1", "output.plots=false")
        assert proc.returncode == 0, proc.stderr
        outputs.append(tmp_path / name / "run")
    for controller in ("impc", "tdc", "tsmc"):
        s1, s2 = (json.loads((o / controller / "summary.json").read_text()) for o in outputs)
        assert {k: v for k, v in s1.items() if k not in TIMING_KEYS} == \
            {k: v for k, v in s2.items() if k not in TIMING_KEYS}
        f1, f2 = (pd.read_csv(o / controller / "timeseries.csv").drop(columns="controller_time_us") for o in outputs)
        pd.testing.assert_frame_equal(f1, f2, check_exact=True)


def test_skip_existing_reuses_complete_runs(tmp_path):
    args = ("controller=tdc", "duration=0.3", "output.skip_existing=true")
    assert run_cli(tmp_path, *args).returncode == 0
    summary = tmp_path / "run" / "summary.json"
    first = summary.stat().st_mtime_ns
    proc = run_cli(tmp_path, *args)
    assert proc.returncode == 0 and summary.stat().st_mtime_ns == first
    proc = run_cli(tmp_path, "controller=tdc", "duration=0.3", "output.skip_existing=true", "tdc.kp=70")
    assert proc.returncode == 0 and summary.stat().st_mtime_ns != first  # another config: rerun


def test_interrupted_run_is_marked_incomplete(tmp_path):
    # long enough (~14 s of wall time) that the interrupt lands mid-run even on a fast, idle machine
    cmd = [sys.executable, "-m", "impc_bench", "controller=tdc", "duration=600", "output.plots=false",
           f"hydra.run.dir={tmp_path / 'run'}"]
    # SIGINT back to its default in the child: a shell's background job (CI started with `&`)
    # inherits it ignored, and Python installs no KeyboardInterrupt handler for an ignored SIGINT
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    log = tmp_path / "run" / "app.log"
    started = time.time()
    # interrupt 1 s after the run has started (its log line), or 30 s after launch if the line is not
    # seen by then: well inside the ~14 s run either way (its start-up took over 8 s on a loaded machine, and
    # an interrupt there is the start-up's, which records no run)
    while time.time() < started + 30 and not (log.is_file() and "running tdc" in log.read_text()):
        time.sleep(0.1)
    time.sleep(1.0)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stderr, log.read_text() if log.is_file() else "no app.log")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["completed"] is False and not summary["diverged"]
    frame = pd.read_csv(tmp_path / "run" / "timeseries.csv")
    assert 100 < len(frame) < 600_000
    assert len(frame) == round(summary["simulated_s"] / 0.001)
    assert not list((tmp_path / "run").glob(".*.csv"))  # no temp file left behind


def test_a_refused_sweep_value_stops_the_sweep_before_its_first_job(tmp_path):
    """A value the checks refuse (ts not a multiple of the physics step) is exit 2 before any job (issue 19);
    a job that fails while running does not stop the sweep (tests/test_promises.py)."""
    proc = run_cli(tmp_path, "-m", "controller=tdc", "ts=0.0013,0.001", "duration=0.2")
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "ts=0.0013" in lines[0]
    assert not list((tmp_path / "sweep").glob("*/summary.json"))


def test_soak_twenty_episodes_no_growth():
    cfg = make_cfg("controller=impc", "duration=0.5", "scenario='3'")
    spec = resolve_runs(cfg)[0]
    run_episode(cfg, spec)  # warm-up: imports, caches
    tracemalloc.start()
    cpu, memory = [], []
    for _ in range(20):
        start = time.process_time()
        result = run_episode(cfg, spec)
        cpu.append(time.process_time() - start)
        del result
        memory.append(tracemalloc.get_traced_memory()[0])
    tracemalloc.stop()
    assert memory[-1] - memory[4] < 1_000_000, memory  # bytes still allocated: no growth
    # the process's own CPU time per episode (not wall time: the other test workers' load does not enter), min
    # over 5 episodes: still sees a steady growth of the work per episode
    assert min(cpu[-5:]) < 1.5 * min(cpu[:5]), cpu

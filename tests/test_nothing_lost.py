"""Nothing lost (issue 31): one folder per run, even for runs started in the same second, and a run never
writes into a folder that holds another run's record."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _start(cwd: Path, *overrides: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "impc_bench", "duration=0.05", "output.plots=false", *overrides],
                            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_runs_and_sweeps_started_together_get_their_own_folders(tmp_path):
    procs = [_start(tmp_path, f"controller={c}") for c in ("tdc", "tsmc", "tdc")]
    procs += [_start(tmp_path, "-m", "controller=tdc,ctc") for _ in range(2)]
    for proc in procs:
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err[-2000:]
    runs = sorted((tmp_path / "outputs").glob("*/*/summary.json"))
    assert len(runs) == 3 and len({p.parent for p in runs}) == 3
    assert sorted(json.loads(p.read_text())["controller"] for p in runs) == ["tdc", "tdc", "tsmc"]
    sweeps = sorted((tmp_path / "multirun").glob("*/*"))
    assert len(sweeps) == 2 and all(len(list(s.glob("*/summary.json"))) == 2 for s in sweeps)


@pytest.mark.parametrize("mode", ["run", "sweep"])
def test_two_runs_or_sweeps_started_together_into_one_given_folder_never_share_it(tmp_path, mode):
    """Given the same hydra.run.dir (or hydra.sweep.dir) at the same moment: the folder is claimed exclusively
    before Hydra writes into it, so one proceeds and the other is one line, exit 2; the winner's folder holds
    only its own record, config and log, and no claim is left behind."""
    folder = tmp_path / "shared"
    key = "hydra.run.dir" if mode == "run" else "hydra.sweep.dir"
    extra = [] if mode == "run" else ["-m"]
    seeds = ["seed=0", "seed=1"] if mode == "run" else ["seed=0,1", "seed=5,6"]
    procs = [subprocess.Popen([sys.executable, "-m", "impc_bench", *extra, f"{key}={folder}", f"controller={c}",
                               "duration=0.3", "output.plots=false", seed], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for c, seed in (("tdc", seeds[0]), ("tsmc", seeds[1]))]
    done = [(p.returncode, err) for p in procs for _, err in [p.communicate(timeout=300)]]
    assert sorted(code for code, _ in done) == [0, 2], done
    (winner,) = [i for i, (code, _) in enumerate(done) if code == 0]
    loser_err = done[1 - winner][1].strip()
    assert len(loser_err.splitlines()) == 1 and "is writing into it" in loser_err
    controller = ("tdc", "tsmc")[winner]
    summaries = [folder / "summary.json"] if mode == "run" else sorted(folder.glob("*/summary.json"))
    assert len(summaries) == (1 if mode == "run" else 2)
    assert {json.loads(p.read_text())["controller"] for p in summaries} == {controller}
    if mode == "run":
        assert f"controller={controller}" in (folder / ".hydra" / "overrides.yaml").read_text()
    assert not list(folder.rglob(".impc-claim"))


def test_two_simulate_calls_into_one_output_dir_at_once_never_share_it(tmp_path):
    """The API claims its output_dir as the CLI does: of two processes calling simulate() into one folder at the
    same moment, one runs and the other gets a ConfigError; the folder holds the winner's record only."""
    script = ("import sys\nfrom impc_bench import ConfigError, simulate\ntry:\n"
              "    simulate(sys.argv[1], duration=1.0, output_dir=sys.argv[2])\n"
              "except ConfigError as exc:\n    print(exc, file=sys.stderr)\n    sys.exit(2)\n")
    folder = tmp_path / "shared"
    procs = [subprocess.Popen([sys.executable, "-c", script, c, str(folder)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for c in ("tdc", "tsmc")]
    done = [(p.returncode, err) for p in procs for _, err in [p.communicate(timeout=300)]]
    assert sorted(code for code, _ in done) == [0, 2], done
    winner = ("tdc", "tsmc")[[code for code, _ in done].index(0)]
    assert json.loads((folder / "summary.json").read_text())["controller"] == winner
    assert "is writing into it" in done[[code for code, _ in done].index(2)][1]
    assert not (folder / ".impc-claim").exists()


def test_a_run_refuses_a_folder_holding_another_runs_record(tmp_path):
    folder = tmp_path / "run"
    first = subprocess.run([sys.executable, "-m", "impc_bench", f"hydra.run.dir={folder}", "controller=tdc",
                            "duration=0.05", "output.plots=false"], capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    record = (folder / "summary.json").read_text()
    second = subprocess.run([sys.executable, "-m", "impc_bench", f"hydra.run.dir={folder}", "controller=tsmc",
                             "duration=0.05", "output.plots=false"], capture_output=True, text=True, timeout=300)
    lines = [line for line in second.stderr.splitlines() if line.strip()]
    assert second.returncode == 2 and len(lines) == 1 and "holds another run's record" in lines[0]
    assert (folder / "summary.json").read_text() == record  # TDC's record untouched
    again = subprocess.run([sys.executable, "-m", "impc_bench", f"hydra.run.dir={folder}", "controller=tdc",
                            "duration=0.05", "output.plots=false", "tdc.omega_n=12"], capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0 and json.loads((folder / "summary.json").read_text())["config"]["tdc"][
        "omega_n"] == 12  # the same run with other parameters replaces its own record


# settings mean what they say ------------------------------------------------------------------------------

import numpy as np  # noqa: E402
from conftest import make_cfg, study_in_journal  # noqa: E402

from impc_bench import Controller, ReferenceTable, simulate  # noqa: E402
from impc_bench.config import ConfigError  # noqa: E402
from impc_bench.study.plan import resolve_runs  # noqa: E402


@pytest.mark.parametrize(("overrides", "needle"), [
    (["ts=0.2", "duration=0.5"], "duration=0.5 is not allowed: expected a whole multiple of ts=0.2 (e.g. 0.4 or 0.6)"),
    (["duration=0.0015"], "duration=0.0015 is not allowed: expected a whole multiple of ts=0.001"),
    (["reference=multisine", "reference.multisine.harmonics=1000"], "reference.multisine.harmonics=1000 is not "
                                                                     "allowed: expected an integer in [1, 5]"),
    (["plant.divergence_velocity=-1"], "plant.divergence_velocity=-1"),
    (["sensor.estimator=kalman", "sensor.velocity_filter_hz=0", "sensor.kalman_jerk=1e300"], "sensor.kalman_jerk"),
    (["reference=waypoints", "reference.waypoints.count=100000"], "reference.waypoints.count=100000 is not allowed"),
])
def test_settings_that_would_be_clamped_or_ignored_are_refused(overrides, needle):
    with pytest.raises(ConfigError, match=None) as caught:
        resolve_runs(make_cfg(*overrides))
    assert needle in str(caught.value) and "\n" not in str(caught.value)


def test_a_duration_that_is_a_multiple_of_ts_runs_exactly_that_long():
    run = simulate("tdc", duration=0.4, ts=0.002, overrides={"output.plots": False})
    assert run.summary["simulated_s"] == pytest.approx(0.4) and len(run.timeseries) == 200


class Huge(Controller):
    """A finite torque far beyond any limit: clipped by the hardware limit, never a 'non-finite' divergence."""
    name = "huge"

    def reset(self, reference: ReferenceTable, q0: np.ndarray) -> None:
        pass

    def step(self, k, q, qd, u_prev):
        self.torque[:] = 1e308
        return self.torque


class Writer(Huge):
    """Writes into the runner's q: refused, naming the rule."""
    def step(self, k, q, qd, u_prev):
        q += 1.0
        return self.torque


def test_a_finite_huge_torque_is_clipped_not_a_divergence():
    run = simulate(Huge, duration=0.05, overrides={"output.plots": False})
    assert run.summary["divergence_reason"] != "non-finite torque from the controller"
    assert run.summary["max_abs_torque"][0] <= 5.0 + 1e-12  # the hardware limit


def test_a_controller_that_writes_into_its_inputs_fails_naming_them():
    from impc_bench.sim.episode import ControllerContractError

    with pytest.raises(ControllerContractError, match="changed (q|qd|u_prev) in place at step 0: q, qd and u_prev "
                                                      "are read-only"):
        simulate(Writer, duration=0.05, overrides={"output.plots": False})


# the API's arguments are not overridden ------------------------------------------------------------------

class Recorder(Huge):
    seen: dict = {}

    def __init__(self, params, ts, horizon, limits, n_joints=3):
        super().__init__(params, ts, horizon, limits, n_joints)
        Recorder.seen = {key: params[key] for key in params}

    def step(self, k, q, qd, u_prev):
        self.torque[:] = 0.0
        return self.torque


@pytest.mark.parametrize(("kwargs", "overrides", "key"), [
    ({"controller": "tdc"}, {"controller": "impc"}, "controller"),
    ({"controller": "tdc", "duration": 0.05}, {"duration": 0.1}, "duration"),
    ({"controller": "tdc", "ts": 0.001, "duration": 0.05}, ["ts=0.002"], "ts"),
    ({"controller": "tdc", "tuning": "paper", "duration": 0.05}, {"tuning": "tuned"}, "tuning"),
    ({"controller": "tdc", "scenario": "1", "duration": 0.05}, {"scenario": "3"}, "scenario"),
])
def test_a_keyword_and_an_override_of_the_same_key_is_one_error(kwargs, overrides, key):
    with pytest.raises(ConfigError, match=f"keyword argument {key}="):
        simulate(**kwargs, overrides=overrides)


def test_params_keep_their_python_types():
    params = {"v": None, "flag": "true", "on": True, "home": "${oc.env:HOME}", "gains": np.array([1.0, 2.0])}
    simulate(Recorder, duration=0.01, params=params, overrides={"output.plots": False})
    seen = Recorder.seen
    assert seen["v"] is None and seen["flag"] == "true" and seen["on"] is True
    assert seen["home"] == "${oc.env:HOME}" and list(seen["gains"]) == [1.0, 2.0]


def test_an_output_dir_that_is_a_file_is_refused_before_simulating(tmp_path):
    (tmp_path / "afile").write_text("x")
    with pytest.raises(ConfigError, match="output_dir=.* is a file"):
        simulate("tdc", duration=0.01, output_dir=tmp_path / "afile")


# interrupts keep what was recorded ------------------------------------------------------------------------

import signal  # noqa: E402
import time  # noqa: E402

import pandas as pd  # noqa: E402


def _chunked_run(tmp_path: Path) -> tuple[Path, subprocess.Popen]:
    """A 60 s TDC run written in 0.5 s chunks, returned once its first chunk is written (the loop runs)."""
    folder = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "impc_bench", f"hydra.run.dir={folder}", "controller=tdc",
                             "duration=60", "output.chunk_seconds=0.5", "output.plots=false"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not any(p.stat().st_size > 0 for p in folder.glob(".timeseries.csv*")):
        time.sleep(0.05)
    return folder, proc


def test_sigterm_while_chunks_are_written_keeps_every_recorded_step(tmp_path):
    """A long run written in 0.5 s chunks, terminated: exit 143, the CSV holds every recorded step, and the
    summary carries the config, its hash, provenance and the metrics of those steps."""
    folder, proc = _chunked_run(tmp_path)
    time.sleep(1.0)  # several chunks written
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-2000:]
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["completed"] is False and summary["config_hash"] and summary["provenance"] and summary["config"]
    assert summary["rms_error_deg"] and summary["simulated_s"] > 0.5
    frame = pd.read_csv(folder / "timeseries.csv")
    assert len(frame) == round(summary["simulated_s"] / 0.001) and not list(folder.glob(".timeseries.csv*"))


def _sweep_until_running(tmp_path: Path, n_jobs: int, jobs: int) -> tuple[subprocess.Popen, Path]:
    """A joblib sweep of long TDC runs, returned once ``jobs`` of them run (their first chunks are written)."""
    seeds = ",".join(str(i) for i in range(jobs + 1))  # one job more than run at once: it must never start
    proc = subprocess.Popen([sys.executable, "-m", "impc_bench", "-m", "hydra/launcher=joblib",
                             f"hydra.launcher.n_jobs={n_jobs}", "controller=tdc", "duration=600",
                             "output.plots=false", "output.chunk_seconds=1", f"seed={seeds}"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 180
    while time.time() < deadline and sum(p.stat().st_size > 0 for p in tmp_path.glob(
            "multirun/*/*/*/.timeseries.csv*")) < jobs:
        time.sleep(0.05)  # each episode loop runs: its first chunk is written
    (sweep,) = tmp_path.glob("multirun/*/*")
    return proc, sweep


def _assert_every_started_job_kept_its_record(sweep: Path, jobs: int) -> None:
    summaries = [json.loads(p.read_text()) for p in sweep.glob("*/summary.json")]
    assert len(summaries) == jobs, sorted(p.name for p in sweep.iterdir())
    for summary in summaries:  # a job stopped before its first step has its config, hash and provenance only
        assert summary["completed"] is False and summary["config_hash"] and summary["provenance"]
        assert summary["simulated_s"] == 0 or summary["rms_error_deg"]
    assert sum(s["simulated_s"] > 0 for s in summaries) >= 2  # the two whose episodes were seen running
    assert not list(sweep.glob("*/.impc-running")) and not list(sweep.glob("*/.timeseries.csv*"))


def test_sigterm_to_a_joblib_sweep_lets_every_running_job_write_its_record(tmp_path):
    """`kill <sweep>` reaches only the parent: it passes the signal on to the running jobs, waits for their
    records, and exits 143; the job not yet started never starts."""
    proc, sweep = _sweep_until_running(tmp_path, n_jobs=2, jobs=2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143 and "interrupted (SIGTERM)" in err, err[-2000:]
    _assert_every_started_job_kept_its_record(sweep, 2)


def test_ctrl_c_to_a_joblib_sweep_with_an_idle_worker_keeps_every_record(tmp_path):
    """Ctrl-C reaches the whole process group, also a pool worker with no job (whose death would make
    the pool kill the busy ones): every running job writes its record, the sweep exits 130."""
    proc, sweep = _sweep_until_running(tmp_path, n_jobs=4, jobs=2)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted (SIGINT)" in err, err[-2000:]
    summaries = list(sweep.glob("*/summary.json"))
    # 3 seeds, 4 workers: the third may have started too
    assert len(summaries) in (2, 3), "\n".join(sorted(str(p) for p in sweep.rglob("*")))
    _assert_every_started_job_kept_its_record(sweep, len(summaries))


def test_sigterm_to_tune_fails_and_replaces_each_workers_trial(tmp_path):
    """The forked workers of `impc-bench tune` stop with the parent: their trials are failed at once and
    replaced (none left RUNNING), the study is kept, exit 143."""
    import optuna

    from impc_bench.study import storage

    proc = subprocess.Popen([str(Path(sys.executable).parent / "impc-bench"), "tune", "--robots", "default",
                             "--controllers", "tdc", "--trials", "40", "--duration", "30", "--workers", "2",
                             "--runs-dir", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    journal = tmp_path / "journal" / "default-tdc.log"
    running_at_signal: list[int] = []
    deadline = time.time() + 180
    while time.time() < deadline:
        study = study_in_journal(journal)
        if study is not None:
            running_at_signal = [t.number for t in study.get_trials(states=(optuna.trial.TrialState.RUNNING,))]
            if len(running_at_signal) == 2 and len(study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))):
                break
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143 and "interrupted (SIGTERM)" in err, err[-2000:]
    study = optuna.load_study(study_name="default-tdc", storage=storage.open_storage(None, journal))
    states = [t.state for t in study.trials]
    assert len(running_at_signal) == 2 and optuna.trial.TrialState.RUNNING not in states
    # A worker whose 30 s episode ends as the signal arrives completes its trial (right, and timing-dependent);
    # every other trial running at the signal is failed, and none ran unrecorded.
    ended = {study.trials[n].state for n in running_at_signal}
    assert ended <= {optuna.trial.TrialState.FAIL, optuna.trial.TrialState.COMPLETE}
    assert optuna.trial.TrialState.FAIL in ended
    assert states.count(optuna.trial.TrialState.FAIL) == sum(
        study.trials[n].state == optuna.trial.TrialState.FAIL for n in running_at_signal)
    waiting = states.count(optuna.trial.TrialState.WAITING)
    assert waiting + states.count(optuna.trial.TrialState.COMPLETE) == 40  # the budget: failed ones replaced


def test_sigterm_to_one_job_of_a_joblib_sweep_keeps_its_record_and_the_sweep_goes_on(tmp_path):
    """kill <pid> of one running job (not the sweep): that job writes its record (completed: false) and the
    sweep goes on; raised into the pool, joblib would stop the other running job before it wrote its own."""
    sweep = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "impc_bench", "-m", "hydra/launcher=joblib",
                             "hydra.launcher.n_jobs=2", "controller=tdc", "duration=6", "output.plots=false",
                             "output.chunk_seconds=1", "seed=0,1,2", f"hydra.sweep.dir={sweep}"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 180
    while time.time() < deadline and not any(p.stat().st_size > 0 for p in sweep.glob("0_*/.timeseries.csv*")):
        time.sleep(0.05)
    (marker,) = sweep.glob("0_*/.impc-running")
    os.kill(int(marker.read_text()), signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    summaries = {p.parent.name[0]: json.loads(p.read_text()) for p in sweep.glob("*/summary.json")}
    assert sorted(summaries) == ["0", "1", "2"]
    assert summaries["0"]["completed"] is False and summaries["0"]["simulated_s"] > 0
    assert summaries["1"]["completed"] is True and summaries["2"]["completed"] is True


def test_a_second_signal_and_a_burst_wait_for_the_record(tmp_path):
    """Ctrl-C then SIGTERM twice (a sweep's parent passing it on, a supervisor repeating itself) while a chunked
    run stops: the burst is held back until the record is whole (exit 130, every recorded step kept); only a
    signal ESCAPE_AFTER_S after the first would stop it at once."""
    folder, proc = _chunked_run(tmp_path)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    for _ in range(2):
        time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["completed"] is False and summary["rms_error_deg"] and summary["simulated_s"] > 0
    assert len(pd.read_csv(folder / "timeseries.csv")) == round(summary["simulated_s"] / 0.001)


def test_a_signal_while_hydra_makes_a_jobs_folder_is_handed_to_the_job_not_raised_into_hydra():
    """Between Hydra's making of a job's folder (.hydra/, the log) and the job's task, a signal is held and
    handed to the job (which writes its record), never raised where it would leave .hydra/ without a
    summary.json; an in-process sweep holds again between its jobs, and not once one has stopped."""
    from impc_bench.util import interrupts

    previous = interrupts.install()
    try:
        interrupts.hold_job_setup(sweep=True)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)  # (the handler runs: noted, not raised)
        assert interrupts.release_job_setup() == signal.SIGTERM
        assert interrupts.release_job_setup() is None  # consumed
        interrupts.hold_between_jobs()  # a signal arrived: the sweep stops, nothing is held again
        interrupts.forget()  # (the job wrote its record; a later signal is raised, not held)
        with pytest.raises(interrupts.Interrupted):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
        interrupts.forget()
        interrupts.hold_job_setup(sweep=True)
        assert interrupts.release_job_setup() is None  # no signal: nothing handed on
        interrupts.hold_between_jobs()
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        interrupts.end_job_holds()  # after the last job: what received() reports, the CLI exits 130
        assert interrupts.received() == signal.SIGINT
    finally:
        interrupts.forget()
        interrupts.uninstall(previous)


def test_a_pool_job_stopped_while_its_folder_was_made_gets_a_record(tmp_path):
    """Seventeenth pass: a joblib sweep stopped while a worker was still making a job's folder (.hydra/ written, the
    job's handler not yet in place) left it without summary.json and with a stale running marker; the CLI now
    writes that job's record (its configuration, hash, completed: false) and drops the dead job's marker."""
    import json

    from omegaconf import OmegaConf

    from impc_bench.app import record_unstarted_jobs
    from impc_bench.study.aggregate import summary_problem
    from impc_bench.study.compose import compose_config
    from impc_bench.util import interrupts

    job, done = tmp_path / "0_seed=0", tmp_path / "1_seed=1"
    for folder in (job, done):
        (folder / ".hydra").mkdir(parents=True)
        OmegaConf.save(compose_config(["controller=tdc", "duration=0.1"]), folder / ".hydra" / "config.yaml")
    (job / ".hydra" / "overrides.yaml").write_text("- seed=0\n")
    (job / interrupts.RUNNING_MARKER).write_text("999999999")  # a pid that is not alive
    (done / "summary.json").write_text('{"kept": true}')
    interrupts.set_sweep_folder(tmp_path)
    try:
        record_unstarted_jobs(143)
    finally:
        interrupts.set_sweep_folder(None)
    record = json.loads((job / "summary.json").read_text())
    assert summary_problem(record) is None and record["completed"] is False and record["controller"] == "tdc"
    assert "SIGTERM before the job's run began" in record["interrupted"] and record["config_hash"]
    assert record["overrides"] == ["seed=0"] and not (job / interrupts.RUNNING_MARKER).exists()
    assert json.loads((done / "summary.json").read_text()) == {"kept": True}  # a record is never replaced


_MAP_SCRIPT = '''
import sys, time
from impc_bench.study.launch import Launcher
from impc_bench.util import interrupts

def task(i):
    end = time.time() + 0.4  # busy, as an episode is; and like the episode loop it returns on a signal
    try:
        while time.time() < end:
            pass
    except KeyboardInterrupt:
        pass
    return i

if __name__ == "__main__":
    interrupts.install()
    interrupts.started()
    with open(sys.argv[1], "a") as out:
        def record(i, result):
            out.write(f"{result}\\n")
            out.flush()
        try:
            Launcher(kind="local", workers=2).map(task, list(range(64)), local_chunksize=16, on_result=record)
        except interrupts.Interrupted:
            sys.exit(143)
    sys.exit(0)
'''


@pytest.mark.parametrize("whom", ["group", "parent"])
def test_sigterm_to_a_local_map_kills_its_workers_at_once_and_keeps_what_was_recorded(tmp_path, whom):
    """Launcher.map (a benchmark's test phase) stopped by SIGTERM, to its process group or to the parent alone,
    while each worker is inside a chunk of 16 tasks of 0.4 s: the map raises within a second or two and no
    worker outlives it. A task returns on the signal, as an episode does (its loop keeps what it recorded), so
    a worker went on to the next task of its chunk: the pool's own exit waited for the running chunks (~6 s
    here; minutes for the benchmark's chunks of 183 test episodes)."""
    import signal
    import time

    script, out = tmp_path / "map.py", tmp_path / "out.txt"
    script.write_text(_MAP_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script), str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and not (out.is_file() and out.read_text().count("\n") >= 1):
        time.sleep(0.02)  # the first chunk returned: each worker is inside its next one
    assert proc.poll() is None, proc.communicate()[1][-2000:]
    signalled = time.time()
    if whom == "group":
        os.killpg(proc.pid, signal.SIGTERM)
    else:
        proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    took = time.time() - signalled
    assert proc.returncode == 143, err[-2000:]
    assert took < 2.5, f"{took:.1f} s from SIGTERM to the map's end"
    time.sleep(0.3)
    with pytest.raises(ProcessLookupError):  # no worker outlived it
        os.killpg(proc.pid, 0)
    assert out.read_text().splitlines() == [str(i) for i in range(len(out.read_text().splitlines()))]
